"""Verification of a spec by full simulation (not the surrogate).

1. **Random phases over a dense speed grid.** Profiles that put every order at its allowed amplitude with
   independent uniform random phases are simulated at every speed of the operating range at most
   ``DENSE_STEP_RPM`` apart, plus every speed of the spec (which holds every crossing and band edge). The
   waviness-induced RMS and, wherever a ball-pass line lies inside a coupled band, the line's worst-direction
   amplitude (semi-major axis of its whirl ellipse, radially; its amplitude axially) are compared with the
   limits.
2. **Adversarial phases.** At the speeds where the random samples came closest to each limit, a fast linear model
   (each order simulated alone at phase 0 gives the complex amplitudes of its ball-pass lines; a phase phi_k
   turns them by e^{i phi_k}, docs/model.md section 4.2) is maximised over the phases from many starts; the best
   phases found are then simulated with the full model, which is what is reported.

The spec passes when no simulated value exceeds its limit by more than the surrogate's stated error (its
95th-percentile relative hold-out error). This also checks the combination rule the allocation assumed: the
adversarial search shows how close to the limits phases can really push the allowed spectrum.
"""

from __future__ import annotations

import math

import numpy as np
from scipy.optimize import minimize

from surrogate.physics.simulate import Run, simulate
from surrogate.physics.system import RPM
from surrogate.physics.waviness import Waviness

from ..spec import Spec, as_spec
from .grid import check_samples, coupled_lines, exceedance, line_value, verification_speeds
from .result import Verification
from .whole import verify_whole_bearing

ADVERSARIAL_STARTS = 24
ADVERSARIAL_SPEEDS = 3


def verify(spec: Spec, samples: int = 50, seed: int = 0, progress=None, adversarial: bool = True) -> Verification:
    """Simulate ``samples`` random-phase profiles of the allowed spectrum over the dense speed grid, and search
    the phases adversarially. A whole-bearing spec is verified with every part wavy at once
    (:func:`allocator.verification.whole.verify_whole_bearing`, whose report adds ``parts`` and ``all_at_once``).

    Parameters
    ----------
    spec : Spec
    samples : int
        Random-phase profiles (1 to ``MAX_SAMPLES``).
    seed : int
        Seed of the phases and of the adversarial starts (>= 0).
    progress : callable(n), optional
        Called with the number of runs finished.
    adversarial : bool
        Also run the adversarial phase search.

    Returns
    -------
    Verification
        ``passed``; ``worst`` per requirement (value [um], limit [um], speed [rpm]); ``ratio_to_limit`` over the
        samples; ``coupling`` per coupled (band, line, direction); ``adversarial`` per requirement
        (``ratio_to_limit``, ``speed_rpm``, ``phases_rad``, ``value_um``); contact statistics; for a whole
        bearing ``all_at_once``.
    """
    check_samples(samples, seed)
    spec = as_spec(spec)
    if len(spec.parts) > 1:  # the whole bearing: every part wavy at once
        return verify_whole_bearing(spec, samples=samples, seed=seed, progress=progress, adversarial=adversarial)
    system = spec.system
    orders = spec.part("outer").order_numbers
    amps = [a * 1e-6 for a in spec.part("outer").amplitudes_um]
    speeds = verification_speeds(spec)
    lim = spec.limits
    limits = {"radial": lim.radial_limit_um, "axial": lim.axial_limit_um}
    stated = spec.surrogate.stated_relative_error
    rng = np.random.default_rng(seed)
    phases = rng.uniform(0.0, 2.0 * np.pi, size=(samples, len(orders)))
    runs = [Run(Waviness(tuple(orders), tuple(amps), tuple(ph)), s * RPM) for ph in phases for s in speeds]
    sim = simulate(system, runs, progress=progress)
    res = np.array(sim.results, dtype=object).reshape(samples, len(speeds))
    worst, ratios, passed = {}, {}, True
    per_speed, exceeded = {}, {}
    for key, attr in (("radial", "radial_rms"), ("axial", "axial_rms")):
        vals = np.array([[getattr(r, attr) * 1e6 for r in row] for row in res])
        exceeded[key] = (vals > limits[key]).any(axis=1)
        per_speed[key] = vals.max(axis=0)
        ratios[key] = (vals.max(axis=1) / limits[key]).tolist()
        i, j = np.unravel_index(np.argmax(vals), vals.shape)
        tol = stated.get(attr, 0.0)
        ok = bool(vals.max() <= limits[key] * (1 + tol))
        passed &= ok
        worst[key] = {"value_um": float(vals.max()), "limit_um": limits[key], "speed_rpm": float(speeds[j]),
                      "sample": int(i), "allowed_with_stated_error_um": limits[key] * (1 + tol), "passed": ok}
    coupling_list, worst_sample = _coupling_worst(spec, res, speeds, samples, stated, exceeded)
    passed &= all(c["passed"] for c in coupling_list)
    if coupling_list:
        worst["coupling"] = coupling_list[0]
    loads = np.array([[r.min_ball_load for r in row] for row in res])
    dist = {k: {"min": float(np.min(v)), "median": float(np.median(v)), "p95": float(np.percentile(v, 95)),
                "max": float(np.max(v))} for k, v in ratios.items()}
    out = {"passed": bool(passed), "parts": ("outer",), "samples": samples, "runs": len(runs), "seed": seed,
           "speeds_checked": int(len(speeds)), "worst": worst, "ratio_to_limit": dist, "coupling": coupling_list,
           "predicted_peak_um": {k: spec.peak_predicted(k) for k in ("radial", "axial")},
           "contact_lost_runs": int((loads <= 0).sum()), "min_ball_load_n": float(loads.min()),
           "not_converged_runs": int(sum(not r.converged for r in sim.results))}
    statistical = spec.limits.combination == "statistical"
    if statistical:
        out["exceedance"] = exceedance(exceeded, spec.limits.yield_target)
        out["passed"] = all(e["consistent_with_yield"] for e in out["exceedance"]["limits"].values())
    if adversarial:
        samples_at = {k: (worst[k]["speed_rpm"], phases[worst[k]["sample"]]) for k in ("radial", "axial")}
        if coupling_list:
            c = coupling_list[0]
            samples_at["coupling"] = (c["speed_rpm"], phases[worst_sample[(c["band"], c["line"], c["direction"])]])
        _add_adversarial(out, spec, speeds, per_speed, coupling_list, rng, samples_at, stated, statistical)
    out["coupling"] = tuple(out["coupling"])
    return Verification(**out)


def _add_adversarial(out: dict, spec: Spec, speeds, per_speed, coupling_list, rng, samples_at, stated,
                     statistical: bool) -> None:
    """The adversarial phase search from the worst samples, its verdict per requirement into ``out`` (a
    statistical spec is allowed to exceed for the worst phases: its verdict is the exceedance)."""
    adv, single_runs = adversarial_search(spec, speeds, per_speed, coupling_list, rng, samples_at)
    for key, a in adv.items():
        output = {"radial": "radial_rms", "axial": "axial_rms"}.get(key) or f"l{a['line']}_{a['direction']}"
        a["passed"] = bool(a["ratio_to_limit"] <= 1 + stated.get(output, 0.0))
        if not statistical:
            out["passed"] &= a["passed"]
    out["adversarial"] = adv
    out["runs"] += single_runs + sum(a["runs"] for a in adv.values())


def _coupling_worst(spec: Spec, res, speeds, samples: int, stated: dict, exceeded: dict):
    """(every coupled (band, line, direction) at its worst over the samples, worst first; the sample of each):
    the simulated line against its limit and the spec's own prediction of it. ``exceeded`` gains each line's
    per-sample exceedance."""
    coupling, worst_sample = {}, {}
    for i, l, d, source, limit in coupled_lines(spec, speeds, spec.bpfo_per_rpm):
        vals = np.array([line_value(row[i], l, d) for row in res])
        key = (source, l, d)
        name = f"coupling {source} l{l} {d}"
        exceeded[name] = exceeded.get(name, np.zeros(samples, dtype=bool)) | (vals > limit)
        tol = stated.get(f"l{l}_{d}", 0.0)
        if key not in coupling or vals.max() > coupling[key]["value_um"]:
            coupling[key] = {"band": source, "line": l, "direction": d, "value_um": float(vals.max()),
                             "limit_um": limit, "speed_rpm": float(speeds[i]),
                             "passed": bool(vals.max() <= limit * (1 + tol))}
            worst_sample[key] = int(np.argmax(vals))
    for (source, l, d), entry in coupling.items():  # the spec's own prediction of the same line
        own = [c for c in spec.coupling_lines if (c.band, c.line, c.direction) == (source, l, d)]
        top = max(own, key=lambda c: c.line_um, default=None)
        entry["constraint"] = top.constraint if top else None
        entry["predicted_um"] = top.line_um if top else None
    coupling_list = sorted(coupling.values(), key=lambda c: -c["value_um"] / c["limit_um"])
    return coupling_list, worst_sample


# ------------------------------------------------------------------------------------- adversarial phases
def _phasors(spec: Spec, rpm: float) -> np.ndarray:
    """Complex amplitudes (orders, lines, 3) [um] of each order alone at phase 0 at ``rpm``."""
    orders, amps = spec.part("outer").order_numbers, spec.part("outer").amplitudes_um
    sim = simulate(spec.system, [Run(Waviness.single(k, a * 1e-6), rpm * RPM) for k, a in zip(orders, amps)])
    return np.array([[ln.phasor for ln in r.ball_pass_lines] for r in sim.results]) * 1e6


def _objective(p: np.ndarray, what: tuple):
    """-(value) and its gradient over the phases for the linear model of phasors p (orders, lines, 3)."""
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


def _maximise(p: np.ndarray, what: tuple, rng, starts: int = ADVERSARIAL_STARTS) -> tuple[np.ndarray, float]:
    f = _objective(p, what)
    best_phi, best = None, -math.inf
    for _ in range(starts):
        r = minimize(f, rng.uniform(0, 2 * np.pi, p.shape[0]), jac=True, method="L-BFGS-B")
        if -r.fun > best:
            best, best_phi = -r.fun, np.mod(r.x, 2 * np.pi)
    value = math.sqrt(best) if what[0] in ("radial", "axial") else best
    return best_phi, value


def _value(result, what: tuple) -> float:
    """The requirement's simulated value [um]."""
    if what[0] == "radial":
        return result.radial_rms * 1e6
    if what[0] == "axial":
        return result.axial_rms * 1e6
    return line_value(result, what[1], what[2])


def _simulate_phases(spec: Spec, rpm: float, phase_sets) -> list:
    amps = tuple(a * 1e-6 for a in spec.part("outer").amplitudes_um)
    runs = [Run(Waviness(tuple(spec.part("outer").order_numbers), amps, tuple(float(x) for x in ph)), rpm * RPM)
            for ph in phase_sets]
    return simulate(spec.system, runs).results


def _ascend(spec: Spec, rpm: float, what: tuple, phi: np.ndarray, value: float, sweeps: int, trials: int):
    """Coordinate ascent on the full model: every order tried at ``trials`` phase shifts (one batch per sweep),
    all improving moves taken together when that helps, else the single best one. Returns (phi, value, runs)."""
    n = len(phi)
    shifts = 2 * np.pi * np.arange(1, trials) / trials
    runs = 0
    for _ in range(sweeps):
        cand = np.repeat(phi[None, :], n * len(shifts), axis=0)
        for j in range(n):
            cand[j * len(shifts):(j + 1) * len(shifts), j] += shifts
        vals = np.array([_value(r, what) for r in _simulate_phases(spec, rpm, cand)]).reshape(n, len(shifts))
        runs += cand.shape[0]
        best_shift = np.argmax(vals, axis=1)
        gain = vals[np.arange(n), best_shift] > value
        if not gain.any():
            break
        together = phi.copy()
        together[gain] += shifts[best_shift[gain]]
        v_together = _value(_simulate_phases(spec, rpm, [together])[0], what)
        runs += 1
        j = int(np.argmax(vals.max(axis=1)))
        v_single = float(vals[j].max())
        if v_together >= v_single:
            phi, value = together, v_together
        else:
            phi = phi.copy()
            phi[j] += shifts[best_shift[j]]
            value = v_single
    return np.mod(phi, 2 * np.pi), value, runs


def adversarial_search(spec: Spec, speeds: np.ndarray, per_speed: dict, coupling: list, rng,
                       worst_samples: dict | None = None, sweeps: int = 2,
                       trials: int = 6) -> tuple[dict, int]:
    """Worst phases found per requirement, confirmed by full simulation.

    At the speeds where random phases came closest to each limit, a fast linear model of the ball-pass lines is
    maximised from ``ADVERSARIAL_STARTS`` random starts; the best of its optimum and the worst random sample
    then climbs on the full model (coordinate ascent, ``sweeps`` batches of every order at ``trials`` phases),
    which sees what the linear model does not (intermodulation, the Hertz second-order lines).

    Returns (per requirement: value [um], ratio to the limit, speed [rpm], phases [rad], the fast model's value
    [um] and the full-model ``runs`` spent; the number of single-order runs that built the fast model).
    """
    lim = spec.limits
    worst_samples = worst_samples or {}
    targets = []
    for key, limit in (("radial", lim.radial_limit_um), ("axial", lim.axial_limit_um)):
        top = np.argsort(per_speed[key])[::-1][:ADVERSARIAL_SPEEDS]
        targets.append((key, (key,), [float(speeds[i]) for i in top], limit))
    if coupling:
        c = coupling[0]
        targets.append(("coupling", ("coupling", c["line"], c["direction"]), [c["speed_rpm"]], c["limit_um"]))
    phasors: dict[float, np.ndarray] = {}
    out = {}
    for key, what, rpms, limit in targets:
        candidates = []
        for rpm in rpms:
            if rpm not in phasors:
                phasors[rpm] = _phasors(spec, rpm)
            phi, fast = _maximise(phasors[rpm], what, rng)
            candidates.append((fast, rpm, phi))
        if key in worst_samples:
            rpm, phi = worst_samples[key]
            candidates.append((math.nan, rpm, np.asarray(phi)))
        results = [_simulate_phases(spec, rpm, [phi])[0] for _, rpm, phi in candidates]
        values = [_value(r, what) for r in results]
        j = int(np.nanargmax(values))
        fast, rpm, phi = candidates[j]
        phi, value, runs = _ascend(spec, rpm, what, phi, values[j], sweeps, trials)
        entry = {"ratio_to_limit": float(value / limit), "value_um": float(value), "limit_um": limit,
                 "speed_rpm": rpm, "phases_rad": [float(x) for x in phi],
                 "fast_model_um": None if math.isnan(fast) else float(fast), "runs": len(candidates) + runs}
        if key == "coupling":
            entry.update(line=what[1], direction=what[2])
        out[key] = entry
    return out, len(spec.part("outer").order_numbers) * len(phasors)
