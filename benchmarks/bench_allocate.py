"""Allocation speed (issue 4): IPOPT and Clarabel side by side on the built-in Table 1 surrogate.

0. The main job (``wavetol allocate`` without arguments, in-process, plots included): target <= 10 s.
1. One solve with 40 orders (1-40) x 11 speeds (4000-6000 rpm): target <= 1 s for IPOPT. Printed apart: building
   the CasADi problem (expressions + nlpsol, once per problem structure) and the IPOPT solve itself; Clarabel's
   build-and-solve of the convex variant beside it.
2. A what-if sweep of 50 radial-limit values (0.01-0.05 um), each warm-started from the previous point with the
   built solver reused (limits are solve-time bounds): target <= 20 s; Clarabel re-solving the same 50 beside it.

Run: ``python benchmarks/bench_allocate.py``.
"""

from __future__ import annotations

import time

import numpy as np

from allocator.allocation.problem import AllocationProblem
from allocator.allocation.solvers import ipopt_solver, solve_clarabel, solve_ipopt
from allocator.settings import Coupling, Limits, Settings, with_overrides
from surrogate.builtin import builtin_surrogate
from surrogate.physics.system import System


def main_job_seconds() -> tuple[float, float]:
    """The main job in-process: allocate the built-in case and write spec and plots (target <= 10 s)."""
    import tempfile

    import allocator

    t0 = time.perf_counter()
    a = allocator.allocate()
    with tempfile.TemporaryDirectory() as tmp:
        a.write(tmp)
    return time.perf_counter() - t0, a.spec.solver.seconds


def main():
    t_job, t_ipopt_job = main_job_seconds()
    print(f"bench_allocate: main job (allocate + spec + 6 plots, built-in case): {t_job:.2f} s (target <= 10 s), "
          f"of which the IPOPT solve {t_ipopt_job * 1e3:.0f} ms")
    model = builtin_surrogate()
    system = System()
    settings = Settings(limits=Limits(order_min=1, order_max=40, speed_points=11),
                        coupling=Coupling(natural_margin=0.0, avoid=()))
    t0 = time.perf_counter()
    problem = AllocationProblem(system, model, settings)
    problem.symbolic()
    t_expr = time.perf_counter() - t0
    t0 = time.perf_counter()
    ipopt_solver(problem)
    t_nlpsol = time.perf_counter() - t0
    t0 = time.perf_counter()
    res = solve_ipopt(problem)
    t_ipopt = time.perf_counter() - t0
    t0 = time.perf_counter()
    cvx = solve_clarabel(problem)
    t_clarabel = time.perf_counter() - t0
    print(f"bench_allocate: Table 1, {len(problem.orders)} orders x {len(problem.speeds_rpm)} speeds, "
          f"{len(problem.constraints)} constraints")
    print(f"  IPOPT solve: {t_ipopt:.3f} s ({res.iterations} iterations; target <= 1 s); problem build once: "
          f"expressions {t_expr:.2f} s + nlpsol {t_nlpsol:.2f} s")
    print(f"  Clarabel (convex variant, build + {cvx.iterations} iterations): {t_clarabel:.3f} s; "
          f"max rel. difference {np.max(np.abs(cvx.amplitudes_um / res.amplitudes_um - 1)):.2e}")

    limits = np.linspace(0.01, 0.05, 50)
    t0 = time.perf_counter()
    warm = None
    costs = []
    for lim in limits:
        r = solve_ipopt(problem, warm_start=warm, settings=with_overrides(settings, radial_limit_um=float(lim)))
        warm = r.amplitudes_um
        costs.append(r.objective)
    t_sweep = time.perf_counter() - t0
    t0 = time.perf_counter()
    for lim in limits:
        solve_clarabel(problem, settings=with_overrides(settings, radial_limit_um=float(lim)))
    t_sweep_c = time.perf_counter() - t0
    print(f"  sweep of 50 radial limits, warm-started IPOPT: {t_sweep:.2f} s ({t_sweep / 50 * 1e3:.0f} ms/point; "
          f"target <= 20 s); Clarabel: {t_sweep_c:.2f} s; cost falls {costs[0]:.4g} -> {costs[-1]:.4g}")
    assert all(b <= a * (1 + 1e-9) for a, b in zip(costs, costs[1:])), "looser limits must not cost more"


if __name__ == "__main__":
    main()
