"""Two-bearing contact mechanics: preload, equilibrium, stiffness, natural frequencies (docs/model.md 3-4)."""

import math

import numpy as np
import pytest

from surrogate.errors import InvalidInputError
from surrogate.physics.assembly import Assembly, contact_forces, static_equilibrium, stiffness_matrix
from surrogate.physics.contact import contact_stiffness
from surrogate.physics.system import Operation, System


def test_preload_gives_every_ball_its_load_and_the_loaded_angle(table1):
    asm = Assembly.build(table1)
    eq = static_equilibrium(asm)
    np.testing.assert_allclose(eq.ball_loads, 10.0, rtol=1e-9)
    np.testing.assert_allclose(eq.displacement, 0.0, atol=1e-15)
    assert math.degrees(asm.preload_contact_angle) == pytest.approx(15.35, abs=0.01), "docs/model.md section 3"


@pytest.mark.parametrize("radial, axial", [(100.0, 0.0), (0.0, 60.0), (275.0, 120.0)])
def test_static_equilibrium_balances_applied_loads(radial, axial):
    system = System(operation=Operation(radial_load=radial, axial_load=axial))
    asm = Assembly.build(system)
    eq = static_equilibrium(asm)
    psi = asm.ball_angles()
    f = contact_forces(asm, eq.displacement[None], np.cos(psi)[None], np.sin(psi)[None])[0]
    np.testing.assert_allclose(f + [radial, 0.0, axial], 0.0, atol=1e-7)
    # the ball loads themselves carry the loads: sum Q cos(alpha) cos(psi) over both bearings = radial load
    q, a = eq.ball_loads, eq.contact_angles
    assert (q * np.cos(a) * np.cos(psi)[None]).sum() == pytest.approx(radial, abs=1e-6)
    assert ((q * np.sin(a)).sum(axis=1) * [1, -1]).sum() == pytest.approx(axial, abs=1e-6)


def test_stiffness_matrix_is_the_derivative_of_the_forces():
    system = System(operation=Operation(radial_load=200.0, axial_load=50.0))
    asm = Assembly.build(system)
    eq = static_equilibrium(asm)
    psi = asm.ball_angles()
    c, s = np.cos(psi)[None], np.sin(psi)[None]
    h = 1e-10
    fd = np.empty((3, 3))
    for j in range(3):
        du = np.zeros(3)
        du[j] = h
        fp = contact_forces(asm, (eq.displacement + du)[None], c, s)[0]
        fm = contact_forces(asm, (eq.displacement - du)[None], c, s)[0]
        fd[:, j] = -(fp - fm) / (2 * h)
    np.testing.assert_allclose(stiffness_matrix(asm, eq.displacement, psi), fd, rtol=1e-5, atol=1.0)


def test_natural_frequencies_match_closed_form_and_physics_notes(table1):
    asm = Assembly.build(table1)
    eq = static_equilibrium(asm)
    kn = contact_stiffness(10.0, asm.hertz_constant)
    alpha = asm.preload_contact_angle
    z, m = 8, table1.operation.shaft_mass
    # per ball: k_n along the contact line, Q/A across it (the contact angle turns); two bearings of Z balls,
    # radially each (Z/2)(k_n cos^2 + Q/A sin^2), axially Z (k_n sin^2 + Q/A cos^2)
    kt = 10.0 / (asm.a0 + asm.preload_deflection)
    c2, s2 = math.cos(alpha) ** 2, math.sin(alpha) ** 2
    f_r = math.sqrt(z * (kn * c2 + kt * s2) / m) / (2 * math.pi)
    f_a = math.sqrt(2 * z * (kn * s2 + kt * c2) / m) / (2 * math.pi)
    assert eq.natural_frequency("radial") == pytest.approx(f_r, rel=1e-6)
    assert eq.natural_frequency("axial") == pytest.approx(f_a, rel=1e-6)
    assert eq.natural_frequency("radial") == pytest.approx(209.0, rel=0.01), "docs/model.md section 4: near 209 Hz"
    assert eq.natural_frequency("axial") == pytest.approx(80.0, rel=0.03), "docs/model.md section 4: near 80 Hz"
    kinds = sorted(mode.kind for mode in eq.modes)
    assert kinds == ["axial", "radial", "radial"]
    with pytest.raises(InvalidInputError, match="kind"):
        eq.natural_frequency("torsional")


def test_damping_follows_the_stated_rule(table1):
    eq = static_equilibrium(Assembly.build(table1))
    m = table1.operation.shaft_mass
    expected = 2 * 0.05 * np.sqrt(np.diag(eq.stiffness) * m)
    np.testing.assert_allclose(np.diag(eq.damping), expected, rtol=1e-12)


def test_heavy_radial_load_unloads_balls():
    """docs/model.md section 1: the shaft's weight (550 N radial) leaves only about 5 of 8 balls loaded."""
    system = System(operation=Operation(radial_load=550.0))
    eq = static_equilibrium(Assembly.build(system))
    assert eq.contact_lost
    assert eq.min_ball_load == 0.0
    loaded = (eq.ball_loads > 0).sum(axis=1)
    assert np.all((loaded >= 4) & (loaded <= 6)), loaded
