"""The cold main job (issue 13, item 3): ``wavetol allocate`` in a fresh process, with its baselines side by side.

1. ``wavetol --help`` in a fresh process: target < 0.3 s.
2. ``wavetol allocate`` (built-in case, plots included: the PNG figures) in a fresh process, best of
   ``--repeat``: target <= 2 s; beside it the same command with ``WAVETOL_SERIAL=1`` (the cross-check and the
   figures in the one process, as before the work beside it), with ``--svg`` (the vector figures too) and with
   ``--no-plots``.
3. In this process: the CasADi problem built as MX (what the solver uses) against the same constraints as an SX
   graph (the earlier form): nlpsol construction and one IPOPT solve each.

Run: ``python benchmarks/bench_cold_start.py [--repeat 3]``.
"""

from __future__ import annotations

import argparse
import os
import subprocess
import sys
import tempfile
import time


def fresh(args, env=None, repeat=3) -> float:
    best = float("inf")
    for _ in range(repeat):
        with tempfile.TemporaryDirectory() as tmp:
            t0 = time.perf_counter()
            done = subprocess.run([sys.executable, "-m", "allocator", *args, *(["--out", tmp] if args[:1] ==
                                                                               ["allocate"] else [])],
                                  capture_output=True, text=True, env=dict(os.environ, **(env or {})))
            best = min(best, time.perf_counter() - t0)
        if done.returncode != 0:
            raise SystemExit(f"wavetol {' '.join(args)} failed: {done.stderr.strip()[-400:]}")
    return best


def nlpsol_build(symbol) -> tuple[float, float, int]:
    import casadi as ca

    from allocator.allocation.problem import AllocationProblem
    from allocator.allocation.responses import SurrogateResponse
    from allocator.settings import Settings
    from surrogate.builtin import builtin_surrogate
    from surrogate.physics.system import System

    problem = AllocationProblem(System(), builtin_surrogate(), Settings())
    t0 = time.perf_counter()
    a = symbol.sym("a", len(problem.orders))
    kappa2 = symbol.sym("kappa2", len(problem.constraints))
    g = problem.constraint_vector(a, SurrogateResponse(problem.surrogates), kappa2)
    f = problem.cost_expression(a)
    solver = ca.nlpsol("s", "ipopt", {"x": a, "f": f, "g": g, "p": kappa2},
                       {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.tol": 1e-10,
                        "ipopt.mu_strategy": "adaptive"})
    t_build = time.perf_counter() - t0
    x0 = problem.lower ** 0.75 * problem.upper ** 0.25  # the cold start solve_ipopt takes
    t0 = time.perf_counter()
    solver(x0=x0, lbx=problem.lower, ubx=problem.upper, ubg=problem.upper_bounds(), p=problem.unit_factors())
    t_solve = time.perf_counter() - t0
    return t_build, t_solve, solver.stats()["iter_count"]


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3, help="fresh processes per command; the best is shown")
    args = ap.parse_args(argv)
    t_help = fresh(["--help"], repeat=args.repeat)
    print(f"bench_cold_start: wavetol --help {t_help:.2f} s (target < 0.3 s)")
    t_job = fresh(["allocate"], repeat=args.repeat)
    t_serial = fresh(["allocate"], {"WAVETOL_SERIAL": "1"}, repeat=args.repeat)
    t_svg = fresh(["allocate", "--svg"], repeat=args.repeat)
    t_noplots = fresh(["allocate", "--no-plots"], repeat=args.repeat)
    print(f"  wavetol allocate (built-in case, plots): {t_job:.2f} s (target <= 2 s); all in one process "
          f"(WAVETOL_SERIAL=1): {t_serial:.2f} s ({t_serial / t_job:.2f}x); with --svg {t_svg:.2f} s "
          f"({t_svg / t_job:.2f}x); without plots {t_noplots:.2f} s ({t_noplots / t_job:.2f}x)")
    import casadi as ca

    mx = nlpsol_build(ca.MX)
    sx = nlpsol_build(ca.SX)
    print(f"  CasADi problem as MX: nlpsol {mx[0]:.2f} s, IPOPT {mx[1] * 1e3:.0f} ms ({mx[2]} iterations); the same "
          f"constraints as SX: nlpsol {sx[0]:.2f} s, IPOPT {sx[1] * 1e3:.0f} ms ({sx[2]} iterations); build "
          f"{sx[0] / mx[0]:.1f}x faster as MX")


if __name__ == "__main__":
    main()
