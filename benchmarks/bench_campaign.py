"""Campaign and surrogate speed (issue 3), with the solve_ivp baseline run side by side.

1. A 1,600-run campaign (orders 1-40 x 8 amplitudes 0.02-0.8 um x 5 speeds 2000-6000 rpm, Table 1) plus 100
   hold-out runs, on all cores with the local executor: runs per second, and the per-run ratio against the
   solve_ivp baseline of bench_simulate.py (timed here on a few of the same runs). Target <= 120 s.
2. Training the surrogate on it: target <= 30 s.
3. The CasADi surrogate and its Jacobian for 40 orders x 11 speeds (radial and axial RMS): target <= 1 ms
   per evaluation, against the numpy evaluation of the same 880 values.

Run: ``python benchmarks/bench_campaign.py``.
"""

from __future__ import annotations

import os
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np
from _baseline import baseline_rms

from surrogate.campaign import Grid, run_campaign
from surrogate.physics.assembly import Assembly, static_equilibrium
from surrogate.physics.system import RPM, System
from surrogate.train import train


def main():
    system = System()
    amps = tuple(a * 1e-6 for a in np.geomspace(0.02, 0.8, 8))
    speeds = tuple(s * RPM for s in np.linspace(2000, 6000, 5))
    grid = Grid(tuple(range(1, 41)), amps, speeds, holdout=100, seed=1)
    with tempfile.TemporaryDirectory() as tmp:
        d = Path(tmp) / "campaign"
        t0 = time.perf_counter()
        report = run_campaign(system, grid, d)
        t_campaign = time.perf_counter() - t0
        t0 = time.perf_counter()
        model, val = train(d, Path(tmp) / "s.json.gz")
        t_train = time.perf_counter() - t0

    asm = Assembly.build(system)
    eq = static_equilibrium(asm)
    sample = [r for _, r in grid.runs()[::400]]
    t0 = time.perf_counter()
    for run in sample:
        baseline_rms(system, asm, eq, run)
    t_base = (time.perf_counter() - t0) / len(sample)

    rpms = np.linspace(2000, 6000, 11)
    f = model.casadi_function(orders=range(1, 41), rpms=rpms)
    a = ca.SX.sym("a", 40)
    jac = ca.Function("value_and_jacobian", [a], [f(a), ca.jacobian(f(a), a)])
    x = np.full(40, 0.05)
    jac(x)
    n = 200
    t0 = time.perf_counter()
    for _ in range(n):
        jac(x)
    t_casadi = (time.perf_counter() - t0) / n
    t0 = time.perf_counter()
    for _ in range(5):
        for k in range(1, 41):
            model.predict(k, 0.05, rpms)
    t_numpy = (time.perf_counter() - t0) / 5

    per_run = t_campaign / report.total
    print(f"bench_campaign: Table 1, {report.total} runs ({len(grid.runs()) - 100} grid + 100 hold-out), "
          f"{os.cpu_count()} cores, local executor")
    print(f"  campaign: {t_campaign:.1f} s, {report.total / t_campaign:.0f} runs/s (target 1600 runs <= 120 s)")
    print(f"  solve_ivp baseline: {t_base:.2f} s/run ({len(sample)} runs) -> campaign is "
          f"{t_base / per_run:.0f}x faster per run")
    print(f"  training: {t_train:.2f} s (target <= 30 s); hold-out radial RMS median "
          f"{100 * val['outputs']['radial_rms']['median_rel']:.2f} %, p95 {100 * val['outputs']['radial_rms']['p95_rel']:.2f} %"
          " (5 speeds 1000 rpm apart do not resolve the nonlinear resonances; the built-in surrogate's 125 rpm"
          " grid meets the targets, see surrogate/data/README.md)")
    print(f"  CasADi surrogate + Jacobian, 40 orders x 11 speeds x 2 outputs: {t_casadi * 1e3:.3f} ms "
          f"(target <= 1 ms); numpy values alone {t_numpy * 1e3:.1f} ms ({t_numpy / t_casadi:.0f}x slower)")


if __name__ == "__main__":
    main()
