"""Nonlinear dynamics of the rigid shaft on its two bearings, integrated with classical Runge-Kutta (RK4).

State of a run: (x, y, z, vx, vy, vz) [m, m/s]. Equation of motion:

    m u'' + C u' = F_contact(u, t) + F_external

with the Hertz contact forces of :mod:`surrogate.physics.assembly` and diagonal viscous damping C. Many runs are
integrated at once: every array carries a leading run axis R, and one RK4 step advances all runs.

Two ways to reach the steady state
----------------------------------
*Periodic steady state by shooting* (outer-race waviness). With the outer ring fixed, ball j at time t + T,
T = 1 / (Z f_c), is where ball j + 1 was at t, and it sees the same waviness; the summed forces are therefore
T-periodic and so is the steady response. We solve Phi_T(X0) = X0 for the initial state of the periodic orbit,
Phi_T being N RK4 steps over one ball-pass period, with a chord-Newton iteration whose Jacobian M - I uses the
monodromy M of the RK4 map of the linearised system (exact for the linear part). Weak nonlinearity converges in
a few periods; if the chord stalls, the true monodromy is built by finite differences (6 extra trajectories).
No transient is integrated at all, so none has to be removed.

*Relative-periodic steady state by shooting* (inner-race waviness on an axisymmetric system: no radial load).
Ball j sits at psi_j = omega_c t + 2 pi j / Z and meets the inner race at theta_j = psi_j - omega_s t. After
T_i = 1 / (Z f_i), f_i = f_s - f_c, theta_j(t + T_i) = theta_{j-1}(t) and psi_j(t + T_i) = psi_{j-1}(t) +
omega_s T_i: the whole excitation is the one at t turned by alpha = omega_s T_i about the shaft axis. A system
that looks the same from every angle then has a steady response with u(t + T_i) = R(alpha) u(t) (x, y and their
velocities turned, z unchanged), and shooting solves Phi_T(X0) = R X0 with the Jacobian M - R. In the frame
turning with the shaft this is an ordinary periodic orbit; the fixed-frame lines follow from it exactly: the
radial motion x + i y = e^{i alpha t / T} p(t) with p T-periodic has lines at f_s + m Z f_i (m any integer: the
l Z f_i + f_s and l Z f_i - f_s of the literature), the axial motion the harmonics l Z f_i.

*Ball waviness* is relative-periodic in the same way: after T_b = 2 pi / (g omega_b) (g the greatest common
divisor of the even ball orders; odd orders change no diameter) every ball's diameter is back where it was and
the balls have moved on by alpha = omega_c T_b, so u(t + T_b) = R(alpha) u(t): lines at f_c + m g f_b radially
(k f_b + f_c and k f_b - f_c for one order k), m g f_b axially.

*Transient* (any waviness; used for the inner race and the balls under a radial load, for runs the shooting
cannot settle, and as an independent check). Fixed-step RK4 from the static
equilibrium for a settle time t_s = ln(1 / eps) / (zeta omega_min), which lets the slowest free mode decay by
eps (default 1e-4), then a recorded window. The waviness excitation is switched on at t = 0.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InvalidInputError, SolverError
from .assembly import Assembly, Equilibrium, contact_forces
from .kinematics import ball_spin_speed, cage_speed
from .waviness import RACES, Waviness, ball_spin_divisor

PART_CODES = {race: code for code, race in enumerate(RACES)}
"""The part of an order in a batch of runs with several parts wavy at once (:attr:`Batch.part`)."""

DISCRETISATION_RTOL = 1e-4
"""Stated time-discretisation error of the default step (24 RK4 steps per cycle of the top frequency): halving
the step changes an RMS response by less than this, relative. Measured on Table 1, orders 1-41, 0.05 and 0.2 um,
1000 / 5000 / 8000 rpm: 1.5e-5 on every response above 1e-3 of the largest, 6e-5 on all (see tests)."""


@dataclass(frozen=True)
class Batch:
    """Excitation of R runs, padded to a common number K of waviness orders.

    Attributes
    ----------
    speed : ndarray (R,)
        Shaft speed omega_s [rad/s].
    orders, amplitudes, phases : ndarray (R, K)
        Waviness orders, amplitudes [m] and phases [rad]; padding has amplitude 0.
    inner : ndarray (R,) of bool
        True where the waviness is on the inner race.
    ball : ndarray (R,) of bool, optional
        True where the waviness is on the balls; ``ball_phases`` (R, Z, K) then holds each ball's phases.
    part : ndarray (R, K) of int, optional
        Runs with waviness on several parts at once (``Run.also``): the part of every order, 0 outer race,
        1 inner race, 2 balls. Such a run has ``inner`` and ``ball`` False (it has no single-race period); without
        ``part`` every order of a run is on the run's one race.
    """

    speed: np.ndarray
    orders: np.ndarray
    amplitudes: np.ndarray
    phases: np.ndarray
    inner: np.ndarray
    ball: np.ndarray | None = None
    ball_phases: np.ndarray | None = None
    part: np.ndarray | None = None

    @classmethod
    def from_runs(cls, runs, ball_count: int | None = None) -> "Batch":
        """Build from a sequence of (waviness, speed [rad/s]) pairs: a Waviness, a tuple of Waviness on distinct
        parts (all wavy at once), or None (a speed-only perfect run); ``ball_count`` is needed when a run has
        ball waviness (its phases are per ball)."""
        parts_of = [() if w is None else ((w,) if isinstance(w, Waviness) else tuple(w)) for w, _ in runs]
        kmax = max([sum(len(w.orders) for w in ws) for ws in parts_of] + [1])
        r = len(runs)
        orders = np.ones((r, kmax))
        amps = np.zeros((r, kmax))
        phases = np.zeros((r, kmax))
        inner = np.zeros(r, dtype=bool)
        ball = np.zeros(r, dtype=bool)
        has_ball = any(w.race == "ball" for ws in parts_of for w in ws)
        if has_ball and ball_count is None:
            raise InvalidInputError("ball_count", None, "is needed to build a batch with ball waviness")
        ball_phases = np.zeros((r, ball_count, kmax)) if has_ball else None
        several = any(len(ws) > 1 for ws in parts_of)
        part = np.zeros((r, kmax), dtype=int) if several else None
        speed = np.empty(r)
        for i, ((_, s), ws) in enumerate(zip(runs, parts_of)):
            speed[i] = s
            start = 0
            for w in ws:
                n = len(w.orders)
                cols = slice(start, start + n)
                orders[i, cols] = w.orders
                amps[i, cols] = w.amplitudes
                phases[i, cols] = w.phases
                if w.race == "ball":
                    ball_phases[i, :, cols] = w.phases_per_ball(ball_count)
                if part is not None:
                    part[i, cols] = PART_CODES[w.race]
                start += n
            if len(ws) == 1:
                inner[i] = ws[0].race == "inner"
                ball[i] = ws[0].race == "ball"
        return cls(speed, orders, amps, phases, inner, ball if has_ball else None, ball_phases, part)

    def __len__(self) -> int:
        return len(self.speed)

    def take(self, idx) -> "Batch":
        return Batch(self.speed[idx], self.orders[idx], self.amplitudes[idx], self.phases[idx], self.inner[idx],
                     None if self.ball is None else self.ball[idx],
                     None if self.ball_phases is None else self.ball_phases[idx],
                     None if self.part is None else self.part[idx])

    @property
    def inner_orders(self) -> np.ndarray:
        """(R, K): True for the orders on the inner race."""
        return self.inner[:, None] if self.part is None else self.part == PART_CODES["inner"]

    @property
    def ball_orders(self) -> np.ndarray:
        """(R, K): True for the orders on the balls."""
        if self.part is not None:
            return self.part == PART_CODES["ball"]
        return np.zeros((len(self), 1), dtype=bool) if self.ball is None else self.ball[:, None]

    @property
    def several_parts(self) -> np.ndarray:
        """(R,): True for the runs with waviness on more than one part (no single-race period: transient)."""
        if self.part is None:
            return np.zeros(len(self), dtype=bool)
        used = [((self.part == c) & (self.amplitudes > 0)).any(axis=1) for c in PART_CODES.values()]
        return np.sum(used, axis=0) > 1

    @property
    def race_amplitudes(self) -> np.ndarray:
        """Amplitudes of the race waviness (zero for ball orders)."""
        return self.amplitudes * ~self.ball_orders


def excitation(asm: Assembly, batch: Batch, t: np.ndarray):
    """Ball positions and waviness heights at times t.

    Parameters
    ----------
    t : ndarray (R,)
        One time per run [s].

    Returns
    -------
    cos_psi, sin_psi : ndarray (R, Z)
    waviness : ndarray (R, 2, Z)  [m]
    """
    z = asm.ball_count
    wc = cage_speed(asm.system.bearing, batch.speed)
    psi = wc[:, None] * t[:, None] + (2.0 * np.pi / z) * np.arange(z)[None, :]
    # a ball meets the outer race at psi and the inner race, turning with the shaft, at psi - omega_s t
    cols = _columns(batch, batch.race_amplitudes)
    amps = batch.race_amplitudes[:, cols]
    theta = psi[:, :, None] - (batch.inner_orders[:, cols] * (batch.speed * t)[:, None])[:, None, :]
    arg = batch.orders[:, None, cols] * theta + batch.phases[:, None, cols]
    w = (amps[:, None, :] * np.sin(arg)).sum(axis=2)
    return np.cos(psi), np.sin(psi), w[:, None, :] * asm.wavy_mask[None, :, None]


def _columns(batch: Batch, amplitudes: np.ndarray):
    """The order columns an excitation sums: every column, or for a batch with several parts at once only those
    some run excites (a third of a whole-bearing run's columns are another part's; the sums are the same)."""
    if batch.part is None:
        return slice(None)
    return np.flatnonzero((amplitudes != 0).any(axis=0))


def ball_excitation(asm: Assembly, batch: Batch, t: np.ndarray) -> np.ndarray | None:
    """Change of every ball's diameter along its contact line at times t [m], shape (R, 2, Z), or None when no
    run of the batch has ball waviness.

    Ball j spins at omega_b relative to the cage (about an axis normal to its contact line); its contact points
    with the two races are diametrically opposite on the great circle it rolls on, at spin angles omega_b t and
    omega_b t + pi, so the diameter between them is D + w_j(omega_b t) + w_j(omega_b t + pi): for order k,
    C_k sin(k omega_b t + phi_jk) (1 + (-1)^k). The same balls run in every wavy bearing.
    """
    if batch.ball is None:
        return None
    omega_b = ball_spin_speed(asm.system.bearing, batch.speed)
    amp = batch.amplitudes * batch.ball_orders
    # odd orders change no diameter (both = 0 below): a batch with several parts leaves them out with the others
    cols = _columns(batch, amp * (batch.orders % 2 == 0))
    k = batch.orders[:, None, cols]
    arg = k * (omega_b * t)[:, None, None] + batch.ball_phases[:, :, cols]
    both = 1.0 + np.cos(np.pi * k)  # w(theta) + w(theta + pi): 2 for even k, 0 for odd
    d = (amp[:, None, cols] * both * np.sin(arg)).sum(axis=2)
    return d[:, None, :] * asm.wavy_mask[None, :, None]


class _Rhs:
    """Right-hand side X' = f(X, excitation), shared constants bound once."""

    def __init__(self, asm: Assembly, eq: Equilibrium):
        self.asm = asm
        self.inv_m = 1.0 / asm.mass
        self.c_diag = np.diag(eq.damping).copy()
        self.f_ext = asm.external_force

    def __call__(self, state, cos_psi, sin_psi, wav, ball=None):
        f = contact_forces(self.asm, state[:, :3], cos_psi, sin_psi, wav, ball=ball)
        acc = (f + self.f_ext - state[:, 3:] * self.c_diag) * self.inv_m
        return np.concatenate([state[:, 3:], acc], axis=1)


def _rk4(rhs: _Rhs, x0, h, n_steps, exc_at, record=True):
    """Integrate ``n_steps`` RK4 steps; ``exc_at(i)`` gives the excitation at half-step index i.

    Returns (samples (R, n_steps, 6) of the state at the start of each step, or None; final state).
    """
    x = x0
    hh = h[:, None]
    out = np.empty((x0.shape[0], n_steps, 6)) if record else None
    e_next = exc_at(0)
    for n in range(n_steps):
        if record:
            out[:, n] = x
        e0 = e_next
        e1 = exc_at(2 * n + 1)
        e_next = exc_at(2 * n + 2)
        k1 = rhs(x, *e0)
        k2 = rhs(x + 0.5 * hh * k1, *e1)
        k3 = rhs(x + 0.5 * hh * k2, *e1)
        k4 = rhs(x + hh * k3, *e_next)
        x = x + (hh / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return out, x


def linear_state_matrix(asm: Assembly, eq: Equilibrium) -> np.ndarray:
    """A of the linearised system X' = A X, shape (6, 6) [1/s]."""
    a = np.zeros((6, 6))
    a[:3, 3:] = np.eye(3)
    a[3:, :3] = -eq.stiffness / asm.mass
    a[3:, 3:] = -eq.damping / asm.mass
    return a


def rk4_monodromy(a: np.ndarray, h: np.ndarray, n_steps: int) -> np.ndarray:
    """Monodromy of n_steps RK4 steps of X' = A X for each step size in h, shape (R, 6, 6)."""
    ha = h[:, None, None] * a[None]
    eye = np.eye(6)[None]
    ha2 = ha @ ha
    step = eye + ha + ha2 / 2.0 + ha2 @ ha / 6.0 + ha2 @ ha2 / 24.0
    return np.linalg.matrix_power(step, n_steps)


@dataclass(frozen=True)
class Trajectory:
    """Sampled steady-state motion of R runs.

    Attributes
    ----------
    states : ndarray (R, N, 6)
        State at t_n = t_start + n h [m, m/s].
    step : ndarray (R,)
        Sample spacing h [s].
    period : ndarray (R,) or None
        Period T = N h of a periodic orbit, None for a transient window.
    converged : ndarray (R,) of bool
    iterations : ndarray (R,) of int
        Shooting iterations (periods integrated), or steps integrated for a transient.
    t_start : ndarray (R,)
        Time of the first sample [s].
    """

    states: np.ndarray
    step: np.ndarray
    period: np.ndarray | None
    converged: np.ndarray
    iterations: np.ndarray
    t_start: np.ndarray
    turn: np.ndarray | None = None
    """Per run, the angle [rad] by which the orbit of a shooting closes turned (0: periodic; omega_s T_i for an
    inner-race run, omega_c T_b for a ball run); None for a transient window."""


def ball_pass_period(asm: Assembly, speed) -> np.ndarray:
    """T = 1 / (Z f_c) [s], the period of the steady state with outer-race waviness."""
    wc = cage_speed(asm.system.bearing, np.asarray(speed, dtype=float))
    return 2.0 * np.pi / (asm.ball_count * wc)


def inner_pass_period(asm: Assembly, speed) -> np.ndarray:
    """T_i = 1 / (Z f_i) [s], f_i = f_s - f_c: the period after which inner-race waviness repeats turned by
    omega_s T_i (see the module docstring)."""
    speed = np.asarray(speed, dtype=float)
    return 2.0 * np.pi / (asm.ball_count * (speed - cage_speed(asm.system.bearing, speed)))


def axisymmetric(asm: Assembly) -> bool:
    """True when the system looks the same from every angle about the shaft axis (no radial external force),
    the condition of the inner race's and the balls' relative-periodic steady states."""
    return bool(np.all(np.abs(asm.external_force[:2]) <= 1e-12 * max(1.0, abs(float(asm.external_force[2])))))


def ball_spin_period(asm: Assembly, batch: "Batch") -> np.ndarray:
    """T_b = 2 pi / (g omega_b) [s] per run, g the greatest common divisor of the run's even ball orders (2 where
    it has none): after T_b every ball's diameter is back where it was, and the balls have moved on by
    omega_c T_b (see the module docstring)."""
    g = np.full(len(batch), 2)
    if batch.ball is not None:
        for r in np.flatnonzero(batch.ball):
            g[r] = ball_spin_divisor(batch.orders[r], batch.amplitudes[r])
    return 2.0 * np.pi / (g * ball_spin_speed(asm.system.bearing, batch.speed))


def shooting_period(asm: Assembly, batch: "Batch") -> tuple[np.ndarray, np.ndarray]:
    """(T [s], alpha [rad]) per run of a shooting: the ball-pass period and no turn for the outer race; T_i and
    the turn omega_s T_i for the inner race; T_b and the turn omega_c T_b for the balls."""
    period = np.where(batch.inner, inner_pass_period(asm, batch.speed), ball_pass_period(asm, batch.speed))
    alpha = np.where(batch.inner, batch.speed * period, 0.0)
    if batch.ball is not None and np.any(batch.ball):
        t_b = ball_spin_period(asm, batch)
        period = np.where(batch.ball, t_b, period)
        alpha = np.where(batch.ball, cage_speed(asm.system.bearing, batch.speed) * t_b, alpha)
    return period, alpha


def turn(x: np.ndarray, alpha: np.ndarray) -> np.ndarray:
    """States (R, 6) turned by alpha (R,) [rad] about the shaft axis: (x, y) and (vx, vy) rotated, z kept."""
    return np.einsum("rij,rj->ri", turn_matrix(alpha), x)


def turn_matrix(alpha: np.ndarray) -> np.ndarray:
    """The (R, 6, 6) matrices of :func:`turn`: R(alpha) on (x, y) and on (vx, vy), 1 on z and vz."""
    m = np.repeat(np.eye(6)[None], len(alpha), axis=0)
    c, s = np.cos(alpha), np.sin(alpha)
    for i in (0, 3):
        m[:, i, i], m[:, i, i + 1], m[:, i + 1, i], m[:, i + 1, i + 1] = c, -s, s, c
    return m


def steps_per_period(asm: Assembly, eq: Equilibrium, batch: Batch, points_per_cycle: int = 24,
                     minimum: int = 64) -> int:
    """Fixed RK4 steps per ball-pass period that resolve every line the batch can excite.

    The top frequency resolved is the larger of (l_max + 2) Z f_c, l_max = k_max / Z + 1 (the linear lines of the
    highest order plus room for the Hertz harmonics), and twice the highest natural frequency; it gets
    ``points_per_cycle`` steps per cycle.
    """
    z = asm.ball_count
    race_orders = np.where(batch.race_amplitudes > 0, batch.orders, 1.0)
    k_max = float(np.max(race_orders))
    f_bp = 1.0 / ball_pass_period(asm, batch.speed)
    # an inner-race run's steps span T_i < T: its top line (k_max / Z + 2) Z f_i + f_s stays below
    # (k_max / Z + 4) Z f_i, which is fewer ball-pass harmonics of its own period than of the outer one's
    harmonic = k_max / z + (4.0 if np.any(batch.inner_orders & (batch.race_amplitudes > 0)) else 3.0)
    if batch.ball is not None and np.any(batch.ball_orders & (batch.amplitudes > 0)):
        # ball order k: lines at k f_b +/- f_c and their Hertz harmonics; f_b / f_bp = d_m (1 + gamma) / (D Z)
        b = asm.system.bearing
        spin_per_bp = b.pitch_diameter * (1.0 + b.gamma) / (b.ball_diameter * z)
        k_ball = float(np.max(np.where(batch.ball_orders & (batch.amplitudes > 0), batch.orders, 1.0)))
        harmonic = max(harmonic, 2.0 * k_ball * spin_per_bp + 3.0)
    if np.any(batch.several_parts):
        # several parts at once share the ball-pass step: it must also resolve the inner race's top line
        # (k_max / Z + 2) Z f_i + f_s, which lies above (k_max / Z + 4) Z f_c where f_i > f_c
        on_inner = batch.inner_orders & (batch.race_amplitudes > 0) & batch.several_parts[:, None]
        if on_inner.any():
            k_in = np.max(np.where(on_inner, batch.orders, 1.0), axis=1)
            fs = batch.speed / (2.0 * np.pi)
            fc = cage_speed(asm.system.bearing, batch.speed) / (2.0 * np.pi)
            top = (k_in / z + 2.0) * (fs - fc) / fc + fs / f_bp + 1.0
            harmonic = np.maximum(harmonic, np.where(on_inner.any(axis=1), top, 0.0))
    f_nat = max(m.frequency for m in eq.modes)
    ratio = np.maximum(harmonic, 2.0 * f_nat / f_bp)
    if batch.ball is not None and np.any(batch.ball):
        # a shot ball run spreads the steps over T_b: never a coarser step than over a ball-pass period
        stretch = ball_spin_period(asm, batch) * f_bp
        ratio = ratio * np.max(np.where(batch.ball, np.maximum(stretch, 1.0), 1.0))
    n = int(math.ceil(float(np.max(ratio)) * points_per_cycle / 8.0) * 8)
    return max(minimum, n)


def _period_tables(asm: Assembly, eq: Equilibrium, batch: Batch, n_steps: int, h, compiled: bool,
                   has_ball: bool) -> "_PeriodTables":
    """The excitation at every half step of one period (index i <-> t = i h / 2), precomputed once and reused by
    every shooting iteration."""
    r = len(batch)
    cos_all = np.empty((2 * n_steps + 1, r, asm.ball_count))
    sin_all = np.empty_like(cos_all)
    wav_all = np.empty((2 * n_steps + 1, r, 2, asm.ball_count))
    ball_all = np.empty((2 * n_steps + 1, r, 2, asm.ball_count)) if has_ball else None
    for i in range(2 * n_steps + 1):
        cos_all[i], sin_all[i], wav_all[i] = excitation(asm, batch, i * h / 2.0)
        if has_ball:
            ball_all[i] = ball_excitation(asm, batch, i * h / 2.0)
    return _PeriodTables(asm, eq, n_steps, cos_all, sin_all, wav_all, compiled, ball_all)


def periodic_steady_state(asm: Assembly, eq: Equilibrium, batch: Batch, n_steps: int,
                          rtol: float = 1e-9, max_iter: int = 60, compiled: bool = True) -> Trajectory:
    """Periodic orbit of every run by chord-Newton shooting over one ball-pass period (outer race), or its
    relative-periodic orbit over T_i (inner race, axisymmetric systems only; see the module docstring) or its
    relative-periodic orbit over T_b (balls); raises for inner-race and ball runs on a system with a radial load.

    Parameters
    ----------
    n_steps : int
        RK4 steps per period.
    rtol : float
        The shooting residual |Phi_T(X0) - X0| must fall below rtol times the run's waviness amplitude (velocity:
        times that amplitude and the top angular frequency resolved) [-].
    compiled : bool
        Integrate the periods with the compiled kernel (default) or the numpy right-hand side (same numbers to
        round-off; kept as the reference the kernel is tested against).
    """
    has_ball = batch.ball is not None and bool(np.any(batch.ball))
    if (np.any(batch.inner) or has_ball) and not axisymmetric(asm):
        raise InvalidInputError("race", "ball" if has_ball else "inner", "has no periodic steady state under a "
                                                                         "radial load; use method='transient'")
    r = len(batch)
    period, alpha = shooting_period(asm, batch)
    h = period / n_steps
    tables = _period_tables(asm, eq, batch, n_steps, h, compiled, has_ball)
    x0 = np.tile(np.concatenate([eq.displacement, np.zeros(3)]), (r, 1))
    amp = batch.amplitudes.sum(axis=1)
    scale = np.maximum(amp, 1e-6 * eq.reference(asm).deflection)
    w_top = np.pi / h  # Nyquist of the step, an upper bound on any resolved angular frequency
    tol = np.concatenate([np.repeat((rtol * scale)[:, None], 3, axis=1),
                          np.repeat((rtol * scale * w_top)[:, None], 3, axis=1)], axis=1)
    back = turn_matrix(alpha)  # the orbit closes on the start turned by alpha (identity for the outer race)
    jac = rk4_monodromy(linear_state_matrix(asm, eq), h, n_steps) - back
    converged = np.zeros(r, dtype=bool)
    iterations = np.zeros(r, dtype=int)
    states = np.empty((r, n_steps, 6))
    active = np.arange(r)
    prev_norm = np.full(r, np.inf)
    finite_difference_done = np.zeros(r, dtype=bool)
    for _ in range(max_iter):
        if active.size == 0:
            break

        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            samples, xn = tables.integrate(x0[active], h[active], active)
        states[active] = samples
        iterations[active] += 1
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):  # a diverged iterate: inf, given up
            res = xn - np.einsum("rij,rj->ri", back[active], x0[active])
            norm = np.max(np.abs(res) / tol[active], axis=1)
        finite = np.isfinite(norm) & np.all(np.isfinite(samples), axis=(1, 2))
        norm = np.where(finite, norm, np.inf)
        done = norm <= 1.0
        converged[active[done]] = True
        # a diverged Newton iterate (non-finite orbit) is given up: the caller falls back to the transient
        diverged = ~finite
        done = done | diverged
        # a chord step that does not contract by 2 gets the true monodromy (once per run)
        slow = (~done) & (norm > 0.5 * prev_norm[active]) & (~finite_difference_done[active]) & finite
        if np.any(slow):
            idx = active[slow]
            with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
                jac[idx] = _fd_monodromy(tables, x0[idx], h[idx], idx, tol[idx]) - back[idx]
            finite_difference_done[idx] = True
        prev_norm[active] = norm
        keep = ~done
        idx = active[keep]
        if idx.size:
            with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
                try:
                    x0[idx] = x0[idx] - np.linalg.solve(jac[idx], res[keep][..., None])[..., 0]
                except np.linalg.LinAlgError:  # a singular Jacobian: give these runs up to the transient
                    break
        active = idx
    return Trajectory(states=states, step=h, period=period, converged=converged, iterations=iterations,
                      t_start=np.zeros(r), turn=alpha)


def _fd_monodromy(tables: "_PeriodTables", x0, h, idx, tol):
    """Monodromy of the nonlinear period map at x0 by forward differences, shape (len(idx), 6, 6)."""
    m = len(idx)
    eps = np.maximum(1e3 * tol, 1e-12 * np.abs(x0) + 1e-30)  # per state component, well above the residual
    pert = np.repeat(x0[:, None, :], 7, axis=1)
    for c in range(6):
        pert[:, c + 1, c] += eps[:, c]
    pert = pert.reshape(m * 7, 6)
    _, xn = tables.integrate(pert, np.repeat(h, 7), np.repeat(idx, 7), record=False)
    xn = xn.reshape(m, 7, 6)
    return ((xn[:, 1:, :] - xn[:, :1, :]) / eps[:, :, None]).transpose(0, 2, 1)


class _PeriodTables:
    """One period of RK4 over the excitation tables a shooting precomputed (half step i: ball positions
    ``cos_all[i]``, ``sin_all[i]`` (R, Z), race waviness ``wav_all[i]`` and ball diameter change ``ball_all[i]``
    (R, 2, Z)), compiled
    (:mod:`surrogate.physics._compiled`, the default) or with the numpy right-hand side."""

    def __init__(self, asm: Assembly, eq: Equilibrium, n_steps: int, cos_all, sin_all, wav_all, compiled=True,
                 ball_all=None):
        self.n_steps = n_steps
        self.cos_all, self.sin_all, self.wav_all = cos_all, sin_all, wav_all
        # no ball waviness: a zero-stride view of one zero (no memory; the tables are MiB for a large batch)
        self.ball_all = np.broadcast_to(np.zeros(()), wav_all.shape) if ball_all is None else ball_all
        self.compiled = compiled
        self.rhs = _Rhs(asm, eq)
        self.constants = np.concatenate([[asm.p0, asm.q0, asm.a0, asm.preload_offset, asm.hertz_constant,
                                          1.0 / asm.mass], np.diag(eq.damping), asm.external_force,
                                         [asm.approach_constant, asm.system.bearing.bearing_count]]).astype(float)

    def integrate(self, x0, h, rows, record=True):
        """(samples (M, n_steps, 6) of the state at the start of each step or None, final states (M, 6)) of the
        runs x0 (M, 6), steps h (M,), reading excitation row ``rows[m]``."""
        if self.compiled:
            from ._compiled import rk4_tables

            out = np.empty((x0.shape[0], self.n_steps if record else 0, 6))
            final = rk4_tables(np.ascontiguousarray(x0, dtype=float), np.ascontiguousarray(h, dtype=float),
                               self.n_steps, self.cos_all, self.sin_all, self.wav_all, self.ball_all,
                               np.ascontiguousarray(rows, dtype=np.int64), self.constants, out)
            return (out if record else None), final

        def exc_at(i):
            return self.cos_all[i][rows], self.sin_all[i][rows], self.wav_all[i][rows], self.ball_all[i][rows]

        return _rk4(self.rhs, x0, h, self.n_steps, exc_at, record=record)


def settle_time(eq: Equilibrium, damping_ratio: float, decay: float = 1e-4) -> float:
    """Time for the slowest free mode to decay by ``decay``: ln(1/decay) / (zeta omega_min) [s]."""
    if damping_ratio <= 0.0:
        raise InvalidInputError("operation.damping_ratio", damping_ratio,
                                "must be > 0 for a transient simulation (the free response never decays)")
    w_min = 2.0 * np.pi * min(m.frequency for m in eq.modes)
    return math.log(1.0 / decay) / (damping_ratio * w_min)


TRANSIENT_CHUNK = 1024
"""Steps of a transient integrated per compiled call (its excitation tables: 2 x 1024 + 1 half steps)."""


def transient(asm: Assembly, eq: Equilibrium, batch: Batch, step: np.ndarray, settle_steps: int,
              window_steps: int, compiled: bool = True) -> Trajectory:
    """Fixed-step RK4 from the static equilibrium; returns the window after ``settle_steps`` steps.

    Parameters
    ----------
    step : ndarray (R,)
        Step h of each run [s].
    compiled : bool
        Integrate with the compiled kernel of the shooting, ``TRANSIENT_CHUNK`` steps at a time over excitation
        tables computed per chunk (default), or with the numpy right-hand side (same numbers to round-off; the
        reference the kernel is tested against).
    """
    r = len(batch)
    x0 = np.tile(np.concatenate([eq.displacement, np.zeros(3)]), (r, 1))
    has_ball = batch.ball is not None
    if compiled:
        # half steps per excitation call: about 2 million (run, ball, order) terms at a time
        block = int(max(1, min(2 * TRANSIENT_CHUNK + 1, 2_000_000 // max(1, r * asm.ball_count *
                                                                          batch.orders.shape[1]))))
        repeated = batch.take(np.tile(np.arange(r), block))

        def integrate(x, first_step, n_steps, record):
            out = np.empty((r, n_steps, 6)) if record else None
            done = 0
            while done < n_steps:
                c = min(TRANSIENT_CHUNK, n_steps - done)
                # the chunk's excitation at its 2c + 1 half steps, many half steps per numpy call: the batch
                # repeated once per half step of a block evaluates a block in one call
                n_half = 2 * c + 1
                cos_all = np.empty((n_half, r, asm.ball_count))
                sin_all = np.empty_like(cos_all)
                wav_all = np.empty((n_half, r, 2, asm.ball_count))
                ball_all = np.empty_like(wav_all) if has_ball else None
                for lo in range(0, n_half, block):
                    hi = min(n_half, lo + block)
                    rep = repeated if hi - lo == block else batch.take(np.tile(np.arange(r), hi - lo))
                    t = (((first_step + done) * 2 + np.arange(lo, hi))[:, None] * step[None, :] / 2.0).ravel()
                    c_, s_, w_ = excitation(asm, rep, t)
                    cos_all[lo:hi] = c_.reshape(hi - lo, r, -1)
                    sin_all[lo:hi] = s_.reshape(hi - lo, r, -1)
                    wav_all[lo:hi] = w_.reshape(hi - lo, r, 2, -1)
                    if has_ball:
                        ball_all[lo:hi] = ball_excitation(asm, rep, t).reshape(hi - lo, r, 2, -1)
                tables = _PeriodTables(asm, eq, c, cos_all, sin_all, wav_all, True, ball_all)
                states, x = tables.integrate(x, step, np.arange(r), record=record)
                if record:
                    out[:, done:done + c] = states
                done += c
            return out, x
    else:
        rhs = _Rhs(asm, eq)

        def exc_at(i, first_step):
            t = (first_step * 2 + i) * step / 2.0
            return excitation(asm, batch, t) + ((ball_excitation(asm, batch, t),) if has_ball else ())

        def integrate(x, first_step, n_steps, record):
            return _rk4(rhs, x, step, n_steps, lambda i: exc_at(i, first_step), record=record)

    _, x = integrate(x0, 0, settle_steps, False)
    states, _ = integrate(x, settle_steps, window_steps, True)
    if not np.all(np.isfinite(states)):
        raise SolverError("transient integration diverged (non-finite state); reduce the step")
    return Trajectory(states=states, step=step, period=None, converged=np.ones(r, dtype=bool),
                      iterations=np.full(r, settle_steps + window_steps), t_start=settle_steps * step)
