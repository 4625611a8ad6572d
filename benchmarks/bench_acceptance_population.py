"""Acceptance by function of inner rings and ball sets with large orders away from their table, against the
whole bearing's full simulation (issue 41).

Population (default three-part spec of Table 1): ``--parts-count`` inner rings (``--part inner``: grinding and
honing spectra) or ball sets (``--part ball``: superfinishing and lapping spectra, every ball alike, its
orientation free), orders 2-60, uniform phases; two thirds process-like, scaled so that the largest ratio to the
table is log-uniform in 0.3-3, one third "away from the table": a process-like base at 0.3-0.8 of the table plus
one or two orders several times their allowed amplitude (2-30 times, log-uniform), drawn from the ball-pass
orders l Z - 1, l Z, l Z + 1 (l = 1..6; a ball's even orders) and from the orders whose products with a mate's
cross a coupled band over the speed range.

Truth per ring, two parts:
1. its whole profile at every speed of the verification grid, superposed with the mates at their allowed
   amplitudes (two random phase sets of the outer race and its adversarial phases for the radial and the axial
   RMS, each with the balls' three bounding patterns: ``simulated_part_function``; a ball set in each of its
   own three patterns), which holds every line of one part at a time;
2. for every line the ring makes with a mate that the checker puts above half its band's limit, a full
   simulation of the whole bearing (ring, outer race at its allowed amplitudes, balls at theirs) at that line's
   worst speed with the balls' orientation that makes the line (each ball's phase of that order turned by
   m 2 pi j / Z, m the index the line asks), its simulated line against the band's limit, and that run's RMS;
3. where the checker puts an RMS within 0.95-1.05 of its limit, the whole bearing with every part wavy at once
   at that RMS's worst speed, the outer race at its adversarial phases for that RMS and speed, the balls in
   their three patterns (the parts' interaction, which superposition leaves out).
A part works when every requirement holds in all of them. Records stream to ``--truth`` (JSON lines): a killed run
resumes where it stopped.

Printed: accepted, false accepts and false rejects by spec mode and by function; the truth's margins; judging
time per ring against the checker without the products (side by side in this process).

Run: ``python benchmarks/bench_acceptance_population.py [--part inner|ball] [--parts-count 200] [--seed 0]
[--truth FILE] [--report-only]`` (``--report-only``: the figures for the parts whose truth the file holds).
"""

from __future__ import annotations

import argparse
import json
import os
import tempfile
import time

import numpy as np

import allocator
from allocator.settings import Settings, with_overrides
from allocator.shopfloor.check import FunctionModeChecker
from allocator.shopfloor.population import synthetic_parts
from allocator.shopfloor.profiles import Profile
from allocator.shopfloor.spec_mode import SpecChecker
from allocator.verification.phases import mate_adversarial_phases
from allocator.verification.products import simulated_all_at_once_rms, simulated_product_line
from allocator.verification.superposition import simulated_part_function
from surrogate.physics.waviness import Waviness

PARTS = ("outer", "inner", "ball")
PRODUCT_SHARE = 0.5
"""A product line the checker puts above this share of its band's limit is simulated whole."""
NEAR = (0.95, 1.05)
"""An RMS the checker puts (unguarded) within this share of its limit is simulated with every part wavy at once."""


def allowed_of(spec, part):
    table = {o.order: o.max_amplitude_um for o in spec.part(part).orders}
    top = table[max(table)]
    return lambda k: table.get(k, top)


def population(spec, part: str, n: int, seed: int, candidates):
    """(Waviness, its large orders) of ``n`` parts of ``part`` (see the module docstring)."""
    z = spec.system.bearing.ball_count
    allowed = allowed_of(spec, part)
    rng = np.random.default_rng(seed + 7)
    processes = ("grinding", "honing") if part == "inner" else ("superfinishing", "lapping")
    out = []
    for i, p in enumerate(synthetic_parts(n, z, processes=processes, seed=seed)):
        orders, amps, phases = (list(x) for x in (p.orders, p.amplitudes_um, p.phases_rad))
        ratio = max(a / allowed(k) for k, a in zip(orders, amps) if k <= 34)
        away = i % 3 == 2
        target = float(np.exp(rng.uniform(np.log(0.3), np.log(0.8 if away else 3.0))))
        amps = [a * target / ratio for a in amps]
        big = []
        if away:
            for k in rng.choice(candidates, size=int(rng.integers(1, 3)), replace=False):
                k = int(k)
                a = allowed(k) * float(np.exp(rng.uniform(np.log(2.0), np.log(30.0))))
                if k in orders:
                    amps[orders.index(k)] = a
                else:
                    orders.append(k)
                    amps.append(a)
                    phases.append(float(rng.uniform(0.0, 2.0 * np.pi)))
                big.append(k)
        out.append((Waviness(tuple(orders), tuple(a * 1e-6 for a in amps), tuple(phases), part), big))
    return out


def profile_of(w: Waviness, name: str) -> Profile:
    theta = np.arange(2048) * 360.0 / 2048
    return Profile(name, theta, Waviness(w.orders, w.amplitudes, w.phases, "outer").height(np.radians(theta)) * 1e6)


def vibration_ok(result) -> bool:
    return all(r["status"] == "PASS" for r in result.rows if r["order"] not in ("contact", "roundness"))


def superposed(spec, part: str, ws, seed: int, adversarial):
    """The superposed truth (``simulated_part_function``); a ball set in each of its three bounding patterns,
    the worst of them per requirement."""
    if part != "ball":
        return simulated_part_function(spec, part, ws, seed=seed, race_phases=adversarial)
    variants = [Waviness(w.orders, w.amplitudes, None, "ball", ball_pattern=pat)
                for w in ws for pat in ("in_phase", "forward", "backward")]
    got = simulated_part_function(spec, part, variants, seed=seed, race_phases=adversarial)
    out = []
    for i in range(len(ws)):
        three = got[3 * i:3 * i + 3]
        doc = dict(three[0])
        for t in three[1:]:
            for k, v in t.items():
                if isinstance(v, dict) and "ratio" in v and v["ratio"] > doc[k]["ratio"]:
                    doc[k] = v
        doc["converged"] = all(t["converged"] for t in three)
        out.append(doc)
    return out


def main(part="inner", n_parts=200, seed=0, truth_file=None, report_only=False):
    os.environ.setdefault("WAVETOL_CACHE", tempfile.mkdtemp(prefix="wavetol-bench-"))
    t0 = time.perf_counter()
    spec = allocator.allocate(settings=with_overrides(Settings(), parts=PARTS), cross_check=False).spec
    print(f"spec: default three-part Table 1 spec in {time.perf_counter() - t0:.1f} s", flush=True)
    measured = FunctionModeChecker(spec, part=part)
    fc = measured.function
    budget = fc.products
    z = spec.system.bearing.ball_count
    lin = len(budget.linear.hz_per_rpm)
    in_band = sorted({int(budget.lines.source[i, 1]) for b in budget.bands for i in b["lines"] if i < lin})
    top = fc.model.max_order if fc.model is not None else max(spec.part(part).order_numbers)
    if part == "ball":
        candidates = sorted({k for k in range(2, top + 1, 2)} & (set(in_band) | set(range(2, 13, 2))))
    else:
        candidates = [k for k in sorted({k for l in range(1, 7) for k in (l * z - 1, l * z, l * z + 1)}
                                        | set(in_band)) if 2 <= k <= top]
    print(f"large orders drawn from {candidates}", flush=True)
    pop = population(spec, part, n_parts, seed, np.array(candidates))
    profiles = [profile_of(w, f"{part}{i:04d}") for i, (w, _) in enumerate(pop)]

    t0 = time.perf_counter()
    results = [measured.check(p) for p in profiles]
    t_measured = time.perf_counter() - t0
    kept = fc.products
    fc.products = None
    t0 = time.perf_counter()
    [measured.check(p) for p in profiles]
    t_without = time.perf_counter() - t0
    fc.products = kept
    spec_results = [SpecChecker(spec, predict=False, part=part).check(p) for p in profiles]

    done = {}
    if truth_file and os.path.exists(truth_file):
        for line in open(truth_file):
            try:
                rec = json.loads(line)
            except json.JSONDecodeError:
                continue  # a torn last line: computed again
            done[rec["index"]] = rec
    todo = [] if report_only else [i for i in range(n_parts) if i not in done]
    adversarial_at: dict = {}

    def adversarial(speed):
        if speed not in adversarial_at:
            adversarial_at[speed] = mate_adversarial_phases(spec, part, [speed], seed=seed) if part != "outer" \
                else []
        return adversarial_at[speed]

    if todo:
        worst = sorted({max(spec.predicted, key=lambda q: q.radial_rms_um).speed_rpm,
                        max(spec.predicted, key=lambda q: q.axial_rms_um).speed_rpm})
        t0 = time.perf_counter()
        base = [a for s in worst for a in adversarial(s)]
        print(f"mates' adversarial phases in {time.perf_counter() - t0:.0f} s", flush=True)
        mix = budget.mixing
        for start in range(0, len(todo), 10):
            chunk = todo[start:start + 10]
            t0 = time.perf_counter()
            sup = superposed(spec, part, [pop[i][0] for i in chunk], seed, base)
            for i, s in zip(chunk, sup):
                f = results[i].function
                products = []
                for e in f["coupling"]:
                    if " x " in e["label"] and not e.get("mates_alone") and \
                            e["value_um"] > PRODUCT_SHARE * e["limit_um"]:
                        t = simulated_product_line(spec, part, pop[i][0], e, mix, seed + i)
                        if t is not None:
                            products.append(t)
                whole = []
                for key in ("radial", "axial"):  # near the limit: every part wavy at once at the worst speed
                    if NEAR[0] <= f[key]["value_um"] / f[key]["limit_um"] <= NEAR[1]:
                        speed = f[key]["speed_rpm"]
                        sets = [a["outer"] for a in adversarial(speed)]  # (the radial's, then the axial's)
                        pick = sets[0 if key == "radial" else -1:][:1] if sets else [None]
                        whole.append(simulated_all_at_once_rms(spec, part, pop[i][0], speed, pick, seed + i))
                ratios = [v["ratio"] for v in s.values() if isinstance(v, dict) and "ratio" in v] + \
                    [p["ratio"] for p in products] + [max(p["radial_ratio"], p["axial_ratio"]) for p in products] + \
                    [max(x["radial"], x["axial"]) for x in whole]
                rec = {"index": i, "big": pop[i][1], "superposed": s, "products": products, "whole": whole,
                       "worst_ratio": float(max(ratios)),
                       "works": bool(s["converged"] and max(ratios) <= 1.0)}
                done[i] = rec
                if truth_file:
                    with open(truth_file, "a") as fh:
                        fh.write(json.dumps(rec) + "\n")
            print(f"  truth: {len(done)} of {n_parts} ({time.perf_counter() - t0:.0f} s for {len(chunk)})",
                  flush=True)

    idx = sorted(done)
    works = [done[i]["works"] for i in idx]
    func = [vibration_ok(results[i]) for i in idx]
    table = [all(r["status"] == "PASS" for r in spec_results[i].rows if r["order"] != "roundness") for i in idx]
    print(f"\n{len(idx)} {part} parts judged against the truth ({sum(works)} work); "
          f"{sum(1 for i in idx if pop[i][1])} with large orders away from the table")
    print(f"{'acceptance (vibration requirements)':<40} {'accepted':>9} {'false accepts':>14} {'false rejects':>14}")
    for name, acc in ((f"spec mode (the {part} table)", table), ("function", func)):
        fa = sum(a and not w for a, w in zip(acc, works))
        fr = sum(w and not a for a, w in zip(acc, works))
        print(f"{name:<40} {sum(acc):>9} {fa:>14} {fr:>9} ({100 * fr / max(sum(works), 1):.1f} %)")
    for g, gp in ((0.0, 0.0), (0.005, 0.035), (0.01, 0.05), (0.02, 0.07)):  # what the guards cost and buy
        fc.guard, fc.product_guard = g, gp
        acc = [vibration_ok(measured.check(profiles[i])) for i in idx]
        fa = sum(a and not w for a, w in zip(acc, works))
        fr = sum(w and not a for a, w in zip(acc, works))
        print(f"{f'  guards {100 * g:g} % / {100 * gp:g} % (products)':<40} {sum(acc):>9} {fa:>14} {fr:>9} "
              f"({100 * fr / max(sum(works), 1):.1f} %)")
    fc.guard, fc.product_guard = spec.function_guard, spec.product_guard
    rejected_working = sorted(done[i]["worst_ratio"] for i, a, w in zip(idx, func, works) if w and not a)
    if rejected_working:
        print("false rejects' true worst ratio: " + ", ".join(f"{x:.3f}" for x in rejected_working))
    sims = [p for i in idx for p in done[i]["products"]]
    if sims:
        err = np.array([p["value_um"] / p["predicted_um"] - 1.0 for p in sims if p["predicted_um"] > 0])
        print(f"product lines simulated whole: {len(sims)}; simulated / predicted - 1: median "
              f"{100 * np.median(err):+.1f} %, min {100 * err.min():+.1f} %, max {100 * err.max():+.1f} %")
    wholes = [(i, x) for i in idx for x in done[i].get("whole", [])]
    if wholes:
        errs = []
        for i, x in wholes:
            f = results[i].function
            for key in ("radial", "axial"):  # (the RMS the run was made for)
                plain = f[key]["value_um"] / f[key]["limit_um"]
                if f[key]["speed_rpm"] == x["speed_rpm"] and NEAR[0] <= plain <= NEAR[1]:
                    errs.append(plain - max(x[key], done[i]["superposed"][key]["ratio"]))
        e = np.array(errs)
        print(f"near the limit ({len(wholes)} RMS also simulated all at once): (predicted - true) / limit "
              f"median {100 * np.median(e):+.2f} %, min {100 * e.min():+.2f} %, max {100 * e.max():+.2f} %")
    margins = sorted(done[i]["worst_ratio"] for i, a in zip(idx, func) if a)
    if margins:
        print(f"accepted parts' worst true ratio: {margins[-1]:.3f}")
    print(f"\njudging {n_parts} parts: {1e3 * t_measured / n_parts:.1f} ms a part with the products, "
          f"{1e3 * t_without / n_parts:.1f} ms without (ratio {t_measured / t_without:.2f})")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--part", choices=("inner", "ball"), default="inner")
    ap.add_argument("--parts-count", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--truth", default=None, help="the truth's JSON lines file (appended; a rerun resumes)")
    ap.add_argument("--report-only", action="store_true", help="judge against the truth already in --truth")
    a = ap.parse_args()
    main(a.part, a.parts_count, a.seed, a.truth, a.report_only)
