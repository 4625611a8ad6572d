"""Adversarial phases: the search for the phases of a spec's allowed spectra that push a requirement highest
(docs/model.md section 7.2).

1. **A linear start for the outer race.** Each outer-race order simulated alone at phase 0 gives the complex
   amplitudes of its ball-pass lines; a phase phi_k turns them by e^{i phi_k} (docs/model.md section 4.2), so
   the outer race's share of a requirement is a smooth function of its phases, maximised from many starts.
2. **Coordinate ascent on the full model** from the better of that optimum and the worst random sample: every
   race order (outer and inner) tried at ``trials`` phase shifts, one batch per part and sweep, all improving
   moves taken together when that helps, else the best single one; the balls' three bounding phase patterns.
   It sees what the linear model does not (intermodulation, the Hertz second-order lines, the other parts).

:class:`RunMemo` simulates each distinct run once: a requirement's searches share their runs, and a run asked
again (the all-at-once confirmation of a spec of one part is its part's run) costs nothing.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import minimize

from surrogate.physics.simulate import Run
from surrogate.physics.system import RPM
from surrogate.physics.waviness import Waviness

from ..allocation.constraints import in_band
from ..spec import Spec
from .runs import simulate_runs
from .superposition import BALL_PATTERNS, RACE_PARTS, Combined, part_waviness

ADVERSARIAL_STARTS = 24
"""Random starts of the linear model's maximisation."""
ADVERSARIAL_SPEEDS = 3
"""Speeds (those where the random samples came closest) the linear start is tried at for an RMS limit."""


class RunMemo:
    """Simulates runs, each distinct run once (``simulated`` counts the runs done)."""

    def __init__(self, system, options=None, progress=None, shaft=None):
        self.system, self.options, self.progress, self.shaft = system, options, progress, shaft
        self.done: dict = {}
        self.simulated = 0

    def __call__(self, runs) -> list:
        runs = list(runs)
        todo = [r for r in dict.fromkeys(runs) if r not in self.done]
        if todo:
            res = simulate_runs(self.system, todo, self.options, self.progress, self.shaft)
            self.done.update(zip(todo, res))
            self.simulated += len(todo)
        return [self.done[r] for r in runs]


# ------------------------------------------------------------------------------------------ linear start
def outer_phasors(spec: Spec, rpm: float, memo: RunMemo) -> np.ndarray:
    """Complex amplitudes (orders, lines, 3) [um] of each outer-race order alone at phase 0 at ``rpm``."""
    table = spec.part("outer")
    res = memo(Run(Waviness.single(k, a * 1e-6), rpm * RPM) for k, a in zip(table.order_numbers,
                                                                          table.amplitudes_um))
    return np.array([[ln.phasor for ln in r.ball_pass_lines] for r in res]) * 1e6


def _objective(p: np.ndarray, what: tuple):
    """-(value) and its gradient over the phases for the linear model of phasors p (orders, lines, 3):
    ``("radial",)``, ``("axial",)`` or ``("line", l, direction)``."""
    kind = what[0]

    def f(phi):
        e = np.exp(1j * phi)
        s = np.einsum("klc,k->lc", p, e)  # line sums (lines, 3)
        if kind == "radial":
            val = 0.5 * np.sum(np.abs(s[:, 0]) ** 2 + np.abs(s[:, 1]) ** 2)
            grad = np.einsum("lc,klc->k", np.conj(s[:, :2]), p[:, :, :2] * (1j * e)[:, None, None]).real
            return -val, -grad
        if kind == "axial":
            val = 0.5 * np.sum(np.abs(s[:, 2]) ** 2)
            grad = np.einsum("l,kl->k", np.conj(s[:, 2]), p[:, :, 2] * (1j * e)[:, None]).real
            return -val, -grad
        _, line, direction = what
        li = line - 1
        if direction == "axial":
            u = s[li, 2]
            du = p[:, li, 2] * 1j * e
            val = abs(u)
            grad = (np.conj(u) * du).real / max(val, 1e-300)
            return -val, -grad
        fw, bw = (s[li, 0] + 1j * s[li, 1]) / 2, (s[li, 0] - 1j * s[li, 1]) / 2
        dfw = (p[:, li, 0] + 1j * p[:, li, 1]) / 2 * 1j * e
        dbw = (p[:, li, 0] - 1j * p[:, li, 1]) / 2 * 1j * e
        val = abs(fw) + abs(bw)
        grad = (np.conj(fw) * dfw).real / max(abs(fw), 1e-300) + (np.conj(bw) * dbw).real / max(abs(bw), 1e-300)
        return -val, -grad

    return f


def maximise(p: np.ndarray, what: tuple, rng, starts: int = ADVERSARIAL_STARTS) -> tuple[np.ndarray, float]:
    """(phases [rad], value [um]) of the linear model's best optimum from ``starts`` random starts."""
    f = _objective(p, what)
    best_phi, best = None, -math.inf
    for _ in range(starts):
        r = minimize(f, rng.uniform(0, 2 * np.pi, p.shape[0]), jac=True, method="L-BFGS-B")
        if -r.fun > best:
            best, best_phi = -r.fun, np.mod(r.x, 2 * np.pi)
    value = math.sqrt(best) if what[0] in ("radial", "axial") else best
    return best_phi, value


def linear_target(spec: Spec, what: tuple, rpm: float, lines: int) -> tuple | None:
    """The linear model's objective for a requirement at ``rpm``: the RMS itself, or the outer race's ball-pass
    line inside a coupled band (None when no line of it lies in the band)."""
    if what[0] in ("radial", "axial"):
        return what
    _, low, high, direction = what
    for l in range(1, lines + 1):
        if in_band(l * spec.bpfo_per_rpm * rpm, low, high):
            return ("line", l, direction)
    return None


# ------------------------------------------------------------------------------------------ ascent
def ascend(spec: Spec, memo: RunMemo, rpm: float, what: tuple, phases: dict, results: dict, ball_seed: int,
           sweeps: int, trials: int) -> tuple[dict, str | None, float]:
    """Coordinate ascent of one requirement's superposed value over the race orders' phases and the balls'
    bounding patterns (see the module docstring). Returns (phases per part, ball pattern or None, value)."""
    phi = {p: np.mod(np.array(v, dtype=float), 2 * np.pi) for p, v in phases.items()}
    res = dict(results)
    value = Combined(res.values()).value(what)
    pattern = None
    shifts = 2 * np.pi * np.arange(1, trials) / trials

    def with_part(p, r):
        return Combined([r if q == p else res[q] for q in res]).value(what)

    def run(p, ph, pat=None):
        return Run(part_waviness(spec, p, ph, ball_seed, pat), rpm * RPM)

    if "ball" in res:  # the three patterns that bound every set of ball phases
        sim = memo(run("ball", phi["ball"], pat) for pat in BALL_PATTERNS)
        vals = [with_part("ball", r) for r in sim]
        j = int(np.argmax(vals))
        if vals[j] > value:
            value, pattern, res["ball"] = vals[j], BALL_PATTERNS[j], sim[j]
    for _ in range(sweeps):
        moved = False
        for p in (q for q in RACE_PARTS if q in res):
            n = len(phi[p])
            cand = np.repeat(phi[p][None, :], n * len(shifts), axis=0)
            for j in range(n):
                cand[j * len(shifts):(j + 1) * len(shifts), j] += shifts
            cand = np.mod(cand, 2 * np.pi)  # (the phases reported are the phases run)
            sim = memo(run(p, c) for c in cand)
            vals = np.array([with_part(p, r) for r in sim]).reshape(n, len(shifts))
            best_shift = np.argmax(vals, axis=1)
            gain = vals[np.arange(n), best_shift] > value
            if not gain.any():
                continue
            together = phi[p].copy()
            together[gain] += shifts[best_shift[gain]]
            together = np.mod(together, 2 * np.pi)
            r_together = memo([run(p, together)])[0]
            v_together = with_part(p, r_together)
            j = int(np.argmax(vals.max(axis=1)))
            if v_together >= float(vals[j].max()):
                phi[p], value, res[p] = together, v_together, r_together
            else:
                phi[p] = cand[j * len(shifts) + int(best_shift[j])].copy()
                value, res[p] = float(vals[j].max()), sim[j * len(shifts) + int(best_shift[j])]
            moved = True
        if not moved:
            break
    return phi, pattern, value


def mate_adversarial_phases(spec: Spec, part: str, speeds_rpm, starts: int = 24, seed: int = 0, sweeps: int = 10,
                            trials: int = 8) -> list[dict]:
    """Worst-case candidates of the outer race's phases as a mate of ``part``: at each of ``speeds_rpm``, the
    phases that maximise its radial and its axial RMS, by the linear model of its lines
    (:func:`allocator.verification.phases.maximise`) and then by ``sweeps`` sweeps of coordinate ascent on the
    full model (:func:`ascend`; the linear model does not see the orders without a line of their own, whose
    phases set how the outer race's intermodulation products add to its lines). None when the outer race is
    the part measured."""
    if part == "outer" or "outer" not in spec.parts:
        return []
    memo = RunMemo(spec.system, shaft=spec.settings.shaft)
    rng = np.random.default_rng(seed)
    out = []
    for rpm in speeds_rpm:
        p = outer_phasors(spec, float(rpm), memo)
        for what in (("radial",), ("axial",)):
            phi = maximise(p, what, rng, starts)[0]
            if sweeps:
                start = memo([Run(part_waviness(spec, "outer", phi), float(rpm) * RPM)])[0]
                phi = ascend(spec, memo, float(rpm), what, {"outer": phi}, {"outer": start}, 0, sweeps, trials)[0]["outer"]
            out.append({"outer": phi})
    return out


__all__ = ["RunMemo", "ascend", "mate_adversarial_phases", "maximise", "outer_phasors", "linear_target",
           "ADVERSARIAL_STARTS",
           "ADVERSARIAL_SPEEDS"]
