"""Process-aware allocation speed (issue 14): route selection over the built-in catalog on one built problem.

Every route of the catalog (7 processes, 5 chains) re-solves the one problem with its own floors (the yield
NLP built once per problem); the uniform comparison is included. Baseline, side by side in the same process:
one plain IPOPT solve of the same problem (the default cost model), warm. Also printed: the first selection
(which builds the yield NLPs) and what the routes cost per good part.
Run: ``python benchmarks/bench_routes.py``.
"""

from __future__ import annotations

import time

import allocator
from allocator.allocation.building import uniform_equivalent
from allocator.allocation.routes import select_route
from allocator.allocation.solvers import solve_ipopt


def main(repeats: int = 3):
    a = allocator.allocate()
    problem = a.problem
    t0 = time.perf_counter()
    u = uniform_equivalent(problem)
    first = select_route(problem, "auto", uniform_um=u)
    t_first = time.perf_counter() - t0
    warm = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        u = uniform_equivalent(problem)
        chosen = select_route(problem, "auto", uniform_um=u)
        warm.append(time.perf_counter() - t0)
    base = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        solve_ipopt(problem, warm_start=a.result.amplitudes_um)
        base.append(time.perf_counter() - t0)
    doc = chosen.document
    n = len(doc["routes"])
    feasible = sum(r["feasible"] for r in doc["routes"])
    print(f"route selection over the built-in catalog: {n} routes ({feasible} feasible), uniform comparison "
          f"included")
    print(f"  first (builds the yield NLPs): {t_first:.2f} s; warm: best {min(warm):.2f} s of {repeats}")
    print(f"  baseline, one plain IPOPT solve (warm): {min(base) * 1e3:.0f} ms; selection / solve = "
          f"{min(warm) / min(base):.1f}")
    print(f"  chosen: {doc['route']} at {doc['cost_per_good_part']:.4f} per good part; uniform spec: "
          f"{doc['uniform']['route']} at {doc['uniform']['cost_per_good_part']:.4f}")
    assert first.document["route"] == doc["route"]


if __name__ == "__main__":
    main()
