"""The inner race's steady state by shooting: its orbit closes turned by omega_s T_i (docs/model.md 4.6).

Checked against the transient, the independent method (same model, no symmetry assumed): RMS and lines agree;
the lines are exactly at f_s + m Z f_i with the whirl direction the selection rule gives; what the lines carry
adds up to the RMS; a radial load (no symmetry) hands the inner race back to the transient."""

from dataclasses import replace

import numpy as np
import pytest

from surrogate.physics.assembly import Assembly
from surrogate.physics.dynamics import axisymmetric, inner_pass_period, turn, turn_matrix
from surrogate.physics.kinematics import frequencies
from surrogate.physics.response import whirl_radii
from surrogate.physics.simulate import Options, grid_runs, simulate
from surrogate.physics.system import RPM

SPEED = 5000 * RPM
AMP = 0.05e-6


@pytest.fixture(scope="module")
def shot(table1):
    return simulate(table1, grid_runs([1, 7, 8, 9, 17], [AMP], [SPEED], race="inner"))


def test_shooting_agrees_with_the_transient(table1, shot):
    """Orders 7 (radial) and 8 (axial): RMS to 1e-4 (the transient's settle and window error), the strongest
    line to 1 % (the transient's off-bin peak estimate)."""
    runs = [r.run for r in shot.results if r.run.waviness.orders[0] in (7, 8)]
    slow = simulate(table1, runs, Options(method="transient")).results
    fast = [r for r in shot.results if r.run.waviness.orders[0] in (7, 8)]
    for a, b in zip(fast, slow):
        assert a.method == "periodic" and b.method == "transient" and a.converged and b.converged
        assert a.radial_rms == pytest.approx(b.radial_rms, rel=1e-4, abs=1e-4 * AMP)
        assert a.axial_rms == pytest.approx(b.axial_rms, rel=1e-4, abs=1e-4 * AMP)
        top_a = max(a.lines, key=lambda ln: max(ln.radial, ln.axial))
        top_b = max(b.lines, key=lambda ln: max(ln.radial, ln.axial))
        assert top_a.frequency == pytest.approx(top_b.frequency, rel=2e-4)
        assert max(top_a.radial, top_a.axial) == pytest.approx(max(top_b.radial, top_b.axial), rel=0.01)


def test_lines_sit_at_shaft_plus_multiples_of_the_inner_pass_frequency_with_the_rule_s_whirl(table1, shot):
    """k = lZ + 1: a forward whirl at l Z f_i + f_s; k = lZ - 1: a backward one at l Z f_i - f_s; k = lZ: the
    axial line l Z f_i; k = 1: the shaft centre whirls forward at f_s (no static offset in the fixed frame)."""
    f = frequencies(table1.bearing, SPEED)
    fi, fs = f.shaft - f.cage, f.shaft
    z = table1.bearing.ball_count
    expect = {1: (fs, "forward"), 7: (z * fi - fs, "backward"), 9: (z * fi + fs, "forward"),
              17: (2 * z * fi + fs, "forward"), 8: (z * fi, "axial")}
    for r in shot.results:
        k = r.run.waviness.orders[0]
        freq, kind = expect[k]
        top = max(r.lines, key=lambda ln: max(ln.radial, ln.axial))
        assert top.frequency == pytest.approx(freq, rel=1e-9), k
        if kind == "axial":
            assert top.axial > 1e3 * top.radial
            continue
        i = int(np.argmin(np.abs(_line_freqs(r) - freq)))
        fwd, bwd = whirl_radii(_phasors(r)[i])
        assert (fwd > 1e6 * bwd) if kind == "forward" else (bwd > 1e6 * fwd), k
        assert r.radial_offset == 0.0


def test_the_lines_carry_the_whole_rms(shot):
    """Parseval over all time: the squared radial lines add up to the radial RMS squared, the axial ones (peak)
    to twice the axial RMS squared."""
    for r in shot.results:
        rad = sum(ln.radial ** 2 for ln in r.lines)
        ax = sum(ln.axial ** 2 for ln in r.lines) / 2
        scale = AMP ** 2 * 1e-12
        assert rad == pytest.approx(r.radial_rms ** 2, rel=1e-6, abs=scale)
        assert ax == pytest.approx(r.axial_rms ** 2, rel=1e-6, abs=scale)


def test_the_turn_is_a_rotation_and_its_matrix_is_the_same_map(table1):
    rng = np.random.default_rng(3)
    x = rng.normal(size=(4, 6))
    alpha = rng.uniform(-3, 3, size=4)
    np.testing.assert_allclose(turn(x, alpha), (turn_matrix(alpha) @ x[..., None])[..., 0], rtol=1e-14)
    np.testing.assert_allclose(np.linalg.norm(turn(x, alpha)[:, :2], axis=1), np.linalg.norm(x[:, :2], axis=1))
    asm = Assembly.build(table1)
    f = frequencies(table1.bearing, SPEED)
    assert float(inner_pass_period(asm, SPEED)) == pytest.approx(1 / f.bpfi, rel=1e-12)


def test_a_radial_load_hands_the_inner_race_to_the_transient(table1):
    loaded = replace(table1, operation=replace(table1.operation, radial_load=50.0))
    assert axisymmetric(Assembly.build(table1)) and not axisymmetric(Assembly.build(loaded))
    r = simulate(loaded, grid_runs([8], [AMP], [SPEED], race="inner"), Options(window_periods=8)).results[0]
    assert r.method == "transient"


def _line_freqs(r):
    return np.array([ln.frequency for ln in r.lines])


def _phasors(r):
    """(X, Y, Z) of every line of a run, from the simulator's line spectrum (the lines keep them)."""
    return np.array([ln.phasor for ln in r.lines])
