"""The small-amplitude response of outer-race waviness on a bearing with a load zone, by Hill's method
(docs/model.md section 3.4).

Under a load zone the perfect bearing itself vibrates (its stiffness varies as the balls pass through the zone),
so the small motion x about its periodic orbit x_p(t) obeys a linear *time-periodic* system,

    m x'' + C x' + K(t) x = F_w(t),

K(t) the tangent stiffness on the orbit and F_w(t) = dF/dw . w the force a wave of unit height raises there, both
periodic over one ball pass T (the outer ring stands still, so ball j + 1 takes ball j's place after T). Written
as Fourier series over T (harmonic balance, ``HARMONICS`` harmonics), it becomes one complex linear system per
speed, solved for every order at once. The outer race is the one part this covers (its wave stands in space with
the load zone; an inner race's turns through it, which is not T-periodic).

A wave's response depends on where its crests stand against the zone (its phase phi): w = A sin(k psi + phi)
gives each line the phasors cos(phi) X_s + sin(phi) X_c (the responses to sin(k psi) and cos(k psi)). A ring's
orientation on its seat is not known, so every output here is at its worst phase, exactly: |cos(phi) u + sin(phi)
v|^2 is a quadratic form in (cos phi, sin phi), its maximum the larger eigenvalue of [[|u|^2, Re(u v*)],
[Re(u v*), |v|^2]].
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..errors import InvalidInputError
from .assembly import Assembly, contact_forces, static_equilibrium, stiffness_matrix
from .dynamics import Batch, periodic_steady_state, steps_per_period
from .system import RPM, System
from .waviness import Waviness

HARMONICS = 30
"""Fourier harmonics of the ball pass kept in Hill's method: 0.2 % against the full model on the first two lines
of every order (tests/surrogate/test_bearing_kinds.py)."""

DERIVATIVE_STEP_M = 1e-10
"""Wave height of the central difference that gives dF/dw on the orbit [m] (the force is smooth in w there)."""


@dataclass(frozen=True)
class HillResponse:
    """Line phasors of unit outer-race waves at a set of speeds.

    Attributes
    ----------
    orders : ndarray (K,)
    speeds_rpm : ndarray (S,)
    bpfo_hz : ndarray (S,)
        The ball-pass frequency of each speed [Hz] (line m is at m bpfo).
    sine, cosine : ndarray (K, S, H, 3) complex
        Single-sided complex amplitudes X, Y, Z [m per m of wave height] of lines m = 1..H for the waves
        sin(k psi) and cos(k psi) (x = Re(X e^{i 2 pi m bpfo t})).
    """

    orders: np.ndarray
    speeds_rpm: np.ndarray
    bpfo_hz: np.ndarray
    sine: np.ndarray
    cosine: np.ndarray

    # ------------------------------------------------------------ worst phase
    def _worst(self, u: np.ndarray, v: np.ndarray) -> np.ndarray:
        """max over phi of |cos(phi) u + sin(phi) v| (element-wise on complex arrays)."""
        return _largest(np.abs(u) ** 2, np.abs(v) ** 2, np.real(u * np.conj(v)))

    def whirls(self) -> tuple[np.ndarray, np.ndarray]:
        """(forward, backward) whirl radii of every line at its worst phase, (K, S, H) [m/m]: z = x + i y =
        F e^{i w t} + B e^{-i w t}, F = |X + iY| / 2, B = |X - iY| / 2 (each line's F and B are worst at their own
        phases: the combination rule adds them as an upper bound)."""
        s, c = self.sine, self.cosine
        fwd = self._worst(s[..., 0] + 1j * s[..., 1], c[..., 0] + 1j * c[..., 1]) / 2.0
        bwd = self._worst(s[..., 0] - 1j * s[..., 1], c[..., 0] - 1j * c[..., 1]) / 2.0
        return fwd, bwd

    def axial(self) -> np.ndarray:
        """The axial line amplitudes |Z| at their worst phases, (K, S, H) [m/m]."""
        return self._worst(self.sine[..., 2], self.cosine[..., 2])

    def _mean_square_form(self, axes: tuple, whole: bool):
        """(a, b, c) of the mean square over ``axes`` (per line, or over every line when ``whole``) as the form
        a cos^2 + b sin^2 + 2 c cos sin in the phase."""
        s, c = self.sine[..., axes], self.cosine[..., axes]
        over = (-1, -2) if whole else -1
        return (0.5 * (np.abs(s) ** 2).sum(axis=over), 0.5 * (np.abs(c) ** 2).sum(axis=over),
                0.5 * np.real(s * np.conj(c)).sum(axis=over))

    def radial_lines(self) -> np.ndarray:
        """Every line's radial amplitude sqrt((|X|^2 + |Y|^2) / 2) at its worst phase, (K, S, H) [m/m]."""
        return _largest(*self._mean_square_form((0, 1), False))

    def rms(self) -> tuple[np.ndarray, np.ndarray]:
        """(radial, axial) RMS of the whole response at its worst phase, (K, S) [m/m]: the mean square
        sum_m (|X|^2 + |Y|^2) / 2 (radial), sum_m |Z|^2 / 2 (axial) is one quadratic form in (cos phi, sin phi)."""
        return _largest(*self._mean_square_form((0, 1), True)), _largest(*self._mean_square_form((2,), True))


def _largest(a, b, c) -> np.ndarray:
    """sqrt of the larger eigenvalue of [[a, c], [c, b]]: the largest of sqrt(a cos^2 + b sin^2 + 2 c cos sin)."""
    return np.sqrt(np.maximum(0.5 * (a + b) + np.sqrt(0.25 * (a - b) ** 2 + c * c), 0.0))


def hill_response(system: System, orders, speeds_rpm, harmonics: int = HARMONICS) -> HillResponse:
    """The line phasors of unit outer-race waves of ``orders`` at ``speeds_rpm`` on ``system`` (see the module
    docstring): one periodic orbit of the perfect bearing per speed (the shooting of the dynamics, all speeds in
    one batch), the tangent stiffness and the waviness force sampled on it, one harmonic-balance solve per
    speed."""
    orders = np.asarray([int(k) for k in orders])
    speeds = np.asarray([float(s) for s in speeds_rpm])
    if orders.size == 0 or speeds.size == 0:
        raise InvalidInputError("orders", list(orders), "Hill's method needs at least one order and one speed")
    asm = Assembly.build(system)
    eq = static_equilibrium(asm)
    z = asm.ball_count
    top = Batch.from_runs([(Waviness((int(orders.max()),), (1e-9,), (0.0,)), s * RPM) for s in speeds], z)
    n = max(steps_per_period(asm, eq, top), 2 * harmonics + 2)
    perfect = periodic_steady_state(asm, eq, Batch.from_runs([(None, s * RPM) for s in speeds], z), n)
    if not perfect.converged.all():
        bad = float(speeds[~perfect.converged][0])
        raise InvalidInputError("speed_rpm", bad, "gives no periodic orbit of the perfect bearing (the shooting did "
                                "not settle): Hill's method needs one")
    h = harmonics
    sine = np.zeros((orders.size, speeds.size, h, 3), complex)
    cosine = np.zeros_like(sine)
    mask = asm.wavy_mask[None, :, None]
    for i_s in range(speeds.size):
        period = float(perfect.period[i_s])
        orbit = perfect.states[i_s, :, :3]
        t = np.arange(n) * period / n
        psi = (2 * np.pi / (period * z)) * t[:, None] + 2 * np.pi * np.arange(z)[None, :] / z
        c, s = np.cos(psi), np.sin(psi)
        k_t = np.fft.fft(np.array([stiffness_matrix(asm, orbit[i], psi[i]) for i in range(n)]), axis=0) / n
        forcing = []
        for shape in (np.sin, np.cos):
            w = DERIVATIVE_STEP_M * shape(orders[:, None, None] * psi[None]) [:, :, None, :] * mask
            for k in range(orders.size):
                df = (contact_forces(asm, orbit, c, s, waviness=w[k])
                      - contact_forces(asm, orbit, c, s, waviness=-w[k])) / (2 * DERIVATIVE_STEP_M)
                forcing.append(np.fft.fft(df, axis=0) / n)
        omega = 2 * np.pi / period
        idx = np.arange(-h, h + 1)
        size = 3 * idx.size
        a = np.zeros((size, size), complex)
        for i, p in enumerate(idx):
            for j, q in enumerate(idx):
                a[3 * i:3 * i + 3, 3 * j:3 * j + 3] = k_t[(p - q) % n]
            a[3 * i:3 * i + 3, 3 * i:3 * i + 3] += -(p * omega) ** 2 * asm.mass * np.eye(3) + 1j * p * omega * eq.damping
        rhs = np.stack([f[idx % n].reshape(size) for f in forcing], axis=1)
        x = np.linalg.solve(a, rhs).reshape(idx.size, 3, -1)  # two-sided harmonics p = -h..h
        single = 2.0 * x[h + 1:]  # (h, 3, 2K): lines m = 1..h
        sine[:, i_s] = np.moveaxis(single[..., :orders.size], -1, 0)
        cosine[:, i_s] = np.moveaxis(single[..., orders.size:], -1, 0)
    bpfo = 1.0 / (np.asarray(perfect.period, dtype=float))
    return HillResponse(orders, speeds, bpfo, sine, cosine)
