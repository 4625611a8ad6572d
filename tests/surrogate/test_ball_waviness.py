"""Ball waviness in the simulator: the selection rules of the literature and the linear response of
docs/model.md section 4.5 (k = 2l: axial at 2l f_b, radial at 2l f_b +/- f_c; odd orders cancel), from the
relative-periodic orbit the simulator shoots (docs/model.md 4.6) and checked against the transient."""

import math
from dataclasses import replace

import numpy as np
import pytest

from surrogate.errors import InvalidInputError
from surrogate.physics.assembly import Assembly, static_equilibrium
from surrogate.physics.kinematics import frequencies
from surrogate.physics.simulate import Options, Run, simulate
from surrogate.physics.system import RPM
from surrogate.physics.waviness import Waviness

SPEED = 5000 * RPM
AMP = 0.01e-6
TRANSIENT = Options(method="transient", settle_decay=3e-3, window_periods=4)  # shorter than the default


@pytest.fixture(scope="module")
def runs_and_results(table1):
    z = table1.bearing.ball_count
    in_phase = tuple((0.3,) for _ in range(z))
    runs = [Run(Waviness.single(2, AMP, "ball"), SPEED), Run(Waviness.single(3, AMP, "ball"), SPEED),
            Run(Waviness.single(4, AMP, "ball"), SPEED),
            Run(Waviness((2,), (AMP,), (0.0,), "ball", ball_phases=in_phase), SPEED),
            Run(Waviness((2, 4), (AMP, AMP), (0.0, 1.0), "ball", seed=4), SPEED)]
    return runs, simulate(table1, runs).results


def test_the_shot_orbit_agrees_with_the_transient(table1, runs_and_results):
    """The independent method: RMS to 0.1 % (its window and settle error at these short options), the lines to
    1 % (its off-bin peaks); one order and two orders (period 2 pi / (gcd omega_b))."""
    runs, shot = runs_and_results
    picked = [0, 2, 4]
    slow = simulate(table1, [runs[i] for i in picked], TRANSIENT).results
    for i, b in zip(picked, slow):
        a = shot[i]
        assert a.method == "periodic" and b.method == "transient" and a.converged
        assert a.radial_rms == pytest.approx(b.radial_rms, rel=1e-3)
        assert a.axial_rms == pytest.approx(b.axial_rms, rel=1e-3)
        for ln in sorted(a.lines, key=lambda x: -max(x.radial, x.axial))[:3]:
            kind = "axial" if ln.axial > ln.radial else "radial"
            got, _ = _line(b, ln.frequency, kind)
            assert got == pytest.approx(getattr(ln, kind), rel=0.01), (runs[i].waviness.orders, ln.frequency)


def _line(result, f, kind):
    lines = [ln for ln in result.lines if abs(ln.frequency - f) < 2e-3 * f]
    return max((getattr(ln, kind) for ln in lines), default=0.0), lines


def closed_form(system, waviness: Waviness):
    """Axial amplitude at k f_b, forward and backward whirl radii at k f_b +/- f_c [m] (docs/model.md 4.5)."""
    asm = Assembly.build(system)
    eq = static_equilibrium(asm)
    z, k, c = asm.ball_count, waviness.orders[0], waviness.amplitudes[0]
    alpha = asm.preload_contact_angle
    kn = 1.5 * asm.hertz_constant * math.sqrt(asm.preload_deflection)
    phi = waviness.phases_per_ball(z)[:, 0]
    beta = 2 * np.pi * np.arange(z) / z
    fr = frequencies(system.bearing, SPEED)
    m = asm.mass

    def response(force, f, d):
        w = 2 * np.pi * f
        return force / abs(eq.stiffness[d, d] - m * w * w + 1j * eq.damping[d, d] * w)

    axial = response(2 * c * kn * math.sin(alpha) * abs(np.exp(1j * phi).sum()), k * fr.ball_spin, 2)
    forward = response(c * kn * math.cos(alpha) * abs(np.exp(1j * (phi + beta)).sum()), k * fr.ball_spin + fr.cage, 0)
    backward = response(c * kn * math.cos(alpha) * abs(np.exp(1j * (beta - phi)).sum()), k * fr.ball_spin - fr.cage, 0)
    return axial, forward, backward


def test_even_orders_give_axial_lines_at_2l_fb_and_radial_at_2l_fb_plus_minus_fc(table1, runs_and_results):
    fr = frequencies(table1.bearing, SPEED)
    runs, results = runs_and_results
    for run, res in zip(runs[:3:2], results[:3:2]):  # orders 2 and 4
        k = run.waviness.orders[0]
        strongest_axial = max(res.lines, key=lambda ln: ln.axial)
        assert strongest_axial.frequency == pytest.approx(k * fr.ball_spin, rel=1e-9)
        radial = sorted(res.lines, key=lambda ln: -ln.radial)[:2]
        assert sorted(ln.frequency for ln in radial) == pytest.approx(
            [k * fr.ball_spin - fr.cage, k * fr.ball_spin + fr.cage], rel=1e-9)
        assert res.converged and not res.contact_lost and res.method == "periodic"
    assert 2 * fr.ball_spin + fr.cage == pytest.approx(586.7, abs=0.05)  # in the 571 Hz +/- 5 % band
    assert 571 * 0.95 < 2 * fr.ball_spin + fr.cage < 571 * 1.05


def test_odd_orders_cancel_between_the_two_contacts(runs_and_results):
    _, results = runs_and_results
    even, odd = results[0], results[1]
    assert odd.radial_rms < 1e-9 * even.radial_rms and odd.axial_rms < 1e-9 * even.axial_rms


def test_the_linear_response_matches_the_closed_form(table1, runs_and_results):
    fr = frequencies(table1.bearing, SPEED)
    runs, results = runs_and_results
    for run, res in zip(runs[:4], results[:4]):
        k = run.waviness.orders[0]
        if k % 2:
            continue
        axial, forward, backward = closed_form(table1, run.waviness)
        got_axial, _ = _line(res, k * fr.ball_spin, "axial")
        got_fwd, _ = _line(res, k * fr.ball_spin + fr.cage, "radial")
        got_bwd, _ = _line(res, k * fr.ball_spin - fr.cage, "radial")
        assert got_axial == pytest.approx(axial, rel=0.02)
        scale = max(forward, backward, axial)  # (identical balls in phase: no radial line at all)
        assert got_fwd == pytest.approx(forward, rel=0.02, abs=1e-3 * scale)
        assert got_bwd == pytest.approx(backward, rel=0.02, abs=1e-3 * scale)


def test_identical_balls_in_phase_excite_no_radial_line(runs_and_results):
    _, results = runs_and_results
    random_phases, in_phase = results[0], results[3]
    assert in_phase.radial_rms < 1e-3 * random_phases.radial_rms
    assert in_phase.axial_rms > random_phases.axial_rms  # Z in phase against a random sum of Z phasors


def test_ball_waviness_input_is_checked(table1):
    with pytest.raises(InvalidInputError, match="ball_phases"):
        Waviness((2,), (AMP,), race="outer", ball_phases=((0.0,),) * 8)
    with pytest.raises(InvalidInputError, match="one row per ball"):
        simulate(table1, [Run(Waviness((2,), (AMP,), race="ball", ball_phases=((0.0,),) * 7), SPEED)])
    loaded = replace(table1, operation=replace(table1.operation, radial_load=50.0))
    with pytest.raises(InvalidInputError, match="no periodic steady state under a radial load"):
        simulate(loaded, [Run(Waviness.single(2, AMP, "ball"), SPEED)], Options(method="periodic"))
    a, b = Waviness.single(2, AMP, "ball").phases_per_ball(8), Waviness((2,), (AMP,), race="ball", seed=1)
    assert not np.allclose(a, b.phases_per_ball(8)) and np.allclose(a, Waviness.single(2, AMP, "ball")
                                                                     .phases_per_ball(8))


def test_three_phase_patterns_bound_every_phase_set(table1):
    """docs/model.md 4.5: in phase -> axial only, phi_j = -/+ 2 pi j / Z -> one whirl only, each the closed form's
    Z times one ball's line (simulated); the closed form of any random phase set stays below every pattern's line,
    and the three squared phase sums of a set add to at most Z^2 (Parseval)."""
    z = table1.bearing.ball_count
    beta = 2 * np.pi * np.arange(z) / z
    patterns = {"in phase": (np.zeros(z), 0), "forward": (-beta, 1), "backward": (beta, 2)}
    waviness = {name: Waviness((2,), (AMP,), (0.0,), "ball", ball_phases=tuple((p,) for p in ph))
                for name, (ph, _) in patterns.items()}
    res = dict(zip(patterns, simulate(table1, [Run(w, SPEED) for w in waviness.values()]).results))
    fr = frequencies(table1.bearing, SPEED)
    freqs = ((2 * fr.ball_spin, "axial"), (2 * fr.ball_spin + fr.cage, "radial"), (2 * fr.ball_spin - fr.cage, "radial"))
    worst = {}
    for name, (ph, which) in patterns.items():
        sums = [abs(np.exp(1j * (ph + n * beta)).sum()) for n in (0, 1, -1)]
        assert sums[which] == pytest.approx(z) and sum(sums) == pytest.approx(z)  # all of Z in one line
        expected = closed_form(table1, waviness[name])
        got = [_line(res[name], f, kind)[0] for f, kind in freqs]
        assert got[which] == pytest.approx(expected[which], rel=0.01), name
        assert all(g < 1e-3 * got[which] for i, g in enumerate(got) if i != which), name
        worst[which] = got[which]
    rng = np.random.default_rng(11)
    for _ in range(50):
        phi = rng.uniform(0, 2 * np.pi, z)
        s0, s1, sm1 = (abs(np.exp(1j * (phi + n * beta)).sum()) for n in (0, 1, -1))
        assert max(s0, s1, sm1) <= z + 1e-9 and s0 ** 2 + s1 ** 2 + sm1 ** 2 <= z ** 2 + 1e-9
        lines = closed_form(table1, Waviness((2,), (AMP,), (0.0,), "ball", ball_phases=tuple((p,) for p in phi)))
        assert all(x <= worst[i] * 1.01 for i, x in enumerate(lines))
