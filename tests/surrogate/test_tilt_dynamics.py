"""The 5-DOF dynamics of a shaft that tilts (docs/model.md section 3.3): the 3-DOF shaft when the tilts are held,
the frequency response of the linearised 5-DOF shaft (gyroscopic coupling included) at small amplitude, a wave on
either bearing, and the conical mode a wave on one bearing excites."""

import math
from pathlib import Path

import numpy as np
import pytest

import surrogate
from allocator.config import load_case
from surrogate.physics.dynamics import Batch, excitation
from surrogate.physics.kinematics import cage_speed
from surrogate.physics.simulate import Run
from surrogate.physics.tilt import Shaft
from surrogate.physics.tilt_dynamics import TiltingShaft, simulate_tilting
from surrogate.physics.waviness import Waviness

CASE = Path(__file__).resolve().parents[1] / "data" / "tilt" / "table1_tilt.toml"
A = 0.01e-6


@pytest.fixture(scope="module")
def case():
    return load_case(CASE.read_text())


def runs(orders, rpm=5000.0, phase=0.3):
    return [Run(Waviness((k,), (A,), (phase,)), rpm * surrogate.RPM) for k in orders]


def test_with_the_tilts_held_the_centre_moves_as_the_3dof_shaft(case):
    """Table 1's symmetric pair: a wave on bearing 1 pushes the shaft and tilts it. Its translation is the 3-DOF
    shaft's to first order (a symmetric pair's stiffness keeps translation and tilt apart; the 4e-5 left grows as
    the amplitude squared, 1.0e-5 / 4.2e-5 / 1.7e-4 at 5 / 10 / 20 nm: the Hertz nonlinearity coupling the tilt's
    own change of every ball's approach back into the push), and with the tilts held
    (I_t = 1e6 kg m^2) every point of the axis moves with the centre, as the 3-DOF shaft (2e-10)."""
    system, settings = case
    shaft = settings.shaft
    orders = (7, 8, 9)
    three = surrogate.simulate(system, runs(orders)).results
    free = simulate_tilting(system, shaft, runs(orders))
    held = simulate_tilting(system, Shaft(shaft.bearing_spacing, 1e6, shaft.polar_inertia), runs(orders))
    for r3, f, h in zip(three, free, held):
        assert f.converged and h.converged
        assert f.radial_rms_m[2] == pytest.approx(r3.radial_rms, rel=1e-4, abs=1e-6 * A)
        assert f.axial_rms_m[2] == pytest.approx(r3.axial_rms, rel=1e-4, abs=1e-6 * A)
        assert h.radial_rms_m == pytest.approx([r3.radial_rms] * 3, rel=1e-8, abs=1e-6 * A)
    assert free[0].tilt_rms_rad > 0 and free[0].radial_rms_m[1] > 2 * free[0].radial_rms_m[2]


def test_small_waves_follow_the_linearised_5dof_shaft_with_its_gyroscopic_coupling(case):
    """At small amplitude the first line at bearing 2 of order Z + 1 on bearing 1 is H(w) F(w): F the line of
    the bearing's force and moment at rest (the wave alone, the shaft held), H = (K - w^2 M + i w (C + Omega G))^-1
    of the 5-DOF shaft; computed here from the model's forces, independently of the time integration."""
    system, settings = case
    shaft = settings.shaft
    model = TiltingShaft(system, shaft)
    rpm, k = 5000.0, 9
    (run,) = runs((k,), rpm)
    (res,) = simulate_tilting(system, shaft, [run])
    n = 512
    batch = Batch.from_runs([(run.waviness, run.speed)], model.asm.ball_count)
    period = 2 * math.pi / float(cage_speed(system.bearing, run.speed) * model.asm.ball_count)
    f = []
    for t in np.arange(n) * period / n:
        c, s, w = excitation(model.asm, batch, np.array([t]))
        f.append(model.forces(model.q_eq[None], c, s, w)[0] - model.forces(model.q_eq[None], c, s, 0 * w)[0])
    line = np.fft.rfft(np.array(f), axis=0)[1] * (2.0 / n)
    w = 2 * math.pi / period
    omega = run.speed
    g = np.zeros((5, 5))
    g[3, 4], g[4, 3] = shaft.polar_inertia * omega, -shaft.polar_inertia * omega
    h = np.linalg.inv(model.stiffness - w * w * np.diag(model.mass) + 1j * w * (np.diag(model.damping) + g))
    q = h @ line
    zb = model.zb[1]
    at_bearing_2 = np.array([q[0] + q[4] * zb, q[1] - q[3] * zb, q[2]])
    np.testing.assert_allclose(res.lines[1, 0], at_bearing_2, rtol=2e-3, atol=2e-3 * np.abs(at_bearing_2).max())


def test_a_wave_on_the_second_bearing_mirrors_the_first(case):
    """The pair is symmetric about its centre: the same wave on bearing 2 moves bearing 2 as it moved bearing 1
    (and bearing 1 as it moved bearing 2); on both rings (each with the spectrum) the tilt cancels at the centre
    line by line only for the translation: the centre moves as twice one ring's."""
    import dataclasses

    system, settings = case
    shaft = settings.shaft
    (one,) = simulate_tilting(system, shaft, runs((9,)))
    second = dataclasses.replace(system, operation=dataclasses.replace(system.operation, wavy_bearings=(2,)))
    (two,) = simulate_tilting(second, shaft, runs((9,)))
    assert two.radial_rms_m[[1, 0, 2]] == pytest.approx(one.radial_rms_m, rel=1e-6)
    both = dataclasses.replace(system, operation=dataclasses.replace(system.operation, wavy_bearings=(1, 2)))
    (pair,) = simulate_tilting(both, shaft, runs((9,)))
    assert pair.radial_rms_m[2] == pytest.approx(2 * one.radial_rms_m[2], rel=1e-3)
    assert pair.tilt_rms_rad < 1e-3 * one.tilt_rms_rad
