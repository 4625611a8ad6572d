"""The simulate job: waviness-induced vibration of many runs in a few vectorised calls.

A run is a waviness spectrum on one race at one shaft speed. For every run the simulator also computes the
same system on perfect races at the same speed and on the same time grid, and reports the difference
(docs/model.md section 4: with a radial load the ball-pass vibration exists without waviness).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass, field
from typing import Callable, Iterable, Sequence

import numpy as np

from ..errors import InvalidInputError
from .assembly import Assembly, Equilibrium, contact_forces, static_equilibrium
from .dynamics import (Batch, Trajectory, axisymmetric, ball_excitation, ball_pass_period, excitation,
                       inner_pass_period, periodic_steady_state, settle_time, steps_per_period, transient)
from .kinematics import Frequencies, frequencies, inner_sideband
from .response import induced_response, lines_above, whirl_radii
from .system import RPM, System, plausible
from .waviness import Waviness, ball_sideband, ball_spin_divisor

METHODS = ("auto", "periodic", "transient")
BALL_PASS_HARMONICS = 3
"""Lines at l Z f_c reported for every run, l = 1, 2, 3."""


@dataclass(frozen=True)
class Run:
    """One simulation: a waviness spectrum at a shaft speed [rad/s].

    ``also`` holds the waviness of further parts in the same run (the whole bearing wavy at once: outer race,
    inner race and balls, each at most once). Such a run has no single-race steady-state period and is
    integrated as a transient; its lines are the peaks of its windowed spectrum."""

    waviness: Waviness
    speed: float
    also: tuple = ()

    def __post_init__(self):
        if not isinstance(self.waviness, Waviness):
            raise InvalidInputError("waviness", type(self.waviness).__name__, "must be a Waviness")
        if not (isinstance(self.speed, (int, float)) and math.isfinite(self.speed) and self.speed > 0):
            raise InvalidInputError("speed_rpm", self.speed, "must be a positive number")
        plausible("operation.speed_rpm", self.speed / RPM, field="speed_rpm")
        also = tuple(self.also)
        if any(not isinstance(w, Waviness) for w in also):
            raise InvalidInputError("also", [type(w).__name__ for w in also], "must hold Waviness objects")
        races = [w.race for w in self.parts] if also else []
        if len(set(races)) != len(races):
            raise InvalidInputError("also", ", ".join(races), "must put each part (outer, inner, ball) in a run "
                                                              "once")
        object.__setattr__(self, "also", also)

    @property
    def parts(self) -> tuple[Waviness, ...]:
        """The waviness of every part of the run, the run's own first."""
        return (self.waviness,) + self.also

    @property
    def excitation(self):
        """What :meth:`Batch.from_runs` takes: the Waviness, or all of them when several parts are wavy."""
        return self.parts if self.also else self.waviness


def grid_runs(orders: Iterable[int], amplitudes: Iterable[float], speeds: Iterable[float],
              race: str = "outer", seed: int = 0, ball_pattern: str | None = None) -> list[Run]:
    """Single-order runs for the product orders x amplitudes [m] x speeds [rad/s], in that nesting order
    (``seed``: of the random ball phases, ``race = "ball"``; ``ball_pattern``: a phase pattern instead)."""
    return [Run(Waviness((k,), (a,), (0.0,), race, seed=seed, ball_pattern=ball_pattern), s)
            for k, a, s in itertools.product(orders, amplitudes, speeds)]


@dataclass(frozen=True)
class Options:
    """Numerical settings of the simulator.

    Attributes
    ----------
    method : {"auto", "periodic", "transient"}
        "auto" is shooting for the outer race, and for the inner race and the balls on a system without a radial
        load (their relative-periodic orbits, :mod:`surrogate.physics.dynamics`), the transient otherwise.
    points_per_cycle : int
        RK4 steps per cycle of the highest frequency resolved (see :func:`steps_per_period`).
    settle_decay : float
        Transient only: the slowest free mode decays by this factor before recording [-].
    settle_scale : float
        Transient only: multiplies the settle time (for convergence checks) [-].
    window_periods : int
        Transient, outer race: periods recorded. Inner race: the window is window_periods shaft revolutions.
    line_relative, line_absolute : float
        A line is reported when it exceeds max(line_absolute [m], line_relative * strongest line of the run).
    chunk_size : int
        Runs integrated together in one vectorised batch (memory grows linearly with it).
    steps_per_period : int, optional
        Fix the RK4 steps per ball-pass period instead of choosing them from the batch (a campaign fixes them
        from its whole grid, so that a run's numbers do not depend on which runs share its batch). A run the
        shooting cannot settle goes to the transient on the steps it needs by itself, whatever this is.
    line_harmonics : int
        Ball-pass lines l Z f_c reported in ``ball_pass_lines``, l = 1 .. line_harmonics (lines above the band
        the run resolves are reported as zero).
    """

    method: str = "auto"
    points_per_cycle: int = 24
    settle_decay: float = 1e-4
    settle_scale: float = 1.0
    window_periods: int = 20
    line_relative: float = 1e-3
    line_absolute: float = 1e-14
    chunk_size: int = 256
    steps_per_period: int | None = None
    line_harmonics: int = BALL_PASS_HARMONICS

    def __post_init__(self):
        if self.method not in METHODS:
            raise InvalidInputError("method", self.method, f"must be one of {', '.join(METHODS)}")
        for name, lo in (("points_per_cycle", 8), ("window_periods", 1), ("chunk_size", 1), ("line_harmonics", 1)):
            val = getattr(self, name)
            if isinstance(val, bool) or not isinstance(val, int) or val < lo:
                raise InvalidInputError(name, val, f"must be an integer >= {lo}")
        if not 0 < self.settle_decay < 1:
            raise InvalidInputError("settle_decay", self.settle_decay, "must lie in (0, 1)")
        if not self.settle_scale > 0:
            raise InvalidInputError("settle_scale", self.settle_scale, "must be > 0")
        n = self.steps_per_period
        if n is not None and (isinstance(n, bool) or not isinstance(n, int) or n < 16):
            raise InvalidInputError("steps_per_period", n, "must be an integer >= 16")


@dataclass(frozen=True)
class Line:
    """A spectral line of the induced response: frequency [Hz], radial and axial amplitudes [m].

    For the lines of a periodic run (and its ball-pass lines) also ``radial_major``, the line's largest amplitude
    along a fixed direction (semi-major axis a + b of its whirl ellipse) [m], and ``phasor``, the complex
    amplitudes (X, Y, Z) of x, y, z at the line [m]."""

    frequency: float
    radial: float
    axial: float
    radial_major: float = math.nan
    phasor: tuple = ()


@dataclass(frozen=True)
class RunResult:
    """Waviness-induced response of one run, SI units (see :mod:`surrogate.physics.response` for definitions).

    ``min_ball_load`` [N] and ``contact_lost`` describe the run with waviness itself (every ball, both bearings,
    over the steady window). ``ball_pass_lines`` are the lines at l Z f_c, l = 1 .. Options.line_harmonics, whatever
    their size (outer race; for the inner race its lines l Z f_i + s f_s and l Z f_i, see
    :func:`_ball_pass_lines`; for balls l g f_b + s f_c and l g f_b).
    """

    run: Run
    radial_rms: float
    axial_rms: float
    radial_velocity_rms: float
    axial_velocity_rms: float
    radial_offset: float
    axial_offset: float
    lines: tuple[Line, ...]
    ball_pass_lines: tuple[Line, ...]
    min_ball_load: float
    contact_lost: bool
    method: str
    converged: bool

    def as_dict(self) -> dict:
        """JSON-ready record with unit suffixes (the ``wavetol simulate --json`` run shape)."""
        w = self.run.waviness
        single = len(w.orders) == 1
        return {
            "order": w.orders[0] if single else None,
            "amplitude_um": _echo(w.amplitudes[0] * 1e6) if single else None,
            "orders": list(w.orders),
            "amplitudes_um": [_echo(a * 1e6) for a in w.amplitudes],
            "phases_rad": list(w.phases),
            "speed_rpm": _echo(self.run.speed / RPM),
            "race": "+".join(p.race for p in self.run.parts),
            **({"parts": [{"race": p.race, "orders": list(p.orders), "amplitudes_um": [_echo(a * 1e6) for a in
                                                                                      p.amplitudes],
                           "phases_rad": list(p.phases)} for p in self.run.parts]} if self.run.also else {}),
            "radial_rms_um": self.radial_rms * 1e6,
            "axial_rms_um": self.axial_rms * 1e6,
            "radial_velocity_rms_mm_s": self.radial_velocity_rms * 1e3,
            "axial_velocity_rms_mm_s": self.axial_velocity_rms * 1e3,
            "radial_offset_um": self.radial_offset * 1e6,
            "axial_offset_um": self.axial_offset * 1e6,
            "lines": [{"frequency_hz": ln.frequency, "radial_um": ln.radial * 1e6, "axial_um": ln.axial * 1e6}
                      for ln in self.lines],
            "ball_pass_lines": [{"l": i + 1, "frequency_hz": ln.frequency, "radial_um": ln.radial * 1e6,
                                 "radial_major_um": ln.radial_major * 1e6, "axial_um": ln.axial * 1e6}
                                for i, ln in enumerate(self.ball_pass_lines)],
            "min_ball_load_n": self.min_ball_load,
            "contact_lost": self.contact_lost,
            "method": self.method,
            "converged": self.converged,
        }


def _echo(value: float) -> float:
    """An input echoed back in user units, without the unit round trip's last-digit noise."""
    return float(f"{value:.12g}")


@dataclass(frozen=True)
class Simulation:
    """Results of a simulate job."""

    system: System
    equilibrium: Equilibrium
    frequencies: Frequencies  # at the first run's speed
    results: tuple[RunResult, ...]
    steps_per_period: int
    options: Options = field(default_factory=Options)

    def natural_frequencies(self) -> dict[str, float]:
        """Radial and axial natural frequencies at the configured preload and loads [Hz]."""
        return {"radial": self.equilibrium.natural_frequency("radial"),
                "axial": self.equilibrium.natural_frequency("axial")}

    def as_dict(self) -> dict:
        return {"frequencies_hz": self.frequencies.as_dict(),
                "natural_frequencies_hz": self.natural_frequencies(),
                "steps_per_period": self.steps_per_period,
                "runs": [r.as_dict() for r in self.results]}


MAX_RUNS = 20_000
"""Runs per :func:`simulate` call (minutes on 2 cores); larger jobs are campaigns, which resume."""
MAX_STEPS_PER_PERIOD = 200_000
"""RK4 steps per ball-pass period: the steps resolve twice the highest natural frequency, so a ball-pass frequency
far below it (a speed of 1 rpm, a shaft of 1 mg) needs millions and looks like a hang."""


def simulate(system: System, runs: Sequence[Run], options: Options | None = None,
             progress: Callable[[int], None] | None = None) -> Simulation:
    """Simulate every run and return the waviness-induced responses in the order given.

    Parameters
    ----------
    system : System
    runs : sequence of Run
    options : Options, optional
    progress : callable, optional
        Called with the number of runs just finished, after every batch.

    Raises
    ------
    InvalidInputError
        No runs, or a method that cannot do a run (periodic shooting of inner-race waviness).
    SolverError
        A run that neither shooting nor the transient could bring to a steady state.
    """
    options = options or Options()
    runs = list(runs)
    if not runs:
        raise InvalidInputError("runs", [], "must hold at least one run")
    if len(runs) > MAX_RUNS:
        raise InvalidInputError("runs", f"{len(runs)} runs", f"exceeds the budget of {MAX_RUNS} runs per simulate "
                                                             "call; a campaign resumes and can take more")
    asm = Assembly.build(system)
    eq = static_equilibrium(asm)
    race = np.array(["whole" if r.also else r.waviness.race for r in runs])
    outer = race == "outer"
    whole = race == "whole"
    shootable = outer | ((race != "outer") & ~whole & axisymmetric(asm))
    if options.method == "periodic" and not shootable.all():
        bad = str(race[~shootable][0])
        if bad == "whole":
            raise InvalidInputError("race", "+".join(w.race for w in runs[int(np.argmax(whole))].parts),
                                    "several parts wavy at once have no periodic steady state; use method "
                                    "'transient' (or 'auto')")
        raise InvalidInputError("race", bad, "has no periodic steady state under a radial load; use method "
                                             "'transient'")
    periodic = shootable & (options.method != "transient")
    full = Batch.from_runs([(r.excitation, r.speed) for r in runs], asm.ball_count)
    n_steps = options.steps_per_period or steps_per_period(asm, eq, full, options.points_per_cycle)
    if n_steps > MAX_STEPS_PER_PERIOD:
        f_n = max(m.frequency for m in eq.modes)
        raise InvalidInputError("speed_rpm", float(f"{min(r.speed for r in runs) / RPM:.6g}"),
                                f"needs {n_steps} RK4 steps per ball-pass period (budget {MAX_STEPS_PER_PERIOD}): the "
                                f"{f_n:.4g} Hz natural frequency is resolved at a ball-pass frequency far below it; "
                                "raise the speed (or the shaft mass)")
    out: list[RunResult | None] = [None] * len(runs)
    inner, ball = race == "inner", race == "ball"
    groups = ((periodic & outer, "periodic"), (periodic & inner, "periodic"), (periodic & ball, "periodic"),
              (outer & ~periodic, "transient"), (inner & ~periodic, "transient"), (ball & ~periodic, "transient"),
              (whole, "transient"))
    # a batch holds one race: its period (shooting) or its step and window (transient) follow it
    for mask, method in groups:
        idx = np.flatnonzero(mask)
        for start in range(0, idx.size, options.chunk_size):
            chunk = idx[start:start + options.chunk_size]
            for i, res in zip(chunk, _simulate_chunk(asm, eq, [runs[i] for i in chunk], method, n_steps, options)):
                out[i] = res
            if progress is not None:
                progress(len(chunk))
    freqs = frequencies(system.bearing, runs[0].speed)
    return Simulation(system, eq, freqs, tuple(out), n_steps, options)


def _simulate_chunk(asm: Assembly, eq: Equilibrium, runs: list[Run], method: str, n_steps: int,
                    options: Options) -> list[RunResult]:
    speeds = sorted({r.speed for r in runs})
    ref_index = {s: i for i, s in enumerate(speeds)}
    batch = Batch.from_runs([(None, s) for s in speeds] + [(r.excitation, r.speed) for r in runs], asm.ball_count)
    group = "whole" if runs[0].also else runs[0].waviness.race
    if method == "periodic":
        # (a turned orbit exists on an axisymmetric system only, whose perfect run is the static equilibrium at
        # every time: the reference fits whatever the period its samples span)
        traj = periodic_steady_state(asm, eq, batch, n_steps)
        periodic = True
        if not traj.converged[:len(speeds)].all():
            # a perfect run the shooting cannot settle (a load zone's varying compliance): without its orbit no
            # induced response can be formed; the transient takes the whole chunk
            return _simulate_chunk(asm, eq, runs, "transient", n_steps, options)
    else:
        traj = _transient(asm, eq, batch, n_steps, options, group)
        periodic = group == "outer"
    ref = np.array([ref_index[r.speed] for r in runs])
    n_ref = len(speeds)
    failed = [j for j in range(len(runs)) if not traj.converged[n_ref + j]]
    redo = {}
    if method == "periodic" and failed:
        # shooting could not settle these runs (typically past loss of contact): the transient takes them over;
        # their (possibly non-finite) shooting iterates are not post-processed
        # on the steps each run needs by itself, not the batch's (a campaign fixes those for its highest order:
        # 11 times as many for an order-2 ball run, which its long transient window pays for every step), so a
        # fallback's numbers still do not depend on its batch
        own = {}
        for j in failed:
            alone = Batch.from_runs([(runs[j].excitation, runs[j].speed)], asm.ball_count)
            own.setdefault(steps_per_period(asm, eq, alone, options.points_per_cycle), []).append(j)
        redo = {}
        for n_own, js in own.items():
            redo.update(zip(js, _simulate_chunk(asm, eq, [runs[j] for j in js], "transient", n_own, options)))
        traj.states[n_ref + np.array(failed)] = traj.states[ref[failed]]
    wavy = traj.states[n_ref:]
    resp = induced_response(wavy, traj.states[ref], traj.step[n_ref:], periodic=periodic,
                            turn=None if traj.turn is None else traj.turn[n_ref:])
    steady = (np.ones(len(runs), dtype=bool) if method == "periodic" else
              _steady(wavy - traj.states[ref], floor=ZERO_RESPONSE * batch.amplitudes[n_ref:].sum(axis=1)))
    min_load = _min_ball_load(asm, batch.take(np.arange(n_ref, len(batch))), wavy, traj.step[n_ref:],
                              traj.t_start[n_ref:])
    results = []
    for j, run in enumerate(runs):
        if j in redo:
            results.append(redo[j])
            continue
        lines = [_line(f, a, b, resp.line_spectra[j, i] if periodic or group == "whole" else None) for f, a, b, i in
                 lines_above(resp.line_frequencies[j], resp.line_radial[j], resp.line_axial[j],
                             options.line_relative, options.line_absolute)]
        bp = _ball_pass_lines(asm, run, resp.line_frequencies[j], resp.line_radial[j], resp.line_axial[j],
                              periodic, resp.line_spectra[j], options.line_harmonics)
        results.append(RunResult(
            run=run, radial_rms=float(resp.radial_rms[j]), axial_rms=float(resp.axial_rms[j]),
            radial_velocity_rms=float(resp.radial_velocity_rms[j]),
            axial_velocity_rms=float(resp.axial_velocity_rms[j]),
            radial_offset=float(resp.radial_offset[j]), axial_offset=float(resp.axial_offset[j]),
            lines=tuple(lines), ball_pass_lines=bp, min_ball_load=float(min_load[j]),
            contact_lost=bool(min_load[j] <= 0.0), method=method,
            converged=bool(traj.converged[n_ref + j]) and bool(steady[j])))
    return results


def _line(frequency, radial, axial, phasor) -> Line:
    """A line of the spectrum; a periodic run's exact line also keeps its whirl (``radial_major``, ``phasor``)."""
    if phasor is None:
        return Line(frequency, radial, axial)
    a, b = whirl_radii(phasor)
    return Line(frequency, radial, axial, float(a + b), tuple(complex(c) for c in phasor))


def _transient(asm: Assembly, eq: Equilibrium, batch: Batch, n_steps: int, options: Options,
               race: str = "outer") -> Trajectory:
    """Transient integration on a grid that depends only on speed (so reference and wavy runs share it)."""
    t_settle = settle_time(eq, asm.system.operation.damping_ratio, options.settle_decay) * options.settle_scale
    # several parts at once take the balls' plan: n_steps per ball-pass period, which steps_per_period makes
    # resolve every part's lines, over window_periods cage revolutions, the longest window any part needs
    if race in ("outer", "ball", "whole"):
        period = ball_pass_period(asm, batch.speed)
        step = period / n_steps
        settle = int(math.ceil(t_settle / float(period.min()))) * n_steps
        # balls: lines at 2l f_b and 2l f_b +/- f_c: window_periods cage revolutions resolve the sidebands
        window = options.window_periods * n_steps * (1 if race == "outer" else asm.ball_count)
    else:
        # inner race: lines at l Z f_i +/- f_s; give l Z f_i + f_s the steps a ball-pass harmonic gets outside
        fs = batch.speed / (2 * np.pi)
        fc = 0.5 * fs * (1.0 - asm.system.bearing.gamma)
        bpfi = asm.ball_count * (fs - fc)
        step = 1.0 / (n_steps * (bpfi + fs))
        settle = int(math.ceil(t_settle / float(step.min())))
        window = int(math.ceil(options.window_periods / float((fs * step).min())))
    return transient(asm, eq, batch, step, settle, window)


def _ball_pass_lines(asm: Assembly, run: Run, freqs, radial, axial, periodic: bool, spectra,
                     harmonics: int = BALL_PASS_HARMONICS) -> tuple[Line, ...]:
    """The run's lines l = 1 .. harmonics from its full spectrum (exact harmonics of a periodic run).

    Outer race: at l Z f_c, radial and axial. Inner race (relative-periodic runs): radially at l Z f_i + s f_s
    (s = :func:`~surrogate.physics.kinematics.inner_sideband` of the order), axially at l Z f_i. Balls (shot):
    radially at l g f_b + s f_c (g the gcd of the even orders, s =
    :func:`~surrogate.physics.waviness.ball_sideband`: the side of the stronger first line), axially at l g f_b.
    ``frequency`` is the radial line's and ``phasor`` holds X and Y of the radial line and Z of the axial one.
    An inner-race or ball transient reports the peaks of its windowed spectrum within 0.2 % of those frequencies
    (to about 1 %; 0 where none is)."""
    race = run.waviness.race
    speed = np.array([run.speed])
    if race == "inner":
        f_base = 1.0 / float(inner_pass_period(asm, speed)[0])
        offset = inner_sideband(run.waviness.orders[0], asm.ball_count) * run.speed / (2 * np.pi)
    elif race == "ball":
        fr = frequencies(asm.system.bearing, run.speed)
        f_base = ball_spin_divisor(run.waviness.orders, run.waviness.amplitudes) * fr.ball_spin
        offset = ball_sideband(run.waviness, asm.ball_count) * fr.cage
    else:
        f_base, offset = 1.0 / float(ball_pass_period(asm, speed)[0]), 0.0
    out = []
    for l in range(1, harmonics + 1):
        f, f_ax = l * f_base + offset, l * f_base
        if not periodic:  # an inner-race or ball transient (radial load, or past loss of contact): its peaks
            # (an outer-race transient's window spans whole periods: its lines are exact, ``periodic``)
            near = [int(np.argmin(np.abs(freqs - x))) for x in (f, f_ax)]
            amp = [float(arr[i]) if abs(freqs[i] - x) <= 2e-3 * x else 0.0
                   for arr, i, x in ((radial, near[0], f), (axial, near[1], f_ax))]
            out.append(Line(f, amp[0], amp[1]))
            continue
        i = int(np.argmin(np.abs(freqs - f)))
        i_ax = int(np.argmin(np.abs(freqs - f_ax)))
        if abs(freqs[i] - f) > 1e-6 * f or abs(freqs[i_ax] - f_ax) > 1e-6 * f_ax:
            out.append(Line(f, 0.0, 0.0, 0.0, (0j, 0j, 0j)))  # above the resolved band
        else:
            a, b = whirl_radii(spectra[i])
            out.append(Line(f, float(radial[i]), float(axial[i_ax]), float(a + b),
                            (complex(spectra[i][0]), complex(spectra[i][1]), complex(spectra[i_ax][2]))))
    return tuple(out)


NEGLIGIBLE = 1e-3
"""A direction whose response is below this fraction of the run's largest is not judged by the steadiness check."""
ZERO_RESPONSE = 1e-6
"""A response below this fraction of the run's waviness amplitude is zero for the steadiness check: what is left
of the switch-on transient of an order that excites nothing (1e-8 um of an inner-race order 6 at 0.05 um)."""


def _steady(d: np.ndarray, rtol: float = 0.01, floor=0.0) -> np.ndarray:
    """A transient window is steady when the Hann-weighted RMS of its two halves agree to ``rtol`` (per run,
    radial and axial).

    A steady response is a sum of lines of constant amplitude, periodic or not (the inner race's l Z f_i +/- f_s
    and the balls' k f_b +/- f_c are not harmonics of one period). With plain means, two lines whose beat does not
    fit a whole number of times into a half make the halves' RMS differ by a few per cent although nothing
    drifts; a Hann weight suppresses those cross terms (its spectrum falls as 1/f^3 beyond two bins), so only a
    real change shows: a response still decaying or growing, or one past loss of contact that bifurcates. Such
    runs are reported with ``converged = False``.
    """
    n = d.shape[1] // 2
    w = np.hanning(n)[None, :, None]
    rms = {}
    for cols in ((0, 1), (2,)):
        halves = []
        for part in (d[:, :n, cols], d[:, n:2 * n, cols]):
            centred = part - (w * part).sum(axis=1, keepdims=True) / w.sum()
            halves.append(np.sqrt((w * centred ** 2).sum(axis=(1, 2)) / w.sum()))
        rms[cols] = halves
    big = np.maximum.reduce([np.maximum(a, b) for a, b in rms.values()])
    ok = np.ones(d.shape[0], dtype=bool)
    for a, b in rms.values():
        size = np.maximum(a, b)
        # a direction with next to no response (order 7's axial: round-off, 1e-6 of the radial) is not judged:
        # its halves differ by noise; the run's own motion is judged in the direction that carries it
        ok &= (np.abs(a - b) <= rtol * size) | (size < NEGLIGIBLE * big) | (size < floor) | (big < 1e-30)
    return ok


def _min_ball_load(asm: Assembly, batch: Batch, states: np.ndarray, step: np.ndarray,
                   t_start: np.ndarray) -> np.ndarray:
    """Smallest Hertz load of any ball over the sampled window, per run [N]."""
    r, n, _ = states.shape
    stride = max(1, n // 2048)  # every sample of a period, >= 100 per period of a window
    low = np.full(r, np.inf)
    for k in range(0, n, stride):
        c, s, w = excitation(asm, batch, t_start + k * step)
        _, load = contact_forces(asm, states[:, k, :3], c, s, w, return_loads=True,
                                 ball=ball_excitation(asm, batch, t_start + k * step))
        low = np.minimum(low, load[:, :asm.system.bearing.bearing_count].min(axis=(1, 2)))  # (the bearings there)
    return low
