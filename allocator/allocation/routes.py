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

import itertools
import math
import time
import warnings
from dataclasses import dataclass

import numpy as np

from surrogate.errors import InvalidInputError, SolverError

from ..errors import CrossCheckWarning, InfeasibleError
from ..settings import PART_WORDS
from .building import build_spec, uniform_equivalent
from .catalog import catalog_options, chain_capability, load_catalog
from .problem import AllocationProblem
from .solvers import (YIELD_CROSS_CHECK_TOLERANCE, SolveResult, cross_check_disagreement, log_yield_terms, solve,
                      solve_clarabel, solve_ipopt)
from .statistical import solve_statistical

DEFAULT_CAPABILITY_FACTOR = 1.33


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


@dataclass(frozen=True)
class PartsRoute(Route):
    """A bearing's route: one route per part a route makes (``per_part``: part -> Route over the part's orders;
    the rings, or the outer race alone), laid out over the problem's columns, each ring at its route's own
    capability and quantile. The balls (no route: the catalog holds raceway processes) keep what the cost model
    alone allocates them (:func:`select_route`; fixed in the route solves: a flat direction of the yield, over which
    IPOPT took 451 iterations) and take no share of the yield (a Rayleigh scale of ``NO_ROUTE_SIGMA_SHARE`` of
    their floor: every allowed amplitude passes). The cost per good bearing is the rings' sum of route cost /
    yield. Named by its rings' route when they share one, else ``outer: a; inner: b``."""

    per_part: tuple = ()
    columns: tuple = ()
    scale_um: np.ndarray | None = None

    @property
    def name(self) -> str:
        names = {r.name for _, r in self.per_part}
        return names.pop() if len(names) == 1 else "; ".join(f"{p}: {r.name}" for p, r in self.per_part)

    @property
    def sigma_um(self) -> np.ndarray:
        return self.scale_um

    def part_yield(self, amplitudes_um) -> dict[str, float]:
        a = np.asarray(amplitudes_um, dtype=float)
        out = {}
        for p, r in self.per_part:
            cols = [j for j, (q, _) in enumerate(self.columns) if q == p]
            out[p] = r.spec_yield(a[cols])
        return out

    @property
    def routed(self) -> np.ndarray:
        """Which columns a route makes (the rings')."""
        rings = {p for p, _ in self.per_part}
        return np.array([p in rings for p, _ in self.columns])

    def cost_per_good_bearing(self, amplitudes_um) -> float:
        y = self.part_yield(amplitudes_um)
        return float(sum(r.cost / y[p] for p, r in self.per_part))


ROUTED_PARTS = ("outer", "inner")
"""The parts a catalog route makes (raceway processes); the balls keep the cost model's allocation."""


UNIFORM_INSIDE = 0.01
"""A whole bearing's route solve starts this far (relative) inside the uniform spec, which is feasible but on a
limit (from on it IPOPT declared the problem infeasible)."""
BALL_ROOM = 1e-3
"""The balls' floors of a whole bearing's process-aware allocation sit this far (relative) below the cost model's
amplitudes, which put the balls' roundness on its limit: IPOPT needs room inside (at 1e-6 it declared the
problem infeasible where the uniform spec showed a feasible point)."""
NO_ROUTE_SIGMA_SHARE = 0.1
"""Rayleigh scale of an order no route makes (the balls of a whole bearing), as a share of its floor: at the floor
F = 1 - e^-50, so it takes no share of the yield (a smaller scale only stiffens IPOPT's problem)."""


@dataclass(frozen=True)
class RouteSelection:
    """The route chosen by :func:`select_route`: its solve on the route's floors, the route, the floors [um] and
    the spec's ``process`` block (``document``: every route tried, the uniform spec's best route, the yield)."""

    result: SolveResult
    route: object
    floors: np.ndarray
    document: dict

    def __repr__(self) -> str:
        d = self.document
        return (f"RouteSelection({d['route']}: {d['cost_per_good_part']:.4f} per good {d.get('per', 'part')}, "
                f"spec yield {100 * d['spec_yield']:.4f} %)")


def parts_route(problem, per_part: dict[str, Route]) -> PartsRoute:
    """The route of a problem with ``per_part`` (part -> Route) on its rings, laid out over its columns."""
    to_cap = math.sqrt(-2.0 * math.log(1.0 - 0.9973))
    scale = np.asarray(problem.lower, dtype=float) * NO_ROUTE_SIGMA_SHARE
    cap = scale * to_cap
    for part, route in per_part.items():
        cols = problem.part_columns(part)
        cap[cols], scale[cols] = route.capability_um, route.sigma_um
    ordered = tuple((p, per_part[p]) for p in problem.parts if p in per_part)
    steps = {r.steps for _, r in ordered}
    quantiles = {r.quantile for _, r in ordered}
    return PartsRoute(steps.pop() if len(steps) == 1 else tuple(f"{p}: {r.name}" for p, r in ordered),
                      float(sum(r.cost for _, r in ordered)), cap,
                      quantiles.pop() if len(quantiles) == 1 else 0.9973, ordered, tuple(problem.columns), scale)


def catalog_routes(orders, catalog=None) -> tuple[list[Route], str]:
    """Every process and chain of a catalog as a :class:`Route` over ``orders``, and the catalog's label."""
    procs, chains = load_catalog(catalog)
    out = []
    for steps in catalog_options(procs, chains):
        cap = chain_capability(procs, steps, list(orders))
        last = procs[steps[-1]]
        out.append(Route(tuple(steps), float(sum(procs[s].relative_cost for s in steps)), np.asarray(cap, float),
                         last.quantile))
    return out, ("built-in" if catalog is None else str(catalog))


def validate_factor(factor) -> float:
    if isinstance(factor, bool) or not isinstance(factor, (int, float)) or not math.isfinite(factor) \
            or not 1.0 <= factor <= 10.0:
        raise InvalidInputError("capability_factor", factor, "must be a number from 1 to 10 (1.33: Cpk-style margin)")
    return float(factor)


YIELD_LOSS = 1e-6
"""Yield the second stage may give up to widen the spec (1 part per million: cost per good part moves by 1e-6)."""


def route_bounds(problem: AllocationProblem, floors: np.ndarray, fixed=None) -> tuple[np.ndarray, np.ndarray]:
    """(lower, upper) [um] of a route: its floors, and as upper bounds the problem's, or the floors themselves for
    the ``fixed`` columns (a whole bearing's balls, which no route makes)."""
    upper = problem.upper if fixed is None or not np.any(fixed) else np.where(fixed, floors, problem.upper)
    return np.asarray(floors, dtype=float), upper


def solve_route(problem: AllocationProblem, route: Route, floors: np.ndarray, warm_start=None, settings=None,
                solver: str = "ipopt", uniform_um: float | None = None, kappa2=None):
    """Maximise the route's spec yield above ``floors`` subject to the function, then widen within
    ``YIELD_LOSS`` of that yield, never below the yield of the uniform spec ``uniform_um`` when the route can make
    it (``kappa2``: the statistical mode's factors). Returns a SolveResult; the problem is not changed."""
    made = getattr(route, "routed", np.ones(len(floors), dtype=bool))  # a whole bearing: the rings' orders
    lower, upper = route_bounds(problem, floors, fixed=~made)
    problem.check_feasible_at_floors(settings=settings, lower=lower, upper=upper, kappa2=kappa2)
    if solver == "clarabel":
        return solve_clarabel(problem, settings=settings, yield_sigma=route.sigma_um, lower=lower, upper=upper,
                              kappa2=kappa2)
    ref = None
    if uniform_um and np.all(floors[made] <= uniform_um * (1 + 1e-12)):
        ref = -math.log(route.spec_yield(np.full(len(floors), uniform_um)))
    return solve_ipopt(problem, warm_start=warm_start, settings=settings, yield_sigma=route.sigma_um,
                       yield_loss=YIELD_LOSS, yield_reference=ref, lower=lower, upper=upper, kappa2=kappa2)


def _solve_route_mode(problem: AllocationProblem, route: Route, floors, start, settings, uniform_um):
    """:func:`solve_route` in the problem's combination mode: the statistical mode recalibrates its quantile
    factors at the route's spec and solves again until they settle (:func:`allocator.allocation.statistical.
    solve_statistical`; without it the factors stayed 1, the mean square alone, far below the yield asked)."""
    if not problem.statistical:
        return solve_route(problem, route, floors, start, settings, uniform_um=uniform_um)
    return solve_statistical(problem, lambda warm, kappa2: solve_route(
        problem, route, floors, start if warm is None else warm, settings, uniform_um=uniform_um, kappa2=kappa2))


def _candidates(problem: AllocationProblem, process: str, catalog):
    """(each ring's routes over its orders, the catalog's label, the routes to solve): every route (``auto``) or
    the one named, one per ring, every combination (the balls keep the cost model's floors), cheapest first."""
    rings = [p for p in problem.parts if p in ROUTED_PARTS]
    # each ring's routes over its own orders (a test rig gives each ring high orders of its own)
    per_ring = {p: catalog_routes([k for q, k in problem.columns if q == p], catalog)[0] for p in rings}
    routes, label = per_ring[rings[0]], ("built-in" if catalog is None else str(catalog))
    picked = list(range(len(routes)))
    if process != "auto":
        wanted = process.replace("->", " -> ").replace("  ", " ").strip()
        picked = [i for i, r in enumerate(routes) if r.name == wanted or "+".join(r.steps) == process]
        if not picked:
            raise InvalidInputError("process", process, f"must be 'auto' or a route of the {label} catalog: "
                                    f"{', '.join(r.name for r in routes)} (chains as 'a -> b' or 'a+b')")
    candidates = sorted((parts_route(problem, {p: per_ring[p][i] for p, i in zip(rings, combo)})
                         for combo in itertools.product(picked, repeat=len(rings))),
                        key=lambda r: (r.cost, r.name))
    return per_ring, label, candidates


def _solve_candidates(problem: AllocationProblem, candidates, factor: float, base, settings, uniform_um):
    """(a row per route: feasible or why not, its yield and cost per good part; the solved ones) of every
    candidate route, on its floors. A route whose cost alone reaches the best cost per good bearing found is
    skipped (its cost per good bearing is at least its cost)."""
    rows, solved = [], []
    warm = None
    for route in candidates:
        floors = route.floors_um(factor, base)
        best = min((s_[0] for s_ in solved), default=math.inf)
        if route.cost >= best:  # its cost per good bearing is at least its route cost
            rows.append({"route": route.name, "feasible": None, "skipped": True, "route_cost": route.cost,
                         "reason": f"not solved: its route cost {route.cost:.2f} is already at least the best cost "
                                   f"per good part found ({best:.4f})", "cost_per_good_part": None,
                         "spec_yield": None})
            continue
        start = warm
        if uniform_um and np.all(floors[route.routed] <= uniform_um * (1 + 1e-12)):
            # just inside the uniform spec (which sits on a limit), the balls at their own floors
            start = np.maximum(uniform_um * (1 - UNIFORM_INSIDE), floors)
        try:
            res = _solve_route_mode(problem, route, floors, start, settings, uniform_um)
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
        per_good = route.cost_per_good_bearing(res.amplitudes_um)
        rows.append({"route": route.name, "feasible": True, "reason": None, "route_cost": route.cost,
                     "cost_per_good_part": per_good, "spec_yield": y})
        solved.append((per_good, route.name, route, floors, res))
    return rows, solved


def select_route(problem: AllocationProblem, process: str = "auto", catalog=None,
                 capability_factor: float = DEFAULT_CAPABILITY_FACTOR, settings=None,
                 uniform_um: float | None = None) -> RouteSelection:
    """Allocate for every route of the catalog (``process="auto"``) or one named route, and compare with the
    uniform spec made by the same catalog.

    Returns
    -------
    RouteSelection : ``result`` (SolveResult of the chosen route), ``route`` (Route), ``floors`` [um] and the JSON block
    ``document`` (route, steps, route_cost, capability_factor, spec_yield, cost_per_good_part, governing_order,
    floors_um, uniform, routes).

    Raises
    ------
    InvalidInputError
        An unknown route, or a bad factor.
    InfeasibleError
        No route (or the named one) can hold the function; the message names the requirement and the numbers.
    """
    factor = validate_factor(capability_factor)
    per_ring, label, candidates = _candidates(problem, process, catalog)
    base = problem.lower.copy()
    balls = np.array([p == "ball" for p, _ in problem.columns])
    if balls.any():  # the balls keep what the cost model gives them (their floors): the rings' yield must not take it
        alone = solve_ipopt(problem, settings=settings).amplitudes_um[balls] * (1 - BALL_ROOM)  # off the limits
        base[balls] = np.maximum(base[balls], alone)
    t0 = time.perf_counter()
    rows, solved = _solve_candidates(problem, candidates, factor, base, settings, uniform_um)
    seconds = time.perf_counter() - t0
    if not solved:
        if len(rows) == 1:
            raise InfeasibleError("process", process, f"cannot hold the function with capability factor {factor:g} "
                                  f"(floors = its capability x {factor:g}): {reason_numbers(rows[0]['reason'])}")
        near = sorted(rows, key=lambda r: reason_excess(r["reason"]))[:2]
        raise InfeasibleError("process", process, f"no route can hold the function with capability factor "
                              f"{factor:g}; nearest: " + "; ".join(f"{r['route']}: {reason_numbers(r['reason'])}"
                                                                   for r in near))
    cpgp, _, route, floors, res = min(solved, key=lambda s: (s[0], s[1]))  # (res.kappa2: its route's factors)
    p = route.pass_probability(res.amplitudes_um)
    uniform = uniform_comparison_parts(problem, per_ring, factor, base, uniform_um)
    doc = {"route": route.name, "steps": list(route.steps), "route_cost": route.cost,
           "capability_factor": factor, "spec_yield": route.spec_yield(res.amplitudes_um),
           "cost_per_good_part": cpgp, "governing_order": int(problem.orders[int(np.argmin(p))]),
           "governing_part": problem.columns[int(np.argmin(p))][0],
           "floors_um": [float(x) for x in floors[:problem.low_count]], "distribution": "rayleigh",
           "quantile": route.quantile,
           "catalog": label, "uniform": uniform,
           "routes": sorted(rows, key=lambda r: (not r["feasible"], r["cost_per_good_part"] or math.inf)),
           "seconds": seconds}
    if problem.high_columns:  # the test rig's high orders (the spec's test_rig block holds their amplitudes)
        # (keyed by order, "<part> <order>" for the inner race's and the balls')
        doc["high_order_floors_um"] = {(str(k) if p == "outer" else f"{p} {k}"): float(floors[j])
                                       for j in problem.high_columns for p, k in [problem.columns[j]]}
    doc.update(_per_part_document(problem, route, floors, res))
    if uniform and uniform.get("cost_per_good_part"):
        doc["saving_over_uniform"] = 1.0 - cpgp / uniform["cost_per_good_part"]
    return RouteSelection(res, route, floors, doc)


def _per_part_document(problem: AllocationProblem, route, floors, res) -> dict:
    """A whole bearing's route block: per ring its route, yield and floors; the balls held where the cost model
    alone puts them (no route: the catalog holds raceway processes)."""
    y = route.part_yield(res.amplitudes_um)
    doc = {"per": " and ".join(PART_WORDS[q] for q, _ in route.per_part),  # what one good unit is
           "parts": {q: {"route": r.name, "steps": list(r.steps), "route_cost": r.cost, "spec_yield": y[q],
                         "cost_per_good_part": r.cost / y[q],
                         "floors_um": [float(floors[j]) for j in problem.part_columns(q) if j < problem.low_count]}
                     for q, r in route.per_part}}
    if "ball" in problem.parts:  # ("process" in their binding)
        doc["balls"] = {"route": None, "held_at": "the cost model's allocation without routes (the catalog holds "
                        "raceway processes)", "floors_um": [float(floors[j]) for j in problem.part_columns("ball")]}
    return doc


def route_spec(problem: AllocationProblem, settings, source, process: str, catalog=None,
               capability_factor: float = DEFAULT_CAPABILITY_FACTOR, cross_check: bool = False):
    """The spec of a process-aware allocation on a built problem: (Spec, SolveResult). The uniform cap is the
    problem's own (its settings' floors); ``cross_check`` re-solves the chosen route with Clarabel and records
    both yields (a failed cross-check warns with ``allocator.CrossCheckWarning``)."""
    if not isinstance(process, str) or not process.strip():
        raise InvalidInputError("process", process, "must be 'auto' or a route name of the catalog")
    kappa2 = None
    if problem.statistical:  # quantile factors at the cost model's statistical spec, for the uniform cap
        kappa2 = solve(problem, "ipopt", cross_check=False, settings=settings)[0].kappa2
    u = uniform_equivalent(problem, settings, kappa2=kappa2)
    chosen = select_route(problem, process.strip(), catalog, capability_factor, settings, uniform_um=u)
    result, route, floors = chosen.result, chosen.route, chosen.floors
    check = None
    if cross_check:
        try:
            convex = solve_route(problem, route, floors, settings=settings, solver="clarabel", kappa2=result.kappa2)
            y_c, y_i = route.spec_yield(convex.amplitudes_um), route.spec_yield(result.amplitudes_um)
            check = {"solver": "clarabel", "status": convex.status, "seconds": convex.seconds,
                     "spec_yield": y_c, "ipopt_spec_yield": y_i,
                     "relative_difference_yield": abs(y_c - y_i) / y_i,
                     "max_relative_difference": float(np.max(np.abs(convex.amplitudes_um - result.amplitudes_um)
                                                             / result.amplitudes_um)),
                     "tolerance": YIELD_CROSS_CHECK_TOLERANCE,
                     "within_tolerance": bool(abs(y_c - y_i) / y_i <= YIELD_CROSS_CHECK_TOLERANCE),
                     "note": "the yield is flat near 1, so amplitudes of similar yield may differ; the yields "
                             "are what must agree"}
        except SolverError as exc:
            check = {"solver": "clarabel", "status": "failed", "message": str(exc)}
        disagreement = cross_check_disagreement(check)
        if disagreement is not None:
            warnings.warn(disagreement, CrossCheckWarning, stacklevel=3)
    spec = build_spec(problem, result, check, settings, source, process=chosen.document, uniform_um=u,
                      lower=floors)  # the spec's floors are the route's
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


def uniform_comparison_parts(problem, routes, factor: float, base_um, uniform_um: float | None):
    """The uniform spec (cap ``uniform_um`` on every order of every part) with each ring made by its cheapest
    route per good part whose floors lie within the cap: the cost per good bearing is the rings' sum. ``routes``:
    ring -> its routes over its own orders (or one list for every ring)."""
    if not uniform_um:
        return None
    rings = [p for p in problem.parts if p in ROUTED_PARTS]
    chosen, total = {}, 0.0
    for part in rings:
        base = np.asarray(base_um, dtype=float)[problem.part_columns(part)]
        best = uniform_comparison(routes[part] if isinstance(routes, dict) else routes, factor, base, uniform_um)
        if not best or not best.get("route"):
            return {"route": None, "route_cost": None, "spec_yield": None, "cost_per_good_part": None,
                    "cap_um": float(uniform_um), "reason": f"no route's floors (capability x {factor:g}) lie "
                    f"within the uniform cap on the {part} race"}
        chosen[part] = best
        total += best["cost_per_good_part"]
    y = float(np.prod([b["spec_yield"] for b in chosen.values()]))
    names = {b["route"] for b in chosen.values()}
    return {"route": names.pop() if len(names) == 1 else "; ".join(f"{p}: {b['route']}" for p, b in chosen.items()),
            "route_cost": float(sum(b["route_cost"] for b in chosen.values())), "spec_yield": y,
            "cost_per_good_part": total, "cap_um": float(uniform_um), "parts": chosen}


def reason_excess(reason: str) -> float:
    """value / limit of an infeasibility reason 'reaches V unit (limit L unit)' (inf when it has none)."""
    import re

    m = re.search(r"reaches ([0-9.eE+-]+) \S+ \(limit ([0-9.eE+-]+)", reason or "")
    return float(m.group(1)) / float(m.group(2)) if m else math.inf


def reason_numbers(reason: str) -> str:
    """The numbers of an infeasibility reason, without the key it is reported under."""
    text = reason.split(" is not allowed: ", 1)[-1]
    return text.replace("cannot be met: ", "")
