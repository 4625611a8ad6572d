"""Profiles whose angles an export rounded (360/1024 written as 0.3516), against the same profiles with exact
angles, side by side (issue 29): read and judged in function mode, the phasor build timed apart.

Before an even grid written rounded was read as an uneven one (least squares over ~300 columns): 1,000 such
profiles took 106 s in function mode. Prints the times, their ratio and whether the verdicts agree.

Run: ``python benchmarks/bench_rounded_angles.py [--parts 1000] [--decimals 4]``.
"""

from __future__ import annotations

import argparse
import os
import tempfile
import time
from pathlib import Path

import numpy as np


def main(n_parts: int = 1000, decimals: int = 4) -> None:
    os.environ.setdefault("WAVETOL_CACHE", tempfile.mkdtemp(prefix="wavetol-bench-"))
    import allocator
    from allocator.shopfloor.check import FunctionModeChecker
    from allocator.shopfloor.phasors import FunctionModel
    from allocator.shopfloor.population import synthetic_parts
    from allocator.shopfloor.profiles import read_profile

    spec = allocator.allocate(cross_check=False).spec
    d = Path(tempfile.mkdtemp(prefix="wavetol-rounded-"))
    th = np.arange(1024) * 360.0 / 1024
    sets = {"exact angles": [], f"{decimals}-decimal angles": []}
    for i, p in enumerate(synthetic_parts(n_parts, spec.system.bearing.ball_count, seed=1)):
        r = p.waviness.height(np.radians(th)) * 1e6
        for (name, files), fmt in zip(sets.items(), ("{!r}", f"{{:.{decimals}f}}")):
            f = d / f"{name[:5]}{i}.csv"
            f.write_text("angle_deg,deviation_um\n" + "".join(f"{fmt.format(float(a))},{float(v)!r}\n"
                                                              for a, v in zip(th, r)))
            files.append(f)
    t0 = time.perf_counter()
    model = FunctionModel.for_spec(spec, cache=False)
    checker = FunctionModeChecker(spec, model=model)
    build = time.perf_counter() - t0
    print(f"phasors of the spec: {build:.1f} s (once per spec)")
    seconds, verdicts = {}, {}
    for name, files in sets.items():
        t0 = time.perf_counter()
        profiles = [read_profile(f) for f in files]
        verdicts[name] = [checker.check(p).accepted for p in profiles]
        seconds[name] = time.perf_counter() - t0
        print(f"{name:<20} {n_parts} profiles read and judged in {seconds[name]:.2f} s "
              f"({sum(p.uniform for p in profiles)} read as the even grid); with the phasors "
              f"{seconds[name] + build:.1f} s")
    a, b = seconds.values()
    print(f"ratio rounded / exact: {b / a:.2f}; verdicts agree on {sum(x == y for x, y in zip(*verdicts.values()))} "
          f"of {n_parts}")


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--parts", type=int, default=1000)
    ap.add_argument("--decimals", type=int, default=4)
    a = ap.parse_args()
    main(a.parts, a.decimals)
