"""A new bearing in seconds (issue 13, item 1), against one solve_ivp run of the same model side by side.

The workload: the 10-ball variant of Table 1 (same rings, 6.5 mm balls), which has no built-in surrogate.
1. Baseline: one ``solve_ivp`` run (RK45, rtol 1e-8; benchmarks/_baseline.py) of that bearing, order 11 (Z + 1),
   0.1 um, 5000 rpm, timed in this process.
2. ``wavetol allocate --config ten_balls.toml`` with an empty cache, in a fresh process (imports, campaign,
   training, allocation, plots): target <= 4 x the baseline.
3. The same allocation on the full-resolution surrogate (the last of allocator.allocation.autobuild.GRID_LEVELS, the
   built-in surrogate's 9 amplitudes x 125 rpm), built in this process: the fast spec must equal it within
   1 % per order; its build time is printed beside the fast one.
4. ``wavetol sweep --param ball_count --values 6:12:7`` with an empty cache, in a fresh process: target
   <= 120 s.

Run: ``python benchmarks/bench_new_bearing.py [--skip-sweep]``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from _baseline import baseline_rms

from allocator import allocate
from allocator.allocation.autobuild import build_grids, surrogate_for_system
from allocator.settings import Settings, with_overrides
from surrogate.physics.assembly import Assembly, static_equilibrium
from surrogate.physics.simulate import Run
from surrogate.physics.system import RPM, Bearing, System
from surrogate.physics.waviness import Waviness

TEN_BALLS_TOML = """[bearing]
ball_count = 10
ball_diameter_mm = 6.5
inner_groove_radius_mm = 3.35
outer_groove_radius_mm = 3.75
"""


def ten_balls() -> System:
    mm = 1e-3
    return System(bearing=Bearing(ball_count=10, ball_diameter=6.5 * mm, inner_groove_radius=3.35 * mm,
                                  outer_groove_radius=3.75 * mm))


def wavetol(args, cache: Path, cwd: Path) -> float:
    t0 = time.perf_counter()
    done = subprocess.run([sys.executable, "-m", "allocator", *args], cwd=cwd, capture_output=True, text=True,
                          env=dict(os.environ, WAVETOL_CACHE=str(cache)))
    seconds = time.perf_counter() - t0
    if done.returncode != 0:
        raise SystemExit(f"wavetol {' '.join(args)} failed ({done.returncode}): {done.stderr.strip()[-500:]}")
    return seconds


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--skip-sweep", action="store_true", help="leave out the ball-count sweep (about a minute)")
    args = ap.parse_args(argv)
    system = ten_balls()
    asm = Assembly.build(system)
    eq = static_equilibrium(asm)
    run = Run(Waviness((11,), (0.1e-6,), (0.0,)), 5000 * RPM)
    t0 = time.perf_counter()
    baseline_rms(system, asm, eq, run)
    t_ivp = time.perf_counter() - t0
    print(f"bench_new_bearing: baseline, one solve_ivp run (10 balls, order 11, 0.1 um, 5000 rpm): {t_ivp:.2f} s")

    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        (tmp / "ten_balls.toml").write_text(TEN_BALLS_TOML)
        t_alloc = wavetol(["allocate", "--config", "ten_balls.toml", "--out", "out"], tmp / "cache", tmp)
        print(f"  wavetol allocate, 10 balls, empty cache: {t_alloc:.2f} s = {t_alloc / t_ivp:.2f} x the baseline "
              "(target <= 4)")

        os.environ["WAVETOL_CACHE"] = str(tmp / "cache")
        settings = Settings()
        order_max = max(settings.limits.order_list(system.bearing.ball_count))
        full_grid = build_grids(order_max, settings.limits.speed_range_rpm)[-1]
        t0 = time.perf_counter()
        full_model, _ = surrogate_for_system(system, full_grid)
        t_full = time.perf_counter() - t0
        print(f"  full-resolution surrogate ({len(full_grid.amplitudes)} amplitudes x {len(full_grid.speeds)} "
              f"speeds, {len(full_grid.runs())} runs): built in {t_full:.1f} s")
        # the default limits leave this bearing's orders to roundness and coupling; tighter ones make the
        # vibration limits (the surrogate's nonlinear responses) hold most orders
        for name, case in (("default limits", settings),
                           ("radial 0.006 um, axial 0.0006 um", with_overrides(settings, radial_limit_um=0.006,
                                                                               axial_limit_um=0.0006))):
            fast = allocate(system, case)  # the fast surrogate, from the cache the command filled
            full = allocate(system, case, surrogate=full_model)
            rel = np.abs(fast.spec.part("outer").amplitudes_um / full.spec.part("outer").amplitudes_um - 1.0)
            k = fast.spec.part("outer").order_numbers[int(np.argmax(rel))]
            held = sum(1 for o in fast.spec.part("outer").orders if set(o.binding) & {"radial", "axial"})
            print(f"  {name}: fast spec against the full one: max {100 * rel.max():.3f} % (order {k}), "
                  f"median {100 * np.median(rel):.3f} % per order (target <= 1 %); {held} of "
                  f"{len(rel)} orders held by a vibration limit")

        if not args.skip_sweep:
            t_sweep = wavetol(["sweep", "--param", "ball_count", "--values", "6:12:7", "--out", "sweep"],
                              tmp / "cache_sweep", tmp)
            print(f"  wavetol sweep --param ball_count --values 6:12:7, empty cache: {t_sweep:.1f} s (target <= 120 s)"
                  f" = {t_sweep / t_ivp:.1f} x the baseline")


if __name__ == "__main__":
    main()
