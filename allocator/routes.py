"""Process-aware allocation: the cheapest process route that holds the function, and the spec it can make.

A route is a process or a chain of a catalog (:mod:`allocator.shopfloor.processes`). Its capability C_k per order
times a capability factor becomes the order's floor: a spec is never tighter than what the route makes with
margin. The amplitudes a route leaves at order k are Rayleigh-distributed with C_k as their quantile q
(default 0.9973), sigma_k = C_k / sqrt(-2 ln(1 - q)); the **spec yield** of a route is the probability that one
of its parts passes every order of the spec,

    Y(A) = prod_k F_k(A_k),   F_k(A) = 1 - exp(-A^2 / (2 sigma_k^2)),

and the **cost per good part** is the route cost / Y. For each route the allocation maximises log Y subject to
the function (the same constraints as every allocation) with the route's floors; routes whose floors already
break a requirement are discarded with the requirement and the numbers. The winner is the route with the lowest
cost per good part.

Why the yield objective is a well-posed optimisation: the Rayleigh density f(A) = (A / sigma^2) e^{-A^2 / 2
sigma^2} is log-concave on A > 0 (log f = log A - A^2 / 2 sigma^2, both terms concave), so its CDF F is
log-concave (Prekopa), and log Y = sum_k log F_k(A_k) is a concave, increasing function of the amplitudes:
maximised over the (convex, in the convex variant) feasible set it has one optimum. IPOPT maximises it exactly;
the convex variant writes it with its tangents (a concave function is the minimum of its tangents, so
``t_k <= log F_k(a_j) + (log F_k)'(a_j) (A_k - a_j)`` on a geometric grid of a_j is an outer approximation that
touches log F_k at every a_j), which Clarabel solves as a linear program over the same cones.

The conventional comparison uses the same catalog, factor and yield model: the uniform spec (one cap u for every
order) can be made by a route whose floors are all within u, at cost route cost / prod_k F_k(u). Since that cap
is a feasible spec above the route's floors, the order-resolved spec of the same route has at least its yield:
``--process auto`` is never dearer per good part than the uniform spec's best route.
"""

from __future__ import annotations

import math
import time
import warnings
from contextlib import contextmanager
from dataclasses import dataclass

import numpy as np

from surrogate.errors import InvalidInputError, SolverError

from .problem import AllocationProblem, InfeasibleError
from .solvers import log_yield_terms

DEFAULT_CAPABILITY_FACTOR = 1.33
TANGENTS = 40
"""Tangent points per order of the convex variant's log-yield."""


@dataclass(frozen=True)
class Route:
    """A process or chain: its steps, cost per part and per-order capability [um] at ``quantile``."""

    steps: tuple[str, ...]
    cost: float
    capability_um: np.ndarray
    quantile: float = 0.9973

    @property
    def name(self) -> str:
        return " -> ".join(self.steps)

    @property
    def sigma_um(self) -> np.ndarray:
        """Rayleigh scale per order [um]."""
        return self.capability_um / math.sqrt(-2.0 * math.log(1.0 - self.quantile))

    def pass_probability(self, amplitudes_um) -> np.ndarray:
        """F_k(A_k): the share of the route's parts within each allowed amplitude."""
        return np.exp(log_yield_terms(amplitudes_um, self.sigma_um))

    def spec_yield(self, amplitudes_um) -> float:
        """The share of parts that pass every order: prod_k F_k(A_k)."""
        return float(np.exp(np.sum(log_yield_terms(amplitudes_um, self.sigma_um))))

    def floors_um(self, factor: float, base_um) -> np.ndarray:
        return np.maximum(np.asarray(base_um, dtype=float), factor * self.capability_um)


def catalog_routes(orders, catalog=None) -> tuple[list[Route], str]:
    """Every process and chain of a catalog as a :class:`Route` over ``orders``, and the catalog's label."""
    from .shopfloor.processes import chain_capability, load_catalog

    procs, chains = load_catalog(catalog)
    out = []
    for steps in [(p,) for p in procs] + list(chains):
        cap = chain_capability(procs, steps, list(orders))
        last = procs[steps[-1]]
        out.append(Route(tuple(steps), float(sum(procs[s].relative_cost for s in steps)), np.asarray(cap, float),
                         last.quantile))
    return out, ("built-in" if catalog is None else str(catalog))


def _validate_factor(factor) -> float:
    if isinstance(factor, bool) or not isinstance(factor, (int, float)) or not math.isfinite(factor) \
            or not 1.0 <= factor <= 10.0:
        raise InvalidInputError("capability_factor", factor, "must be a number from 1 to 10 (1.33: Cpk-style margin)")
    return float(factor)


YIELD_LOSS = 1e-6
"""Yield the second stage may give up to widen the spec (1 part per million: cost per good part moves by 1e-6)."""


@contextmanager
def route_floors(problem: AllocationProblem, floors: np.ndarray):
    """The problem with a route's floors as its lower bounds, restored afterwards."""
    saved = problem.lower
    problem.lower = floors
    try:
        yield problem
    finally:
        problem.lower = saved


def solve_route(problem: AllocationProblem, route: Route, floors: np.ndarray, warm_start=None, settings=None,
                solver: str = "ipopt", uniform_um: float | None = None):
    """Maximise the route's spec yield above ``floors`` subject to the function, then widen within
    ``YIELD_LOSS`` of that yield, never below the yield of the uniform spec ``uniform_um`` when the route can make
    it. Returns a SolveResult."""
    from .solvers import solve_clarabel, solve_ipopt

    with route_floors(problem, floors):
        problem.check_feasible_at_floors(settings=settings)
        if solver == "clarabel":
            return solve_clarabel(problem, settings=settings, yield_sigma=route.sigma_um)
        ref = None
        if uniform_um and np.all(floors <= uniform_um * (1 + 1e-12)):
            ref = -math.log(route.spec_yield(np.full(len(floors), uniform_um)))
        return solve_ipopt(problem, warm_start=warm_start, settings=settings, yield_sigma=route.sigma_um,
                           yield_loss=YIELD_LOSS, yield_reference=ref)


def select_route(problem: AllocationProblem, process: str = "auto", catalog=None,
                 capability_factor: float = DEFAULT_CAPABILITY_FACTOR, settings=None,
                 uniform_um: float | None = None) -> dict:
    """Allocate for every route of the catalog (``process="auto"``) or one named route, and compare with the
    uniform spec made by the same catalog.

    Returns
    -------
    dict : ``result`` (SolveResult of the chosen route), ``route`` (Route), ``floors`` [um] and the JSON block
    ``document`` (route, steps, route_cost, capability_factor, spec_yield, cost_per_good_part, governing_order,
    floors_um, uniform, routes).

    Raises
    ------
    InvalidInputError
        An unknown route, or a bad factor.
    InfeasibleError
        No route (or the named one) can hold the function; the message names the requirement and the numbers.
    """
    factor = _validate_factor(capability_factor)
    routes, label = catalog_routes(problem.orders, catalog)
    names = [r.name for r in routes]
    if process != "auto":
        wanted = process.replace("->", " -> ").replace("  ", " ").strip()
        chosen = [r for r in routes if r.name == wanted or "+".join(r.steps) == process]
        if not chosen:
            raise InvalidInputError("process", process, f"must be 'auto' or a route of the {label} catalog: "
                                    f"{', '.join(names)} (chains as 'a -> b' or 'a+b')")
        candidates = chosen
    else:
        candidates = routes
    base = problem.lower.copy()
    rows, solved = [], []
    t0 = time.perf_counter()
    warm = None
    for route in candidates:
        floors = route.floors_um(factor, base)
        try:
            res = solve_route(problem, route, floors, warm, settings, uniform_um=uniform_um)
        except InfeasibleError as exc:
            rows.append({"route": route.name, "feasible": False, "reason": str(exc), "route_cost": route.cost,
                         "cost_per_good_part": None, "spec_yield": None})
            continue
        except SolverError as exc:
            rows.append({"route": route.name, "feasible": False, "reason": str(exc), "route_cost": route.cost,
                         "cost_per_good_part": None, "spec_yield": None})
            continue
        warm = res.amplitudes_um
        y = route.spec_yield(res.amplitudes_um)
        rows.append({"route": route.name, "feasible": True, "reason": None, "route_cost": route.cost,
                     "cost_per_good_part": route.cost / y, "spec_yield": y})
        solved.append((route.cost / y, route.name, route, floors, res))
    seconds = time.perf_counter() - t0
    if not solved:
        if len(rows) == 1:
            raise InfeasibleError("process", process, f"cannot hold the function with capability factor {factor:g} "
                                  f"(floors = its capability x {factor:g}): {_short(rows[0]['reason'])}")
        near = sorted(rows, key=lambda r: _excess(r["reason"]))[:2]
        raise InfeasibleError("process", process, f"no route can hold the function with capability factor "
                              f"{factor:g}; nearest: " + "; ".join(f"{r['route']}: {_short(r['reason'])}"
                                                                   for r in near))
    cpgp, _, route, floors, res = min(solved, key=lambda s: (s[0], s[1]))
    p = route.pass_probability(res.amplitudes_um)
    uniform = uniform_comparison(routes, factor, base, uniform_um)
    doc = {"route": route.name, "steps": list(route.steps), "route_cost": route.cost,
           "capability_factor": factor, "spec_yield": route.spec_yield(res.amplitudes_um),
           "cost_per_good_part": cpgp, "governing_order": int(problem.orders[int(np.argmin(p))]),
           "floors_um": [float(x) for x in floors], "distribution": "rayleigh", "quantile": route.quantile,
           "catalog": label, "uniform": uniform,
           "routes": sorted(rows, key=lambda r: (not r["feasible"], r["cost_per_good_part"] or math.inf)),
           "seconds": seconds}
    if uniform and uniform.get("cost_per_good_part"):
        doc["saving_over_uniform"] = 1.0 - cpgp / uniform["cost_per_good_part"]
    return {"result": res, "route": route, "floors": floors, "document": doc}


def route_spec(problem: AllocationProblem, settings, source, process: str, catalog=None,
               capability_factor: float = DEFAULT_CAPABILITY_FACTOR, cross_check: bool = False):
    """The spec of a process-aware allocation on a built problem: (Spec, SolveResult). The uniform cap is the
    problem's own (its settings' floors); ``cross_check`` re-solves the chosen route with Clarabel and records
    both yields (a failed cross-check warns with ``allocator.CrossCheckWarning``)."""
    from .spec import build_spec, uniform_equivalent

    if not isinstance(process, str) or not process.strip():
        raise InvalidInputError("process", process, "must be 'auto' or a route name of the catalog")
    u = uniform_equivalent(problem, settings)
    chosen = select_route(problem, process.strip(), catalog, capability_factor, settings, uniform_um=u)
    result, route, floors = chosen["result"], chosen["route"], chosen["floors"]
    check = None
    if cross_check:
        try:
            convex = solve_route(problem, route, floors, settings=settings, solver="clarabel")
            y_c, y_i = route.spec_yield(convex.amplitudes_um), route.spec_yield(result.amplitudes_um)
            check = {"solver": "clarabel", "status": convex.status, "seconds": convex.seconds,
                     "spec_yield": y_c, "ipopt_spec_yield": y_i,
                     "relative_difference_yield": abs(y_c - y_i) / y_i,
                     "max_relative_difference": float(np.max(np.abs(convex.amplitudes_um - result.amplitudes_um)
                                                             / result.amplitudes_um)),
                     "note": "the yield is flat near 1, so amplitudes of similar yield may differ; the yields "
                             "are what must agree"}
        except SolverError as exc:
            from .pipeline import CrossCheckWarning

            check = {"solver": "clarabel", "status": "failed", "message": str(exc)}
            warnings.warn(f"the convex cross-check failed ({exc}); the IPOPT spec stands unchecked",
                          CrossCheckWarning, stacklevel=3)
    with route_floors(problem, floors):  # the spec's floors are the route's
        spec = build_spec(problem, result, check, settings, source, process=chosen["document"], uniform_um=u)
    return spec, result


def uniform_comparison(routes: list[Route], factor: float, base_um, uniform_um: float | None) -> dict | None:
    """The uniform spec (cap ``uniform_um`` on every order) made by the cheapest route per good part whose floors
    lie within the cap."""
    if not uniform_um:
        return None
    best = None
    for r in routes:
        if np.all(r.floors_um(factor, base_um) <= uniform_um * (1 + 1e-12)):
            y = r.spec_yield(np.full(len(r.capability_um), uniform_um))
            cand = {"route": r.name, "route_cost": r.cost, "spec_yield": y, "cost_per_good_part": r.cost / y,
                    "cap_um": float(uniform_um)}
            if best is None or cand["cost_per_good_part"] < best["cost_per_good_part"]:
                best = cand
    return best or {"route": None, "route_cost": None, "spec_yield": None, "cost_per_good_part": None,
                    "cap_um": float(uniform_um),
                    "reason": f"no route's floors (capability x {factor:g}) lie within the uniform cap"}


def route_table(doc: dict) -> str:
    """Every route tried: cost, feasibility, spec yield and cost per good part, or why it cannot hold the function."""
    lines = [f"process routes (capability x {doc['capability_factor']:g} as floors, {doc['catalog']} catalog):",
             f"  {'route':<42} {'cost':>5} {'yield %':>9} {'per good part':>13}  why not"]
    for r in doc["routes"]:
        if r["feasible"]:
            lines.append(f"  {r['route']:<42} {r['route_cost']:>5.2f} {100 * r['spec_yield']:>9.4f} "
                         f"{r['cost_per_good_part']:>13.4f}")
        else:
            lines.append(f"  {r['route']:<42} {r['route_cost']:>5.2f} {'-':>9} {'-':>13}  {_short(r['reason'])}")
    return "\n".join(lines)


def _excess(reason: str) -> float:
    """value / limit of an infeasibility reason 'reaches V unit (limit L unit)' (inf when it has none)."""
    import re

    m = re.search(r"reaches ([0-9.eE+-]+) \S+ \(limit ([0-9.eE+-]+)", reason or "")
    return float(m.group(1)) / float(m.group(2)) if m else math.inf


def _short(reason: str) -> str:
    """The numbers of an infeasibility reason, without the key it is reported under."""
    text = reason.split(" is not allowed: ", 1)[-1]
    return text.replace("cannot be met: ", "")


def comparison_line(doc: dict) -> str:
    """One line comparing the order-resolved and the uniform spec in process terms."""
    u = doc.get("uniform") or {}
    head = (f"process: order-resolved spec by {doc['route']} at {doc['cost_per_good_part']:.4f} per good part "
            f"(route cost {doc['route_cost']:.2f}, spec yield {100 * doc['spec_yield']:.4f} %)")
    if not u.get("route"):
        return head + f"; the uniform spec ({u.get('cap_um', float('nan')):.4f} um) cannot be made by any route"
    saving = doc.get("saving_over_uniform", 0.0)
    tail = (f"; uniform spec ({u['cap_um']:.4f} um per order) by {u['route']} at {u['cost_per_good_part']:.4f} "
            f"per good part")
    if saving > 1e-3:
        return head + tail + f": {100 * saving:.1f} % cheaper per good part"
    cheaper = [r for r in doc["routes"] if not r["feasible"] and r["route_cost"] < doc["route_cost"]]
    why = ""
    if cheaper:
        c = min(cheaper, key=lambda r: (_excess(r["reason"]), -r["route_cost"]))
        why = f"; no cheaper route holds the function ({c['route']}: {_short(c['reason'])})"
    return head + tail + f": {100 * saving:.4f} % cheaper" + why
