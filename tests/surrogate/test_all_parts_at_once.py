"""Runs with several parts wavy at once (``Run.also``): the excitation of each part, one transient for all."""

import numpy as np
import pytest

from surrogate.errors import InvalidInputError
from surrogate.physics.assembly import Assembly
from surrogate.physics.dynamics import Batch, ball_excitation, excitation
from surrogate.physics.simulate import Options, Run, simulate
from surrogate.physics.system import RPM
from surrogate.physics.waviness import Waviness

OUTER = Waviness((7, 15, 16), (5e-9, 7e-9, 8e-9), (0.3, 1.0, 2.0), "outer")
INNER = Waviness((7, 8, 9), (6e-9, 8e-9, 9e-9), (0.5, 0.1, 2.2), "inner")
BALL = Waviness((2, 3, 4), (5e-9, 2.6e-8, 5e-9), (0.0, 0.0, 0.0), "ball", seed=4)
SHORT = Options(window_periods=6)
"""A short window (six cage revolutions, three per half of the steadiness check) for the runs with several
parts (a transient)."""


def test_the_excitation_of_parts_at_once_is_each_parts_own(table1):
    """Race heights add (outer and inner race meet the same ball on its two contacts); the balls' diameter
    change is the ball part's alone; at times that are no multiple of any period."""
    asm = Assembly.build(table1)
    z = asm.ball_count
    speed = 5000 * RPM
    both = Batch.from_runs([((OUTER, INNER, BALL), speed)], z)
    alone = [Batch.from_runs([(w, speed)], z) for w in (OUTER, INNER, BALL)]
    for t in (0.0, 1.234e-3, 0.0371):
        tt = np.array([t])
        c, s, w = excitation(asm, both, tt)
        parts = [excitation(asm, b, tt) for b in alone]
        np.testing.assert_allclose(c, parts[0][0], rtol=0, atol=1e-15)
        np.testing.assert_allclose(w, parts[0][2] + parts[1][2], rtol=0, atol=1e-22)
        np.testing.assert_allclose(parts[2][2], 0.0, atol=0)  # ball waviness moves no raceway
        np.testing.assert_allclose(ball_excitation(asm, both, tt), ball_excitation(asm, alone[2], tt), rtol=0,
                                   atol=1e-22)
    assert both.several_parts.all() and not both.inner.any() and not both.ball.any()


def test_parts_at_once_superpose_at_small_amplitudes(table1):
    """All three parts in one run (a transient over six cage revolutions) against the three parts alone on their
    exact steady states: the parts' lines lie at different frequencies, so their mean squares add (to the
    transient's spectral leakage); and the run's strongest lines are the parts' own, at their own frequencies."""
    speed = 5000 * RPM
    sim = simulate(table1, [Run(OUTER, speed, (INNER, BALL)), Run(OUTER, speed), Run(INNER, speed),
                            Run(BALL, speed)], SHORT)
    whole, *alone = sim.results
    assert whole.method == "transient" and whole.converged
    assert whole.as_dict()["race"] == "outer+inner+ball" and len(whole.as_dict()["parts"]) == 3
    for name, tol in (("radial_rms", 2e-3), ("axial_rms", 1e-2)):
        superposed = np.sqrt(sum(getattr(r, name) ** 2 for r in alone))
        assert getattr(whole, name) == pytest.approx(superposed, rel=tol), name
    own = [ln for r in alone for ln in r.lines]
    for ln in sorted(whole.lines, key=lambda x: -x.radial)[:4]:  # a part's own line, to the window's resolution
        near = [x for x in own if abs(x.frequency / ln.frequency - 1) < 1e-2]
        assert near and max(x.radial for x in near) == pytest.approx(ln.radial, rel=0.2), ln.frequency
    assert all(len(ln.phasor) == 3 for ln in whole.lines)  # the phasors the coupling check combines


def test_runs_with_several_parts_are_checked():
    with pytest.raises(InvalidInputError, match="also.*each part"):
        Run(OUTER, 5000 * RPM, (Waviness((3,), (1e-8,), race="outer"),))
    with pytest.raises(InvalidInputError, match="also.*Waviness"):
        Run(OUTER, 5000 * RPM, ("inner",))


def test_parts_at_once_have_no_periodic_steady_state(table1):
    with pytest.raises(InvalidInputError, match="race.*outer\\+inner.*no periodic steady state"):
        simulate(table1, [Run(OUTER, 5000 * RPM, (INNER,))], Options(method="periodic"))


def test_the_races_intermodulate_into_axial_lines_no_race_makes_alone(table1):
    """Outer order a and inner order b at the same ball: the Hertz contact's second-order term w_o w_i holds
    cos(a psi + b theta_i), and the sum over the balls keeps a + b = l Z axially, at |(a + b) f_c - b f_s|. For
    a = b = 8 at 4900 rpm: |2 Z f_c - 8 f_s| = 93.5 Hz, next to the 81.7 Hz axial mode; neither race alone has it,
    and it grows with the product of the amplitudes (docs/model.md section 7.2)."""
    from surrogate.physics.kinematics import frequencies

    speed = 4900 * RPM
    f = frequencies(table1.bearing, speed)
    expected = abs(2 * table1.bearing.ball_count * f.cage - 8 * f.shaft)
    runs = []
    for a in (0.02e-6, 0.01e-6):
        outer, inner = Waviness((8,), (a,), (0.3,)), Waviness((8,), (a,), (1.1,), "inner")
        runs += [Run(outer, speed, (inner,)), Run(outer, speed), Run(inner, speed)]
    res = simulate(table1, runs, SHORT).results

    def near(result):
        return max([ln.axial for ln in result.lines if abs(ln.frequency / expected - 1) < 2e-3], default=0.0)

    big, small = near(res[0]), near(res[3])
    assert res[0].converged and big > 0.05 * res[0].axial_rms
    assert near(res[1]) == near(res[2]) == near(res[4]) == near(res[5]) == 0.0
    assert big / small == pytest.approx(4.0, rel=0.05)
