"""The two maxims of functional tolerancing, measured (issue 10).

A population of synthetic parts whose spectra look like the built-in catalog's processes
(``allocator.shopfloor.population``: Rayleigh amplitudes per band with the catalog value as their 99.73 %
quantile, a log-normal severity per part, chatter near lZ +/- 1 on 30 % of the parts, centreless odd lobes,
uniform phases) is judged three ways against the default Table 1 spec:
- the conventional uniform spec (every order within the uniform cap, and the roundness tolerance);
- the order-resolved spec (``wavetol check``, spec mode);
- functional acceptance (``wavetol check --accept function``);
and the truth for each part is decided by full simulation of its whole profile at every speed of the
verification grid. Printed: accepted, false accepts (accepted, does not work) and false rejects (rejected,
works), with counts; the functional prediction's error against the full model; and the time to judge 1,000
parts in each mode (the phasor build of the spec timed apart, as it is paid once per spec).

Run: ``python benchmarks/bench_acceptance.py [--parts 300] [--seed 0] [--workers 2]``.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor

import numpy as np

import allocator
from allocator.shopfloor.check import FunctionModeChecker
from allocator.shopfloor.function import FunctionModel, simulated_function
from allocator.shopfloor.population import synthetic_parts
from allocator.shopfloor.profiles import harmonic_amplitudes
from allocator.shopfloor.results import summarise
from allocator.shopfloor.spec_mode import SpecChecker


def _truth(args):
    spec_json, parts = args
    from allocator.spec import Spec

    spec = Spec.from_document(json.loads(spec_json))
    return simulated_function(spec, [p.waviness for p in parts])


def uniform_accepts(spec, profiles) -> list[bool]:
    """The conventional spec: every resolved order within the uniform cap, and the roundness tolerance."""
    from allocator.shopfloor.profiles import peak_to_valley

    cap = spec.uniform_equivalent_um
    out = []
    for p in profiles:
        a = harmonic_amplitudes(p, (len(p.angle_deg) - 1) // 2)
        out.append(bool(a[1:].max() <= cap and peak_to_valley(p) <= spec.part("outer").roundness_tolerance_um))
    return out


def table(name, accepted, works):
    n, good = len(works), sum(works)
    fa = sum(a and not w for a, w in zip(accepted, works))
    fr = sum(w and not a for a, w in zip(accepted, works))
    return (f"{name:<31} {sum(accepted):>4} of {n:<4} {fa:>14} {fr:>14} ({100 * fr / max(good, 1):5.1f} % of "
            f"the {good} working)")


def main(n_parts=300, seed=0, workers=2, timing_parts=1000):
    os.environ.setdefault("WAVETOL_CACHE", tempfile.mkdtemp(prefix="wavetol-bench-"))
    spec = allocator.allocate().spec
    z = spec.system.bearing.ball_count
    parts = synthetic_parts(n_parts, z, seed=seed)
    profiles = [p.profile() for p in parts]
    print(f"population: {n_parts} parts (grinding, centreless grinding, honing, superfinishing in turn), "
          f"orders 2-{max(parts[0].orders)}, 1,024 points per profile; spec: default Table 1 "
          f"({len(spec.part('outer').order_numbers)} orders, uniform cap {spec.uniform_equivalent_um:.4f} um)")

    t0 = time.perf_counter()
    model = FunctionModel.for_spec(spec, cache=False)
    t_model = time.perf_counter() - t0
    print(f"phasors of the spec: {FunctionModel.runs_needed(spec)} single-order runs in {t_model:.1f} s "
          "(once per spec, cached)")

    t0 = time.perf_counter()
    chunks = [parts[i::workers * 4] for i in range(workers * 4)]
    doc = spec.to_json()
    with ProcessPoolExecutor(workers) as ex:
        truth_chunks = list(ex.map(_truth, [(doc, c) for c in chunks]))
    truth = [None] * n_parts
    for i, chunk in enumerate(truth_chunks):
        for j, t in enumerate(chunk):
            truth[i + j * workers * 4] = t
    t_truth = time.perf_counter() - t0
    works = [t["works"] for t in truth]
    print(f"truth by full simulation: {n_parts * len(model.speeds_rpm)} whole-profile runs "
          f"({len(model.speeds_rpm)} speeds per part) in {t_truth:.0f} s; {sum(works)} parts work, "
          f"{n_parts - sum(works)} do not")

    spec_checker = SpecChecker(spec, predict=False)
    func_checker = FunctionModeChecker(spec, model=model)
    spec_res = [spec_checker.check(p) for p in profiles]
    func_res = [func_checker.check(p) for p in profiles]
    uni = uniform_accepts(spec, profiles)

    print("")
    print(f"{'acceptance':<31} {'accepted':>12} {'false accepts':>14} {'false rejects':>14}")
    print(table("uniform (roundness-style)", uni, works))
    print(table("order-resolved spec", [r.accepted for r in spec_res], works))
    print(table("functional (--accept function)", [r.accepted for r in func_res], works))
    s = summarise(func_res, works)
    assert s.false_accepts == sum(r.accepted and not w for r, w in zip(func_res, works))

    # prediction error of the functional model against the full model, per requirement: relative to the value,
    # and as a share of the limit (what a decision near the limit depends on), for every part and for the parts
    # near working (every requirement within 1.5 x its limit)
    errs = {"radial": [], "axial": [], "coupling": []}
    for r, t in zip(func_res, truth):
        f = r.function
        near_working = max([t["radial"]["ratio"], t["axial"]["ratio"]] + [c["ratio"] for c in t["coupling"]]) <= 1.5
        for key in ("radial", "axial"):
            errs[key].append((f[key]["value_um"] / t[key]["value"] - 1.0,
                              (f[key]["value_um"] - t[key]["value"]) / t[key]["limit"], near_working))
        byk = {(c["band"], c["line"], c["direction"]): c for c in t["coupling"]}
        for c in f["coupling"]:
            tc = byk.get((c["band"], c["line"], c["direction"]))
            if tc and tc["value"] > 0:
                errs["coupling"].append((c["value_um"] / tc["value"] - 1.0, (c["value_um"] - tc["value"]) /
                                         tc["limit"], near_working))
    print("")
    print("functional prediction against full simulation (worst speed per part):")
    print(f"  {'':<9} {'relative error: median':>22} {'p95':>7} {'max':>7}   {'error / limit: max':>18} "
          f"{'near-working max':>16}")
    for key, e in errs.items():
        rel = np.abs(np.array([x[0] for x in e]))
        lim = np.abs(np.array([x[1] for x in e]))
        near = np.array([x[2] for x in e])
        print(f"  {key:<9} {100 * np.median(rel):>21.3f}% {100 * np.percentile(rel, 95):>6.3f}% "
              f"{100 * rel.max():>6.3f}%   {100 * lim.max():>17.3f}% "
              f"{100 * lim[near].max() if near.any() else float('nan'):>15.3f}%")
    close = [abs(t["radial"]["ratio"] - 1) < 0.05 or abs(t["axial"]["ratio"] - 1) < 0.05 for t in truth]
    print(f"  parts within 5 % of a vibration limit: {sum(close)}; guard band {100 * func_checker.function.guard:g} %")

    # speed: judging 1,000 parts from their profiles (the phasors already built)
    many = [profiles[i % n_parts] for i in range(timing_parts)]
    t0 = time.perf_counter()
    for p in many:
        spec_checker.check(p)
    t_spec = time.perf_counter() - t0
    t0 = time.perf_counter()
    for p in many:
        func_checker.check(p)
    t_func = time.perf_counter() - t0
    print("")
    print(f"judging {timing_parts} profiles: spec mode {t_spec:.2f} s, function mode {t_func:.2f} s "
          f"(ratio {t_func / t_spec:.1f}); function mode with the phasor build: {t_func + t_model:.1f} s")
    return 0


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--parts", type=int, default=300)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--workers", type=int, default=2)
    a = ap.parse_args()
    sys.exit(main(a.parts, a.seed, a.workers))
