"""The inner race and the balls shot as relative-periodic orbits, against the transient they replaced, side by side.

Workload: Table 1 at 5000 rpm; inner-race orders 1-17 at 0.05 um (the case that used to report 2 of 3 runs
unsteady), ball orders 2, 4, 6 at 0.05 um (same random ball phases in both). Both methods run in this process on
the same runs: the shooting (``method="periodic"``, the default now) and the transient (``method="transient"``,
the default window: 20 shaft revolutions for the inner race, 20 cage revolutions for the balls). Prints wall
time per run of each, the ratio, and how far the transient's RMS is from the shot orbit's (the transient's
settle and window error; the orbit has neither) on every response above 1e-6 of the amplitude, and the
converged flags.

Run: ``python benchmarks/bench_turned_orbits.py``.
"""

from __future__ import annotations

import time

import numpy as np

from surrogate.physics.simulate import Options, Run, grid_runs, simulate
from surrogate.physics.system import RPM, System
from surrogate.physics.waviness import Waviness


def timed(system, runs, method):
    t0 = time.perf_counter()
    sim = simulate(system, runs, Options(method=method))
    return time.perf_counter() - t0, sim.results


def main():
    system = System()
    cases = {"inner race, orders 1-17": grid_runs(range(1, 18), [0.05e-6], [5000 * RPM], race="inner"),
             "balls, orders 2, 4, 6": [Run(Waviness((k,), (0.05e-6,), (0.0,), "ball", seed=7), 5000 * RPM)
                                       for k in (2, 4, 6)]}
    simulate(system, cases["balls, orders 2, 4, 6"][:1])  # warm-up: the compiled kernel, imports
    print("bench_turned_orbits: Table 1, 5000 rpm, 0.05 um")
    for name, runs in cases.items():
        t_shot, shot = timed(system, runs, "periodic")
        t_tr, tr = timed(system, runs, "transient")
        errs = []
        for a, b in zip(shot, tr):
            for key in ("radial_rms", "axial_rms"):
                x, y = getattr(a, key), getattr(b, key)
                # responses below 1e-6 of the amplitude are zero for both (the transient keeps 1e-14 m of its
                # switch-on there), as for the simulator's steadiness check
                if x > max(1e-3 * max(a.radial_rms, a.axial_rms), 1e-6 * 0.05e-6):
                    errs.append(abs(y - x) / x)
        print(f"  {name}: shot {t_shot / len(runs) * 1e3:.0f} ms/run, transient {t_tr / len(runs) * 1e3:.0f} ms/run "
              f"({t_tr / t_shot:.0f}x); transient RMS from the orbit's: max {max(errs):.1e}, median "
              f"{float(np.median(errs)):.1e}; converged: shot {sum(r.converged for r in shot)}/{len(runs)}, "
              f"transient {sum(r.converged for r in tr)}/{len(runs)}")


if __name__ == "__main__":
    main()
