"""Hertz point contact between a ball and its raceways (FEq1 of the seed paper; docs/model.md section 3).

Q = K delta^1.5 for delta > 0, else 0. The load-deflection constant K comes from the curvature sums of the
ball-race pair, with the ellipticity found from the exact complete elliptic integrals or from the
Hamrock-Brewe curve fits; inner and outer contacts act in series.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InvalidInputError
from .system import Bearing, Material


@dataclass(frozen=True)
class ContactConstants:
    """Load-deflection constants [N/m^1.5] and ellipticities of one ball's two contacts."""

    inner: float
    outer: float
    inner_ellipticity: float
    outer_ellipticity: float

    @property
    def series(self) -> float:
        """K = (K_i^(-2/3) + K_o^(-2/3))^(-3/2), the ball's total constant [N/m^1.5]."""
        return series_constant(self.inner, self.outer)


def series_constant(k_inner: float, k_outer: float) -> float:
    """Two Hertz contacts in series: K = (K_i^(-2/3) + K_o^(-2/3))^(-3/2) [N/m^1.5]."""
    return (k_inner ** (-2.0 / 3.0) + k_outer ** (-2.0 / 3.0)) ** -1.5


def curvatures(bearing: Bearing, race: str) -> tuple[float, float, float, float]:
    """Principal curvatures (rho_I1, rho_I2, rho_II1, rho_II2) of ball and race [1/m].

    Plane 1 is the rolling direction, plane 2 the groove (transverse) direction; concave surfaces negative.
    """
    d = bearing.ball_diameter
    g = bearing.gamma
    if race == "inner":
        return 2 / d, 2 / d, (2 / d) * g / (1 - g), -1 / bearing.inner_groove_radius
    if race == "outer":
        return 2 / d, 2 / d, -(2 / d) * g / (1 + g), -1 / bearing.outer_groove_radius
    raise InvalidInputError("race", race, "must be 'inner' or 'outer'")


def _constant(kappa: float, e_int: float, k_int: float, curvature_sum: float, reduced_modulus: float) -> float:
    """K_contact = pi kappa E' sqrt(2 E / (9 S K^3)) [N/m^1.5]."""
    return math.pi * kappa * reduced_modulus * math.sqrt(2.0 * e_int / (9.0 * curvature_sum * k_int ** 3))


def complete_elliptic_integrals(m: float) -> tuple[float, float]:
    """K(m) and E(m), the complete elliptic integrals of the first and second kind (parameter m = k^2 < 1).

    Gauss's arithmetic-geometric mean (Abramowitz and Stegun 17.6): a_0 = 1, b_0 = sqrt(1 - m), c_0 = sqrt(m);
    a_(n+1) = (a_n + b_n) / 2, b_(n+1) = sqrt(a_n b_n), c_(n+1) = (a_n - b_n) / 2; then K = pi / (2 a_N) and
    E = K (1 - sum_n 2^(n-1) c_n^2). The mean converges quadratically: five to six steps reach machine precision
    for the ellipticities of ball bearings (k up to about 0.9999). Closed form here, not scipy.special: solving one
    bearing's ellipticity must not cost a cold main job the 0.6 s of importing scipy (tests compare both)."""
    if not 0.0 <= m < 1.0:
        raise InvalidInputError("elliptic parameter m", m, "must lie in [0, 1)")
    a, b, c2 = 1.0, math.sqrt(1.0 - m), m
    total, weight = 0.5 * c2, 0.5
    for _ in range(64):
        if abs(a - b) <= 1e-16 * a:
            break
        a, b, c = 0.5 * (a + b), math.sqrt(a * b), 0.5 * (a - b)
        weight *= 2.0
        total += weight * c * c
    k_int = math.pi / (2.0 * a)
    return k_int, k_int * (1.0 - total)


def exact_ellipticity(curvature_difference: float) -> tuple[float, float, float]:
    """Solve F(rho) = [(k^2 + 1) E(m) - 2 K(m)] / [(k^2 - 1) E(m)], m = 1 - 1/k^2, for k.

    The right-hand side rises monotonically from 0 (k -> 1) towards 1 (k -> infinity), so bisection on ln k
    over (1, 1000] finds the root to the last bits in about 55 halvings.

    Returns
    -------
    (kappa, E, K) : ellipticity a/b and the complete elliptic integrals at m.
    """
    f_rho = curvature_difference
    if not 0.0 < f_rho < 1.0:
        raise InvalidInputError("curvature difference F(rho)", f_rho, "must lie in (0, 1)")

    def residual(kappa):
        k_int, e_int = complete_elliptic_integrals(1.0 - 1.0 / kappa ** 2)
        return ((kappa ** 2 + 1) * e_int - 2 * k_int) / ((kappa ** 2 - 1) * e_int) - f_rho

    lo, hi = math.log(1.0 + 1e-9), math.log(1e3)
    if residual(math.exp(hi)) < 0.0:
        raise InvalidInputError("curvature difference F(rho)", f_rho, "gives an ellipticity above 1000 (a "
                                "degenerate groove conformity)")
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if hi - lo <= 1e-15 * abs(mid) or mid in (lo, hi):
            break
        if residual(math.exp(mid)) < 0.0:
            lo = mid
        else:
            hi = mid
    kappa = math.exp(0.5 * (lo + hi))
    k_int, e_int = complete_elliptic_integrals(1.0 - 1.0 / kappa ** 2)
    return kappa, e_int, k_int


def race_constant(bearing: Bearing, material: Material, race: str, method: str = "exact") -> tuple[float, float]:
    """Hertz constant of the ball against one race.

    Parameters
    ----------
    bearing, material : geometry and elastic constants.
    race : {"inner", "outer"}
    method : {"exact", "hamrock_brewe"}
        Exact elliptic integrals, or the Hamrock-Brewe approximations
        kappa = 1.0339 (R_y/R_x)^0.636, E = 1.0003 + 0.5968 R_x/R_y, K = 1.5277 + 0.6023 ln(R_y/R_x).

    Returns
    -------
    (K_contact [N/m^1.5], kappa [-])
    """
    r_i1, r_i2, r_ii1, r_ii2 = curvatures(bearing, race)
    s = r_i1 + r_i2 + r_ii1 + r_ii2
    e_prime = material.reduced_modulus
    if method == "exact":
        f_rho = ((r_i1 - r_i2) + (r_ii1 - r_ii2)) / s
        kappa, e_int, k_int = exact_ellipticity(f_rho)
    elif method == "hamrock_brewe":
        rx = 1.0 / (r_i1 + r_ii1)
        ry = 1.0 / (r_i2 + r_ii2)
        ratio = ry / rx
        kappa = 1.0339 * ratio ** 0.636
        e_int = 1.0003 + 0.5968 / ratio
        k_int = 1.5277 + 0.6023 * math.log(ratio)
    else:
        raise InvalidInputError("method", method, "must be 'exact' or 'hamrock_brewe'")
    return _constant(kappa, e_int, k_int, s, e_prime), kappa


def contact_constants(bearing: Bearing, material: Material, method: str | None = None) -> ContactConstants:
    """Both Hertz constants of a ball (see :func:`race_constant`; ``method`` default: the bearing's
    ``contact_method``)."""
    method = bearing.contact_method if method is None else method
    ki, kappa_i = race_constant(bearing, material, "inner", method)
    ko, kappa_o = race_constant(bearing, material, "outer", method)
    return ContactConstants(inner=ki, outer=ko, inner_ellipticity=kappa_i, outer_ellipticity=kappa_o)


def hertz_load(deflection, constant: float):
    """Q = K delta^1.5 where delta > 0, else 0 [N] (vectorised).

    Parameters
    ----------
    deflection : array_like
        Total elastic approach delta [m].
    constant : float
        K [N/m^1.5].
    """
    d = np.maximum(np.asarray(deflection, dtype=float), 0.0)
    return constant * d * np.sqrt(d)


def deflection_at_load(load: float, constant: float) -> float:
    """delta = (Q / K)^(2/3) [m]."""
    return (load / constant) ** (2.0 / 3.0)


def contact_stiffness(load: float, constant: float) -> float:
    """dQ/d delta = 1.5 K delta^0.5 at load Q [N/m]."""
    return 1.5 * constant * math.sqrt(deflection_at_load(load, constant))
