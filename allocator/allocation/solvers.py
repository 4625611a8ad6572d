"""The solvers behind one face: ``solve(problem, solver="ipopt" | "clarabel")`` -> :class:`SolveResult`.

- ``ipopt``: CasADi + IPOPT on the nonlinear surrogate (exact first and second derivatives from CasADi),
  amplitudes in micrometres; warm-started from the convex solution when one is given.
- ``clarabel``: cvxpy + Clarabel on the convex variant: responses linear in amplitude (the surrogate's
  small-amplitude sensitivities), vibration limits as second-order cones, reciprocal-power cost as power
  cones (exponential cost as exponential cones), coupling, roundness and contact as linear constraints.

A failed solve raises :class:`~surrogate.errors.SolverError`; nothing is returned that could pass for a
solution.
"""

from __future__ import annotations

import math
import pickle
import time
import warnings
import weakref
from dataclasses import dataclass, field

import numpy as np

from surrogate.errors import InvalidInputError, SolverError

from ..background import beside, parallel_available, prepare, take
from .combination import Kind
from .problem import AllocationProblem
from .responses import LinearResponse
from .statistical import solve_statistical


@dataclass(frozen=True)
class SolveResult:
    """One result type for every solver.

    Attributes
    ----------
    amplitudes_um : ndarray
        Allowed amplitude per order of ``problem.orders`` [um].
    multipliers : ndarray
        Lagrange multipliers of the normalised constraints (>= 0).
    lower_active, upper_active : ndarray of bool
        Bounds (process floor; loss-of-contact domain) that hold an order.
    """

    solver: str
    success: bool
    status: str
    message: str
    amplitudes_um: np.ndarray
    objective: float
    multipliers: np.ndarray
    lower_active: np.ndarray
    upper_active: np.ndarray
    iterations: int
    seconds: float
    stats: dict = field(default_factory=dict)
    kappa2: np.ndarray | None = None
    """The statistical factors the solve used, one per constraint (None: 1, the worst-case mode)."""


def _bounds_active(lower, upper, a, mult_lower=None, mult_upper=None):
    lo = (a <= lower * (1 + 1e-6) + 1e-12)
    hi = (a >= upper * (1 - 1e-6) - 1e-12)
    if mult_lower is not None:
        lo &= mult_lower > 1e-9
    if mult_upper is not None:
        hi &= mult_upper > 1e-9
    return lo, hi


LIMITED_MEMORY_ITERATIONS = 200
"""Iterations an IPOPT with a limited-memory Hessian gets before the exact Hessian takes over: a few times what
it takes where it converges (``benchmarks/bench_whole_bearing.py`` prints it); where it stalls, it stalls for
hundreds."""
TANGENTS = 40
"""Tangent points per order of the convex variant's log-yield."""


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


class ClarabelBackend:
    """cvxpy with Clarabel on the convex variant (:func:`solve_clarabel`): its assembly is :class:`_ConvexModel`,
    built per solve (its parameters are the intermodulation fixed point's)."""

    name = "clarabel"

    def __init__(self, problem: AllocationProblem):
        self.problem = problem

    @classmethod
    def of(cls, problem: AllocationProblem) -> "ClarabelBackend":
        return cls(problem)

    def solve(self, **kwargs) -> "SolveResult":
        return solve_clarabel(self.problem, **kwargs)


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
    x = within_limits(problem, np.array(sol["x"]).ravel(), ubg, response, lb, factors)
    lam_x = np.array(sol["lam_x"]).ravel()
    lo, hi = _bounds_active(lb, ub, x, -lam_x, lam_x)
    lam_g = np.array(sol["lam_g"]).ravel()[:len(problem.constraints)]
    return SolveResult("ipopt", True, status, f"IPOPT: {status}", x, float(sol["f"]) * unscale,
                       np.maximum(lam_g, 0.0) * unscale, lo, hi,
                       int(stats.get("iter_count", 0)), seconds,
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


def solve_clarabel(problem: AllocationProblem, response: LinearResponse | None = None,
                   settings=None, fixed_point_iterations: int = 4, yield_sigma=None, lower=None, upper=None,
                   kappa2=None) -> SolveResult:
    """cvxpy + Clarabel on the convex variant (linear responses), same normalised constraints and bounds.

    The intermodulation terms (bilinear, not convex) enter as constants evaluated at the previous solution:
    the problem is re-solved ``fixed_point_iterations`` times (they are a few per cent of the lines).
    ``yield_sigma``: maximise the spec yield instead (its concave log written by tangents, see
    :mod:`allocator.allocation.routes`). ``lower``, ``upper``, ``kappa2``: as :func:`solve_ipopt`'s.
    """
    response = response or problem.linear
    lb = problem.lower if lower is None else np.asarray(lower, dtype=float)
    model = _ConvexModel(problem, response, settings, yield_sigma, lb,
                         problem.upper if upper is None else np.asarray(upper, dtype=float), kappa2)
    total_s = 0.0
    a_prev = None
    iters = 0
    for _ in range(fixed_point_iterations if problem.pairs else 1):
        for _damping in range(8):
            try:
                res = model.solve(a_prev)
                break
            except SolverError:
                if a_prev is None:
                    raise
                # offsets taken at too large amplitudes can overshoot: pull them towards the floors and retry
                a_prev = np.sqrt(a_prev * lb)
        else:
            raise SolverError("Clarabel: the intermodulation fixed point found no feasible iterate; no spec written")
        total_s += res.seconds
        iters += res.iterations
        if a_prev is not None and np.max(np.abs(res.amplitudes_um - a_prev) / res.amplitudes_um) < 1e-7:
            a_prev = res.amplitudes_um
            break
        a_prev = res.amplitudes_um
    return SolveResult(res.solver, res.success, res.status, res.message, res.amplitudes_um, res.objective,
                       res.multipliers, res.lower_active, res.upper_active, iters, total_s, res.stats, kappa2)


class _ConvexModel:
    """The convex variant as one cvxpy problem, built once: the intermodulation fixed point only changes the
    equivalent amplitudes, a cvxpy Parameter, so the problem is canonicalised once (DPP) and every later solve
    goes straight to Clarabel (``benchmarks/bench_allocate.py`` times it)."""

    def __init__(self, problem, response, settings, yield_sigma, lower, upper, kappa2):
        import cvxpy as cp

        self.problem = problem
        self.bounds = (lower, upper)
        self.ubg = ubg = problem.upper_bounds(settings)
        n = len(problem.orders)
        x_var = cp.Variable(n, name="amplitude_per_ref")
        self.a_ref = a_ref = float(np.sqrt(lower * np.maximum(upper, lower)).mean())
        a = a_ref * x_var  # variables of order 1 (Clarabel stalls on ~1e-3 um variables with a ~1e3 cost)
        n_eq = len(problem.rule.equivalent_orders)
        self.eq = cp.Parameter(n_eq, name="equivalent_amplitude_um", value=np.zeros(n_eq)) if n_eq else None
        self.cons = convex_constraints(problem, a, response, ubg, self.eq, kappa2)
        self.lower = x_var >= lower / a_ref
        self.upper = x_var <= upper / a_ref
        cost = problem.settings.cost
        extra = []
        if yield_sigma is not None:
            objective, extra, scale = _convex_log_yield(problem, a, np.asarray(yield_sigma, dtype=float), lower,
                                                        upper)
        elif cost.model == "reciprocal_power":
            objective = n * cost.a + cost.b * a_ref ** (-cost.p) * cp.sum(cp.power(x_var, -cost.p))
        elif cost.model == "exponential":
            objective = n * cost.a + cost.b * cp.sum(cp.exp(-a / cost.scale_um))
        else:
            objective = _convex_table(cost, a, n)
        if yield_sigma is None:
            # O(1) objective: Clarabel stalls short of full accuracy on the raw ~1e3 cost with ~1e-3 um variables
            scale = n * float(cost.value(0.01, np_=np))
        self.scale = scale
        self.x_var = x_var
        self.prob = cp.Problem(cp.Minimize(objective / scale), self.cons + [self.lower, self.upper] + extra)

    def solve(self, a_prev) -> SolveResult:
        import cvxpy as cp

        problem, scale, a_ref = self.problem, self.scale, self.a_ref
        if self.eq is not None:
            eq = problem.equivalent_amplitudes(a_prev) if a_prev is not None else {}
            self.eq.value = np.array([eq.get(m, 0.0) for m in problem.rule.equivalent_orders])
        t0 = time.perf_counter()
        try:
            with warnings.catch_warnings():  # cvxpy warns on inaccurate solutions; the status is checked below
                warnings.simplefilter("ignore", UserWarning)
                self.prob.solve(solver=cp.CLARABEL)
        except cp.error.SolverError as exc:
            raise SolverError(f"Clarabel failed: {exc}; no spec written") from None
        seconds = time.perf_counter() - t0
        status = self.prob.status
        if status not in (cp.OPTIMAL,):
            raise SolverError(f"Clarabel failed: status {status}; no spec written")
        x = a_ref * np.asarray(self.x_var.value, dtype=float)
        mult = scale * np.array([float(np.atleast_1d(c.dual_value)[0]) for c in self.cons])
        # the SOC rows were written as ||.|| <= sqrt(bound): convert to multipliers of the squared form g <= bound
        for j, c in enumerate(problem.constraints):
            if problem.squared(c) and self.ubg[j] > 0:
                mult[j] = mult[j] / (2.0 * math.sqrt(self.ubg[j]))
        lo, hi = _bounds_active(*self.bounds, x, np.asarray(self.lower.dual_value) * scale / a_ref,
                                np.asarray(self.upper.dual_value) * scale / a_ref)
        st = self.prob.solver_stats
        return SolveResult("clarabel", True, status, f"Clarabel: {status}", x, float(self.prob.value) * scale,
                           np.maximum(mult, 0.0), lo, hi, int(st.num_iters or 0), seconds,
                           {"solve_time": st.solve_time})


def convex_values(problem: AllocationProblem, a, response: LinearResponse, eq: dict[int, float],
                  normalised: bool = False, kappa2=None) -> list:
    """The constraint values as cvxpy expressions of the amplitudes ``a`` [um], by the one combination rule:
    the RMS kinds as the 2-norm of the line vector (so that ``value <= limit`` is a second-order cone), the
    others as in :meth:`AllocationProblem.constraint_vector`. Intermodulation enters through the equivalent
    amplitudes ``eq`` (constants: the convex variant takes them at the previous iterate). ``normalised``
    divides every value by its limit inside the expression (better conditioned cones for Clarabel)."""
    import cvxpy as cp

    rule = problem.rule
    if isinstance(eq, dict):
        e = np.array([eq.get(n, 0.0) for n in rule.equivalent_orders]) if eq else None
    else:  # a cvxpy Parameter (or None): the fixed point's equivalent amplitudes, one per equivalent order
        e = eq
    columns = problem.term_columns()
    n = len(problem.orders)
    out = []
    for i_c, c in enumerate(problem.constraints):
        w = 1.0 / c.limit if normalised else 1.0
        kappa = math.sqrt(kappa2[i_c]) if problem.statistical and kappa2 is not None else 1.0
        if c.kind in (Kind.ROUNDNESS, Kind.CONTACT):
            out.append((problem.plain_row(c) * w) @ a)
            continue
        # the line vector v = M a + E e, its matrices summed over the rule's blocks in numpy: one product per
        # constraint for cvxpy to canonicalise, not one per block and term
        blocks, squared = problem.blocks(c)
        m_total = np.zeros((blocks[0][1].shape[0], n))
        e_total = None
        for key, m_o, m_e in blocks:
            g = problem.weighed_gains(response, c, key, m_o)
            np.add.at(m_total.T, columns, (m_o * g * w).T)
            if e is not None and m_e.size:
                e_block = m_e * (problem.equivalent_gains(c.speed_rpm, key) * w)
                e_total = e_block if e_total is None else e_total + e_block
        v = m_total @ a
        if e_total is not None:
            v = v + e_total @ e
        out.append(kappa * cp.norm(v, 2) if squared else v[0])
    return out


def convex_constraints(problem: AllocationProblem, a, response: LinearResponse, ubg: np.ndarray, eq,
                       kappa2=None) -> list:
    """cvxpy constraints value / limit <= bound (RMS kinds: norm / limit <= sqrt(bound))."""
    out = []
    for c, val, bound in zip(problem.constraints, convex_values(problem, a, response, eq, normalised=True,
                                                                kappa2=kappa2), ubg):
        out.append(val <= (math.sqrt(bound) if problem.squared(c) else bound))
    return out


def _convex_log_yield(problem, a, sigma, lower, upper):
    """(-sum t, tangent constraints, scale): t_k below every tangent of the concave log F_k at a geometric grid
    of amplitudes from the floor to the upper bound, an outer approximation touching log F_k at each point."""
    import cvxpy as cp

    n = len(problem.orders)
    t = cp.Variable(n, name="log_pass_probability")
    # above 12 sigma log F < -e^-72: the tangents span the floor to there (or the upper bound)
    top = np.maximum(np.minimum(upper, 12.0 * sigma), lower * (1 + 1e-9))
    pts = np.geomspace(lower, top, TANGENTS, axis=1)
    w = 1.0 / (2.0 * sigma ** 2)
    g = log_yield_terms(pts, sigma[:, None])
    dg = 2.0 * w[:, None] * pts * np.exp(-w[:, None] * pts ** 2 - g)  # (log F)' = f / F
    scale = max(1e-300, -float(np.sum(g[:, 0])))
    cons = [t <= g[:, j] + cp.multiply(dg[:, j], a - pts[:, j]) for j in range(TANGENTS)]
    return -cp.sum(t), cons, scale


def _convex_table(cost, a, n):
    import cvxpy as cp

    xs = [r[0] for r in cost.table]
    ys = [r[1] for r in cost.table]
    slopes = [(y2 - y1) / (x2 - x1) for (x1, y1), (x2, y2) in zip(cost.table, cost.table[1:])]
    if any(s2 < s1 - 1e-12 for s1, s2 in zip(slopes, slopes[1:])):
        raise InvalidInputError("cost.table", [list(r) for r in cost.table],
                                "is not convex; the convex solver cannot use it (use --solver ipopt)")
    pieces = [slopes[i] * (a - xs[i]) + ys[i] for i in range(len(slopes))]
    return cp.sum(cp.maximum(*pieces)) if len(pieces) > 1 else cp.sum(pieces[0])


SOLVERS = {"ipopt": IpoptBackend, "clarabel": ClarabelBackend}
"""The solver backends by name, one interface: ``Backend.of(problem).solve(**arguments) -> SolveResult``."""


def solve(problem: AllocationProblem, solver: str = "ipopt", cross_check: bool = True, settings=None, idle=None):
    """Solve with the named backend; IPOPT is cross-checked against Clarabel.

    The cross-check runs in a process beside IPOPT (:mod:`allocator.background`; in this process where fork is
    not available, and then IPOPT is warm-started from it). Should a cold IPOPT fail, it is run again from the
    convex solution before the failure is reported. ``idle``, a callable, is called once with IPOPT's result when
    IPOPT is done, before the cross-check running beside it is waited for (the command line draws its figures
    there); never when nothing runs beside.

    Returns
    -------
    (SolveResult, dict or None) : the result and the cross-check. A failed cross-check is recorded as
    ``{"solver": "clarabel", "status": "failed", "message": ...}``.
    """
    if solver not in SOLVERS:
        raise InvalidInputError("solver", solver, f"must be one of {', '.join(SOLVERS)}")
    parallel = solver == "ipopt" and cross_check and not problem.statistical and parallel_available()
    prepared = take(CROSS_CHECK) if parallel else None
    if not parallel:
        problem.check_feasible_at_floors(settings=settings)
        if problem.statistical:
            return _solve_statistical(problem, solver, cross_check, settings)
        if solver == "clarabel":
            return solve_clarabel(problem, settings=settings), None
        if not cross_check:
            return solve_ipopt(problem, settings=settings), None
        convex, failure = _convex_or_failure(problem, settings)
        warm = None if convex is None else convex.amplitudes_um
        result = solve_ipopt(problem, warm_start=warm, settings=settings)
        return result, _cross_check(result, convex, failure, problem)
    pending = None
    if prepared is not None:  # a process that imported cvxpy while the problem was built: the problem goes to it
        try:
            pending = prepared.send(_convex_or_failure, problem.detached(), settings)
        except (pickle.PicklingError, TypeError, AttributeError):  # a problem that cannot travel: fork instead
            prepared.cancel()
    if pending is None:
        pending = beside(_convex_or_failure, problem, settings)
    try:
        problem.check_feasible_at_floors(settings=settings)
        result = solve_ipopt(problem, settings=settings)
    except SolverError:
        convex, failure = pending.result()
        if convex is None:
            raise
        result = solve_ipopt(problem, warm_start=convex.amplitudes_um, settings=settings)
    except BaseException:
        pending.cancel()
        raise
    if idle is not None:
        try:
            idle(result)
        except BaseException:
            pending.cancel()
            raise
    convex, failure = pending.result()
    return result, _cross_check(result, convex, failure, problem)


CROSS_CHECK = "convex cross-check"
"""The kind of prepared process (:func:`allocator.background.prepare`) :func:`solve` sends its cross-check to:
prepare it with :func:`prepare_cross_check`."""


def prepare_cross_check() -> None:
    """Fork the convex cross-check's process now, importing cvxpy (most of a cold job's start-up) while this process
    builds the problem; the next :func:`solve` with a cross-check beside IPOPT sends it the problem. The caller
    ends with :func:`allocator.background.release`."""
    prepare(CROSS_CHECK, _import_convex)


def _import_convex() -> None:
    import clarabel  # noqa: F401
    import cvxpy  # noqa: F401


def _convex_or_failure(problem: AllocationProblem, settings, kappa2=None) -> tuple[SolveResult | None, str | None]:
    """(Clarabel's result, None) or (None, why it failed): a failed cross-check is a record, not an error."""
    try:
        return solve_clarabel(problem, settings=settings, kappa2=kappa2), None
    except SolverError as exc:
        return None, str(exc)


def _solve_statistical(problem: AllocationProblem, solver: str, cross_check: bool, settings):
    """The statistical mode: quantile factors calibrated by Monte Carlo, re-solved to a fixed point."""
    if solver == "clarabel":
        once = lambda warm, kappa2: solve_clarabel(problem, settings=settings, kappa2=kappa2)  # noqa: E731
    else:
        once = lambda warm, kappa2: solve_ipopt(problem, warm_start=warm, settings=settings,  # noqa: E731
                                                kappa2=kappa2)
    result = solve_statistical(problem, once)
    if solver == "clarabel" or not cross_check:
        return result, None
    return result, _cross_check(result, *_convex_or_failure(problem, settings, result.kappa2), problem)


CROSS_CHECK_TOLERANCE = 0.10
"""The largest relative difference per order between the IPOPT spec and the convex (Clarabel) solution that the
cross-check accepts. The convex variant takes the surrogate's small-amplitude sensitivities and intermodulation
as a fixed point, so the two differ by the surrogate's nonlinearity at the allowed amplitudes, which grows where
intermodulation takes much of a budget (docs/model.md section 7, with figures). Beyond the tolerance the
cross-check warns (:class:`allocator.CrossCheckWarning`): the spec then rests on the nonlinear surrogate alone."""

YIELD_CROSS_CHECK_TOLERANCE = 1e-3
"""The largest relative difference of the spec yields (IPOPT against Clarabel) a route's cross-check accepts."""


def cross_check_disagreement(check: dict | None) -> str | None:
    """Why a cross-check record does not confirm its spec (failed, or beyond its tolerance); None when it does
    or when there is none."""
    if not check:
        return None
    if check.get("status") == "failed":
        return f"the convex cross-check failed ({check.get('message')}); the IPOPT spec stands unchecked"
    if check.get("within_tolerance", True):
        return None
    if "relative_difference_yield" in check:
        return (f"the convex cross-check's spec yield differs from the IPOPT spec's by "
                f"{check['relative_difference_yield']:.1e} (relative), more than its tolerance "
                f"{check['tolerance']:.0e}; the IPOPT spec stands, checked by the nonlinear surrogate alone")
    return (f"the convex cross-check differs from the IPOPT spec by {100 * check['max_relative_difference']:.0f} % "
            f"at order {check['worst_order']}, more than its tolerance {100 * check['tolerance']:.0f} %: the convex "
            "variant's linear responses do not hold at these amplitudes; the IPOPT spec stands, checked by the "
            "nonlinear surrogate alone (verify it by full simulation)")


def _order_label(problem: AllocationProblem, j: int):
    """Order ``j`` of the problem's amplitudes as a person names it: ``7``, or ``inner 7`` on a whole bearing."""
    columns = getattr(problem, "columns", None)
    if columns and len({part for part, _ in columns}) > 1:
        part, order = columns[j]
        return f"{part} {order}"
    return int(problem.orders[j])


def _cross_check(result: SolveResult, convex: SolveResult | None, failure: str | None,
                 problem: AllocationProblem) -> dict | None:
    """The cross-check record of an IPOPT result against the convex solution (or its failure)."""
    check = None
    if convex is not None:
        rel = np.abs(convex.amplitudes_um - result.amplitudes_um) / result.amplitudes_um
        worst = int(np.argmax(rel))
        check = {"solver": "clarabel", "status": convex.status, "seconds": convex.seconds,
                 "objective": convex.objective, "max_relative_difference": float(rel.max()),
                 "median_relative_difference": float(np.median(rel)),
                 "worst_order": _order_label(problem, worst),
                 "tolerance": CROSS_CHECK_TOLERANCE,
                 "within_tolerance": bool(rel.max() <= CROSS_CHECK_TOLERANCE),
                 "note": "the convex variant uses small-amplitude sensitivities; differences measure the "
                         "surrogate's nonlinearity at the allowed amplitudes"}
    elif failure is not None:
        check = {"solver": "clarabel", "status": "failed", "message": failure}
    return check
