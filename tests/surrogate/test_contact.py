"""Hertz constants against docs/model.md section 3 (and the ISO/TS 16281 one-line form)."""

import math

import numpy as np
import pytest

from surrogate.errors import InvalidInputError
from surrogate.physics.contact import (complete_elliptic_integrals, contact_constants, contact_stiffness,
                                       deflection_at_load, exact_ellipticity, hertz_load, series_constant)
from surrogate.physics.system import Bearing, Material, System

SRC = "docs/model.md section 3 (values given to 3 significant figures)"


def test_exact_constants_match_physics_notes(table1):
    c = contact_constants(table1.bearing, table1.material, "exact")
    assert c.inner == pytest.approx(3.06e10, rel=5e-3), SRC
    assert c.outer == pytest.approx(1.78e10, rel=5e-3), SRC
    assert c.series == pytest.approx(8.06e9, rel=2e-3), SRC


def test_hamrock_brewe_matches_physics_notes_and_exact_within_one_percent(table1):
    hb = contact_constants(table1.bearing, table1.material, "hamrock_brewe").series
    ex = contact_constants(table1.bearing, table1.material, "exact").series
    assert hb == pytest.approx(8.12e9, rel=3e-3), SRC
    assert hb == pytest.approx(ex, rel=0.01), "Hamrock-Brewe fits are good to about 1 % (Hamrock & Brewe 1983)"


def test_iso_16281_one_line_form():
    """docs/model.md quotes ISO/TS 16281's one-line form of K as 8.058e9 N/m^1.5 for Table 1."""
    b = System().bearing
    ex = contact_constants(b, Material(), "exact").series
    assert ex == pytest.approx(8.058e9, rel=2e-3), SRC


def test_ellipticity_solves_its_defining_equation():
    from scipy.special import ellipe, ellipk

    for f_rho in (0.1, 0.5, 0.74, 0.96):
        k, e, kk = exact_ellipticity(f_rho)
        m = 1 - 1 / k ** 2
        assert e == pytest.approx(ellipe(m), rel=1e-12) and kk == pytest.approx(ellipk(m), rel=1e-12)
        assert ((k * k + 1) * e - 2 * kk) / ((k * k - 1) * e) == pytest.approx(f_rho, rel=1e-10)


def test_point_contact_of_equal_spheres_is_circular():
    """Ball on a flat plate (groove radius -> infinity in neither direction): F(rho) -> 0 gives kappa -> 1."""
    k, e, kk = exact_ellipticity(1e-6)
    assert k == pytest.approx(1.0, abs=1e-3)
    assert e == pytest.approx(math.pi / 2, rel=1e-3) and kk == pytest.approx(math.pi / 2, rel=1e-3)


def test_preload_deflection_and_stiffness(table1):
    k = contact_constants(table1.bearing, table1.material).series
    assert deflection_at_load(10.0, k) == pytest.approx(1.15e-6, rel=5e-3), SRC
    assert contact_stiffness(10.0, k) == pytest.approx(1.3e7, rel=5e-3), SRC
    # the derivative of the law itself
    d0 = deflection_at_load(10.0, k)
    h = 1e-12
    fd = (hertz_load(d0 + h, k) - hertz_load(d0 - h, k)) / (2 * h)
    assert fd == pytest.approx(contact_stiffness(10.0, k), rel=1e-6)


def test_hertz_load_is_zero_without_contact():
    np.testing.assert_array_equal(hertz_load([-1e-6, 0.0], 8e9), [0.0, 0.0])
    assert hertz_load(1e-6, 8e9) == pytest.approx(8e9 * 1e-9, rel=1e-12)


def test_series_constant_of_two_equal_contacts():
    """Two equal springs Q = K d^1.5 in series: d doubles at equal Q, so K_series = K / 2^1.5."""
    assert series_constant(1e10, 1e10) == pytest.approx(1e10 / 2 ** 1.5, rel=1e-12)


def test_softer_material_gives_softer_contact():
    b = Bearing()
    stiff = contact_constants(b, Material(young_modulus=208e9)).series
    soft = contact_constants(b, Material(young_modulus=104e9)).series
    assert soft == pytest.approx(stiff / 2, rel=1e-12), "K is proportional to E' (Hertz)"


def test_smaller_balls_of_the_same_conformity_give_a_softer_contact(table1, ten_balls):
    """The 10-ball variant keeps the conformities (f = r / D about 0.515 and 0.577) with 6.5 mm balls: Hertz
    gives K proportional to E' sqrt(R) for similar contacts, so K drops about as sqrt(6.5 / 8) (not exactly:
    the race curvatures also change with gamma = D cos(alpha) / d_m)."""
    k8 = contact_constants(table1.bearing, table1.material).series
    k10 = contact_constants(ten_balls.bearing, ten_balls.material).series
    assert ten_balls.bearing.inner_groove_radius / ten_balls.bearing.ball_diameter == pytest.approx(0.515, abs=1e-3)
    assert k10 < k8
    assert k10 / k8 == pytest.approx(math.sqrt(6.5 / 8.0), rel=0.05)


@pytest.mark.parametrize("m", [0.0, 1e-8, 0.25, 0.5, 0.9, 0.99, 0.9999, 1 - 1e-8])
def test_complete_elliptic_integrals_match_scipy(m):
    """The arithmetic-geometric-mean form against scipy.special, from a circle (m = 0) to k = 0.99999999."""
    from scipy.special import ellipe, ellipk

    k_int, e_int = complete_elliptic_integrals(m)
    assert k_int == pytest.approx(ellipk(m), rel=1e-13) and e_int == pytest.approx(ellipe(m), rel=1e-13)


def test_complete_elliptic_integrals_refuse_m_outside_zero_one():
    for m in (-0.1, 1.0, 2.0):
        with pytest.raises(InvalidInputError, match="elliptic parameter m"):
            complete_elliptic_integrals(m)


def test_ellipticity_matches_a_library_root_finder():
    from scipy.optimize import brentq
    from scipy.special import ellipe, ellipk

    for f_rho in (0.01, 0.3, 0.9, 0.97, 0.999):
        def residual(k, f=f_rho):
            m = 1 - 1 / k ** 2
            return ((k * k + 1) * ellipe(m) - 2 * ellipk(m)) / ((k * k - 1) * ellipe(m)) - f

        assert exact_ellipticity(f_rho)[0] == pytest.approx(brentq(residual, 1 + 1e-9, 1e3, xtol=1e-14,
                                                                   rtol=1e-14), rel=1e-12)
