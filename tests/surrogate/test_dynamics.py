"""Properties of the simulator: analytic small-amplitude forces and responses, linearity, zero waviness,
step and settle-time independence, agreement of the two steady-state methods, resonance, loss of contact."""

import math
from dataclasses import replace

import numpy as np
import pytest

from surrogate.errors import InvalidInputError
from surrogate.physics.assembly import Assembly, contact_forces, static_equilibrium
from surrogate.physics.contact import contact_stiffness
from surrogate.physics.dynamics import DISCRETISATION_RTOL, Batch, excitation
from surrogate.physics.kinematics import frequencies
from surrogate.physics.simulate import Options, Run, grid_runs, simulate
from surrogate.physics.system import RPM, Operation, System
from surrogate.physics.waviness import Waviness

SRC = "docs/model.md section 4 (small-amplitude force amplitudes)"


def _forces_on_fixed_shaft(system, order, amp, n=64):
    """Bearing force on a shaft held at its equilibrium over one ball-pass period, shape (n, 3)."""
    asm = Assembly.build(system)
    eq = static_equilibrium(asm)
    batch = Batch.from_runs([(Waviness.single(order, amp), system.operation.speed)])
    f = frequencies(system.bearing, system.operation.speed)
    out = []
    for t in np.arange(n) / (n * f.bpfo):
        c, s, w = excitation(asm, batch, np.array([t]))
        out.append(contact_forces(asm, eq.displacement[None], c, s, w)[0])
    return np.array(out), asm


def _kn_alpha(asm):
    return contact_stiffness(asm.system.operation.preload_per_ball, asm.hertz_constant), asm.preload_contact_angle


def test_radial_force_of_order_z_plus_minus_one(table1):
    for k in (7, 9):
        f, asm = _forces_on_fixed_shaft(table1, k, 0.1e-6)
        kn, alpha = _kn_alpha(asm)
        expected = 4 * kn * 0.1e-6 * math.cos(alpha) ** 2
        assert expected == pytest.approx(4.85, rel=0.01), SRC
        magnitude = np.hypot(f[:, 0], f[:, 1])
        np.testing.assert_allclose(magnitude, expected, rtol=0.03, err_msg=SRC)  # a rotating force
        # no pulsating axial force (a constant one of 0.6 % remains from the Hertz curvature: sum of w^2)
        assert np.ptp(f[:, 2]) < 1e-6 * expected


def test_axial_force_of_order_z(table1):
    f, asm = _forces_on_fixed_shaft(table1, 8, 0.1e-6)
    kn, alpha = _kn_alpha(asm)
    expected = 8 * kn * 0.1e-6 * math.sin(alpha) * math.cos(alpha)
    assert expected == pytest.approx(2.67, rel=0.01), SRC
    amplitude = 0.5 * (f[:, 2].max() - f[:, 2].min())
    assert amplitude == pytest.approx(expected, rel=0.03), SRC
    np.testing.assert_allclose(np.hypot(f[:, 0], f[:, 1]), 0.0, atol=1e-3 * expected)


def test_linear_response_matches_dynamic_stiffness(table1):
    """Force / |k - m w^2 + i c w| at w = 2 pi BPFO; radially a circular whirl, axially RMS = amplitude / sqrt 2."""
    amp = 0.02e-6
    sim = simulate(table1, grid_runs([8, 9], [amp], [table1.operation.speed]))
    asm = Assembly.build(table1)
    eq = static_equilibrium(asm)
    kn, alpha = _kn_alpha(asm)
    m = table1.operation.shaft_mass
    w = 2 * math.pi * frequencies(table1.bearing, table1.operation.speed).bpfo
    dyn = [abs(eq.stiffness[i, i] - m * w * w + 1j * eq.damping[i, i] * w) for i in (0, 2)]
    radial = 4 * kn * amp * math.cos(alpha) ** 2 / dyn[0]
    axial = 8 * kn * amp * math.sin(alpha) * math.cos(alpha) / dyn[1] / math.sqrt(2)
    r8, r9 = sim.results
    assert r9.radial_rms == pytest.approx(radial, rel=0.03), SRC
    assert r8.axial_rms == pytest.approx(axial, rel=0.03), SRC
    assert r9.radial_velocity_rms == pytest.approx(radial * w, rel=0.03)
    assert r8.axial_velocity_rms == pytest.approx(axial * w, rel=0.03)
    # the squares of the line amplitudes add up to the RMS (radial) or twice the mean square (axial)
    assert math.sqrt(sum(ln.radial ** 2 for ln in r9.lines)) == pytest.approx(r9.radial_rms, rel=1e-6)
    assert math.sqrt(sum(ln.axial ** 2 for ln in r8.lines) / 2) == pytest.approx(r8.axial_rms, rel=1e-6)


@pytest.mark.parametrize("order", [7, 8, 9, 16, 17])
def test_response_is_linear_at_small_amplitude(table1, order):
    sim = simulate(table1, grid_runs([order], [0.02e-6, 0.04e-6], [table1.operation.speed]))
    a, b = sim.results
    main = "axial_rms" if order % 8 == 0 else "radial_rms"
    assert getattr(b, main) / getattr(a, main) == pytest.approx(2.0, rel=0.01)


def test_zero_waviness_gives_zero_induced_response():
    for op in (Operation(), Operation(radial_load=200.0, axial_load=40.0)):
        system = System(operation=op)
        sim = simulate(system, grid_runs([9], [0.0], [op.speed]))
        r = sim.results[0]
        assert r.radial_rms == 0.0 and r.axial_rms == 0.0
        assert r.radial_velocity_rms == 0.0 and r.lines == ()


def test_radial_load_makes_ball_pass_vibration_that_the_difference_removes():
    """With a radial load the perfect bearing itself vibrates at BPFO (varying compliance); the induced
    response of a tiny waviness must be tiny, not that vibration."""
    system = System(operation=Operation(radial_load=200.0))
    sim = simulate(system, grid_runs([9], [1e-12, 2e-12], [5000 * RPM]))
    a, b = sim.results
    assert a.radial_rms < 1e-12
    assert b.radial_rms / a.radial_rms == pytest.approx(2.0, rel=0.01)


def test_halving_the_step_changes_rms_less_than_the_stated_error(table1):
    runs = grid_runs([2, 7, 8, 17, 24, 41], [0.1e-6], [1000 * RPM, 5000 * RPM])
    coarse = simulate(table1, runs)
    fine = simulate(table1, runs, Options(points_per_cycle=48))
    assert fine.steps_per_period >= 2 * coarse.steps_per_period - 8
    for a, b in zip(coarse.results, fine.results):
        for name in ("radial_rms", "axial_rms"):
            ref = getattr(b, name)
            if ref > 1e-3 * max(b.radial_rms, b.axial_rms):
                assert getattr(a, name) == pytest.approx(ref, rel=DISCRETISATION_RTOL), (a.run, name)


def test_transient_agrees_with_periodic_and_does_not_depend_on_settle_time(table1):
    """The periodic orbit needs no transient; the transient integration must reach the same answer, and doubling
    its settle time must change the RMS by less than 0.5 %."""
    runs = grid_runs([7, 8, 16], [0.1e-6], [4000 * RPM])
    per = simulate(table1, runs)
    tr = simulate(table1, runs, Options(method="transient"))
    tr2 = simulate(table1, runs, Options(method="transient", settle_scale=2.0))
    for p, a, b in zip(per.results, tr.results, tr2.results):
        name = "axial_rms" if p.run.waviness.orders[0] % 8 == 0 else "radial_rms"
        assert getattr(b, name) == pytest.approx(getattr(a, name), rel=5e-3)
        assert getattr(a, name) == pytest.approx(getattr(p, name), rel=1e-3)
        assert a.method == "transient" and p.method == "periodic"


def test_radial_response_peaks_where_bpfo_meets_the_radial_natural_frequency(table1):
    speeds = np.arange(3400.0, 3950.0, 10.0)
    sim = simulate(table1, grid_runs([9], [0.02e-6], speeds * RPM))
    rms = np.array([r.radial_rms for r in sim.results])
    peak_rpm = speeds[int(np.argmax(rms))]
    f_n = sim.natural_frequencies()["radial"]
    bpfo_per_rpm = frequencies(table1.bearing, RPM).bpfo
    predicted = f_n / bpfo_per_rpm
    assert predicted == pytest.approx(3658.0, rel=1e-3), "docs/model.md section 4.3: 209.0 Hz / BPFO per rpm = 3658 rpm"
    assert peak_rpm == pytest.approx(predicted, abs=15.0)  # the speed grid is 10 rpm; damping shifts it < 0.3 %
    # zeta = 0.05: 10 x static at resonance, 5.9 x at 0.926 omega_n (3400 rpm): the peak stands 1.7 x above it
    assert rms.max() > 1.5 * rms[0] and rms.max() > 1.5 * rms[-1]


def test_large_radial_load_reports_loss_of_contact():
    system = System(operation=Operation(radial_load=550.0))
    sim = simulate(system, grid_runs([9], [0.05e-6], [5000 * RPM]))
    r = sim.results[0]
    assert r.contact_lost and r.min_ball_load == 0.0
    assert r.converged


def test_large_waviness_unloads_balls_under_preload_only(table1):
    """The approach of a ball changes by about w cos(alpha): a 2 um lobe exceeds delta_0 = 1.15 um."""
    sim = simulate(table1, grid_runs([9], [0.1e-6, 2.0e-6], [5000 * RPM]))
    small, large = sim.results
    assert not small.contact_lost and small.min_ball_load > 5.0
    assert large.contact_lost and large.min_ball_load == 0.0


def test_spectrum_of_two_orders_adds_in_the_linear_range(table1):
    """Orders 7 and 9 both drive lines at BPFO (forward and backward whirl); 8 drives the axial line."""
    speed = table1.operation.speed
    both = simulate(table1, [Run(Waviness((9, 8), (0.02e-6, 0.02e-6)), speed)]).results[0]
    single = simulate(table1, grid_runs([9, 8], [0.02e-6], [speed])).results
    assert both.radial_rms == pytest.approx(single[0].radial_rms, rel=0.01)
    assert both.axial_rms == pytest.approx(single[1].axial_rms, rel=0.01)


def test_periodic_method_refuses_inner_race_and_balls_under_a_radial_load(table1):
    """The relative-periodic orbits of the inner race and the balls need a system that looks the same from every
    angle."""
    loaded = replace(table1, operation=replace(table1.operation, radial_load=50.0))
    with pytest.raises(InvalidInputError, match="race = 'inner' .*no periodic steady state under a radial load"):
        simulate(loaded, grid_runs([9], [0.05e-6], [5000 * RPM], race="inner"), Options(method="periodic"))
    with pytest.raises(InvalidInputError, match="race = 'ball' .*under a radial load"):
        simulate(loaded, grid_runs([2], [0.05e-6], [5000 * RPM], race="ball"), Options(method="periodic"))


def test_transient_needs_damping():
    system = System(operation=Operation(damping_ratio=0.0))
    with pytest.raises(InvalidInputError, match="damping_ratio"):
        simulate(system, grid_runs([9], [0.05e-6], [5000 * RPM]), Options(method="transient"))
    # the periodic orbit exists without damping away from resonance
    r = simulate(system, grid_runs([9], [0.02e-6], [5000 * RPM])).results[0]
    assert r.converged and r.radial_rms > 0


def test_runs_shooting_cannot_settle_fall_back_to_the_transient_alone(table1):
    """Past loss of contact at resonance (order 9, 1.2 um, 3670 rpm) the shooting Newton does not converge; that
    run alone goes to the transient, the others of its batch keep their periodic orbits, no warning leaks."""
    sim = simulate(table1, grid_runs([9], [0.05e-6, 1.2e-6], [3670 * RPM, 5000 * RPM]))
    methods = {(round(r.run.waviness.amplitudes[0] * 1e6, 2), round(r.run.speed / RPM)): r.method
               for r in sim.results}
    assert methods[(1.2, 3670)] == "transient"
    assert methods[(0.05, 3670)] == methods[(0.05, 5000)] == "periodic"
    bad = [r for r in sim.results if r.run.waviness.amplitudes[0] > 1e-6 and round(r.run.speed / RPM) == 3670][0]
    assert bad.contact_lost and np.isfinite(bad.radial_rms)
    # the transient takes it on the steps it needs by itself: the same numbers alone and beside order 40, and
    # under a campaign's fixed steps for a higher order
    alone = simulate(table1, grid_runs([9], [1.2e-6], [3670 * RPM])).results[0]
    beside = simulate(table1, grid_runs([9], [1.2e-6], [3670 * RPM]) + grid_runs([40], [0.05e-6], [3670 * RPM]),
                      Options(steps_per_period=4 * sim.steps_per_period)).results[0]
    assert alone.method == beside.method == "transient"
    assert beside.radial_rms == alone.radial_rms == bad.radial_rms


def test_converged_means_a_steady_state_was_reached_also_when_it_is_not_periodic(table1):
    """Inner-race lines l Z f_i +/- f_s are no harmonics of one period: the steadiness check must not read their
    beats as drift (orders 7 and 9 were once reported unconverged although their RMS was right to 1 %), and must
    still refuse a window recorded before the switch-on transient has decayed."""
    from surrogate.physics.simulate import Options, grid_runs, simulate

    runs = grid_runs([6, 7, 8, 9], [0.05e-6], [5000 * RPM], "inner")
    settled = simulate(table1, runs, Options(method="transient")).results  # (the default shoots them)
    assert all(r.converged and r.method == "transient" for r in settled)
    assert settled[1].radial_rms > 1e-8 and settled[3].radial_rms > 1e-9  # real responses, judged
    early = simulate(table1, runs[1:2], Options(method="transient", settle_scale=0.02,
                                                window_periods=6)).results[0]
    assert not early.converged  # the 209 Hz mode still rings down through the window


def test_compiled_shooting_equals_the_numpy_right_hand_side(table1):
    """The compiled period integration does the numpy right-hand side's arithmetic: same orbits (to the
    shooting tolerance), same iterations, with and without a radial load (a perfect run that vibrates)."""
    from surrogate.physics.dynamics import periodic_steady_state, steps_per_period
    from surrogate.physics.waviness import Waviness

    for system in (table1, System(operation=Operation(radial_load=200.0))):
        asm = Assembly.build(system)
        eq = static_equilibrium(asm)
        batch = Batch.from_runs([(Waviness((k,), (a,), (0.3,)), s * RPM) for k in (2, 7, 8, 9, 17, 24)
                                 for a in (0.05e-6, 0.4e-6) for s in (1000, 5000)])
        n = steps_per_period(asm, eq, batch)
        fast = periodic_steady_state(asm, eq, batch, n)
        ref = periodic_steady_state(asm, eq, batch, n, compiled=False)
        assert fast.converged.all() and ref.converged.all()
        np.testing.assert_array_equal(fast.iterations, ref.iterations)
        # within 1e-9 of each run's amplitude: the shooting tolerance, far inside the discretisation error
        amp = batch.amplitudes.sum(axis=1)
        err = np.abs(fast.states[:, :, :3] - ref.states[:, :, :3]).max(axis=(1, 2)) / amp
        assert err.max() < 1e-9
    # the turned orbits of the inner race and the balls (their ball table is the kernel's other input)
    asm = Assembly.build(table1)
    eq = static_equilibrium(asm)
    batch = Batch.from_runs([(Waviness((k,), (0.1e-6,), (0.3,), race), 4000 * RPM) for k in (2, 4, 7, 9)
                             for race in ("inner", "ball")], asm.ball_count)
    n = steps_per_period(asm, eq, batch)
    fast = periodic_steady_state(asm, eq, batch, n)
    ref = periodic_steady_state(asm, eq, batch, n, compiled=False)
    assert fast.converged.all() and np.all(fast.turn != 0)
    np.testing.assert_array_equal(fast.iterations, ref.iterations)
    assert (np.abs(fast.states[:, :, :3] - ref.states[:, :, :3]).max() / 0.1e-6) < 1e-9


def test_compiled_transient_equals_the_numpy_right_hand_side(table1):
    """The transient on the compiled kernel (excitation tables per chunk of steps) does the numpy path's
    arithmetic: a perfect run, one race, a ball run and all three parts at once, at two speeds and steps, over
    more than one chunk and a chunk's remainder, with and without a radial load."""
    from surrogate.physics.dynamics import TRANSIENT_CHUNK, transient

    outer = Waviness((7, 15), (5e-9, 7e-9), (0.3, 1.0))
    inner = Waviness((7, 9), (6e-9, 9e-9), (0.5, 2.2), "inner")
    ball = Waviness((2, 3, 4), (5e-9, 2.6e-8, 5e-9), race="ball", seed=4)
    for system in (table1, System(operation=Operation(radial_load=200.0))):
        asm = Assembly.build(system)
        eq = static_equilibrium(asm)
        batch = Batch.from_runs([(None, 5000 * RPM), (outer, 5000 * RPM), (ball, 4000 * RPM),
                                 ((outer, inner, ball), 4000 * RPM)], asm.ball_count)
        step = np.array([1.0e-5, 1.0e-5, 1.2e-5, 1.2e-5])
        fast = transient(asm, eq, batch, step, TRANSIENT_CHUNK + 7, 300)
        ref = transient(asm, eq, batch, step, TRANSIENT_CHUNK + 7, 300, compiled=False)
        scale = np.abs(ref.states - ref.states[[0]]).max()
        assert scale > 0 and np.abs(fast.states - ref.states).max() < 1e-12 * scale


def test_the_compiled_kernel_caches_under_the_wavetol_cache_not_in_the_package(tmp_path):
    """Its machine code goes to $WAVETOL_CACHE/numba: a cache file inside the installed package would outlive an
    uninstall and shadow a later editable install."""
    import os
    import subprocess
    import sys
    from pathlib import Path

    import surrogate

    code = ("from surrogate.physics.simulate import simulate, grid_runs\n"
            "from surrogate.physics.system import System, RPM\n"
            "simulate(System(), grid_runs([7], [1e-7], [5000 * RPM]))\n")
    env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
    env["WAVETOL_CACHE"] = str(tmp_path)
    p = subprocess.run([sys.executable, "-c", code], env=env, timeout=300, capture_output=True, text=True)
    assert p.returncode == 0, p.stderr
    assert list((tmp_path / "numba").rglob("*rk4_tables*.nbi"))
    assert not list(Path(surrogate.__file__).parent.rglob("*.nbi"))
