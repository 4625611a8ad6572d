"""Simulator speed: the batched periodic-shooting RK4 against scipy's solve_ivp, side by side.

Workload (issue 2): 120 runs, orders 1-40 x amplitudes 0.05, 0.1, 0.2 um, 5000 rpm, Table 1 bearing.
Baseline: ``scipy.integrate.solve_ivp`` (RK45, rtol 1e-8, atol 1e-8 of the state scale) on the same model, one
run at a time, as a transient from the static equilibrium: a settle time that lets the slowest free mode decay
by 3e-5 (the least that keeps every sampled run within 1 %: the axial start-up transient of a radially severe
order is the last to go), then 10 ball-pass periods sampled for the RMS. Both must reach the same accuracy: RMS within 1 % of a
fine-step reference (the periodic orbit at 4x the default steps per cycle). The baseline is timed on a sample
of runs (it takes seconds per run) and the mean per-run time is used. Errors are relative to the reference,
floored at 1e-3 of the strongest response at the same amplitude.

Prints: per-run times, the speed-up (target >= 1000x), accuracy of both against the reference, the shooting with
the compiled kernel against the same shooting with the numpy right-hand side, and the batch's peak memory.
Run: ``python benchmarks/bench_simulate.py [--baseline-runs N]``.
"""

from __future__ import annotations

import argparse
import resource
import time
import tracemalloc

import numpy as np
from _baseline import baseline_rms

from surrogate.physics.assembly import Assembly, static_equilibrium
from surrogate.physics.simulate import Options, grid_runs, simulate
from surrogate.physics.system import RPM, System


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline-runs", type=int, default=6, help="runs timed with solve_ivp (default 6)")
    args = ap.parse_args(argv)
    system = System()
    runs = grid_runs(range(1, 41), [0.05e-6, 0.1e-6, 0.2e-6], [5000 * RPM])

    simulate(system, runs[:2])  # warm-up (imports, caches)
    t0 = time.perf_counter()
    sim = simulate(system, runs)
    t_batch = time.perf_counter() - t0
    per_run = t_batch / len(runs)

    # the same shooting with the numpy right-hand side (the simulator before the compiled kernel)
    from surrogate.physics.dynamics import Batch, periodic_steady_state

    asm0 = Assembly.build(system)
    eq0 = static_equilibrium(asm0)
    batch = Batch.from_runs([(r.waviness, r.speed) for r in runs])
    t0 = time.perf_counter()
    periodic_steady_state(asm0, eq0, batch, sim.steps_per_period, compiled=False)
    t_numpy = time.perf_counter() - t0
    t0 = time.perf_counter()
    periodic_steady_state(asm0, eq0, batch, sim.steps_per_period)
    t_compiled = time.perf_counter() - t0

    tracemalloc.start()
    simulate(system, runs)
    _, peak = tracemalloc.get_traced_memory()
    tracemalloc.stop()

    ref = simulate(system, runs, Options(points_per_cycle=96))

    # error relative to the reference, floored at 1e-3 of the strongest response of the same amplitude (a
    # relative error of a 1e-13 um response is noise, not accuracy)
    strongest = {}
    for q in ref.results:
        a = q.run.waviness.amplitudes[0]
        strongest[a] = max(strongest.get(a, 0.0), q.radial_rms, q.axial_rms)

    def rel_err(got, q):
        floor = 1e-3 * strongest[q.run.waviness.amplitudes[0]]
        return max(abs(x - y) / max(y, floor) for x, y in zip(got, (q.radial_rms, q.axial_rms)))

    errs = [rel_err((r.radial_rms, r.axial_rms), q) for r, q in zip(sim.results, ref.results)]

    asm = Assembly.build(system)
    eq = static_equilibrium(asm)
    pick = np.linspace(0, len(runs) - 1, args.baseline_runs).round().astype(int)
    # make sure the sample holds severe orders of both kinds
    pick = sorted(set(pick.tolist()) | {runs.index(r) for r in runs
                                        if r.waviness.orders[0] in (8, 9) and r.waviness.amplitudes[0] == 0.1e-6})
    t_base, base_errs, nfev = [], [], []
    for i in pick:
        t1 = time.perf_counter()
        rr, ra, n = baseline_rms(system, asm, eq, runs[i])
        t_base.append(time.perf_counter() - t1)
        q = ref.results[i]
        base_errs.append(rel_err((rr, ra), q))
        nfev.append(n)
        print(f"  baseline run order {runs[i].waviness.orders[0]:2d} at {runs[i].waviness.amplitudes[0] * 1e6:.2f} um: "
              f"{t_base[-1]:.2f} s, {n} RHS evaluations, rel. error {base_errs[-1]:.1e}")
    base_per_run = float(np.mean(t_base))

    print("bench_simulate: 120 runs, orders 1-40 x (0.05, 0.1, 0.2) um, 5000 rpm, Table 1")
    print(f"  batched periodic RK4: {t_batch:.3f} s total, {per_run * 1e3:.2f} ms/run, "
          f"{sim.steps_per_period} steps/period, max rel. RMS error vs reference {max(errs):.2e}")
    print(f"  solve_ivp RK45 baseline: {base_per_run:.3f} s/run (mean of {len(pick)} runs, "
          f"{np.mean(nfev):.0f} RHS evaluations/run), max rel. RMS error vs reference {max(base_errs):.2e}")
    print(f"  speed-up per run: {base_per_run / per_run:.0f}x (target >= 1000x)")
    print(f"  the shooting alone, compiled kernel against the numpy right-hand side: {t_compiled:.3f} s against "
          f"{t_numpy:.3f} s ({t_numpy / t_compiled:.1f}x)")
    print(f"  peak traced memory of the batch: {peak / 2**20:.1f} MiB; process max RSS "
          f"{resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 2**10:.0f} MiB (target < 2048 MiB)")
    ok = max(errs) < 0.01 and max(base_errs) < 0.01
    print(f"  both within 1 % of the reference: {'yes' if ok else 'NO'}")
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
