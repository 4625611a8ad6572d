"""The small-amplitude response of race waviness on a bearing with a load zone, by Hill's method
(docs/model.md section 3.4).

Under a load zone the perfect bearing itself vibrates (its stiffness varies as the balls pass through the zone),
so the small motion x about its periodic orbit x_p(t) obeys a linear *time-periodic* system,

    m x'' + C x' + K(t) x = F_w(t),

K(t) the tangent stiffness on the orbit and F_w(t) = dF/dw . w the force a wave of unit height raises there, both
periodic over one ball pass T (the outer ring stands still, so ball j + 1 takes ball j's place after T). Written
as Fourier series over T (harmonic balance, ``HARMONICS`` harmonics), it becomes one complex linear system per
speed, solved for every order at once. An outer-race wave stands in space with the load zone; an inner race's turns
through it, which the same orbit answers with every harmonic's frequency shifted (:class:`TurningHillResponse`).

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

    def halves(self) -> dict:
        """(half, what) -> (K, S, H) [m/m]: a line of the wave sin(k psi + phi) is cos(phi) u + sin(phi) v =
        e^{i phi} (u - i v) / 2 + e^{-i phi} (u + i v) / 2 for each of its forward and backward whirls and its axial
        size (u, v its responses to sin and cos): ``plus`` |u - i v| / 2, ``minus`` |u + i v| / 2. Their sum is
        the worst phase's size; over a uniform random phase the mean square is the sum of their squares."""
        s, c = self.sine, self.cosine
        parts = {"forward": (s[..., 0] + 1j * s[..., 1], c[..., 0] + 1j * c[..., 1]),
                 "backward": (s[..., 0] - 1j * s[..., 1], c[..., 0] - 1j * c[..., 1]),
                 "axial": (2.0 * s[..., 2], 2.0 * c[..., 2])}
        out = {}
        for what, (u, v) in parts.items():  # (whirl radii are |.| / 2: u, v are twice a radius' phasor)
            out[("plus", what)] = np.abs(u - 1j * v) / 4.0
            out[("minus", what)] = np.abs(u + 1j * v) / 4.0
        return out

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
    orders, speeds, samples = _orbit_samples(system, orders, speeds_rpm, harmonics)
    h = harmonics
    sine = np.zeros((orders.size, speeds.size, h, 3), complex)
    cosine = np.zeros_like(sine)
    for i_s, at in enumerate(samples):
        rhs = np.stack([f.reshape(-1) for f in at.sine + at.cosine], axis=1)
        x = np.linalg.solve(at.matrix(0.0), rhs).reshape(2 * h + 1, 3, -1)  # two-sided harmonics p = -h..h
        single = 2.0 * x[h + 1:]  # (h, 3, 2K): lines m = 1..h
        sine[:, i_s] = np.moveaxis(single[..., :orders.size], -1, 0)
        cosine[:, i_s] = np.moveaxis(single[..., orders.size:], -1, 0)
    bpfo = np.array([1.0 / at.period for at in samples])
    return HillResponse(orders, speeds, bpfo, sine, cosine)


@dataclass(frozen=True)
class TurningHillResponse:
    """Line phasors of unit inner-race waves under a load zone (docs/model.md section 3.4).

    The ring turns with the shaft: ball j meets it at theta_j = psi_j - omega_s t, so the complex wave e^{i k
    theta} raises the force e^{-i k omega_s t} Q(t), where Q(t) = sum_j G_j(t) e^{i k psi_j} is exactly the
    complex force of the *outer*-race wave e^{i k psi} (both waves enter the approach alike), periodic over a
    ball pass T. A linear T-periodic system driven by e^{i s t} x (T-periodic) answers e^{i s t} x (T-periodic):
    Hill's method with every harmonic p omega shifted to p omega - k omega_s. So order k drives the lines
    nu_p = |p Z f_c - k f_s|, p = -h..h (the selection rule's k = l Z +/- 1 on p = l alone, the load zone's
    modulation on its neighbours); each line is one complex exponential, so its size does not depend on the
    ring's orientation on the shaft (a phase of the wave only turns every line's phase).

    Attributes
    ----------
    orders : ndarray (K,)
    speeds_rpm : ndarray (S,)
    bpfo_hz, shaft_hz : ndarray (S,)
        Z f_c and f_s at each speed [Hz].
    harmonics : ndarray (P,)
        p = -h..h.
    phasors : ndarray (K, S, P, 3) complex
        Single-sided complex amplitudes X, Y, Z [m per m of wave height] of the wave cos(k theta) on the line
        nu_p (x = Re(X e^{i 2 pi nu_p t})).
    """

    orders: np.ndarray
    speeds_rpm: np.ndarray
    bpfo_hz: np.ndarray
    shaft_hz: np.ndarray
    harmonics: np.ndarray
    phasors: np.ndarray

    def frequencies_hz(self) -> np.ndarray:
        """|p Z f_c - k f_s| of every order, speed and line, (K, S, P) [Hz]."""
        return np.abs(self.harmonics[None, None, :] * self.bpfo_hz[None, :, None]
                      - self.orders[:, None, None] * self.shaft_hz[None, :, None])

    def whirls(self) -> tuple[np.ndarray, np.ndarray]:
        """(forward, backward) whirl radii of every line, (K, S, P) [m/m] (z = x + i y = F e^{i nu t} + B e^{-i nu
        t}); a line of negative p omega - k omega_s is the conjugate of its phasor: its whirls swap."""
        positive = (self.harmonics[None, None, :] * self.bpfo_hz[None, :, None]
                    - self.orders[:, None, None] * self.shaft_hz[None, :, None]) > 0
        return shifted_whirls(self.phasors[..., 0], self.phasors[..., 1], positive)

    def axial(self) -> np.ndarray:
        """|Z| of every line, (K, S, P) [m/m]."""
        return np.abs(self.phasors[..., 2])

    def radial_lines(self) -> np.ndarray:
        """sqrt((|X|^2 + |Y|^2) / 2) of every line, (K, S, P) [m/m]."""
        return np.sqrt(0.5 * (np.abs(self.phasors[..., :2]) ** 2).sum(axis=-1))

    def rms(self) -> tuple[np.ndarray, np.ndarray]:
        """(radial, axial) RMS of the whole response, (K, S) [m/m]: its lines in mean square (no two orders'
        or lines' frequencies meet: p Z f_c / f_s is not rational for a real bearing)."""
        return (np.sqrt(0.5 * (np.abs(self.phasors[..., :2]) ** 2).sum(axis=(-1, -2))),
                np.sqrt(0.5 * (np.abs(self.phasors[..., 2]) ** 2).sum(axis=-1)))


def shifted_whirls(x: np.ndarray, y: np.ndarray, positive: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(forward, backward) radii of lines x = Re(X e^{i nu t}), y = Re(Y e^{i nu t}) written at nu = p W + shift of
    either sign: |X + iY| / 2 and |X - iY| / 2, swapped where nu < 0 (``positive`` False): there the line at |nu|
    is the conjugate phasor."""
    plus, minus = np.abs(x + 1j * y) / 2.0, np.abs(x - 1j * y) / 2.0
    return np.where(positive, plus, minus), np.where(positive, minus, plus)


def turning_hill_response(system: System, orders, speeds_rpm, harmonics: int = HARMONICS) -> TurningHillResponse:
    """The line phasors of unit inner-race waves of ``orders`` at ``speeds_rpm`` on a bearing with a load zone
    (:class:`TurningHillResponse`): the outer race's orbits and forcing, one shifted harmonic-balance solve per
    order and speed."""
    orders, speeds, samples = _orbit_samples(system, orders, speeds_rpm, harmonics)
    h = harmonics
    idx = np.arange(-h, h + 1)
    out = np.zeros((orders.size, speeds.size, idx.size, 3), complex)
    for i_s, at in enumerate(samples):
        omega_s = float(speeds[i_s]) * RPM
        for i_k, k in enumerate(orders):
            rhs = (at.cosine[i_k] + 1j * at.sine[i_k]).reshape(-1)
            x = np.linalg.solve(at.matrix(-k * omega_s), rhs).reshape(idx.size, 3)
            nu = idx * at.omega - k * omega_s
            out[i_k, i_s] = np.where((nu > 0)[:, None], x, np.conj(x))  # x_c = Re(sum_p X_p e^{i nu_p t})
    bpfo = np.array([1.0 / at.period for at in samples])
    return TurningHillResponse(orders, speeds, bpfo, speeds / 60.0, idx, out)


@dataclass
class _OrbitSample:
    """One speed's perfect orbit as Hill's method reads it: the stiffness harmonics, the unit waves' force
    harmonics p = -h..h (outer race, sin and cos of k psi, each (2h + 1, 3)), the dynamics' matrices."""

    period: float
    omega: float
    orbit: np.ndarray
    k_t: np.ndarray
    sine: list
    cosine: list
    mass: float
    damping: np.ndarray
    harmonics: int

    def matrix(self, shift: float) -> np.ndarray:
        """The harmonic-balance matrix with every harmonic's frequency p omega + ``shift`` [rad/s]."""
        h, n = self.harmonics, self.k_t.shape[0]
        idx = np.arange(-h, h + 1)
        size = 3 * idx.size
        a = np.zeros((size, size), complex)
        for i, p in enumerate(idx):
            for j, q in enumerate(idx):
                a[3 * i:3 * i + 3, 3 * j:3 * j + 3] = self.k_t[(p - q) % n]
            w = p * self.omega + shift
            a[3 * i:3 * i + 3, 3 * i:3 * i + 3] += -w ** 2 * self.mass * np.eye(3) + 1j * w * self.damping
        return a


def _orbit_samples(system: System, orders, speeds_rpm, harmonics: int):
    """(orders, speeds, one :class:`_OrbitSample` per speed): the perfect bearing's periodic orbits (one shooting
    batch), the tangent stiffness and the unit outer-race waves' force sampled on them."""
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
    idx = np.arange(-harmonics, harmonics + 1)
    mask = asm.wavy_mask[None, :, None]
    samples = []
    for i_s in range(speeds.size):
        period = float(perfect.period[i_s])
        orbit = perfect.states[i_s, :, :3]
        t = np.arange(n) * period / n
        psi = (2 * np.pi / (period * z)) * t[:, None] + 2 * np.pi * np.arange(z)[None, :] / z
        c, s = np.cos(psi), np.sin(psi)
        k_t = np.fft.fft(np.array([stiffness_matrix(asm, orbit[i], psi[i]) for i in range(n)]), axis=0) / n
        forcing = {}
        for name, shape in (("sine", np.sin), ("cosine", np.cos)):
            w = DERIVATIVE_STEP_M * shape(orders[:, None, None] * psi[None])[:, :, None, :] * mask
            forcing[name] = [(np.fft.fft((contact_forces(asm, orbit, c, s, waviness=w[k])
                                          - contact_forces(asm, orbit, c, s, waviness=-w[k]))
                                         / (2 * DERIVATIVE_STEP_M), axis=0) / n)[idx % n]
                             for k in range(orders.size)]
        samples.append(_OrbitSample(period, 2 * np.pi / period, orbit, k_t, forcing["sine"], forcing["cosine"],
                                    asm.mass, eq.damping, harmonics))
    return orders, speeds, samples

