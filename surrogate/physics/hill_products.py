"""A race's own products under a load zone, by Hill's method to second order (docs/model.md section 3.4).

Two waves of one race, u_a and u_b, each with the small motion it drives, meet in the Hertz curvature and the
turning contact geometry: the force's second-order term (1/2) D^2F[u, u] has the cross term D^2F[u_a, u_b]. Each
ball's force depends on the shaft's displacement and on its own wave height only, so D^2F is a sum over the balls
of 4 x 4 Hessians in (x, y, z, w_j), sampled on the perfect orbit (:func:`ball_hessians`). Written with the
complex waves e^{i a theta} and the motions they drive (Hill's phasors), u_a = Re(A_a e^{i phi_a} U_a), so

    D^2F[u_a, u_b] = 1/2 Re(A_a A_b e^{i(phi_a + phi_b)} D^2F[U_a, U_b])
                   + 1/2 Re(A_a A_b e^{i(phi_a - phi_b)} D^2F[U_a, conj U_b]),

a force at the sum and one at the difference: for an inner race e^{-i(a +/- b) omega_s t} times a ball-pass
periodic function, which drives exactly the lines |p Z f_c - (a +/- b) f_s| of order a +/- b (coherently with
that order's own wave); for an outer race a ball-pass periodic force on the lines m Z f_c. Each is one more
shifted harmonic-balance solve. The same wave with itself (a = b) enters at half the coefficient; its
difference (order 0, a constant change of every ball's approach) is left out.

The response of the sum and difference are returned per unit A_a A_b [m/m^2] at the pair's worst phases (an
inner race's lines do not depend on them; an outer race's line m takes p = +/- m at once, worst aligned).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .assembly import AXIAL_SIGN, Assembly, approach
from .hill import HARMONICS, _orbit_samples, shifted_whirls
from .system import RPM, System

HESSIAN_STEP_M = 2e-8
"""Step of the central differences that give each ball's force Hessian on the orbit [m] (displacements and the
wave height alike). A ball entering the zone has a Hertz curvature ~ delta^(-1/2), integrable but singular: the
products then depend on the step below the amplitudes' scale (0.92 of the full model at 0.5 nm, 1.02 at 20 nm on
the 6205-like case, whose full-model products are quadratic within 1 % from 20 to 50 nm). A step at the scale of
the allowed amplitudes gives the full model's products, a little above."""


def ball_forces(asm: Assembly, disp: np.ndarray, cos_psi: np.ndarray, sin_psi: np.ndarray,
                waviness: np.ndarray) -> np.ndarray:
    """Each ball's force on the shaft (both bearings' balls at one angle summed), (R, Z, 3) [N]."""
    p, q, delta, big_a = approach(asm, disp, cos_psi, sin_psi, waviness)
    dpos = np.maximum(delta, 0.0)
    qa = asm.hertz_constant * dpos * np.sqrt(dpos) * asm.bearing_mask[None, :, None] / big_a
    qp = (qa * p).sum(axis=1)
    fz = ((qa * q) * AXIAL_SIGN[None, :, None]).sum(axis=1)
    return -np.stack([qp * cos_psi, qp * sin_psi, fz], axis=-1)


def ball_hessians(asm: Assembly, orbit: np.ndarray, cos_psi: np.ndarray, sin_psi: np.ndarray) -> np.ndarray:
    """d^2 f_j / dq dq' of every ball's force on the orbit, q = (x, y, z, w_j), (n, Z, 3, 4, 4) [N/m^2]; the wave
    height acts on the wavy bearings, as the waviness does."""
    h = HESSIAN_STEP_M
    n, z = cos_psi.shape
    mask = asm.wavy_mask[None, :, None]

    def at(v):
        disp = orbit + v[:3][None, :]
        return ball_forces(asm, disp, cos_psi, sin_psi, np.full((n, 2, z), v[3]) * mask)

    eye = np.eye(4) * h
    out = np.zeros((n, z, 3, 4, 4))
    for i in range(4):
        for j in range(i, 4):
            d2 = (at(eye[i] + eye[j]) - at(eye[i] - eye[j]) - at(-eye[i] + eye[j]) + at(-eye[i] - eye[j])) / (4 * h * h)
            out[..., i, j] = d2
            out[..., j, i] = d2
    return out


@dataclass(frozen=True)
class RaceProducts:
    """The lines a race's own pairs of orders drive, per unit A_a A_b (see the module docstring).

    Attributes
    ----------
    race : str
    pairs : ndarray (N, 2)
        (a, b), a <= b, each pair twice: its sum and its difference (``sign`` +1 / -1).
    sign : ndarray (N,)
    target : ndarray (N,)
        a + b or b - a: the order whose lines the product drives.
    harmonics : ndarray (P,)
        p = -h..h (an inner race's line |p Z f_c - target f_s|) or m = 1..h (an outer race's m Z f_c).
    hz_per_rpm : ndarray (N, P)
    forward, backward, axial : ndarray (N, S, P)
        Whirl radii and axial amplitude of each line at the pair's worst phases [m per m^2 of A_a A_b].
    """

    race: str
    speeds_rpm: np.ndarray
    pairs: np.ndarray
    sign: np.ndarray
    target: np.ndarray
    harmonics: np.ndarray
    hz_per_rpm: np.ndarray
    forward: np.ndarray
    backward: np.ndarray
    axial: np.ndarray


def race_products(system: System, race: str, orders, speeds_rpm, harmonics: int = HARMONICS) -> RaceProducts:
    """Every pair of ``orders`` of one race (``outer`` or ``inner``) on a bearing with a load zone, at
    ``speeds_rpm`` (see the module docstring)."""
    orders, speeds, samples = _orbit_samples(system, orders, speeds_rpm, harmonics)
    asm = Assembly.build(system)
    z = asm.ball_count
    h = harmonics
    idx = np.arange(-h, h + 1)
    turning = race == "inner"
    pairs = [(int(a), int(b)) for i, a in enumerate(orders) for b in orders[i:]]
    rows = [(a, b, s) for a, b in pairs for s in (1, -1) if not (a == b and s == -1)]
    n_rows = len(rows)
    p_out = idx if turning else np.arange(1, h + 1)
    fwd = np.zeros((n_rows, speeds.size, p_out.size))
    bwd, axl = np.zeros_like(fwd), np.zeros_like(fwd)
    hz = np.zeros((n_rows, speeds.size, p_out.size))
    for i_s, at in enumerate(samples):
        omega_s = float(speeds[i_s]) * RPM
        n = at.k_t.shape[0]
        t = np.arange(n) * at.period / n
        psi = (at.omega / z) * t[:, None] + 2 * np.pi * np.arange(z)[None, :] / z
        hess = ball_hessians(asm, at.orbit, np.cos(psi), np.sin(psi))
        # each order's complex wave at the balls and the motion it drives (envelopes over one ball pass)
        phase = np.exp(1j * np.outer(t, idx) * at.omega)  # (n, 2h + 1)
        u = {}
        for i_k, k in enumerate(orders):
            x = np.linalg.solve(at.matrix(-k * omega_s if turning else 0.0),
                                (at.cosine[i_k] + 1j * at.sine[i_k]).reshape(-1)).reshape(idx.size, 3)
            motion = phase @ x  # (n, 3)
            wave = np.exp(1j * k * psi)  # (n, Z)
            u[int(k)] = np.concatenate([np.broadcast_to(motion[:, None, :], (n, z, 3)), wave[..., None]], axis=-1)
        matrices = {}
        for r, (a, b, s) in enumerate(rows):
            ub = u[b] if s > 0 else np.conj(u[b])
            force = np.einsum("nzq,nzfqr,nzr->nf", u[a], hess, ub)  # (n, 3)
            coefficient = 0.25 if a == b else 0.5
            rhs = (np.fft.fft(force, axis=0) / n)[idx % n].reshape(-1) * coefficient
            shift = -(a + s * b) * omega_s if turning else 0.0
            if shift not in matrices:
                matrices[shift] = np.linalg.inv(at.matrix(shift))
            x = (matrices[shift] @ rhs).reshape(idx.size, 3)
            nu = idx * at.omega + shift
            if turning:  # each line one exponential: Re(C X_p e^{i nu_p t}), |C| = A_a A_b
                fwd[r, i_s], bwd[r, i_s] = shifted_whirls(x[:, 0], x[:, 1], nu > 0)
                axl[r, i_s] = np.abs(x[:, 2])
                hz[r, i_s] = np.abs(nu) / (2 * np.pi) / speeds[i_s]
            else:  # line m gets C X_m + conj(C X_-m): worst aligned
                xp, xm = x[h + 1:], x[:h][::-1]
                fwd[r, i_s] = (np.abs(xp[:, 0] + 1j * xp[:, 1]) + np.abs(xm[:, 0] - 1j * xm[:, 1])) / 2.0
                bwd[r, i_s] = (np.abs(xp[:, 0] - 1j * xp[:, 1]) + np.abs(xm[:, 0] + 1j * xm[:, 1])) / 2.0
                axl[r, i_s] = np.abs(xp[:, 2]) + np.abs(xm[:, 2])
                hz[r, i_s] = p_out * at.omega / (2 * np.pi) / speeds[i_s]
    arr = np.array(rows)
    return RaceProducts(race, speeds, arr[:, :2], arr[:, 2], np.abs(arr[:, 0] + arr[:, 2] * arr[:, 1]),
                        p_out, hz[:, speeds.size // 2], fwd, bwd, axl)


def products_table(products: RaceProducts, orders, window_hz_per_rpm: np.ndarray, lines: int) -> dict:
    """What a line-resolved surrogate keeps of its race's products (``products_``): per pair row (a, b, sign,
    target), ``lines`` lines: the target order's own window (``window_hz_per_rpm`` (K, L), its lines by number,
    ``matched`` True) when the target is one of ``orders``, else the row's strongest lines; their frequencies
    per rpm (N, L), whirl radii and axial sizes (N, S, L, 3) [um per um^2], and the mean square of all its lines,
    radial and axial, of displacement [um^2 / um^4] and velocity [(mm/s)^2 / um^4] at each node (N, S, 4)."""
    index = {int(k): i for i, k in enumerate(orders)}
    n_rows, n_speeds = products.pairs.shape[0], products.speeds_rpm.size
    hz = np.zeros((n_rows, lines))
    sizes = np.zeros((n_rows, n_speeds, lines, 3))
    matched = np.zeros(n_rows, dtype=bool)
    sizes_all = np.stack([products.forward, products.backward, products.axial], axis=-1) * 1e-6  # [um/um^2]
    energy = (sizes_all ** 2).sum(axis=(1, 3))  # (N, P)
    for r in range(n_rows):
        # an outer race's products are on its lines m Z f_c, whatever their order; an inner race's on their order's
        i = 0 if products.race == "outer" else index.get(int(products.target[r]))
        if i is not None:
            want = window_hz_per_rpm[i]
            cols = [int(np.argmin(np.abs(products.hz_per_rpm[r] - f))) for f in want]
            matched[r] = all(abs(products.hz_per_rpm[r, c] - f) <= 1e-6 * max(f, 1e-12) for c, f in zip(cols, want))
        if i is None or not matched[r]:
            cols = list(np.argsort(-energy[r], kind="stable")[:lines])
        hz[r] = products.hz_per_rpm[r, cols]
        sizes[r] = sizes_all[r][:, cols]
    w2 = (2 * np.pi * products.hz_per_rpm[:, None, :] * products.speeds_rpm[None, :, None] * 1e-3) ** 2  # um -> mm/s
    radial2 = sizes_all[..., 0] ** 2 + sizes_all[..., 1] ** 2
    axial2 = 0.5 * sizes_all[..., 2] ** 2
    ms = np.stack([radial2.sum(-1), axial2.sum(-1), (radial2 * w2).sum(-1), (axial2 * w2).sum(-1)], axis=-1)
    return {"pairs": products.pairs.tolist(), "sign": products.sign.tolist(), "target": products.target.tolist(),
            "matched": matched.tolist(), "hz_per_rpm": hz.tolist(), "sizes_um_per_um2": sizes.tolist(),
            "mean_squares": ms.tolist()}
