"""Part acceptance speed (issue 5): 1,000 profiles of 3,600 points checked against the default spec.

Target <= 10 s, reading the files included. Baseline beside it: the least-squares harmonic fit (what a
non-uniform profile needs) on the same profiles, to show what the FFT path saves.
Run: ``python benchmarks/bench_check.py``.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

import numpy as np

import allocator
from allocator.shopfloor.profiles import Profile, harmonic_amplitudes, read_profile
from allocator.shopfloor.results import summarise
from allocator.shopfloor.spec_mode import SpecChecker


def main(n=1000, points=3600):
    spec = allocator.allocate().spec
    th = np.linspace(0.0, 360.0, points, endpoint=False)
    rng = np.random.default_rng(0)
    with tempfile.TemporaryDirectory() as tmp:
        files = []
        for i in range(n):
            r = sum(rng.uniform(0, 0.004) * np.sin(k * np.radians(th) + rng.uniform(0, 6.3)) for k in range(2, 35))
            p = Path(tmp) / f"part{i:04d}.csv"
            p.write_text("angle_deg,deviation_um\n" + "\n".join(f"{a:.2f},{b:.6f}" for a, b in zip(th, r)))
            files.append(p)
        checker = SpecChecker(spec)
        t0 = time.perf_counter()
        results = [checker.check(read_profile(f)) for f in files]
        t_check = time.perf_counter() - t0
    s = summarise(results)
    profs = [Profile(f"p{i}", th, np.sin(np.radians(th))) for i in range(50)]
    t0 = time.perf_counter()
    for p in profs:
        harmonic_amplitudes(p, 34)
    t_fft = (time.perf_counter() - t0) / 50
    t0 = time.perf_counter()
    for p in profs:
        harmonic_amplitudes(Profile(p.name, p.angle_deg + 1e-3 * np.arange(points) / points, p.deviation_um), 34)
    t_lsq = (time.perf_counter() - t0) / 50
    print(f"bench_check: {n} profiles x {points} points against the default spec (reading included)")
    print(f"  {t_check:.2f} s ({t_check / n * 1e3:.2f} ms/part; target <= 10 s); yield {100 * s['yield']:.1f} %")
    print(f"  harmonics per profile: FFT {t_fft * 1e3:.2f} ms, least squares (non-uniform) {t_lsq * 1e3:.2f} ms "
          f"({t_lsq / t_fft:.0f}x)")


if __name__ == "__main__":
    main()
