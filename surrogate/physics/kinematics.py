"""Kinematic frequencies of a ball bearing with a stationary outer ring (docs/model.md section 2).

Pure functions, SI in and out. The unloaded contact angle sets gamma, as in docs/model.md (35.70 Hz cage
frequency for Table 1 at 5000 rpm).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from .system import Bearing


@dataclass(frozen=True)
class Frequencies:
    """Characteristic frequencies [Hz] at one shaft speed."""

    shaft: float
    cage: float
    bpfo: float
    bpfi: float
    ball_spin: float

    def as_dict(self) -> dict[str, float]:
        return {"shaft": self.shaft, "cage": self.cage, "bpfo": self.bpfo, "bpfi": self.bpfi,
                "ball_spin": self.ball_spin}


def frequencies(bearing: Bearing, shaft_speed: float, contact_angle: float | None = None) -> Frequencies:
    """Kinematic frequencies for an outer ring held still.

    Parameters
    ----------
    bearing : Bearing
        Geometry.
    shaft_speed : float
        Shaft (inner ring) speed omega_s [rad/s].
    contact_angle : float, optional
        The contact angle that sets gamma [rad] (a loaded one); default the bearing's unloaded alpha_0.

    Returns
    -------
    Frequencies
        Shaft f_s, cage f_c = f_s (1 - gamma) / 2, BPFO = Z f_c, BPFI = Z (f_s - f_c) and ball spin
        f_b = d_m / (2 D) (1 - gamma^2) f_s [Hz].
    """
    fs = shaft_speed / (2.0 * math.pi)
    fc = cage_speed(bearing, fs, contact_angle)
    z = bearing.ball_count
    fb = ball_spin_speed(bearing, fs, contact_angle)
    return Frequencies(shaft=fs, cage=fc, bpfo=z * fc, bpfi=z * (fs - fc), ball_spin=fb)


def _gamma(bearing: Bearing, contact_angle: float | None) -> float:
    """gamma = D cos(alpha) / d_m at ``contact_angle`` (default the bearing's unloaded alpha_0)."""
    if contact_angle is None:
        return bearing.gamma
    return bearing.ball_diameter * math.cos(contact_angle) / bearing.pitch_diameter


def ball_spin_speed(bearing: Bearing, shaft_speed, contact_angle: float | None = None):
    """Ball spin omega_b = omega_s d_m / (2 D) (1 - gamma^2) about its own axis, relative to the cage [rad/s]
    (works on arrays); gamma at ``contact_angle`` (default the unloaded alpha_0)."""
    g = _gamma(bearing, contact_angle)
    return shaft_speed * bearing.pitch_diameter / (2.0 * bearing.ball_diameter) * (1.0 - g ** 2)


def cage_speed(bearing: Bearing, shaft_speed, contact_angle: float | None = None):
    """Cage angular speed omega_c = omega_s (1 - gamma) / 2 [rad/s] (works on arrays); gamma at
    ``contact_angle`` (default the unloaded alpha_0)."""
    return 0.5 * shaft_speed * (1.0 - _gamma(bearing, contact_angle))


def inner_sideband(order: int, ball_count: int) -> int:
    """The side f_s of l Z f_i on which inner-race order k puts its radial lines: +1 (l Z f_i + f_s, forward
    whirl) for k = l Z + r with 0 <= r <= Z / 2, -1 (l Z f_i - f_s, backward) otherwise; the linear rule's
    k = l Z + 1 and l Z - 1 are the two cases (docs/model.md section 4.6)."""
    return 1 if int(order) % int(ball_count) <= ball_count // 2 else -1


def lines_hz(part: str, order: int, ball_count: int, f: Frequencies, direction: str = "radial") -> list[float]:
    """The lines [Hz, in ``f``'s units] one order of ``part`` drives in ``direction`` to first order on an
    axisymmetric bearing: the races' k = l Z +/- 1 radially and l Z axially, the outer race at l Z f_c, the inner
    race at |l Z f_i + s f_s| (s = :func:`inner_sideband`, 0 axially); an even ball order k radially at
    k f_b + f_c and |k f_b - f_c| (its forward and backward phase patterns), axially at k f_b; [] for an order that
    drives none."""
    z = int(ball_count)
    if part == "ball":
        if order % 2 or order < 2:
            return []
        base = order * f.ball_spin
        return [base] if direction == "axial" else [base + f.cage, abs(base - f.cage)]
    rest = order % z
    if not (rest == 0 if direction == "axial" else rest in (1, z - 1) and order > 1):
        return []
    l = max(1, round(order / z))
    if part == "outer":
        return [l * f.bpfo]
    side = 0 if direction == "axial" else inner_sideband(order, z)
    return [abs(l * f.bpfi + side * f.shaft)]
