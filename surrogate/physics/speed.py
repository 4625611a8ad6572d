"""The bearing at speed with balls that have mass: the quasi-static ball equilibrium (Jones; Harris & Kotzalas,
Advanced Concepts of Bearing Technology, ch. 3), for the static and modal state at a speed (docs/model.md section
3.2; ``wavetol simulate --static --speed-rpm N``).

Every ball is held by its two contacts, each on its own line now: in a ball's radial plane, with the outer
groove's curvature centre O at the origin and the inner one at I = (p, q) (the same in-plane and axial
coordinates as the massless model, :func:`surrogate.physics.assembly.approach`), the ball's centre B has
delta_o = |B - O| - (r_o - D / 2) and delta_i = |I - B| - (r_i - D / 2), Q = K delta^1.5 per contact, and

    Q_i n_i - Q_o n_o + F_c e_r + (2 M_g / D) t_o = 0,       n_o = (B - O) / |B - O|,  n_i = (I - B) / |I - B|,

with the centrifugal force F_c = m_b (d_m / 2) w_c^2 outward (m_b = rho pi D^3 / 6) and, under **outer-raceway
control** (the assumption here: the ball rolls on the outer raceway without spinning, its spin axis at the outer
contact angle), the gyroscopic moment M_g = J w_R w_c sin(alpha_o), J = m_b D^2 / 10, resisted entirely by
friction at the outer contact (the force 2 M_g / D along the outer contact's tangent t_o = (sin a_o, -cos a_o) in
(radial, axial)). So Q_o cos(a_o) - Q_i cos(a_i) = F_c (+ the gyroscopic term) and the outer contact carries more
load at a smaller angle than the inner one. The shaft feels -Q_i n_i from every ball.

Kinematics from the same assumption, rolling without slip at both contact centres, the outer ring fixed (derived in
docs/model.md section 3.2): w_c / w_s = (1 - g_i) / ((1 - g_i) + (1 + g_o) cos(a_i - a_o)), g = D cos(a) / d_m, and
the ball's spin |w_R| = 2 w_c (d_m / 2) (1 + g_o) / D; with a_i = a_o both reduce to the massless formulas. The
cage speed sets F_c, which sets the angles: solved to a fixed point.

The shaft's stiffness at speed is the derivative of the bearing's force with every ball re-balanced
(central differences); its natural frequencies follow. The dynamics (the simulations, the surrogates) keeps its
massless balls: this module states what ball inertia changes, it does not change the runs.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import SolverError
from .assembly import AXIAL_SIGN, Assembly, approach, static_equilibrium
from .contact import contact_constants

STEEL_DENSITY_KG_M3 = 7850.0
GYROSCOPIC = ("outer_race_control", "none")
"""How the gyroscopic moment is taken: by friction at the outer contact (outer-raceway control), or left out."""


def ball_mass(bearing, density_kg_m3: float) -> float:
    """m_b = rho pi D^3 / 6 [kg]."""
    return density_kg_m3 * math.pi * bearing.ball_diameter ** 3 / 6.0


def cage_ratio(bearing, inner_angle, outer_angle):
    """w_c / w_s with the outer ring fixed, outer-raceway control, rolling without slip at both contact centres
    (see the module docstring); numpy-vectorised over the angles [rad]."""
    g_i = bearing.ball_diameter * np.cos(inner_angle) / bearing.pitch_diameter
    g_o = bearing.ball_diameter * np.cos(outer_angle) / bearing.pitch_diameter
    return (1.0 - g_i) / ((1.0 - g_i) + (1.0 + g_o) * np.cos(inner_angle - outer_angle))


def spin_speed(bearing, cage_speed, outer_angle):
    """|w_R| = 2 w_c (d_m / 2)(1 + D cos(a_o) / d_m) / D: the ball's spin that rolls it on the outer raceway
    [rad/s]."""
    rho_o = 0.5 * bearing.pitch_diameter + 0.5 * bearing.ball_diameter * np.cos(outer_angle)
    return 2.0 * cage_speed * rho_o / bearing.ball_diameter


@dataclass(frozen=True)
class BallsAtSpeed:
    """Every ball's state, shape (bearings, Z): loads [N], contact angles [rad]; the force on the shaft [N]."""

    inner_load: np.ndarray
    outer_load: np.ndarray
    inner_angle: np.ndarray
    outer_angle: np.ndarray
    shaft_force: np.ndarray


class BallEquilibrium:
    """The balls of one assembly at one speed, centrifugal force and gyroscopic moment given per ball."""

    def __init__(self, asm: Assembly, centrifugal_n: float, gyroscopic_n_m: float):
        b = asm.system.bearing
        cc = contact_constants(b, asm.system.material, b.contact_method)
        self.asm = asm
        self.k_i, self.k_o = cc.inner, cc.outer
        self.rad_i = b.inner_groove_radius - 0.5 * b.ball_diameter
        self.rad_o = b.outer_groove_radius - 0.5 * b.ball_diameter
        self.f_c = centrifugal_n
        self.g = 2.0 * gyroscopic_n_m / b.ball_diameter
        ratio = (self.k_i / self.k_o) ** (2.0 / 3.0)  # massless: delta_o / delta_i = (K_i / K_o)^(2/3)
        self.share_o = ratio / (1.0 + ratio)

    def _contacts(self, br, ba, p, q):
        do_r, do_a = br, ba
        l_o = np.hypot(do_r, do_a)
        di_r, di_a = p - br, q - ba
        l_i = np.hypot(di_r, di_a)
        d_o = np.maximum(l_o - self.rad_o, 0.0)
        d_i = np.maximum(l_i - self.rad_i, 0.0)
        return (do_r / l_o, do_a / l_o, l_o, d_o), (di_r / l_i, di_a / l_i, l_i, d_i)

    def solve(self, p: np.ndarray, q: np.ndarray, start=None, tol: float = 1e-10, max_iter: int = 60):
        """Ball centres (b_r, b_a) [m] balancing every ball at the groove-centre positions (p, q), and the
        contact states; Newton on each ball's two equations, all balls at once."""
        a = np.hypot(p, q)
        if start is None:  # the massless ball: on the line, the outer share of the total approach
            total = np.maximum(a - self.rad_i - self.rad_o, 0.0)
            r_o = self.rad_o + self.share_o * total
            br, ba = p / a * r_o, q / a * r_o
        else:
            br, ba = (np.array(x, dtype=float) for x in start)
        # a ball its inner race does not touch (outside the load zone) rests on the outer raceway alone, where
        # the outer contact carries F_c e_r + (2 M_g / D) t_o: found directly, and kept out of the Newton steps
        fr, fa, alpha = self.f_c, 0.0, np.zeros_like(a)
        for _ in range(4):
            fr, fa = self.f_c + self.g * np.sin(alpha), -self.g * np.cos(alpha)
            alpha = np.arctan2(fa, fr)
        load = np.hypot(fr, fa)
        reach = self.rad_o + (load / self.k_o) ** (2.0 / 3.0)
        out_r, out_a = np.cos(alpha) * reach, np.sin(alpha) * reach
        free = np.hypot(p - out_r, q - out_a) - self.rad_i <= 0.0
        if float(np.max(load)) > 0.0:
            br, ba = np.where(free, out_r, br), np.where(free, out_a, ba)
        else:
            free = free & (a - self.rad_i - self.rad_o <= 0.0)  # massless and untouched: any position, no load
        scale = max(self.f_c, 1e-3) + float(self.k_o * np.max(np.maximum(a - self.rad_i - self.rad_o, 0.0)) ** 1.5)
        for _ in range(max_iter):
            (nor, noa, l_o, d_o), (nir, nia, l_i, d_i) = self._contacts(br, ba, p, q)
            q_o, q_i = self.k_o * d_o ** 1.5, self.k_i * d_i ** 1.5
            rr = np.where(free, 0.0, q_i * nir - q_o * nor + self.f_c + self.g * noa)
            ra = np.where(free, 0.0, q_i * nia - q_o * noa - self.g * nor)
            if max(np.max(np.abs(rr)), np.max(np.abs(ra))) <= tol * scale:
                break
            # d(Q n)/dB = Q' n n^T + (Q / L)(I - n n^T) for the outer contact (B moves away from O); the inner
            # contact's is the same with the opposite sign (B moves towards I); the gyroscopic term is held
            dq_o, dq_i = 1.5 * self.k_o * np.sqrt(d_o), 1.5 * self.k_i * np.sqrt(d_i)

            def block(dq, qq, l, nr, na):
                t = qq / l
                return dq * nr * nr + t * (1 - nr * nr), (dq - t) * nr * na, dq * na * na + t * (1 - na * na)

            o_rr, o_ra, o_aa = block(dq_o, q_o, l_o, nor, noa)
            i_rr, i_ra, i_aa = block(dq_i, q_i, l_i, nir, nia)
            reg = 1e-9 * (self.k_o * self.rad_o ** 0.5)  # keeps a ball at the edge of contact well posed
            j_rr, j_ra, j_aa = -(i_rr + o_rr) - reg, -(i_ra + o_ra), -(i_aa + o_aa) - reg
            det = j_rr * j_aa - j_ra * j_ra
            det = np.where(np.abs(det) > 0, det, 1e-30)
            step_r = (j_aa * rr - j_ra * ra) / det
            step_a = (j_rr * ra - j_ra * rr) / det
            limit = 0.25 * self.rad_o  # never more than a fraction of the groove per step
            size = np.maximum(np.hypot(step_r, step_a) / limit, 1.0)
            br, ba = br - step_r / size, ba - step_a / size
        else:
            raise SolverError(f"a ball's equilibrium at speed did not converge in {max_iter} Newton steps")
        return br, ba

    def state(self, disp: np.ndarray, psi: np.ndarray, start=None):
        """(BallsAtSpeed, ball centres) at shaft displacement ``disp`` (3,)."""
        asm = self.asm
        c, s = np.cos(psi)[None], np.sin(psi)[None]
        p, q, _, _ = approach(asm, disp[None, :], c, s)
        p, q = p[0], np.broadcast_to(q[0], p[0].shape)
        br, ba = self.solve(p, q, start)
        (nor, noa, _, d_o), (nir, nia, _, d_i) = self._contacts(br, ba, p, q)
        mask = asm.bearing_mask[:, None]
        q_o, q_i = self.k_o * d_o ** 1.5 * mask, self.k_i * d_i ** 1.5 * mask
        # the shaft (inner ring) feels -Q_i n_i: in-plane along the ball's direction, axially by the bearing's sign
        qp = (q_i * nir).sum(axis=0)
        force = np.array([-(qp * np.cos(psi)).sum(), -(qp * np.sin(psi)).sum(),
                          -((q_i * nia).sum(axis=1) * AXIAL_SIGN).sum()])
        balls = BallsAtSpeed(q_i, q_o, np.arctan2(nia, nir), np.arctan2(noa, nor), force)
        return balls, (br, ba)


@dataclass(frozen=True)
class SpeedState:
    """The system at one speed with balls that have mass (:func:`speed_equilibrium`)."""

    speed_rpm: float
    displacement: np.ndarray
    balls: BallsAtSpeed
    stiffness: np.ndarray
    natural_frequencies_hz: tuple[dict, ...]
    cage_hz: float
    ball_spin_hz: float
    centrifugal_force_n: float
    gyroscopic_moment_n_m: float
    gyroscopic: str
    ball_mass_kg: float


def speed_equilibrium(asm: Assembly, speed_rpm: float, density_kg_m3: float = STEEL_DENSITY_KG_M3,
                      gyroscopic: str = "outer_race_control", tol: float = 1e-9) -> SpeedState:
    """The shaft's static equilibrium at ``speed_rpm`` with every ball balanced under its centrifugal force and
    gyroscopic moment (see the module docstring), the cage speed at the loaded angles solved to a fixed point,
    the stiffness with the balls re-balanced, and the natural frequencies of the 3-DOF shaft on it."""
    b = asm.system.bearing
    w_s = speed_rpm * 2.0 * math.pi / 60.0
    m_b = ball_mass(b, density_kg_m3)
    j_b = m_b * b.ball_diameter ** 2 / 10.0
    eq0 = static_equilibrium(asm)
    psi = asm.ball_angles()
    loaded = eq0.ball_loads > 0
    a_i = a_o = float(np.mean(eq0.contact_angles[loaded])) if loaded.any() else b.contact_angle
    u = eq0.displacement.copy()
    f_ext = asm.external_force
    scale = max(asm.system.operation.preload_per_ball, float(np.abs(f_ext).max()))
    balls = None
    for _ in range(30):  # the cage speed's fixed point (the angles set it, it sets F_c and M_g)
        w_c = w_s * float(cage_ratio(b, a_i, a_o))
        f_c = m_b * 0.5 * b.pitch_diameter * w_c ** 2
        m_g = j_b * float(spin_speed(b, w_c, a_o)) * w_c * math.sin(a_o) if gyroscopic == "outer_race_control" else 0.0
        model = BallEquilibrium(asm, f_c, m_g)
        u, balls = _shaft_equilibrium(model, u, psi, f_ext, tol * scale)
        load = balls.inner_load > 0
        new_i = float(np.mean(balls.inner_angle[load])) if load.any() else a_i
        new_o = float(np.mean(balls.outer_angle[load])) if load.any() else a_o
        if abs(new_i - a_i) < 1e-12 and abs(new_o - a_o) < 1e-12:
            break
        a_i, a_o = new_i, new_o
    k = _stiffness(model, u, psi)
    m = asm.mass
    w2, vecs = np.linalg.eigh(0.5 * (k + k.T) / m)
    modes = tuple({"frequency_hz": float(math.sqrt(max(x, 0.0)) / (2 * math.pi)),
                   "kind": "axial" if vecs[2, i] ** 2 > 0.5 else "radial",
                   "direction": [float(c) for c in vecs[:, i]]} for i, x in enumerate(w2))
    return SpeedState(float(speed_rpm), u, balls, k, modes, w_c / (2 * math.pi),
                      float(spin_speed(b, w_c, a_o)) / (2 * math.pi), f_c, m_g, gyroscopic, m_b)


def _shaft_equilibrium(model: BallEquilibrium, u, psi, f_ext, tol, max_iter: int = 50):
    """Newton on the shaft's three equations (finite-difference Jacobian, balls re-balanced at every force)."""
    balls, _ = model.state(u, psi)
    r = balls.shaft_force + f_ext
    for _ in range(max_iter):
        if np.linalg.norm(r) <= tol:
            return u, balls
        k = _stiffness(model, u, psi)
        step = np.linalg.lstsq(k, r, rcond=None)[0]
        lam = 1.0
        while True:
            trial = u + lam * step
            b_t, _ = model.state(trial, psi)
            r_t = b_t.shaft_force + f_ext
            if np.linalg.norm(r_t) < np.linalg.norm(r) or lam < 1e-6:
                break
            lam *= 0.5
        u, r, balls = trial, r_t, b_t
    raise SolverError(f"the static equilibrium at speed did not converge (force residual {np.linalg.norm(r):.3g} N)")


def _stiffness(model: BallEquilibrium, u, psi, h: float = 1e-9) -> np.ndarray:
    """K = -dF/du [N/m] by central differences, every ball re-balanced."""
    k = np.zeros((3, 3))
    for j in range(3):
        e = np.zeros(3)
        e[j] = h
        fp = model.state(u + e, psi)[0].shaft_force
        fm = model.state(u - e, psi)[0].shaft_force
        k[:, j] = -(fp - fm) / (2 * h)
    return k



def modes_over_speed(asm: Assembly, speeds_rpm, density_kg_m3: float = STEEL_DENSITY_KG_M3) -> dict:
    """The 3-DOF shaft's natural frequencies with the balls balanced at each speed [Hz]: kind (``radial``,
    ``axial``) -> array (speeds, modes of that kind), each row sorted (the Campbell diagram's modes as they bend),
    and ``cage`` -> (speeds, 1) the cage frequency at the loaded angles there [Hz]."""
    out: dict[str, list] = {"radial": [], "axial": [], "cage": []}
    for s in speeds_rpm:
        state = speed_equilibrium(asm, float(s), density_kg_m3)
        for kind in ("radial", "axial"):
            out[kind].append(sorted(m["frequency_hz"] for m in state.natural_frequencies_hz if m["kind"] == kind))
        out["cage"].append([state.cage_hz])
    return {kind: np.array(rows) for kind, rows in out.items()}


def modes_along(asm: Assembly, speeds_rpm, nodes: int = 9, density_kg_m3: float = STEEL_DENSITY_KG_M3) -> dict:
    """:func:`modes_over_speed` at ``nodes`` speeds spanning ``speeds_rpm``, followed between them by a
    polynomial in the speed squared (least squares, degree up to 3: F_c grows as the square of the speed; within
    5e-5 of the balanced modes at the midpoints on Table 1's range): kind -> array (len(speeds_rpm), modes)."""
    speeds = np.asarray(speeds_rpm, dtype=float)
    lo, hi = float(speeds.min()), float(speeds.max())
    if hi <= lo:
        return modes_over_speed(asm, speeds, density_kg_m3)
    at = np.linspace(lo, hi, max(2, int(nodes)))
    f = modes_over_speed(asm, at, density_kg_m3)
    x, u = (at / hi) ** 2, (speeds / hi) ** 2
    return {kind: np.stack([np.polyval(np.polyfit(x, v[:, i], min(3, at.size - 1)), u) for i in range(v.shape[1])],
                           axis=1) for kind, v in f.items()}


__all__ = ["GYROSCOPIC", "STEEL_DENSITY_KG_M3", "SpeedState", "ball_mass", "cage_ratio", "modes_along",
           "modes_over_speed", "speed_equilibrium", "spin_speed"]
