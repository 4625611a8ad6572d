"""IPOPT through CasADi: the nonlinear allocation on the surrogates (and a route's spec yield)."""

from __future__ import annotations

import math
import time
import weakref

import numpy as np

from surrogate.errors import InvalidInputError, SolverError

from .problem import AllocationProblem
from .result import SolveResult, bounds_active

LIMITED_MEMORY_ITERATIONS = 200
"""Iterations an IPOPT with a limited-memory Hessian gets before the exact Hessian takes over: a few times what
it takes where it converges (``benchmarks/bench_whole_bearing.py`` prints it); where it stalls, it stalls for
hundreds."""
class IpoptBackend:
    """IPOPT through CasADi's nlpsol, for one problem: its assembly (the problem's symbolic expressions, with the
    statistical factors as parameters), its caches (one nlpsol per response and Hessian, the route-yield NLP, the
    constraint Jacobian IPOPT built) and its status mapping (:func:`solve_ipopt`). One backend per problem, kept
    beside it (:meth:`of`), never in it: the problem stays an immutable structure."""

    name = "ipopt"
    _of: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()

    def __init__(self, problem: AllocationProblem):
        self.problem = problem
        self.solvers: dict = {}
        self.jacobians: dict = {}

    @classmethod
    def of(cls, problem: AllocationProblem) -> "IpoptBackend":
        """The problem's backend, built on first use."""
        if problem not in cls._of:
            cls._of[problem] = cls(problem)
        return cls._of[problem]

    def solver(self, response=None, tol: float = 1e-10, max_iter: int = 500, hessian: str | None = None):
        """The nlpsol of the problem on ``response`` (its construction dominates a solve, so it is built once);
        ``hessian``: IPOPT's Hessian approximation, the problem's own (``problem.hessian``) by default."""
        import casadi as ca

        problem = self.problem
        hessian = hessian or problem.hessian
        key = problem.response_key(response)
        if hessian != problem.hessian:
            key = (key, hessian)
        if key not in self.solvers:
            a, g, f, kappa2 = problem.symbolic(response)
            # adaptive barrier updates: fewer iterations than the monotone default, same optimum
            opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes", "ipopt.tol": tol,
                    "ipopt.max_iter": max_iter if hessian == "exact" else min(max_iter, LIMITED_MEMORY_ITERATIONS),
                    "ipopt.mu_strategy": "adaptive", "ipopt.hessian_approximation": hessian}
            self.solvers[key] = ca.nlpsol("allocate", "ipopt", {"x": a, "f": f, "g": g, "p": kappa2}, opts)
            # its constraint Jacobian, (x, p) -> (g, dg/dx), serves the evaluator (no second derivation)
            self.jacobians[key] = self.solvers[key].get_function("nlp_jac_g")
        return self.solvers[key]

    def yield_solver(self, tol: float | None = None, max_iter: int = 500):
        """The nlpsol of a route's spec yield (:mod:`allocator.allocation.routes`), built once for both stages:
        minimise m_y L(a) + m_c cost(a) subject to g and L(a) <= bound, where
        L = -s sum_k log(1 - exp(-w_k a_k^2)) with w_k = 1 / (2 sigma_k^2); the parameters (after the statistical
        factors) are w, the scale s and the stage's weights (m_y, m_c): (1, 0) maximises the yield (bound = inf),
        (0, 1) widens the spec by the cost model with the yield held by the bound."""
        import casadi as ca

        problem = self.problem
        if "yield" not in self.solvers:
            a, g, _, kappa2 = problem.symbolic(None)
            n = len(problem.orders)
            w = ca.MX.sym("w", n)
            scale = ca.MX.sym("s")
            m = ca.MX.sym("m", 2)
            lost = -scale * ca.sum1(ca.log(1.0 - ca.exp(-w * a ** 2)))
            f = m[0] * lost + m[1] * problem.cost_expression(a)
            opts = {"ipopt.print_level": 0, "print_time": False, "ipopt.sb": "yes",
                    "ipopt.tol": problem.yield_tol if tol is None else tol, "ipopt.max_iter": max_iter,
                    "ipopt.mu_strategy": "adaptive"}
            self.solvers["yield"] = ca.nlpsol("allocate_yield", "ipopt",
                                              {"x": a, "f": f, "g": ca.vertcat(g, lost),
                                               "p": ca.vertcat(kappa2, w, scale, m)}, opts)
        return self.solvers["yield"]

    def evaluator(self, response=None):
        """(A, kappa2=None) -> (normalised g, cost, dg/dA): the Jacobian IPOPT built where there is one (on the
        whole bearing differentiating the graph once more costs as much as building it), else the problem's."""
        import casadi as ca

        problem = self.problem
        key = ("evaluator", problem.response_key(response))
        if key not in self.solvers:
            jacobian = self.jacobians.get(problem.response_key(response))
            if jacobian is None:
                self.solvers[key] = problem.evaluator(response)
            else:
                a, _, f, _ = problem.symbolic(response)
                cost = ca.Function("cost", [a], [f])

                def evaluate(amplitudes, factors=None):
                    values, dg = jacobian(amplitudes, problem.unit_factors() if factors is None else factors)
                    return values, cost(amplitudes), dg

                self.solvers[key] = evaluate
        return self.solvers[key]

    def solve(self, **kwargs) -> "SolveResult":
        return solve_ipopt(self.problem, **kwargs)


def ipopt_solver(problem: AllocationProblem, response=None, tol: float = 1e-10, max_iter: int = 500,
                 hessian: str | None = None):
    """The problem's nlpsol (:meth:`IpoptBackend.solver`)."""
    return IpoptBackend.of(problem).solver(response, tol, max_iter, hessian)


def evaluator_of(problem: AllocationProblem, response=None):
    """(A, kappa2=None) -> (normalised g, cost, dg/dA) of the problem, kept with its IPOPT backend
    (:meth:`IpoptBackend.evaluator`)."""
    return IpoptBackend.of(problem).evaluator(response)


def log_yield_terms(a, sigma) -> np.ndarray:
    """log F_k(a_k) of Rayleigh distributions of scale ``sigma`` [um]."""
    return np.log(-np.expm1(-(np.asarray(a, float) / np.asarray(sigma, float)) ** 2 / 2.0))


def solve_ipopt(problem: AllocationProblem, warm_start=None, response=None, settings=None,
                yield_sigma=None, yield_loss: float = 1e-6, yield_reference: float | None = None,
                lower=None, upper=None, kappa2=None) -> SolveResult:
    """IPOPT on the surrogate (or on ``response``, e.g. a :class:`LinearResponse` for cross-checks).

    ``settings`` may change limit values (not the structure: orders, speeds, coupling bands) for what-ifs.
    ``yield_sigma`` [um], one per order: maximise the spec yield of Rayleigh-distributed amplitudes of these
    scales instead of minimising the cost model (:mod:`allocator.allocation.routes`), then widen the spec by the cost model
    while -log(yield) stays within ``yield_loss`` of its optimum (the yield is flat near 1: without this second
    stage orders that barely matter would be held tight for a part per billion of yield) and, when given, within
    ``yield_reference`` (the -log(yield) of another spec that must not be beaten, e.g. the uniform one); the
    objective reported is the cost model's. ``lower``, ``upper`` [um]: bounds other than the problem's (a
    route's floors); ``kappa2``: the statistical mode's factors (default 1). The problem is never changed.
    """
    lb = problem.lower if lower is None else np.asarray(lower, dtype=float)
    ub = problem.upper if upper is None else np.asarray(upper, dtype=float)
    factors = problem.unit_factors() if kappa2 is None else np.asarray(kappa2, dtype=float)
    if warm_start is None:
        # a cold start a quarter of the way from the floors to the bounds (log scale): the geometric mean of the
        # two breaks the limits fifty-fold, and on the whole bearing, whose races' products grow with the
        # amplitudes squared, IPOPT spent 40 of its 56 iterations regaining feasibility (9 from here; outer
        # race alone 9 instead of 12, same optimum)
        x0 = lb ** 0.75 * np.maximum(ub, lb) ** 0.25
    else:
        x0 = np.clip(np.asarray(warm_start, dtype=float), lb, ub)
    ubg = problem.upper_bounds(settings)
    before = 0  # iterations of a first stage (a limited-memory solve the exact Hessian polished)
    if yield_sigma is None:
        solver, p = ipopt_solver(problem, response), factors
        unscale = 1.0
        hessian = problem.hessian
        t0 = time.perf_counter()
        sol = solver(x0=x0, lbx=lb, ubx=ub, lbg=-np.inf, ubg=ubg, p=p)
        if not solver.stats().get("success", False) and problem.hessian != "exact":
            # a limited-memory Hessian can stall where limits bind hard (the whole bearing at a radial limit of
            # 0.004 um: 500 iterations; the exact one converges in 41): the exact Hessian decides
            hessian = "exact"
            solver = ipopt_solver(problem, response, hessian=hessian)
            sol = solver(x0=x0, lbx=lb, ubx=ub, lbg=-np.inf, ubg=ubg, p=p)
        elif solver.stats().get("return_status") == "Solved_To_Acceptable_Level" and hessian != "exact":
            # the limited-memory Hessian stops at the acceptable tolerance where the optimum is flat (a tilting
            # shaft's many line terms: 49 iterations): the exact one polishes from there to the full tolerance
            polish = ipopt_solver(problem, response, hessian="exact")
            again = polish(x0=np.array(sol["x"]).ravel(), lbx=lb, ubx=ub, lbg=-np.inf, ubg=ubg, p=p)
            if polish.stats().get("return_status") == "Solve_Succeeded":
                before = int(solver.stats().get("iter_count", 0))
                solver, sol, hessian = polish, again, "exact"
    else:
        if response is not None:
            raise InvalidInputError("response", type(response).__name__, "the yield objective runs on the surrogate")
        sigma = np.asarray(yield_sigma, dtype=float)
        unscale = max(1e-300, -float(np.sum(log_yield_terms(lb, sigma))))
        hessian = "exact"
        solver = IpoptBackend.of(problem).yield_solver()
        p = np.concatenate([factors, 1.0 / (2.0 * sigma ** 2), [1.0 / unscale]])
        t0 = time.perf_counter()
        sol = solver(x0=x0, lbx=lb, ubx=ub, lbg=-np.inf, ubg=np.concatenate([ubg, [np.inf]]),
                     p=np.concatenate([p, [1.0, 0.0]]))
        if not solver.stats().get("success", False):
            raise SolverError(f"IPOPT (spec yield) failed: {solver.stats().get('return_status')}; no spec written")
        x1 = np.array(sol["x"]).ravel()
        best = float(sol["f"]) * unscale  # -log(yield) at the optimum
        bound = best + yield_loss
        if yield_reference is not None:
            bound = max(best, min(bound, yield_reference))
        sol = solver(x0=x1, lbx=lb, ubx=ub, lbg=-np.inf, ubg=np.concatenate([ubg, [bound / unscale]]),
                     p=np.concatenate([p, [0.0, 1.0]]))
        unscale = 1.0
    seconds = time.perf_counter() - t0
    stats = solver.stats()
    status = stats.get("return_status", "unknown")
    success = bool(stats.get("success", False))
    if not success:
        raise SolverError(f"IPOPT failed: {status} after {stats.get('iter_count', '?')} iterations; no spec written")
    if not math.isfinite(float(sol["f"])) or not np.all(np.isfinite(np.array(sol["x"]))):
        raise SolverError(f"IPOPT ended on a non-finite cost ({float(sol['f'])}) or amplitude: the cost model "
                          f"({problem.settings.cost.model}) cannot be evaluated there; no spec written")
    x = within_limits(problem, np.array(sol["x"]).ravel(), ubg, response, lb, factors)
    lam_x = np.array(sol["lam_x"]).ravel()
    lo, hi = bounds_active(lb, ub, x, -lam_x, lam_x)
    lam_g = np.array(sol["lam_g"]).ravel()[:len(problem.constraints)]
    return SolveResult("ipopt", True, status, f"IPOPT: {status}", x, float(sol["f"]) * unscale,
                       np.maximum(lam_g, 0.0) * unscale, lo, hi,
                       before + int(stats.get("iter_count", 0)), seconds,
                       {"t_wall_total": stats.get("t_wall_total"), "warm_started": warm_start is not None,
                        "hessian": hessian}, None if kappa2 is None else factors)


ROUND_OFF = 1e-6
"""The largest relative excess over a limit that :func:`within_limits` takes for the solver's round-off (IPOPT
relaxes every bound by 1e-8 of its value); more is a real violation and is left for the caller's checks."""


def within_limits(problem: AllocationProblem, x: np.ndarray, ubg: np.ndarray, response=None, lower=None,
                  kappa2=None) -> np.ndarray:
    """``x`` [um] moved towards the floors until no requirement exceeds its limit: a spec never states a
    tolerance above its own limit (IPOPT's solution may exceed a limit by its round-off, a roundness of
    1.00000001 um for a limit of 1 um). Each amplitude keeps its floor; the amplitudes above it shrink by one
    factor (every requirement grows with the amplitudes), at most :data:`ROUND_OFF` relative."""
    lower = np.minimum(problem.lower if lower is None else lower, x)
    values = problem.constraint_values(response)
    positive = ubg > 0
    for shrink in (0.0, 2e-9, 1e-8, 1e-7, ROUND_OFF):
        y = lower + (1.0 - shrink) * (x - lower)
        g = values(y, kappa2)
        if np.all(g[positive] <= ubg[positive]):
            return y
    return x
