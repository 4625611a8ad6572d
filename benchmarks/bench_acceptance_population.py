"""Acceptance by function of inner rings with large orders away from their table, against the whole bearing's
full simulation (issue 41).

Population (default three-part spec of Table 1): ``--rings`` inner rings, two thirds process-like (grinding and
honing spectra, orders 2-60, uniform phases, scaled so that the largest ratio to the table is log-uniform in
0.3-3) and one third "away from the table": a process-like base at 0.3-0.8 of the table plus one or two orders
several times their allowed amplitude (2-30 times, log-uniform), drawn from the ball-pass orders l Z - 1, l Z,
l Z + 1 (l = 1..6) and from the orders whose products with the balls' even orders cross a coupled band over the
speed range.

Truth per ring, two parts:
1. its whole profile at every speed of the verification grid, superposed with the mates at their allowed
   amplitudes (two random phase sets of the outer race and its adversarial phases for the radial and the axial
   RMS, each with the balls' three bounding patterns: ``simulated_part_function``), which holds every line of
   one part at a time;
2. for every line the ring makes with a mate that the checker puts above half its band's limit, a full
   simulation of the whole bearing (ring, outer race at its allowed amplitudes, balls at theirs) at that line's
   worst speed with the balls' orientation that makes the line (each ball's phase of that order turned by
   m 2 pi j / Z, m the index the line asks), its simulated line against the band's limit, and that run's RMS.
A ring works when every requirement holds in both. Records stream to ``--truth`` (JSON lines): a killed run
resumes where it stopped.

Printed: accepted, false accepts and false rejects by spec mode and by function; the truth's margins; judging
time per ring against the checker without the products (side by side in this process).

Run: ``python benchmarks/bench_acceptance_population.py [--rings 200] [--seed 0] [--truth FILE] [--report-only]``
(``--report-only``: the figures for the rings whose truth the file already holds).
"""

from __future__ import annotations

import argparse
import json
import math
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
from allocator.verification.superposition import simulated_part_function
from surrogate.physics.simulate import Run, simulate
from surrogate.physics.system import RPM
from surrogate.physics.waviness import Waviness

PARTS = ("outer", "inner", "ball")
PRODUCT_SHARE = 0.5
"""A product line the checker puts above this share of its band's limit is simulated whole."""


def allowed_of(spec, part):
    table = {o.order: o.max_amplitude_um for o in spec.part(part).orders}
    top = table[max(table)]
    return lambda k: table.get(k, top)


def population(spec, n: int, seed: int, candidates):
    """(Waviness, its large orders) of ``n`` inner rings (see the module docstring)."""
    z = spec.system.bearing.ball_count
    allowed = allowed_of(spec, "inner")
    rng = np.random.default_rng(seed + 7)
    out = []
    for i, p in enumerate(synthetic_parts(n, z, processes=("grinding", "honing"), seed=seed)):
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
        out.append((Waviness(tuple(orders), tuple(a * 1e-6 for a in amps), tuple(phases), "inner"), big))
    return out


def profile_of(w: Waviness, name: str) -> Profile:
    theta = np.arange(2048) * 360.0 / 2048
    return Profile(name, theta, w.height(np.radians(theta)) * 1e6)


def vibration_ok(result) -> bool:
    return all(r["status"] == "PASS" for r in result.rows if r["order"] not in ("contact", "roundness"))


def ball_index(mix, label: str, hz_per_rpm: float) -> int | None:
    """The ball orientation index m that makes the product line ``label`` at ``hz_per_rpm`` (inner k x ball j)."""
    a, b = label.split(" x ")
    if not (a.startswith("inner") and b.startswith("ball")):
        return None
    k, j = int(a.split()[1]), int(b.split()[1])
    for sign in (1, -1):
        nu = -k * mix.inner + sign * j * mix.spin
        for select, shift in ((0, 0.0), (1, mix.cage), (-1, -mix.cage)):
            if abs(abs(nu + shift) - hz_per_rpm) <= 1e-9 * hz_per_rpm:
                return int((-sign * (k + select)) % mix.z)
    return None


def product_truth(spec, w: Waviness, entry, mix, seed: int) -> dict | None:
    """The whole bearing simulated at the product line's worst speed with the orientation that makes it."""
    speed = entry["speed_rpm"]
    first = entry["label"].split(" + ")[0]
    m = ball_index(mix, first, entry["frequency_hz"] / speed)  # None: two races (no orientation to choose)
    z = mix.z
    j = int(first.split(" x ")[1].split()[1]) if m is not None else None
    rng = np.random.default_rng(seed)
    tab = {p: {o.order: o.max_amplitude_um for o in spec.part(p).orders} for p in ("outer", "ball")}
    oo, bo = sorted(tab["outer"]), sorted(tab["ball"])
    wo = Waviness(tuple(oo), tuple(tab["outer"][k] * 1e-6 for k in oo), tuple(rng.uniform(0, 2 * np.pi, len(oo))),
                  "outer")
    rows = tuple(tuple(m * 2 * np.pi * i / z if k == j else rng.uniform(0, 2 * np.pi) for k in bo)
                 for i in range(z))
    wb = Waviness(tuple(bo), tuple(tab["ball"][k] * 1e-6 for k in bo), None, "ball", ball_phases=rows)
    r = simulate(spec.system, [Run(w, speed * RPM, also=(wo, wb))]).results[0]
    f = entry["frequency_hz"]
    got = [ln for ln in r.lines if abs(ln.frequency - f) <= 0.1]
    radial = entry["direction"] == "radial"
    value = max(((ln.radial_major if radial else ln.axial) * 1e6 for ln in got), default=0.0)
    lim = spec.limits
    return {"label": entry["label"], "band": entry["band"], "direction": entry["direction"], "speed_rpm": speed,
            "frequency_hz": f, "m": m, "value_um": value, "predicted_um": entry["value_um"],
            "limit_um": entry["limit_um"], "ratio": value / entry["limit_um"], "converged": bool(r.converged),
            "radial_ratio": r.radial_rms * 1e6 / lim.radial_limit_um,
            "axial_ratio": r.axial_rms * 1e6 / lim.axial_limit_um}


def main(n_rings=200, seed=0, truth_file=None, report_only=False):
    os.environ.setdefault("WAVETOL_CACHE", tempfile.mkdtemp(prefix="wavetol-bench-"))
    t0 = time.perf_counter()
    spec = allocator.allocate(settings=with_overrides(Settings(), parts=PARTS), cross_check=False).spec
    print(f"spec: default three-part Table 1 spec in {time.perf_counter() - t0:.1f} s", flush=True)
    measured = FunctionModeChecker(spec, part="inner")
    fc = measured.function
    budget = fc.products
    z = spec.system.bearing.ball_count
    in_band = sorted({int(budget.lines.source[i, 1]) for b in budget.bands for i in b["lines"]
                      if i < len(budget.linear.hz_per_rpm) and budget.lines.source[i, 2] == 2})
    candidates = sorted({k for l in range(1, 7) for k in (l * z - 1, l * z, l * z + 1)} | set(in_band))
    candidates = [k for k in candidates if 2 <= k <= fc.model.max_order]
    print(f"large orders drawn from {candidates}", flush=True)
    pop = population(spec, n_rings, seed, np.array(candidates))
    profiles = [profile_of(w, f"inner{i:04d}") for i, (w, _) in enumerate(pop)]

    t0 = time.perf_counter()
    results = [measured.check(p) for p in profiles]
    t_measured = time.perf_counter() - t0
    kept = fc.products
    fc.products = None
    t0 = time.perf_counter()
    [measured.check(p) for p in profiles]
    t_without = time.perf_counter() - t0
    fc.products = kept
    spec_results = [SpecChecker(spec, predict=False, part="inner").check(p) for p in profiles]

    done = {}
    if truth_file and os.path.exists(truth_file):
        for line in open(truth_file):
            try:
                rec = json.loads(line)
            except json.JSONDecodeError:
                continue  # a torn last line: computed again
            done[rec["index"]] = rec
    todo = [] if report_only else [i for i in range(n_rings) if i not in done]
    if todo:
        worst = sorted({max(spec.predicted, key=lambda q: q.radial_rms_um).speed_rpm,
                        max(spec.predicted, key=lambda q: q.axial_rms_um).speed_rpm})
        t0 = time.perf_counter()
        adversarial = mate_adversarial_phases(spec, "inner", worst, seed=seed)
        print(f"mates' adversarial phases in {time.perf_counter() - t0:.0f} s", flush=True)
        mix = budget.mixing
        for start in range(0, len(todo), 10):
            chunk = todo[start:start + 10]
            t0 = time.perf_counter()
            sup = simulated_part_function(spec, "inner", [pop[i][0] for i in chunk], seed=seed,
                                          race_phases=adversarial)
            for i, s in zip(chunk, sup):
                products = []
                for e in results[i].function["coupling"]:
                    if " x " in e["label"] and not e.get("mates_alone") and \
                            e["value_um"] > PRODUCT_SHARE * e["limit_um"]:
                        t = product_truth(spec, pop[i][0], e, mix, seed + i)
                        if t is not None:
                            products.append(t)
                ratios = [v["ratio"] for v in s.values() if isinstance(v, dict) and "ratio" in v] + \
                    [p["ratio"] for p in products] + [max(p["radial_ratio"], p["axial_ratio"]) for p in products]
                rec = {"index": i, "big": pop[i][1], "superposed": s, "products": products,
                       "worst_ratio": float(max(ratios)),
                       "works": bool(s["converged"] and max(ratios) <= 1.0)}
                done[i] = rec
                if truth_file:
                    with open(truth_file, "a") as fh:
                        fh.write(json.dumps(rec) + "\n")
            print(f"  truth: {len(done)} of {n_rings} rings ({time.perf_counter() - t0:.0f} s for {len(chunk)})",
                  flush=True)

    idx = sorted(done)
    works = [done[i]["works"] for i in idx]
    func = [vibration_ok(results[i]) for i in idx]
    table = [all(r["status"] == "PASS" for r in spec_results[i].rows if r["order"] != "roundness") for i in idx]
    print(f"\n{len(idx)} rings judged against the truth ({sum(works)} work); "
          f"{sum(1 for i in idx if pop[i][1])} with large orders away from the table")
    print(f"{'acceptance (vibration requirements)':<40} {'accepted':>9} {'false accepts':>14} {'false rejects':>14}")
    for name, acc in (("spec mode (the inner race's table)", table), ("function (measured phases)", func)):
        fa = sum(a and not w for a, w in zip(acc, works))
        fr = sum(w and not a for a, w in zip(acc, works))
        print(f"{name:<40} {sum(acc):>9} {fa:>14} {fr:>9} ({100 * fr / max(sum(works), 1):.1f} %)")
    sims = [p for i in idx for p in done[i]["products"]]
    if sims:
        err = np.array([p["value_um"] / p["predicted_um"] - 1.0 for p in sims if p["predicted_um"] > 0])
        print(f"product lines simulated whole: {len(sims)}; simulated / predicted - 1: median "
              f"{100 * np.median(err):+.1f} %, min {100 * err.min():+.1f} %, max {100 * err.max():+.1f} %")
    margins = sorted(done[i]["worst_ratio"] for i in idx if func[idx.index(i)])
    if margins:
        print(f"accepted rings' worst true ratio: {margins[-1]:.3f} (the truth's largest among them)")
    print(f"\njudging {n_rings} rings: {1e3 * t_measured / n_rings:.1f} ms a ring with the products, "
          f"{1e3 * t_without / n_rings:.1f} ms without (ratio {t_measured / t_without:.2f})")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rings", type=int, default=200)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--truth", default=None, help="the truth's JSON lines file (appended; a rerun resumes)")
    ap.add_argument("--report-only", action="store_true", help="judge against the truth already in --truth")
    a = ap.parse_args()
    main(a.rings, a.seed, a.truth, a.report_only)
