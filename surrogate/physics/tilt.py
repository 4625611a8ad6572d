"""A shaft that tilts: the rigid shaft's five degrees of freedom x, y, z and the tilts theta_x, theta_y on its
bearings, for its natural modes and their whirl at speed (``[shaft]``; docs/model.md section 3.3).

The bearings of a pair sit at z_b = -/+ L / 2 about the shaft's centre of mass (L = ``bearing_spacing``; a single
bearing at the centre). A displacement (x, y, z, theta_x, theta_y) moves bearing b's inner ring by
(x + theta_y z_b, y - theta_x z_b) in-plane and moves ball j's groove centre, at the pitch radius R = d_m / 2 and
angle psi_j, axially by z + R (theta_x sin psi_j - theta_y cos psi_j): the small-rotation kinematics of the rings
(the groove's own turning, of second order, is left out). The ball loads are the massless model's (section 3);
their forces and moments about the centre give the 5 x 5 tangent stiffness (central differences at the static
equilibrium). With the mass m, the transverse inertia I_t and the polar inertia I_p, the tilts whirl at speed
Omega with the gyroscopic coupling:

    M q'' + Omega G q' + K q = 0,   M = diag(m, m, m, I_t, I_t),   G = I_p [[0, 1], [-1, 0]] on (theta_x, theta_y)

whose eigenvalues give the modes: cylindrical (translation), conical (tilt) and axial, each radial one forward or
backward whirling. Held tilts (an infinite I_t) give the 3-DOF shaft's modes back; the cylindrical and conical
modes of a symmetric pair are uncoupled. This module gives the modes the coupling check must avoid; the 5-DOF
shaft in time is :mod:`surrogate.physics.tilt_dynamics`, its linear response to a wave
:mod:`surrogate.tilt_surrogate`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import _validate as v
from .assembly import AXIAL_SIGN, Assembly, approach, static_equilibrium

KEYS = ("bearing_spacing_mm", "transverse_inertia_kg_m2", "polar_inertia_kg_m2")


@dataclass(frozen=True)
class Shaft:
    """``[shaft]``: the bearing spacing [m] and the shaft's transverse and polar inertia about its centre of mass
    [kg m^2]."""

    bearing_spacing: float
    transverse_inertia: float
    polar_inertia: float

    def __post_init__(self):
        for name, key, lo, hi in (("bearing_spacing", "bearing_spacing_mm", 1e-3, 100.0),
                                  ("transverse_inertia", "transverse_inertia_kg_m2", 1e-9, 1e6),
                                  ("polar_inertia", "polar_inertia_kg_m2", 0.0, 1e6)):
            scale = 1e3 if key.endswith("_mm") else 1.0
            value = v.real(f"shaft.{key}", getattr(self, name) * scale) / scale
            v.in_range(f"shaft.{key}", value * scale, lo * scale, hi * scale, lo_open=name != "polar_inertia")
            object.__setattr__(self, name, value)

    def as_document(self) -> dict:
        """The ``[shaft]`` table."""
        return {"bearing_spacing_mm": self.bearing_spacing * 1e3, "transverse_inertia_kg_m2": self.transverse_inertia,
                "polar_inertia_kg_m2": self.polar_inertia}


def shaft_from_document(body) -> Shaft:
    """The ``[shaft]`` table, key by key (all three required)."""
    v.table("shaft", body, KEYS, KEYS, "is required for a shaft that tilts")
    return Shaft(body["bearing_spacing_mm"] * 1e-3, body["transverse_inertia_kg_m2"], body["polar_inertia_kg_m2"])


def bearing_positions(asm: Assembly, shaft: Shaft) -> np.ndarray:
    """z_b of each bearing about the centre of mass [m]: -/+ L / 2 for a pair, 0 for a single bearing."""
    if asm.system.bearing.bearing_count == 2:
        return np.array([-0.5, 0.5]) * shaft.bearing_spacing
    return np.zeros(2)


def _forces(asm: Assembly, q: np.ndarray, zb: np.ndarray, radius: float) -> np.ndarray:
    """(F_x, F_y, F_z, M_x, M_y) of the bearings on the shaft at displacement q = (x, y, z, theta_x, theta_y)."""
    psi = asm.ball_angles()
    c, s = np.cos(psi), np.sin(psi)
    x, y, z, tx, ty = q
    out = np.zeros(5)
    for b in range(2):
        if asm.bearing_mask[b] == 0.0:
            continue
        xb, yb = x + ty * zb[b], y - tx * zb[b]
        # the in-plane and axial approach of every ball of bearing b, from the massless model's geometry
        disp = np.array([[xb, yb, 0.0]])
        p, _, _, _ = approach(asm, disp, c[None], s[None])
        u_ax = z + radius * (tx * s - ty * c)  # each ball's axial displacement of its groove centre
        p = p[0, b]
        qq = asm.q0 + asm.preload_offset + AXIAL_SIGN[b] * u_ax
        big_a = np.hypot(p, qq)
        delta = np.maximum((p * p + qq * qq - asm.a0 ** 2) / (big_a + asm.a0), 0.0)  # A - A_0 (section 3)
        load = asm.hertz_constant * delta ** 1.5
        fp, fq = load * p / big_a, load * qq / big_a  # the ball's push on the inner ring: -(fp e_r + fq e_z)
        fx, fy = -(fp * c).sum(), -(fp * s).sum()
        fz_j = -AXIAL_SIGN[b] * fq
        out[0] += fx
        out[1] += fy
        out[2] += fz_j.sum()
        # moments about the centre of the forces at (R cos psi, R sin psi, z_b): M = r x F
        fxj, fyj = -fp * c, -fp * s
        out[3] += (radius * s * fz_j - zb[b] * fyj).sum()
        out[4] += (zb[b] * fxj - radius * c * fz_j).sum()
    return out


def tilt_stiffness(asm: Assembly, shaft: Shaft, pitch_radius: float | None = None, h: float = 1e-9) -> np.ndarray:
    """K = -d(F, M)/d(x, y, z, theta_x, theta_y) at the static equilibrium [N/m, N/rad, N m/m, N m/rad], central
    differences (a tilt step of h / (d_m / 2))."""
    r = asm.system.bearing.pitch_diameter / 2.0 if pitch_radius is None else pitch_radius
    zb = bearing_positions(asm, shaft)
    eq = static_equilibrium(asm)
    q0 = np.concatenate([eq.displacement, [0.0, 0.0]])
    tilt = h / (asm.system.bearing.pitch_diameter / 2.0)
    steps = np.array([h, h, h, tilt, tilt])
    k = np.zeros((5, 5))
    for j in range(5):
        e = np.zeros(5)
        e[j] = steps[j]
        k[:, j] = -(_forces(asm, q0 + e, zb, r) - _forces(asm, q0 - e, zb, r)) / (2 * steps[j])
    return 0.5 * (k + k.T)


@dataclass(frozen=True)
class TiltMode:
    """One mode of the 5-DOF shaft at one speed."""

    frequency_hz: float
    kind: str  # "cylindrical", "conical" or "axial"
    whirl: str  # "forward", "backward" or "none" (axial)
    direction: str  # the lines it couples with: "radial" or "axial"


def tilt_modes(asm: Assembly, shaft: Shaft, speed_rpm: float, k: np.ndarray | None = None) -> list[TiltMode]:
    """The 5-DOF shaft's modes at ``speed_rpm`` (see the module docstring), lowest first: the quadratic
    eigenproblem as a first-order one, each eigenvector classified by where it moves (translation or tilt) and
    how its tilt (or translation) turns (forward: theta_y leads theta_x by a quarter period)."""
    k = tilt_stiffness(asm, shaft) if k is None else k
    m = np.diag([asm.mass] * 3 + [shaft.transverse_inertia] * 2)
    omega = speed_rpm * 2.0 * math.pi / 60.0
    g = np.zeros((5, 5))
    g[3, 4], g[4, 3] = shaft.polar_inertia * omega, -shaft.polar_inertia * omega
    m_inv = np.linalg.inv(m)
    a = np.block([[np.zeros((5, 5)), np.eye(5)], [-m_inv @ k, -m_inv @ g]])
    lam, vec = np.linalg.eig(a)
    out = []
    for i in np.argsort(np.abs(lam.imag)):
        if lam[i].imag <= 0:
            continue
        u = vec[:5, i]
        energy = np.abs(u) ** 2 * np.diag(m)
        share = {"axial": energy[2], "cylindrical": energy[0] + energy[1], "conical": energy[3] + energy[4]}
        kind = max(share, key=share.get)
        if kind == "axial":
            whirl = "none"
        else:
            a_, b_ = (u[0], u[1]) if kind == "cylindrical" else (u[4], -u[3])  # (theta_y, -theta_x) moves like (x, y)
            # x + i y = [(u_x + i u_y) e^{i w t} + conj(u_x - i u_y) e^{-i w t}] / 2: forward and backward parts
            fwd, bwd = abs(a_ + 1j * b_), abs(a_ - 1j * b_)
            whirl = "forward" if fwd >= bwd else "backward"
        out.append(TiltMode(float(lam[i].imag / (2 * math.pi)), kind, whirl, "axial" if kind == "axial" else "radial"))
    return out


__all__ = ["KEYS", "Shaft", "TiltMode", "bearing_positions", "shaft_from_document", "tilt_modes", "tilt_stiffness"]
