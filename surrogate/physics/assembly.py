"""Contact mechanics of the shaft on its bearings (docs/model.md section 3).

Pure, vectorised functions: the ball-race approach of every ball of every bearing for a batch of shaft
displacements, the Hertz loads, the resultant force on the shaft, its stiffness matrix, and the static
equilibrium with natural frequencies from the linearisation there.

Conventions
-----------
- x, y radial, z axial; bearing 1 has axial sign s = +1, bearing 2 (opposed) s = -1. Arrays carry two bearing
  slots; a single bearing leaves slot 2 empty (``bearing_mask``), its balls carry nothing.
- Ball j sits at psi_j = omega_c t + 2 pi j / Z; at t = 0 ball 0 is on +x.
- u_r = x cos psi + y sin psi + w is the radial approach (w: waviness height, material towards the ball),
  u_a = u_a0 + s z the axial approach, u_a0 the preload offset that gives every ball Q_0 at rest.
- The groove-curvature centres lie (p_0, q_0) apart at rest, in-plane and axially: (A_0 cos alpha_0,
  A_0 sin alpha_0) for an angular-contact bearing, (A_0 - P_d / 2, 0) for a deep-groove bearing with diametral
  clearance P_d (its groove symmetric: q of either sign is a contact on one shoulder or the other).
- With p = p_0 + u_r and q = q_0 + u_a: A = sqrt(p^2 + q^2), delta = A - A_0, alpha = atan2(q, p), and the ball
  pushes the shaft with -Q (p cos psi, p sin psi, s q) / A.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InvalidInputError, SolverError
from .contact import contact_constants, deflection_at_load
from .system import System

AXIAL_SIGN = np.array([1.0, -1.0])
"""Axial sign s of bearings 1 and 2."""


@dataclass(frozen=True)
class Assembly:
    """Constants of the bearing model derived once from a :class:`System`.

    Attributes
    ----------
    system : System
    hertz_constant : float
        Series Hertz constant K of one ball [N/m^1.5].
    a0 : float
        Groove-centre distance A_0 = r_i + r_o - D [m].
    p0, q0 : float
        In-plane and axial distance of the groove centres at rest, before any approach [m].
    approach_constant : float
        p_0^2 + q_0^2 - A_0^2 [m^2]: 0 with no clearance, -(P_d / 2)(2 A_0 - P_d / 2) with it.
    preload_offset : float
        Axial approach u_a0 that loads every ball with Q_0 on perfect races, no external load [m] (0 without
        preload).
    preload_deflection : float
        delta_0 = (Q_0 / K)^(2/3) [m].
    bearing_mask : ndarray, shape (2,)
        1 for the bearings on the shaft (both of a pair, the first of a single one), else 0.
    wavy_mask : ndarray, shape (2,)
        1 for bearings that carry the waviness, else 0.
    external_force : ndarray, shape (3,)
        External force on the shaft (radial along +x, axial along +z) [N].
    """

    system: System
    hertz_constant: float
    a0: float
    p0: float
    q0: float
    approach_constant: float
    preload_offset: float
    preload_deflection: float
    bearing_mask: np.ndarray
    wavy_mask: np.ndarray
    external_force: np.ndarray

    @classmethod
    def build(cls, system: System, contact_method: str | None = None) -> "Assembly":
        """``contact_method`` default: the bearing's own (``bearing.contact_method``)."""
        b, op = system.bearing, system.operation
        k = contact_constants(b, system.material, contact_method).series
        a0 = b.groove_centre_distance
        if b.kind == "deep_groove":
            half = 0.5 * b.radial_clearance
            p0, q0, c0 = a0 - half, 0.0, -half * (2.0 * a0 - half)
        else:
            p0, q0, c0 = a0 * math.cos(b.contact_angle), a0 * math.sin(b.contact_angle), 0.0
        d0 = deflection_at_load(op.preload_per_ball, k)
        # the axial approach that gives every ball A_0 + delta_0: all the clearance taken up, then delta_0
        ua0 = math.sqrt((a0 + d0) ** 2 - p0 ** 2) - q0 if op.preload_per_ball > 0.0 else 0.0
        present = np.array([1.0, 1.0 if b.bearing_count == 2 else 0.0])
        mask = np.array([1.0 if i in op.wavy_bearings else 0.0 for i in (1, 2)]) * present
        f_ext = np.array([op.radial_load, 0.0, op.axial_load])
        return cls(system, k, a0, p0, q0, c0, ua0, d0, present, mask, f_ext)

    @property
    def ball_count(self) -> int:
        return self.system.bearing.ball_count

    @property
    def mass(self) -> float:
        return self.system.operation.shaft_mass

    @property
    def preload_contact_angle(self) -> float:
        """Loaded contact angle at rest with preload only [rad]; without preload the angle of a ball the shaft
        presses radially (alpha_0 for an angular-contact bearing, 0 for a deep-groove one)."""
        return math.atan2(self.q0 + self.preload_offset, self.p0)

    def ball_angles(self, t: float = 0.0, cage_speed: float = 0.0) -> np.ndarray:
        """Angular positions psi_j of the balls at time t [rad], shape (Z,)."""
        z = self.ball_count
        return cage_speed * t + 2.0 * np.pi * np.arange(z) / z


def approach(asm: Assembly, disp: np.ndarray, cos_psi: np.ndarray, sin_psi: np.ndarray,
             waviness: np.ndarray | None = None, ball: np.ndarray | None = None):
    """Radial/axial geometry of every ball.

    Parameters
    ----------
    disp : ndarray, shape (R, 3)
        Shaft displacement x, y, z [m] of R runs.
    cos_psi, sin_psi : ndarray, shape (R, Z)
        Ball positions.
    waviness : ndarray, shape (R, 2, Z), optional
        Waviness height at each ball of each bearing [m].
    ball : ndarray, shape (R, 2, Z), optional
        Change of each ball's diameter along its contact line [m] (ball waviness): it adds to the approach.

    Returns
    -------
    p, q : ndarray, shape (R, 2, Z) and (R, 2, 1)
        In-plane and axial components of the groove-centre line [m].
    delta : ndarray, shape (R, 2, Z)
        Elastic approach A - A_0 [m], computed without cancellation.
    big_a : ndarray, shape (R, 2, Z)
        Groove-centre distance A [m].
    """
    x = disp[:, 0, None, None]
    y = disp[:, 1, None, None]
    z = disp[:, 2, None, None]
    u_r = x * cos_psi[:, None, :] + y * sin_psi[:, None, :]
    if waviness is not None:
        u_r = u_r + waviness
    u_a = asm.preload_offset + AXIAL_SIGN[None, :, None] * z
    p = asm.p0 + u_r
    q = asm.q0 + u_a
    big_a = np.sqrt(p * p + q * q)
    p = np.broadcast_to(p, big_a.shape)
    # A - A0 = (p^2 + q^2 - A0^2) / (A + A0), expanded so that no two large numbers are subtracted
    num = u_r * (2.0 * asm.p0 + u_r) + u_a * (2.0 * asm.q0 + u_a) + asm.approach_constant
    delta = num / (big_a + asm.a0)
    if ball is not None:
        delta = delta + ball  # a ball larger by d between the races: the groove-centre distance A0 - d unloaded
    return p, q, delta, big_a


def contact_forces(asm: Assembly, disp: np.ndarray, cos_psi: np.ndarray, sin_psi: np.ndarray,
                   waviness: np.ndarray | None = None, return_loads: bool = False, ball: np.ndarray | None = None):
    """Resultant bearing force on the shaft [N], shape (R, 3); with ``return_loads`` also Q, shape (R, 2, Z)."""
    p, q, delta, big_a = approach(asm, disp, cos_psi, sin_psi, waviness, ball)
    dpos = np.maximum(delta, 0.0)
    load = asm.hertz_constant * dpos * np.sqrt(dpos) * asm.bearing_mask[None, :, None]
    qa = load / big_a
    qp = (qa * p).sum(axis=1)  # (R, Z): both bearings at the same ball angles
    fx = -(qp * cos_psi).sum(axis=1)
    fy = -(qp * sin_psi).sum(axis=1)
    fz = -((qa * q).sum(axis=2) * AXIAL_SIGN[None, :]).sum(axis=1)
    force = np.stack([fx, fy, fz], axis=1)
    if return_loads:
        return force, load
    return force


def stiffness_matrix(asm: Assembly, disp: np.ndarray, psi: np.ndarray) -> np.ndarray:
    """Tangent stiffness K = -dF/d(x, y, z) of both bearings at one displacement, perfect races [N/m].

    Includes the geometric term from the turning contact angle (Q / A), so it is exact for the model.

    Parameters
    ----------
    disp : ndarray, shape (3,)
    psi : ndarray, shape (Z,)
    """
    c, s = np.cos(psi), np.sin(psi)
    p, q, delta, big_a = approach(asm, disp[None, :], c[None], s[None])
    p, q, delta, big_a = p[0], np.broadcast_to(q[0], p[0].shape), delta[0], big_a[0]
    dpos = np.maximum(delta, 0.0)
    present = asm.bearing_mask[:, None]
    load = asm.hertz_constant * dpos ** 1.5 * present
    dload = 1.5 * asm.hertz_constant * np.sqrt(dpos) * present
    a = big_a
    # derivatives of (Q p / A, Q q / A) with respect to (p, q)
    pp = dload * (p / a) ** 2 + load * q ** 2 / a ** 3
    pq = dload * p * q / a ** 2 - load * p * q / a ** 3
    qq = dload * (q / a) ** 2 + load * p ** 2 / a ** 3
    sign = AXIAL_SIGN[:, None]
    # dp/dx = cos psi, dp/dy = sin psi, dq/dz = s
    grad_p = np.stack([np.broadcast_to(c, p.shape), np.broadcast_to(s, p.shape), np.zeros_like(p)], axis=-1)
    grad_q = np.stack([np.zeros_like(p), np.zeros_like(p), np.broadcast_to(sign, p.shape)], axis=-1)
    # force direction vectors: F = -(Qp/A) e_p - (Qq/A) e_q with e_p = (c, s, 0), e_q = (0, 0, s)
    e_p, e_q = grad_p, grad_q
    k = (np.einsum("bj,bji,bjk->ik", pp, e_p, grad_p) + np.einsum("bj,bji,bjk->ik", pq, e_p, grad_q)
         + np.einsum("bj,bji,bjk->ik", pq, e_q, grad_p) + np.einsum("bj,bji,bjk->ik", qq, e_q, grad_q))
    return k


@dataclass(frozen=True)
class Mode:
    """One natural mode of the linearised shaft."""

    frequency: float  # [Hz]
    direction: np.ndarray  # unit vector in (x, y, z)
    kind: str  # "radial" or "axial"


@dataclass(frozen=True)
class Reference:
    """The ball load a bearing is measured from: the preload Q_0 where there is one; without, the smallest
    load at rest when every ball carries one (a bearing its axial load seats), else the most loaded ball's (a
    load zone). The surrogate's load drop, the contact requirement and the intermodulation coefficient are
    taken from it (docs/model.md section 3.1).

    Attributes
    ----------
    load : float
        Q_ref [N].
    deflection : float
        delta_ref = (Q_ref / K)^(2/3) [m].
    contact_angle : float
        That ball's loaded contact angle [rad].
    load_zone : bool
        Some ball carries nothing at rest.
    """

    load: float
    deflection: float
    contact_angle: float
    load_zone: bool


def reference_load(system: System) -> float:
    """Q_ref of ``system`` [N] (:class:`Reference`): what a run's load drop is measured from."""
    asm = Assembly.build(system)
    return static_equilibrium(asm).reference(asm).load


def require_every_ball_loaded(system: System, what: str) -> Equilibrium:
    """The static equilibrium of ``system``, refused for ``what`` (a campaign, an allocation) when some ball
    carries nothing at rest: the surrogate's domain (the load drop before a ball loses contact), the
    combination rule (each order on its own line, docs/model.md section 4.1) and the contact and intermodulation
    terms are built on every ball loaded; under a load zone every order drives every line (section 3.1)."""
    eq = static_equilibrium(Assembly.build(system))
    if eq.load_zone:
        op = system.operation
        loaded = int((eq.ball_loads > 0.0).sum())
        field, value = (("operation.radial_load_n", op.radial_load) if op.radial_load > 0.0 else
                        ("operation.preload_per_ball_n", op.preload_per_ball))
        raise InvalidInputError(field, value, f"leaves {eq.ball_loads.size - loaded} of {eq.ball_loads.size} balls "
                                f"unloaded at rest (a load zone): {what} needs every ball loaded (a preload, or an "
                                "axial load that seats them all); a load zone is simulated (`wavetol simulate`) and "
                                "allocated on its own linear surrogate (`surrogate.load_zone`, which `wavetol "
                                "allocate` builds), for the outer race")
    return eq


@dataclass(frozen=True)
class Equilibrium:
    """Static equilibrium of the shaft on perfect races, with its linearisation.

    Attributes
    ----------
    displacement : ndarray (3,)
        Shaft x, y, z [m].
    ball_loads : ndarray (2, Z)
        Q of every ball [N].
    contact_angles : ndarray (2, Z)
        Loaded contact angles [rad].
    stiffness : ndarray (3, 3)
        Tangent stiffness [N/m].
    damping : ndarray (3, 3)
        Viscous damping, diagonal, c_d = 2 zeta sqrt(k_dd m) [N s/m].
    modes : tuple of Mode
        Sorted by frequency.
    residual : float
        Norm of the force imbalance left [N].
    iterations : int
    """

    displacement: np.ndarray
    ball_loads: np.ndarray
    contact_angles: np.ndarray
    stiffness: np.ndarray
    damping: np.ndarray
    modes: tuple
    residual: float
    iterations: int

    def natural_frequency(self, kind: str) -> float:
        """Mean natural frequency of the modes of ``kind`` ("radial" or "axial") [Hz]."""
        freqs = [m.frequency for m in self.modes if m.kind == kind]
        if not freqs:
            raise InvalidInputError("kind", kind, "must be 'radial' or 'axial'")
        return float(np.sqrt(np.mean(np.square(freqs))))

    @property
    def min_ball_load(self) -> float:
        return float(self.ball_loads.min())

    @property
    def load_zone(self) -> bool:
        """True when some ball carries nothing at rest (the loads seat the bearing over a load zone only)."""
        return bool(self.ball_loads.min() <= 0.0)

    def reference(self, asm: Assembly) -> "Reference":
        """The ball state the bearing's scales are taken from (:class:`Reference`)."""
        if asm.preload_deflection > 0.0:
            return Reference(asm.system.operation.preload_per_ball, asm.preload_deflection,
                             asm.preload_contact_angle, self.load_zone)
        pick = np.unravel_index(np.argmax(self.ball_loads) if self.load_zone else np.argmin(self.ball_loads),
                                self.ball_loads.shape)
        load = float(self.ball_loads[pick])
        return Reference(load, deflection_at_load(load, asm.hertz_constant), float(self.contact_angles[pick]),
                         self.load_zone)

    @property
    def contact_lost(self) -> bool:
        return bool(self.ball_loads.min() <= 0.0)


def static_equilibrium(asm: Assembly, psi: np.ndarray | None = None, tol: float = 1e-9,
                       max_iter: int = 100) -> Equilibrium:
    """Newton solve of F_contact(x, y, z) + F_external = 0 on perfect races, with backtracking.

    A preloaded bearing starts from the centred shaft (every ball loaded). One the external loads alone seat
    (no preload, or a clearance) starts where the shaft, pushed along the load, first carries it (a bisection on
    that line), since at the centre no ball touches and the stiffness is zero. A bearing no load holds in some
    direction (a stiffness that is not positive definite at the end) is refused with that direction.

    Parameters
    ----------
    psi : ndarray (Z,), optional
        Ball positions; default the t = 0 positions 2 pi j / Z.
    tol : float
        Force balance tolerance relative to max(preload, |F_ext|) [-].
    """
    if psi is None:
        psi = asm.ball_angles()
    c, s = np.cos(psi)[None], np.sin(psi)[None]
    f_ext = asm.external_force
    scale = max(asm.system.operation.preload_per_ball, float(np.abs(f_ext).max()))

    def residual(u):
        return contact_forces(asm, u[None, :], c, s)[0] + f_ext

    u = np.zeros(3) if asm.preload_offset > 0.0 else _seated_start(asm, residual)
    r = residual(u)
    it = 0
    while np.linalg.norm(r) > tol * scale:
        if it >= max_iter:
            raise SolverError(f"static equilibrium did not converge in {max_iter} Newton steps "
                              f"(force residual {np.linalg.norm(r):.3g} N)")
        k = stiffness_matrix(asm, u, psi)
        try:
            step = np.linalg.solve(k, r)
        except np.linalg.LinAlgError:  # no ball touches in some direction yet: the least-squares step
            step = np.linalg.lstsq(k, r, rcond=None)[0]
        lam = 1.0
        while True:
            trial = u + lam * step
            r_trial = residual(trial)
            if np.linalg.norm(r_trial) < np.linalg.norm(r) or lam < 1e-6:
                break
            lam *= 0.5
        u, r = trial, r_trial
        it += 1
    nb = asm.system.bearing.bearing_count
    _, load = contact_forces(asm, u[None, :], c, s, return_loads=True)
    p, q, _, _ = approach(asm, u[None, :], c, s)
    angles = np.arctan2(np.broadcast_to(q, p.shape), p)[0]
    k = stiffness_matrix(asm, u, psi)
    k = 0.5 * (k + k.T)
    _refuse_unseated(asm, k)
    m = asm.mass
    zeta = asm.system.operation.damping_ratio
    damping = np.diag(2.0 * zeta * np.sqrt(np.clip(np.diag(k), 0.0, None) * m))
    w2, vecs = np.linalg.eigh(k / m)
    modes = []
    for i in range(3):
        vec = vecs[:, i] / np.linalg.norm(vecs[:, i])
        kind = "axial" if vec[2] ** 2 > 0.5 else "radial"
        modes.append(Mode(frequency=float(np.sqrt(max(w2[i], 0.0)) / (2 * np.pi)), direction=vec, kind=kind))
    if not any(md.kind == "axial" for md in modes):  # strongly coupled: call the most axial one axial
        i = int(np.argmax(vecs[2] ** 2))
        modes[i] = Mode(modes[i].frequency, modes[i].direction, "axial")
    return Equilibrium(displacement=u, ball_loads=load[0][:nb], contact_angles=angles[:nb], stiffness=k,
                       damping=damping, modes=tuple(modes), residual=float(np.linalg.norm(r)), iterations=it)


def _seated_start(asm: Assembly, residual) -> np.ndarray:
    """The displacement t e along the external load's direction e at which the bearing's reaction along e
    balances the load (bisection: the reaction grows monotonically with t once a ball touches)."""
    f_ext = asm.external_force
    size = float(np.linalg.norm(f_ext))
    e = f_ext / size

    def excess(t):  # the bearing's push back along e beyond the load: < 0 until it carries it
        return -float(np.dot(residual(t * e) - f_ext, e)) - size

    lo, hi = 0.0, asm.system.bearing.radial_clearance + 1e-6
    for _ in range(200):
        if excess(hi) >= 0.0:
            break
        lo, hi = hi, 2.0 * hi
    else:
        raise SolverError("static equilibrium: no displacement along the load carries it")
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if excess(mid) < 0.0:
            lo = mid
        else:
            hi = mid
        if hi - lo <= 1e-12 * hi:
            break
    return hi * e


SEATED_RATIO = 1e-9
"""A direction is held when its stiffness exceeds this share of the stiffest one's."""


def _refuse_unseated(asm: Assembly, k: np.ndarray) -> None:
    """Refuse an equilibrium the loads do not hold in every direction (a load zone too small, a clearance no
    load takes up), naming the direction and what would hold it."""
    w, vecs = np.linalg.eigh(k)
    if w[0] > SEATED_RATIO * max(w[-1], 0.0) and w[-1] > 0.0:
        return
    vec = vecs[:, 0]
    names = ("x", "y", "z")
    direction = names[int(np.argmax(np.abs(vec)))]
    op = asm.system.operation
    raise InvalidInputError("operation", f"radial_load_n = {op.radial_load:g}, axial_load_n = {op.axial_load:g}, "
                            f"preload_per_ball_n = {op.preload_per_ball:g}",
                            f"do not seat the balls: the shaft is free along {direction} (stiffness "
                            f"{w[0]:.3g} N/m against {w[-1]:.3g}); add a preload or a load along {direction}")
