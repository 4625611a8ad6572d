"""The whole-bearing job (issue 15, item 4): ``wavetol allocate --parts outer,inner,ball`` on Table 1 with the
built-in surrogates against the outer-race job, each cold in a fresh process, side by side: target <= 3x.

Also printed, in this process: the joint problem's size (amplitudes, responses, constraints) and its nlpsol build
and IPOPT solve against the outer race's.

Run: ``python benchmarks/bench_whole_bearing.py [--repeat 3]``.
"""

from __future__ import annotations

import argparse
import time

from bench_cold_start import fresh


def in_process() -> None:
    from allocator.allocation.problem import AllocationProblem
    from allocator.allocation.responses import builtin_part_surrogates
    from allocator.allocation.solvers import ipopt_solver, solve_ipopt
    from allocator.settings import Settings, with_overrides
    from surrogate.builtin import builtin_surrogate
    from surrogate.physics.system import System

    parts = ("outer", "inner", "ball")
    rows = []
    for name, build in (("outer race", lambda: AllocationProblem(System(), builtin_surrogate(), Settings())),
                        ("whole bearing", lambda: AllocationProblem(
                            System(), builtin_part_surrogates(parts), with_overrides(Settings(), parts=parts)))):
        t0 = time.perf_counter()
        problem = build()
        t1 = time.perf_counter()
        ipopt_solver(problem)
        t2 = time.perf_counter()
        result = solve_ipopt(problem)
        rows.append((name, len(problem.orders), len(problem.terms), len(problem.constraints), t1 - t0, t2 - t1,
                     result.seconds, result.iterations))
    print(f"{'problem':>14} {'amplitudes':>10} {'responses':>9} {'constraints':>11} {'build s':>8} "
          f"{'nlpsol s':>8} {'ipopt s':>8} {'iter':>4}")
    for r in rows:
        print(f"{r[0]:>14} {r[1]:>10} {r[2]:>9} {r[3]:>11} {r[4]:>8.2f} {r[5]:>8.2f} {r[6]:>8.3f} {r[7]:>4}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=3)
    args = ap.parse_args()
    outer = fresh(["allocate"], repeat=args.repeat)
    whole = fresh(["allocate", "--parts", "outer,inner,ball"], repeat=args.repeat)
    print(f"cold wavetol allocate (plots included), best of {args.repeat}:")
    print(f"  outer race alone          {outer:6.2f} s")
    print(f"  --parts outer,inner,ball  {whole:6.2f} s   ratio {whole / outer:.2f} (target <= 3)")
    in_process()


if __name__ == "__main__":
    main()
