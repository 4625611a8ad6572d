"""Verification of a whole-bearing spec (outer race, inner race, balls) by full simulation.

A whole-bearing spec shares its vibration limits and coupling bands among the parts, so it is verified with
every part wavy at once. Three steps (docs/model.md section 7.2):

1. **Random phases, every part, the dense speed grid, by superposition.** Each part's allowed spectrum is
   simulated alone with random phases (per ball for the balls) at every speed of
   :func:`~allocator.verification.grid.verification_speeds`, on its own exact steady state (shooting: periodic for the
   outer race, relative-periodic for the inner race and the balls); sample s of the whole bearing is sample s of
   every part. Lines of different parts at one frequency add as phasors, all others in mean square: the radial
   mean square is the parts' sum plus Re(X_p X_q* + Y_p Y_q*) for every shared line, and likewise axially. A line
   inside a coupled band is judged by its combined phasor (semi-major axis of its whirl ellipse radially, its
   amplitude axially), whatever part makes it.
2. **Adversarial phases.** At each requirement's worst speed, from its worst sample, coordinate ascent over the
   race orders' phases (every order of the outer and the inner race at ``trials`` phase shifts, one batch per part
   and sweep) and the balls' three bounding phase patterns, on the same superposition of full-model runs.
3. **All parts wavy at once.** The worst random sample and the adversarial phases of every requirement are
   simulated with the outer race, the inner race and the balls wavy in the same run (a transient: the parts'
   lines are not harmonics of one period). These runs are the verdict's last word: the spec passes when none of
   them, and no superposed sample, exceeds a limit by more than the stated surrogate error; the report gives the
   superposition's error against them (``interaction``), which shows how little the parts interact at the
   allowed amplitudes.

A statistical spec (``limits.combination = "statistical"``) may exceed a limit for a share of the phases: its
verdict is the exceedance, as for the outer race alone (:func:`allocator.verification.grid.exceedance`): per
requirement the random samples that exceed it at some speed (by superposition, or all at once for the worst
sample), each limit's fraction consistent with the yield; the adversarial phases are reported, not decisive.
"""

from __future__ import annotations

import math

import numpy as np

from surrogate.errors import InvalidInputError
from surrogate.physics.response import whirl_radii
from surrogate.physics.simulate import Options, Run, simulate
from surrogate.physics.system import RPM
from surrogate.physics.waviness import Waviness

from ..allocation.constraints import in_band
from ..spec import Spec
from .grid import check_samples, exceedance, verification_speeds
from .result import Verification

RACE_PARTS = ("outer", "inner")
"""Parts whose phases the adversarial search moves order by order (a ball's phases are per ball: patterns)."""
BALL_PATTERNS = ("in_phase", "forward", "backward")
LINE_RTOL = 1e-6
"""Lines of different parts closer than this (relative) share a frequency and add as phasors."""


def _waviness(spec: Spec, part: str, phases, ball_seed: int = 0, pattern: str | None = None) -> Waviness:
    table = spec.part(part)
    return Waviness(tuple(table.order_numbers), tuple(a * 1e-6 for a in table.amplitudes_um),
                    tuple(float(x) for x in phases), part, seed=ball_seed,
                    ball_pattern=pattern if part == "ball" else None)


def _lines(result) -> list[tuple[float, np.ndarray]]:
    """(frequency [Hz], phasor (X, Y, Z) [um]) of every line of a run; a line without a phasor (a transient
    fallback) as a circular whirl of its radial amplitude, which bounds its semi-major axis by sqrt(2)."""
    out = []
    for ln in result.lines:
        if ln.phasor:
            out.append((ln.frequency, np.array(ln.phasor, dtype=complex) * 1e6))
        else:
            r = ln.radial * 1e6 * math.sqrt(2.0)
            out.append((ln.frequency, np.array([r, -1j * r, ln.axial * 1e6], dtype=complex)))
    return out


class Combined:
    """The whole bearing's response at one speed, from the parts' runs at that speed (step 1 of the module)."""

    def __init__(self, results):
        results = list(results)
        radial2 = sum((r.radial_rms * 1e6) ** 2 for r in results)
        axial2 = sum((r.axial_rms * 1e6) ** 2 for r in results)
        tagged = sorted((f, p, i) for i, r in enumerate(results) for f, p in _lines(r))
        groups, current = [], []
        for f, p, i in tagged:
            if current and f > current[0][0] * (1 + LINE_RTOL):
                groups.append(current)
                current = []
            current.append((f, p, i))
        if current:
            groups.append(current)
        self.lines = []
        for g in groups:
            total = sum(p for _, p, _ in g)
            if len({i for _, _, i in g}) > 1:  # a frequency two parts share: the cross terms
                radial2 += 0.5 * (abs(total[0]) ** 2 + abs(total[1]) ** 2) \
                    - sum(0.5 * (abs(p[0]) ** 2 + abs(p[1]) ** 2) for _, p, _ in g)
                axial2 += 0.5 * abs(total[2]) ** 2 - sum(0.5 * abs(p[2]) ** 2 for _, p, _ in g)
            self.lines.append((float(np.mean([f for f, _, _ in g])), total))
        self.radial_um = math.sqrt(max(radial2, 0.0))
        self.axial_um = math.sqrt(max(axial2, 0.0))

    def value(self, what: tuple) -> float:
        """A requirement's value [um]: ("radial",), ("axial",) or ("coupling", low_hz, high_hz, direction)."""
        if what[0] == "radial":
            return self.radial_um
        if what[0] == "axial":
            return self.axial_um
        return band_value(self.lines, what[1], what[2], what[3])


PEAK_RTOL = 2e-3
"""How far (relative) a transient's spectral peak may sit from its line: a line on a band edge (the crossing
speeds are on the verification grid) is inside the band for an all-at-once run within this."""


def band_value(lines, low_hz: float, high_hz: float, direction: str, rtol: float = 0.0) -> float:
    """The largest line inside [low, high] Hz (widened by ``rtol``) [um]: semi-major axis of its whirl radially,
    amplitude axially."""
    best = 0.0
    for f, p in lines:
        if in_band(f, low_hz * (1 - rtol), high_hz * (1 + rtol)):
            if direction == "radial":
                a, b = whirl_radii(p)
                best = max(best, float(a + b))
            else:
                best = max(best, float(abs(p[2])))
    return best


def _all_at_once_value(result, what: tuple) -> float:
    if what[0] == "radial":
        return result.radial_rms * 1e6
    if what[0] == "axial":
        return result.axial_rms * 1e6
    return band_value(_lines(result), what[1], what[2], what[3], PEAK_RTOL)


def _stated(spec: Spec) -> dict:
    """Per output, the largest stated relative error of the parts' surrogates."""
    stated = dict(spec.surrogate.stated_relative_error)
    for rec in spec.part_surrogates.values():
        for k, v in (rec.get("stated_relative_error") or {}).items():
            if v is not None and math.isfinite(v):
                stated[k] = max(stated.get(k, 0.0), v)
    return stated


def _requirements(spec: Spec) -> list[tuple]:
    """(name, what Combined.value reads, limit [um], the surrogate output whose stated error it takes) of every
    requirement of a whole-bearing spec: the radial and axial RMS, every coupled band in each direction."""
    lim = spec.limits
    limits = {"radial": lim.radial_limit_um, "axial": lim.axial_limit_um}
    out = [(k, (k,), limits[k], f"{k}_rms") for k in ("radial", "axial")]
    for b in spec.forbidden_frequencies:
        for d in b.directions:
            out.append((f"coupling {b.source.removeprefix('coupling.')} {d}", ("coupling", b.band_hz[0],
                                                                              b.band_hz[1], d),
                        b.line_limit_um, f"l1_{d}"))
    return out


def _sample_worst(requirements, combined, speeds, stated: dict):
    """(worst per requirement, value / limit per sample, passed, the worst sample and speed of each, the samples
    exceeding each) over the random samples superposed."""
    worst, ratios, passed, targets, exceeded = {}, {}, True, [], {}
    for key, what, limit, output in requirements:
        vals = np.array([[c.value(what) for c in row] for row in combined])
        if what[0] == "coupling" and not vals.any():
            continue  # no line of any part inside the band at any speed checked
        s, j = np.unravel_index(np.argmax(vals), vals.shape)
        tol = stated.get(output, 0.0)
        ok = bool(vals.max() <= limit * (1 + tol))
        exceeded[key] = vals.max(axis=1) > limit * (1 + tol)
        passed &= ok
        worst[key] = {"value_um": float(vals.max()), "limit_um": limit, "speed_rpm": float(speeds[j]),
                      "sample": int(s), "allowed_with_stated_error_um": limit * (1 + tol), "passed": ok}
        ratios[key] = (vals.max(axis=1) / limit).tolist()
        targets.append((key, what, limit, tol, int(s), int(j)))
    return worst, ratios, passed, targets, exceeded


def verify_whole_bearing(spec: Spec, samples: int = 20, seed: int = 0, progress=None, adversarial: bool = True,
                         sweeps: int = 2, trials: int = 6, options: Options | None = None) -> Verification:
    """Verify a whole-bearing spec (see the module docstring) into a :class:`~allocator.verification.result.
    Verification` with ``all_at_once`` and ``interaction``; ``options``: the simulator's (its window)."""
    check_samples(samples, seed)
    parts = list(spec.parts)
    if len(parts) < 2:
        raise InvalidInputError("spec", "parts outer", "is a single-part spec: verify it with allocator.verify")
    system, lim = spec.system, spec.limits
    speeds = verification_speeds(spec)
    rng = np.random.default_rng(seed)
    phases = {p: rng.uniform(0.0, 2.0 * np.pi, (samples, len(spec.part(p).orders))) for p in parts}
    ball_seeds = rng.integers(0, 2 ** 31 - 1, samples)
    results = {}
    for p in parts:
        runs = [Run(_waviness(spec, p, phases[p][s], int(ball_seeds[s])), float(rpm) * RPM)
                for s in range(samples) for rpm in speeds]
        results[p] = np.array(simulate(system, runs, options, progress=progress).results,
                              dtype=object).reshape(samples, len(speeds))
    combined = [[Combined(results[p][s, j] for p in parts) for j in range(len(speeds))] for s in range(samples)]
    statistical = lim.combination == "statistical"
    worst, ratios, passed, targets, exceeded = _sample_worst(_requirements(spec), combined, speeds, _stated(spec))
    dist = {k: {"min": float(np.min(v)), "median": float(np.median(v)), "p95": float(np.percentile(v, 95)),
                "max": float(np.max(v))} for k, v in ratios.items()}
    loads = np.array([[r.min_ball_load for r in results[p].ravel()] for p in parts])
    runs_done = samples * len(speeds) * len(parts)
    # adversarial phases per requirement, then every candidate with all parts wavy at once
    at_once = []
    adv = {}
    for key, what, limit, tol, s, j in targets:
        rpm = float(speeds[j])
        start = {p: phases[p][s] for p in parts}
        start_results = {p: results[p][s, j] for p in parts}
        at_once.append((key, "worst sample", what, limit, tol, rpm, start, int(ball_seeds[s]), None,
                        combined[s][j].value(what)))
        if adversarial:
            phi, pattern, value, n = _ascend(spec, rpm, what, start, start_results, int(ball_seeds[s]), sweeps,
                                             trials, options)
            runs_done += n
            adv[key] = {"ratio_to_limit": float(value / limit), "value_um": float(value), "limit_um": limit,
                        "speed_rpm": rpm, "phases_rad": {p: [float(x) for x in phi[p]] for p in phi},
                        "ball_pattern": pattern, "runs": n}
            at_once.append((key, "adversarial", what, limit, tol, rpm, phi, int(ball_seeds[s]), pattern, value))
    whole_runs = []
    for _, _, _, _, _, rpm, phi, ball_seed, pattern, _ in at_once:
        ws = [_waviness(spec, p, phi[p], ball_seed, pattern) for p in parts]
        whole_runs.append(Run(ws[0], rpm * RPM, tuple(ws[1:])))
    sim = simulate(system, whole_runs, options, progress=progress)
    runs_done += len(whole_runs)
    confirmed = []
    for (key, kind, what, limit, tol, rpm, _, _, pattern, superposed), r in zip(at_once, sim.results):
        value = _all_at_once_value(r, what)
        ok = bool(value <= limit * (1 + tol))
        if not (statistical and kind == "adversarial"):
            passed &= ok
        if statistical and kind == "worst sample" and not ok:
            exceeded[key][worst[key]["sample"]] = True  # the superposition missed what the parts do together
        confirmed.append({"requirement": key, "phases": kind, "speed_rpm": rpm, "value_um": value,
                          "superposed_um": superposed, "limit_um": limit, "ratio_to_limit": value / limit,
                          "interaction": (value / superposed - 1.0) if superposed > 0 else None,
                          "ball_pattern": pattern, "converged": bool(r.converged), "passed": ok})
        if kind == "adversarial":
            adv[key]["all_at_once_um"] = value
            adv[key]["passed"] = ok
    interaction = [abs(c["interaction"]) for c in confirmed if c["interaction"] is not None]
    extra = {}
    if statistical:  # a statistical spec may exceed for a share of the phases: the exceedance decides
        extra["exceedance"] = exceedance(exceeded, lim.yield_target)
        passed = all(e["consistent_with_yield"] for e in extra["exceedance"]["limits"].values())
    return Verification(**extra, passed=bool(passed), parts=tuple(parts), samples=samples, runs=runs_done, seed=seed,
                        speeds_checked=int(len(speeds)), worst=worst, ratio_to_limit=dist, adversarial=adv,
                        all_at_once=tuple(confirmed),
                        interaction={"max_abs": max(interaction, default=0.0),
                                     "meaning": "all-at-once value / superposed value - 1, over the confirmation "
                                                "runs"},
                        contact_lost_runs=int((loads <= 0).sum()) + sum(r.contact_lost for r in sim.results),
                        min_ball_load_n=float(min(loads.min(), min(r.min_ball_load for r in sim.results))),
                        not_converged_runs=int(sum(not r.converged for p in parts for r in results[p].ravel())
                                               + sum(not r.converged for r in sim.results)))


def _ascend(spec: Spec, rpm: float, what: tuple, phases: dict, results: dict, ball_seed: int, sweeps: int,
            trials: int, options) -> tuple[dict, str | None, float, int]:
    """Coordinate ascent of one requirement's superposed value over the race orders' phases (every order at
    ``trials`` shifts, one batch per part and sweep; all improving moves together when that helps, else the
    best single one) and the balls' bounding patterns. Returns (phases per part, ball pattern or None, value,
    runs)."""
    phi = {p: np.array(v, dtype=float) for p, v in phases.items()}
    res = dict(results)
    value = Combined(res.values()).value(what)
    runs = 0
    pattern = None
    shifts = 2 * np.pi * np.arange(1, trials) / trials

    def with_part(p, r):
        return Combined([r if q == p else res[q] for q in res]).value(what)

    if "ball" in res:  # the three patterns that bound every set of ball phases
        sim = simulate(spec.system, [Run(_waviness(spec, "ball", phi["ball"], ball_seed, pat), rpm * RPM)
                                     for pat in BALL_PATTERNS], options).results
        runs += len(BALL_PATTERNS)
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
            sim = simulate(spec.system, [Run(_waviness(spec, p, c), rpm * RPM) for c in cand], options).results
            runs += len(cand)
            vals = np.array([with_part(p, r) for r in sim]).reshape(n, len(shifts))
            best_shift = np.argmax(vals, axis=1)
            gain = vals[np.arange(n), best_shift] > value
            if not gain.any():
                continue
            together = phi[p].copy()
            together[gain] += shifts[best_shift[gain]]
            r_together = simulate(spec.system, [Run(_waviness(spec, p, together), rpm * RPM)], options).results[0]
            runs += 1
            v_together = with_part(p, r_together)
            j = int(np.argmax(vals.max(axis=1)))
            if v_together >= float(vals[j].max()):
                phi[p], value, res[p] = together, v_together, r_together
            else:
                phi[p] = phi[p].copy()
                phi[p][j] += shifts[best_shift[j]]
                value, res[p] = float(vals[j].max()), sim[j * len(shifts) + int(best_shift[j])]
            moved = True
        if not moved:
            break
    return {p: np.mod(v, 2 * np.pi) for p, v in phi.items()}, pattern, value, runs
