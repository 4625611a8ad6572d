"""cvxpy with Clarabel: the convex variant of the allocation (linear responses, the intermodulation fixed point),
the cross-check of every IPOPT spec and a solver of its own."""

from __future__ import annotations

import math
import time
import warnings

import numpy as np

from surrogate.errors import InvalidInputError, SolverError

from .combination import Kind
from .ipopt import log_yield_terms
from .problem import AllocationProblem
from .responses import LinearResponse
from .result import SolveResult, bounds_active

TANGENTS = 40
"""Tangent points per order of the convex variant's log-yield."""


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


def solve_clarabel(problem: AllocationProblem, response: LinearResponse | None = None,
                   settings=None, fixed_point_iterations: int = 12, yield_sigma=None, lower=None, upper=None,
                   kappa2=None) -> SolveResult:
    """cvxpy + Clarabel on the convex variant (linear responses), same normalised constraints and bounds.

    The intermodulation terms (bilinear a_i a_j, not convex) enter linearised at the previous solution a0,
    a_i a_j ~ a0_i a_j + a0_j a_i - a0_i a0_j (first solve: without them), re-solved up to
    ``fixed_point_iterations`` times until the amplitudes settle: at the fixed point the linearised constraints
    have the values and gradients of the bilinear ones, so the convex variant's optimum satisfies the nonlinear
    problem's optimality conditions (the cross-check compares like with like; constants alone, as before, missed
    the products' gradient, 18 % apart from IPOPT on a tilting shaft whose products sit near a conical mode).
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
        self.eq = None
        if n_eq:  # the products linearised at the previous iterate (parameters a0 per pair: DPP, one per pair)
            self.pairs = i, j, e_rows = _pair_structure(problem)
            n_pairs = len(i)
            self.a0_i = cp.Parameter(n_pairs, name="a0_first", value=np.zeros(n_pairs))
            self.a0_j = cp.Parameter(n_pairs, name="a0_second", value=np.zeros(n_pairs))
            self.const = cp.Parameter(n_eq, name="equivalent_offset_um", value=np.zeros(n_eq))
            self.eq = e_rows @ (cp.multiply(self.a0_j, a[i]) + cp.multiply(self.a0_i, a[j])) + self.const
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
            self.a0_i.value, self.a0_j.value, self.const.value = _linearised_products(self.pairs, a_prev)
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
        lo, hi = bounds_active(*self.bounds, x, np.asarray(self.lower.dual_value) * scale / a_ref,
                                np.asarray(self.upper.dual_value) * scale / a_ref)
        st = self.prob.solver_stats
        return SolveResult("clarabel", True, status, f"Clarabel: {status}", x, float(self.prob.value) * scale,
                           np.maximum(mult, 0.0), lo, hi, int(st.num_iters or 0), seconds,
                           {"solve_time": st.solve_time})


def _pair_structure(problem: AllocationProblem):
    """(I, J, E) with the equivalent amplitudes e = E (a_I * a_J), E's rows the rule's equivalent orders."""
    i, j, names, e = problem.intermodulation.pair_matrix()
    row = {name: r for r, name in enumerate(names)}
    rows = np.array([e[row[key]] if key in row else np.zeros(e.shape[1]) for key in problem.rule.equivalent_orders])
    return np.asarray(i, dtype=int), np.asarray(j, dtype=int), rows


def _linearised_products(pairs, a0):
    """(a0_I, a0_J, c): the products linearised about ``a0`` [um], a_I a_J ~ a0_J a_I + a0_I a_J - a0_I a0_J,
    so e ~ E (a0_J a_I + a0_I a_J) + c with c = -E (a0_I a0_J); zeros without an ``a0`` (no products).
    ``pairs``: (I, J, E) of :func:`_pair_structure`."""
    i, j, rows = pairs
    if a0 is None:
        return np.zeros(len(i)), np.zeros(len(i)), np.zeros(rows.shape[0])
    a0 = np.asarray(a0, dtype=float)
    return a0[i], a0[j], -(rows @ (a0[i] * a0[j]))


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
        extra = problem.linear_rows(c)
        if c.kind == Kind.RIG_BAND:  # worst case in either mode (rows straight from the amplitudes)
            out.append(cp.norm((extra * w) @ a, 2))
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
        if extra is not None and extra.shape[0]:  # the high orders, each its own row (linear regime)
            v = cp.hstack([v, (extra * w) @ a])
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
