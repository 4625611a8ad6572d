"""Verification of a spec by full simulation (not the surrogate), for any set of parts (docs/model.md
section 7.2).

1. **Random phases, every part, the dense speed grid.** Each part's allowed spectrum with independent uniform
   random phases (per ball for the balls) is simulated alone at every speed of
   :func:`~allocator.verification.grid.verification_speeds` (the operating range at most 25 rpm apart, every
   crossing and band edge); sample s of the bearing is sample s of every part, superposed
   (:class:`~allocator.verification.superposition.Combined`: exact for one part). The waviness-induced RMS and,
   inside every coupled band, the largest line (semi-major axis of its whirl ellipse radially, its amplitude
   axially) are compared with the limits.
2. **Adversarial phases** per requirement (:mod:`allocator.verification.phases`): from the worst random sample
   and the outer race's linear-model optimum, coordinate ascent on the full model over every race order's
   phase and the balls' bounding patterns.
3. **All parts wavy at once.** The worst random sample and the adversarial phases of every requirement are
   simulated with every part wavy in the same run (the outer race with the high orders allocated for a test
   rig too: each alone on its line, their phases do not change an RMS) (a transient when there are several: their lines are not
   harmonics of one period; for one part it is the part's own run). These runs are the verdict's last word; the
   report gives the superposition's error against them (``interaction``: 0 for one part).

The spec passes when no simulated value exceeds its limit by more than the surrogates' stated error (the 95th
percentile relative hold-out error), and, with a test rig's bands, when the rig passes too
(:func:`~allocator.verification.rig.verify_rig`). A statistical spec (``limits.combination = "statistical"``) may exceed a
limit for a share of the phases: its verdict is the exceedance (:func:`~allocator.verification.grid.exceedance`)
per requirement over the random samples (superposed, or all at once for the worst sample); the adversarial
phases are reported, not decisive.
"""

from __future__ import annotations

import numpy as np

from surrogate.physics.simulate import BALL_PASS_HARMONICS, Options, Run
from surrogate.physics.system import RPM

from ..allocation.autobuild import has_load_zone
from ..spec import Spec, as_spec
from .grid import check_samples, exceedance, verification_speeds
from .phases import ADVERSARIAL_SPEEDS, RunMemo, ascend, linear_target, maximise, outer_phasors
from .result import Verification
from .rig import verify_rig
from .superposition import (Combined, all_at_once_value, part_waviness, requirements, stated_errors,
                            with_high_orders)


def verify(spec: Spec, samples: int = 50, seed: int = 0, progress=None, adversarial: bool = True,
           sweeps: int = 2, trials: int = 6, options: Options | None = None) -> Verification:
    """Verify a spec by full simulation (see the module docstring).

    Parameters
    ----------
    spec : Spec or path
    samples : int
        Random-phase samples (1 to ``MAX_SAMPLES``), each with every part wavy.
    seed : int
        Seed of the phases and of the adversarial starts (>= 0).
    progress : callable(n), optional
        Called with the number of runs finished.
    adversarial : bool
        Also search the phases adversarially.
    sweeps, trials : int
        The coordinate ascent's sweeps and phase shifts per order.
    options : surrogate.physics.simulate.Options, optional
        The simulator's (its window).

    Returns
    -------
    Verification
        ``passed``; per requirement (``radial``, ``axial``, ``coupling <band> <direction>``) its ``worst`` over
        the samples, ``ratio_to_limit`` distribution, ``adversarial`` phases and their value; ``coupling`` (every
        coupled band at its worst, with the spec's own prediction); ``all_at_once`` and ``interaction``; contact
        statistics; ``exceedance`` for a statistical spec.
    """
    check_samples(samples, seed)
    spec = as_spec(spec)
    parts = list(spec.parts)
    lim = spec.limits
    speeds = verification_speeds(spec)
    rng = np.random.default_rng(seed)
    phases = {p: rng.uniform(0.0, 2.0 * np.pi, (samples, len(spec.part(p).orders))) for p in parts}
    ball_seeds = rng.integers(0, 2 ** 31 - 1, samples)
    memo = RunMemo(spec.system, options, progress, spec.settings.shaft)
    results = {p: np.array(memo(Run(part_waviness(spec, p, phases[p][s], int(ball_seeds[s])), float(rpm) * RPM)
                                for s in range(samples) for rpm in speeds), dtype=object).reshape(samples, -1)
               for p in parts}
    combined = [[Combined(results[p][s, j] for p in parts) for j in range(len(speeds))] for s in range(samples)]
    statistical = lim.combination == "statistical"
    stated = stated_errors(spec)
    worst, ratios, passed, targets, exceeded = _sample_worst(requirements(spec), combined, speeds, stated)
    at_once, adv = [], {}
    for key, what, limit, tol, s, j in targets:
        rpm = float(speeds[j])
        start = {p: phases[p][s] for p in parts}
        at_once.append((key, "worst sample", what, limit, tol, rpm, start, int(ball_seeds[s]), None,
                        combined[s][j].value(what)))
        if adversarial:
            before = memo.simulated
            rpm, start, start_results, fast = _start(spec, memo, what, s, j, speeds, phases, results, combined,
                                                     int(ball_seeds[s]), rng)
            phi, pattern, value = ascend(spec, memo, rpm, what, start, start_results, int(ball_seeds[s]), sweeps,
                                         trials)
            adv[key] = {"ratio_to_limit": float(value / limit), "value_um": float(value), "limit_um": limit,
                        "speed_rpm": rpm, "phases_rad": {p: [float(x) for x in phi[p]] for p in phi},
                        "ball_pattern": pattern, "fast_model_um": fast, "runs": memo.simulated - before}
            at_once.append((key, "adversarial", what, limit, tol, rpm, phi, int(ball_seeds[s]), pattern, value))
    confirmed, whole = _confirm(spec, memo, at_once, adv, worst, exceeded, statistical)
    passed &= all(c["passed"] for c, (_, kind, *_) in zip(confirmed, at_once)
                  if not (statistical and kind == "adversarial"))
    interaction = [abs(c["interaction"]) for c in confirmed if c["interaction"] is not None]
    extra = {}
    if statistical:  # a statistical spec may exceed for a share of the phases: the exceedance decides
        extra["exceedance"] = exceedance(exceeded, lim.yield_target)
        passed = all(e["consistent_with_yield"] for e in extra["exceedance"]["limits"].values())
    if spec.test_rig is not None:  # the rig's bands, by full simulation of the whole outer race on the rig
        extra["test_rig"] = verify_rig(spec, seed=seed)
        passed &= extra["test_rig"]["passed"]
    every = list({id(r): r for r in [*(r for p in parts for r in results[p].ravel()), *whole]}.values())
    return Verification(**extra, **_run_counts(every), load_zone=has_load_zone(spec.system), passed=bool(passed),
                        parts=tuple(parts), samples=samples, runs=memo.simulated, seed=seed, speeds_checked=int(len(speeds)), worst=worst, ratio_to_limit=_distribution(ratios),
                        adversarial=adv, coupling=tuple(_coupling_report(spec, worst)),
                        predicted_peak_um={k: spec.peak_predicted(k) for k in ("radial", "axial")},
                        all_at_once=tuple(confirmed),
                        interaction={"max_abs": max(interaction, default=0.0),
                                     "meaning": "all-at-once value / superposed value - 1, over the confirmation "
                                                "runs"})


def _run_counts(every) -> dict:
    """Contact and convergence over every run of a verification."""
    return {"contact_lost_runs": int(sum(r.min_ball_load <= 0 or r.contact_lost for r in every)),
            "min_ball_load_n": float(min(r.min_ball_load for r in every)),
            "not_converged_runs": int(sum(not r.converged for r in every))}


def _confirm(spec: Spec, memo: RunMemo, at_once: list, adv: dict, worst: dict, exceeded: dict, statistical: bool):
    """(a record per confirmation run, the runs' results): the worst sample and the adversarial phases of every
    requirement with every part wavy at once (step 3); ``adv`` gains each adversarial run's value and verdict, and
    a statistical spec's ``exceeded`` the worst samples the superposition missed."""
    parts = list(spec.parts)
    whole_runs = []
    for _, _, _, _, _, rpm, phi, ball_seed, pattern, _ in at_once:
        ws = [with_high_orders(spec, part_waviness(spec, p, phi[p], ball_seed, pattern)) for p in parts]
        whole_runs.append(Run(ws[0], rpm * RPM, tuple(ws[1:])))
    whole = memo(whole_runs)
    confirmed = []
    for (key, kind, what, limit, tol, rpm, _, _, pattern, superposed), r in zip(at_once, whole):
        value = all_at_once_value(r, what)
        ok = bool(value <= limit * (1 + tol))
        if statistical and kind == "worst sample" and not ok:
            exceeded[key][worst[key]["sample"]] = True  # the superposition missed what the parts do together
        confirmed.append({"requirement": key, "phases": kind, "speed_rpm": rpm, "value_um": value,
                          "superposed_um": superposed, "limit_um": limit, "ratio_to_limit": value / limit,
                          "interaction": (value / superposed - 1.0) if superposed > 0 else None,
                          "ball_pattern": pattern, "converged": bool(r.converged), "passed": ok})
        if kind == "adversarial":
            adv[key]["all_at_once_um"] = value
            adv[key]["passed"] = ok
    return confirmed, whole


def _distribution(ratios: dict) -> dict:
    """Per requirement the distribution of value / limit over the samples."""
    return {k: {"min": float(np.min(v)), "median": float(np.median(v)), "p95": float(np.percentile(v, 95)),
                "max": float(np.max(v))} for k, v in ratios.items()}


def _sample_worst(checked, combined, speeds, stated: dict):
    """(worst per requirement, value / limit per sample, passed, the worst sample and speed of each, the samples
    exceeding each) over the random samples superposed."""
    worst, ratios, passed, targets, exceeded = {}, {}, True, [], {}
    for key, what, limit, output in checked:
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


def _start(spec: Spec, memo: RunMemo, what: tuple, s: int, j: int, speeds, phases, results, combined,
           ball_seed: int, rng):
    """(speed, phases per part, their results, the linear model's value or None) the ascent starts from: the
    worst random sample, or the outer race's linear optimum (the other parts as in that sample) at one of the
    speeds where the samples came closest, whichever the full model finds higher."""
    parts = list(results)
    best = (combined[s][j].value(what), float(speeds[j]), {p: phases[p][s] for p in parts},
            {p: results[p][s, j] for p in parts}, None)
    if what[0] in ("radial", "axial"):
        per_speed = np.array([[c.value(what) for c in row] for row in combined]).max(axis=0)
        tried = [int(i) for i in np.argsort(per_speed)[::-1][:ADVERSARIAL_SPEEDS]]
    else:
        tried = [j]
    lines = min(spec.settings.coupling.lines, BALL_PASS_HARMONICS)
    for i in tried:
        rpm = float(speeds[i])
        target = linear_target(spec, what, rpm, lines)
        if target is None:
            continue
        phi, fast = maximise(outer_phasors(spec, rpm, memo), target, rng)
        start = {p: phases[p][s] for p in parts}
        start["outer"] = phi
        res = {p: results[p][s, i] for p in parts}
        res["outer"] = memo([Run(part_waviness(spec, "outer", phi, ball_seed), rpm * RPM)])[0]
        value = Combined(res.values()).value(what)
        if value > best[0]:
            best = (value, rpm, start, res, float(fast))
    _, rpm, start, res, fast = best
    return rpm, start, res, fast


def _coupling_report(spec: Spec, worst: dict) -> list[dict]:
    """Every coupled band and direction at its worst over the samples, worst first, with the spec's own
    prediction of its largest line there (``predicted_um``, ``constraint``)."""
    out = []
    for b in spec.forbidden_frequencies:
        for d in b.directions:
            key = f"coupling {b.source.removeprefix('coupling.')} {d}"
            if key not in worst:
                continue
            w = worst[key]
            own = [c for c in spec.coupling_lines if c.band == b.source and c.direction == d]
            top = max(own, key=lambda c: c.line_um, default=None)
            out.append({"band": b.source, "direction": d, "value_um": w["value_um"], "limit_um": w["limit_um"],
                        "speed_rpm": w["speed_rpm"], "passed": w["passed"],
                        "constraint": top.constraint if top else None, "predicted_um": top.line_um if top else None})
    return sorted(out, key=lambda c: -c["value_um"] / c["limit_um"])


__all__ = ["verify"]
