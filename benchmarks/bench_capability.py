"""Capability studies from measured parts (issue 29 item 2): are the stated intervals right, and does a learned
catalog of the right shape make the order-resolved spec cheaper?

1. Coverage: ``--batches`` batches of ``--parts`` synthetic parts (1,024-point profiles) drawn from known
   per-order Rayleigh scales (a form-heavy shape with odd lobes and a chatter order); each order's 99.73 %
   quantile against its stated interval. The interval is exact for Rayleigh parts, so the share covered should
   be the confidence (95 %) within its binomial spread, printed beside it.
2. Routes: two processes learned from synthetic batches of 30 parts, a form-heavy one (cost 1.0, 0.05 um at
   2-4 UPR, 0.0035 um above) and a flat precision one (cost 2.0, 0.0035 um everywhere), written with
   ``wavetol capability`` into a catalog; ``allocate --process auto`` with it: which route the order-resolved spec
   and the uniform spec need, and their costs per good part. Then the same table with the built-in catalog.

Run: ``python benchmarks/bench_capability.py [--batches 20] [--parts 30] [--seed 0]``.
"""

from __future__ import annotations

import argparse
import math
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from allocator.shopfloor.capability import DEFAULT_CONFIDENCE, capability_study
from allocator.shopfloor.profiles import Profile

Q = 0.9973
Z_Q = math.sqrt(-2.0 * math.log(1.0 - Q))
WAVETOL = [sys.executable, "-c", "import sys; from allocator.cli import main; sys.exit(main(sys.argv[1:]))"]


def batch(rng, quantiles_um: np.ndarray, n: int, points: int = 1024) -> list[Profile]:
    """``n`` parts whose order k (2..) has a Rayleigh amplitude with 99.73 % quantile ``quantiles_um[k - 2]``."""
    ks = np.arange(2, len(quantiles_um) + 2)
    th = np.radians(np.arange(points) * 360.0 / points)
    out = []
    for i in range(n):
        a = quantiles_um / Z_Q * rng.rayleigh(1.0, ks.size)
        ph = rng.uniform(0.0, 2.0 * np.pi, ks.size)
        out.append(Profile(f"p{i:03d}", np.degrees(th), np.sin(np.outer(th, ks) + ph) @ a))
    return out


def shape(kind: str, max_order: int = 50) -> np.ndarray:
    ks = np.arange(2, max_order + 1)
    if kind == "form-heavy":
        return np.where(ks <= 4, 0.05, 0.0035)
    if kind == "precision":
        return np.full(ks.size, 0.0035)
    q = np.where(ks <= 4, 0.05, np.where(ks <= 15, 0.004, 0.0015))  # the coverage shape
    q[[1, 3, 5]] = 0.02  # odd lobes 3, 5, 7
    q[20] = 0.012  # chatter at 22
    return q


def coverage(batches: int, parts: int, seed: int) -> None:
    """Each order's quantile against its stated interval, at the default confidence and at 95 % (calibration)."""
    rng = np.random.default_rng(seed)
    truth = shape("coverage")
    levels = (DEFAULT_CONFIDENCE, 0.95)
    hits = dict.fromkeys(levels, 0)
    total = 0
    found = {"odd": 0, "chatter": 0}
    t0 = time.perf_counter()
    for _ in range(batches):
        profiles = batch(rng, truth, parts)
        for level in levels:
            s = capability_study(profiles, "study", 1.0, Q, confidence=level)
            hits[level] += sum(o.interval_um[0] <= q <= o.interval_um[1] for o, q in zip(s.orders, truth))
        total += len(s.orders)
        found["odd"] += s.odd_lobes is not None and set(s.odd_lobes[0]) == {3, 5, 7}
        found["chatter"] += s.chatter_orders == [22]
    print(f"coverage: {batches} batches of {parts} parts, {total} order quantiles:")
    for level in levels:
        spread = math.sqrt(level * (1 - level) / total)
        tag = " (the default)" if level == DEFAULT_CONFIDENCE else ""
        print(f"  {hits[level]} within their {100 * level:g} % interval{tag}: {100 * hits[level] / total:.1f} % "
              f"(a calibrated interval gives {100 * level:g} +/- {100 * spread:.1f} %)")
    print(f"  odd lobes 3, 5, 7 found in {found['odd']} of {batches} batches, chatter at 22 alone in "
          f"{found['chatter']} of {batches}; {1e3 * (time.perf_counter() - t0) / batches / len(levels):.0f} ms a study")


def routes(seed: int, parts: int) -> None:
    rng = np.random.default_rng(seed + 1)
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp)
        catalog = d / "learned.toml"
        for i, (kind, cost) in enumerate((("form-heavy", 1.0), ("precision", 2.0))):
            folder = d / kind
            folder.mkdir()
            for p in batch(rng, shape(kind), parts):
                np.savetxt(folder / f"{p.name}.csv", np.c_[p.angle_deg, p.deviation_um], delimiter=",",
                           header="angle_deg,deviation_um", comments="")
            cmd = ["capability", str(folder), "--name", kind, "--relative-cost", str(cost), "--out", str(catalog)]
            subprocess.run(WAVETOL + cmd + (["--append"] if i else []), check=True, capture_output=True)
        for label, cat in (("learned catalog (form-heavy 1.0, precision 2.0)", catalog), ("built-in catalog", None)):
            out = d / ("o_learned" if cat else "o_builtin")
            cmd = ["allocate", "--process", "auto", "--out", str(out), "--no-plots", "--json"]
            if cat:
                cmd += ["--catalog", str(cat)]
            res = subprocess.run(WAVETOL + cmd, capture_output=True, text=True)
            if res.returncode != 0:
                print(f"{label}: allocate failed: {res.stderr.strip()[:300]}")
                continue
            import json

            doc = json.loads((out / "spec.json").read_text())
            proc = doc.get("process") or {}
            uni = proc.get("uniform") or {}
            print(f"\n{label}:")
            print(f"  order-resolved spec: route {proc.get('route')}, cost per good part "
                  f"{proc.get('cost_per_good_part')}")
            print(f"  uniform spec:        route {uni.get('route')}, cost per good part {uni.get('cost_per_good_part')}")
            for r in proc.get("routes", [])[:12]:
                print(f"    {str(r.get('route')):<40} {r.get('cost_per_good_part')}  {r.get('reason', '')}"[:150])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--batches", type=int, default=20)
    ap.add_argument("--parts", type=int, default=30)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--no-routes", action="store_true")
    a = ap.parse_args()
    coverage(a.batches, a.parts, a.seed)
    if not a.no_routes:
        routes(a.seed, a.parts)


if __name__ == "__main__":
    main()
