"""The dynamics of a shaft that tilts: five degrees of freedom, outer-race waviness on either bearing of a pair
(docs/model.md section 3.3).

The rigid shaft moves by q = (x, y, z, theta_x, theta_y) about its centre of mass; bearing b sits at z_b
(:func:`surrogate.physics.tilt.bearing_positions`). Every ball is the massless model's (section 3): bearing b's
inner ring is displaced in-plane by (x + theta_y z_b, y - theta_x z_b), ball j's groove centre axially by
z + R (theta_x sin psi_j - theta_y cos psi_j) (R = d_m / 2), the outer ring of a wavy bearing carries the wave at
the ball (``operation.wavy_bearings``: bearing 1, 2 or both, each its own ring with the same spectrum). The
balls' forces and their moments about the centre (each applied at (R cos psi_j, R sin psi_j, z_b)) drive

    M q'' + (C + Omega G) q' = F(q, t) + F_ext,   M = diag(m, m, m, I_t, I_t),   G = I_p [[0, 1], [-1, 0]] on the tilts,

C diagonal, c_i = 2 zeta sqrt(K_ii M_ii) on the 5-DOF tangent stiffness K at rest. One ball pass T later ball
j + 1 stands where ball j stood: the steady state of outer-race waviness is T-periodic, found by RK4 over one
period and chord-Newton shooting on the linear monodromy (the 3-DOF dynamics' method, in numpy).

The vibration is reported **at each bearing** (the displacement of the shaft's axis there, what a transducer on
its housing reads: (x + theta_y z_b, y - theta_x z_b, z)) and at the centre of mass; waviness-induced, as
everywhere (the run with waviness less the perfect one). With the tilts held (an infinite I_t) this is the 3-DOF
shaft (tested).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..errors import InvalidInputError
from .assembly import AXIAL_SIGN, Assembly, static_equilibrium
from .dynamics import Batch, excitation, steps_per_period
from .kinematics import cage_speed
from .system import System
from .tilt import Shaft, bearing_positions, tilt_stiffness

POINTS_PER_CYCLE = 24
"""RK4 steps per period of the highest natural frequency (as the 3-DOF dynamics)."""


class TiltingShaft:
    """The 5-DOF model of ``system`` on ``shaft``: forces, equilibrium, damping, and the right-hand side."""

    def __init__(self, system: System, shaft: Shaft):
        self.system, self.shaft = system, shaft
        self.asm = asm = Assembly.build(system)
        self.zb = bearing_positions(asm, shaft)
        self.radius = system.bearing.pitch_diameter / 2.0
        self.mass = np.array([asm.mass] * 3 + [shaft.transverse_inertia] * 2)
        eq = static_equilibrium(asm)
        self.reference_deflection = eq.reference(asm).deflection
        self.q_eq = np.concatenate([eq.displacement, [0.0, 0.0]])
        self.f_ext = np.concatenate([asm.external_force, [0.0, 0.0]])
        if np.abs(self.forces(self.q_eq[None], *self._rest())[0] + self.f_ext).max() > 1e-6 * max(
                1.0, float(np.abs(eq.ball_loads).max())):
            raise InvalidInputError("shaft", "a tilt at rest", "the 5-DOF shaft must rest untilted (a symmetric "
                                    "pair, or a single bearing at the centre): its loads tilt it")
        self.stiffness = tilt_stiffness(asm, shaft)
        if np.linalg.eigvalsh(self.stiffness).min() <= 0.0:
            raise InvalidInputError("shaft", "a tilt no ball holds", "the bearings do not hold the shaft's tilt (a "
                                    "single deep-groove bearing): give a pair")
        zeta = system.operation.damping_ratio
        self.damping = 2.0 * zeta * np.sqrt(np.diag(self.stiffness) * self.mass)

    def _rest(self):
        psi = self.asm.ball_angles()[None]
        return np.cos(psi), np.sin(psi), np.zeros((1, 2, self.asm.ball_count))

    def forces(self, q: np.ndarray, cos_psi: np.ndarray, sin_psi: np.ndarray, wav: np.ndarray,
               return_loads: bool = False) -> np.ndarray:
        """(F_x, F_y, F_z, M_x, M_y) of the bearings on the shaft, (R, 5), at displacements q (R, 5), ball
        positions (R, Z) and outer-race heights at the balls (R, 2, Z); with ``return_loads`` the ball loads
        (R, 2, Z) [N] instead."""
        asm, zb, r = self.asm, self.zb, self.radius
        x, y, z, tx, ty = (q[:, i, None, None] for i in range(5))
        c, s = cos_psi[:, None, :], sin_psi[:, None, :]
        zb3 = zb[None, :, None]
        u_r = (x + ty * zb3) * c + (y - tx * zb3) * s + wav
        u_ax = z + r * (tx * s - ty * c)
        u_a = asm.preload_offset + AXIAL_SIGN[None, :, None] * u_ax
        p, qq = asm.p0 + u_r, asm.q0 + u_a
        big_a = np.sqrt(p * p + qq * qq)
        num = u_r * (2.0 * asm.p0 + u_r) + u_a * (2.0 * asm.q0 + u_a) + asm.approach_constant
        delta = np.maximum(num / (big_a + asm.a0), 0.0)
        load = asm.hertz_constant * delta * np.sqrt(delta) * asm.bearing_mask[None, :, None]
        if return_loads:
            return load
        fp, fq = load * p / big_a, load * qq / big_a
        fx, fy = -fp * c, -fp * s
        fz = -AXIAL_SIGN[None, :, None] * fq
        mx = (r * s * fz - zb3 * fy).sum(axis=(1, 2))
        my = (zb3 * fx - r * c * fz).sum(axis=(1, 2))
        return np.stack([fx.sum(axis=(1, 2)), fy.sum(axis=(1, 2)), fz.sum(axis=(1, 2)), mx, my], axis=1)

    def gyroscopic(self, speed: np.ndarray) -> np.ndarray:
        """Omega G per run, (R, 5, 5)."""
        g = np.zeros((speed.size, 5, 5))
        g[:, 3, 4] = self.shaft.polar_inertia * speed
        g[:, 4, 3] = -self.shaft.polar_inertia * speed
        return g

    def state_matrix(self, speed: np.ndarray) -> np.ndarray:
        """A of the linearised X' = A X at rest, (R, 10, 10)."""
        a = np.zeros((speed.size, 10, 10))
        a[:, :5, 5:] = np.eye(5)
        a[:, 5:, :5] = -self.stiffness / self.mass[:, None]
        a[:, 5:, 5:] = -(np.diag(self.damping)[None] + self.gyroscopic(speed)) / self.mass[None, :, None]
        return a

    def top_frequency_hz(self) -> float:
        m = np.diag(self.mass)
        w2 = np.linalg.eigvals(np.linalg.solve(m, self.stiffness)).real
        return float(math.sqrt(max(w2.max(), 0.0)) / (2 * math.pi))


@dataclass(frozen=True)
class TiltRun:
    """One run's waviness-induced response on the 5-DOF shaft.

    Attributes
    ----------
    radial_rms_m, axial_rms_m : ndarray (3,)
        At bearing 1, bearing 2 and the centre of mass [m] (orbit RMS of the axis there; z alike at all three).
    tilt_rms_rad : float
        RMS of the tilt's magnitude sqrt(theta_x^2 + theta_y^2) [rad].
    line_frequencies_hz : ndarray (L,)
        The ball-pass lines m bpfo, m = 1..L.
    lines : ndarray (3, L, 3) complex
        Single-sided complex amplitudes (X, Y, Z) of each line at bearing 1, bearing 2 and the centre [m].
    converged : bool
    radial_offset_m, axial_offset_m : ndarray (3,)
        The static shift of the axis the waviness causes there [m] (reported apart from the vibration).
    """

    radial_rms_m: np.ndarray
    axial_rms_m: np.ndarray
    tilt_rms_rad: float
    line_frequencies_hz: np.ndarray
    lines: np.ndarray
    converged: bool
    radial_offset_m: np.ndarray
    axial_offset_m: np.ndarray

    def line_radial(self, where: int, line: int) -> float:
        """Radial amplitude sqrt((|X|^2 + |Y|^2) / 2) of line ``line`` (1-based) at ``where`` (0, 1: the
        bearings; 2: the centre) [m]."""
        v = self.lines[where, line - 1]
        return float(math.sqrt(0.5 * (abs(v[0]) ** 2 + abs(v[1]) ** 2)))


def simulate_tilting(system: System, shaft: Shaft, runs, lines: int = 6, rtol: float = 1e-9,
                     max_iter: int = 40) -> list[TiltRun]:
    """The periodic steady state of outer-race waviness runs (``surrogate.Run``: a Waviness on the outer race and
    a speed) on the 5-DOF shaft, each against the perfect run at its speed (see the module docstring)."""
    return [res for res, *_ in _simulate(TiltingShaft(system, shaft), list(runs), lines, rtol, max_iter)]


def _simulate(model: TiltingShaft, runs: list, lines: int, rtol: float = 1e-9, max_iter: int = 40) -> list:
    """(TiltRun, its orbit (N, 10), its one-run Batch, its period [s]) of every run on ``model``."""
    asm = model.asm
    for r in runs:
        if r.waviness is None or r.waviness.race != "outer" or getattr(r, "also", None):
            raise InvalidInputError("race", getattr(r.waviness, "race", None), "the 5-DOF shaft takes outer-race "
                                    "waviness (on the bearings operation.wavy_bearings names)")
    speeds = sorted({float(r.speed) for r in runs})
    batch = Batch.from_runs([(None, s) for s in speeds] + [(r.waviness, r.speed) for r in runs], asm.ball_count)
    t_bp = 2.0 * math.pi / (cage_speed(model.system.bearing, batch.speed) * asm.ball_count)
    n = steps_per_period(asm, static_equilibrium(asm), batch)
    n = int(max(n, math.ceil(2 * model.top_frequency_hz() * float(t_bp.max()) * POINTS_PER_CYCLE)))
    states, converged = _shoot(model, batch, t_bp, n, rtol, max_iter)
    index = {s: i for i, s in enumerate(speeds)}
    out = []
    for j, run in enumerate(runs):
        i, ref = len(speeds) + j, index[float(run.speed)]
        res = _response(model, states[i] - states[ref], float(t_bp[i]), lines, bool(converged[i] and converged[ref]))
        out.append((res, states[i], batch.take(np.array([i])), float(t_bp[i])))
    return out


def _rhs(model: TiltingShaft, x, cos_psi, sin_psi, wav, gyro):
    q, v = x[:, :5], x[:, 5:]
    f = model.forces(q, cos_psi, sin_psi, wav) + model.f_ext
    acc = (f - v * model.damping - np.einsum("rij,rj->ri", gyro, v)) / model.mass
    return np.concatenate([v, acc], axis=1)


def _period(model: TiltingShaft, batch: Batch, x0, h, n: int, gyro):
    """RK4 over n steps from x0 (R, 10): the states at the start of every step, and the last."""
    x, out = x0, np.empty((x0.shape[0], n, 10))
    hh = h[:, None]
    e_next = excitation(model.asm, batch, 0.0 * h)
    for i in range(n):
        out[:, i] = x
        e0, e1, e_next = e_next, excitation(model.asm, batch, (i + 0.5) * h), excitation(model.asm, batch, (i + 1) * h)
        k1 = _rhs(model, x, *e0, gyro)
        k2 = _rhs(model, x + 0.5 * hh * k1, *e1, gyro)
        k3 = _rhs(model, x + 0.5 * hh * k2, *e1, gyro)
        k4 = _rhs(model, x + hh * k3, *e_next, gyro)
        x = x + (hh / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return out, x


def _shoot(model: TiltingShaft, batch: Batch, period: np.ndarray, n: int, rtol: float, max_iter: int):
    """Chord-Newton shooting of every run's T-periodic orbit (the monodromy of the linearised RK4 map)."""
    r = len(batch)
    h = period / n
    gyro = model.gyroscopic(batch.speed)
    a = model.state_matrix(batch.speed)
    ha = h[:, None, None] * a
    ha2 = ha @ ha
    step = np.eye(10)[None] + ha + ha2 / 2.0 + ha2 @ ha / 6.0 + ha2 @ ha2 / 24.0
    jac = np.stack([np.linalg.matrix_power(m, n) for m in step]) - np.eye(10)[None]
    x0 = np.tile(np.concatenate([model.q_eq, np.zeros(5)]), (r, 1))
    amp = np.maximum(batch.amplitudes.sum(axis=1), 1e-6 * model.reference_deflection)
    scale = np.concatenate([np.repeat(amp[:, None], 3, axis=1), np.repeat((amp / model.radius)[:, None], 2, axis=1)],
                           axis=1)
    tol = rtol * np.concatenate([scale, scale * (math.pi / h)[:, None]], axis=1)
    states = np.empty((r, n, 10))
    converged = np.zeros(r, dtype=bool)
    active = np.arange(r)
    for _ in range(max_iter):
        if active.size == 0:
            break
        samples, xn = _period(model, batch.take(active), x0[active], h[active], n, gyro[active])
        states[active] = samples
        res = xn - x0[active]
        done = np.max(np.abs(res) / tol[active], axis=1) <= 1.0
        converged[active[done]] = True
        keep = active[~done]
        if keep.size:
            x0[keep] = x0[keep] - np.linalg.solve(jac[keep], res[~done][..., None])[..., 0]
        active = keep
    return states, converged


def _response(model: TiltingShaft, d: np.ndarray, period: float, lines: int, converged: bool) -> TiltRun:
    """The response at the bearings and the centre from the induced motion d (N, 10) over one period."""
    mean = d[:, :5].mean(axis=0)
    q = d[:, :5] - mean
    points = (model.zb[0], model.zb[1], 0.0)  # the bearings, the centre
    where = np.array([np.stack([q[:, 0] + q[:, 4] * zb, q[:, 1] - q[:, 3] * zb, q[:, 2]], axis=1)
                      for zb in points])  # (3, N, 3)
    shift = np.array([[mean[0] + mean[4] * zb, mean[1] - mean[3] * zb, mean[2]] for zb in points])
    n = d.shape[0]
    radial = np.sqrt(np.mean(where[..., 0] ** 2 + where[..., 1] ** 2, axis=1))
    axial = np.sqrt(np.mean(where[..., 2] ** 2, axis=1))
    spec = np.fft.rfft(where, axis=1) * (2.0 / n)
    top = min(lines, (n - 1) // 2)
    return TiltRun(radial, axial, float(np.sqrt(np.mean(q[:, 3] ** 2 + q[:, 4] ** 2))),
                   np.arange(1, top + 1) / period, spec[:, 1:top + 1], converged, np.hypot(shift[:, 0], shift[:, 1]),
                   np.abs(shift[:, 2]))


def run_results(system: System, shaft: Shaft, runs, options=None, progress=None) -> list:
    """The runs on the 5-DOF shaft as the 3-DOF simulator's :class:`~surrogate.physics.simulate.RunResult`s
    (what the verification and acceptance read), each **at the bearing whose radial RMS is the larger** (the
    requirement at either bearing is the larger of the two; z moves alike at both): its RMS and velocity RMS from
    every harmonic of the periodic orbit, its ball-pass lines with their phasors, the smallest ball load over the
    orbit (both bearings)."""
    from .simulate import BALL_PASS_HARMONICS, Line, RunResult

    harmonics = BALL_PASS_HARMONICS if options is None else options.line_harmonics
    model = TiltingShaft(system, shaft)
    runs = list(runs)
    out = []
    for start in range(0, len(runs), 64):
        chunk = runs[start:start + 64]
        for run, (res, orbit, batch, period) in zip(chunk, _simulate(model, chunk, 10 ** 6)):
            b = int(np.argmax(res.radial_rms_m[:2]))
            spec = res.lines[b]
            f = res.line_frequencies_hz
            radial = np.sqrt(0.5 * (np.abs(spec[:, 0]) ** 2 + np.abs(spec[:, 1]) ** 2))
            axial = np.abs(spec[:, 2])
            w2 = (2 * np.pi * f) ** 2
            major = np.abs(spec[:, 0] + 1j * spec[:, 1]) / 2 + np.abs(spec[:, 0] - 1j * spec[:, 1]) / 2
            every = [Line(float(f[m]), float(radial[m]), float(axial[m]), float(major[m]),
                          tuple(complex(c) for c in spec[m])) for m in range(len(f))]
            floor = max(1e-14, 1e-3 * max(radial.max(), 1e-300))
            loads = _orbit_min_load(model, orbit, batch, period)
            out.append(RunResult(run=run, radial_rms=float(res.radial_rms_m[b]), axial_rms=float(res.axial_rms_m[b]),
                                 radial_velocity_rms=float(np.sqrt((w2 * radial ** 2).sum())),
                                 axial_velocity_rms=float(np.sqrt((w2 * axial ** 2 / 2).sum())),
                                 radial_offset=float(res.radial_offset_m[b]),
                                 axial_offset=float(res.axial_offset_m[b]),
                                 lines=tuple(ln for ln in every if max(ln.radial, ln.axial) > floor),
                                 ball_pass_lines=tuple(every[:harmonics]), min_ball_load=loads,
                                 contact_lost=bool(loads <= 0.0), method="periodic", converged=res.converged))
        if progress is not None:
            progress(len(chunk))
    return out


def _orbit_min_load(model: TiltingShaft, orbit: np.ndarray, batch: Batch, period: float) -> float:
    """The smallest ball load over one run's periodic orbit (N, 10), both bearings [N]."""
    n = orbit.shape[0]
    c, s, w = excitation(model.asm, batch.take(np.zeros(n, dtype=int)), np.arange(n) * period / n)
    load = model.forces(orbit[:, :5], c, s, w, return_loads=True)
    return float(load[:, model.asm.bearing_mask > 0].min())


__all__ = ["TiltRun", "TiltingShaft", "run_results", "simulate_tilting"]
