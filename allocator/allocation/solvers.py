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

import pickle
from dataclasses import replace

import numpy as np

from surrogate.errors import InvalidInputError, SolverError

from ..background import beside, parallel_available, prepare, take
from .clarabel import TANGENTS, ClarabelBackend, convex_constraints, convex_values, solve_clarabel
from .ipopt import (LIMITED_MEMORY_ITERATIONS, ROUND_OFF, IpoptBackend, evaluator_of, ipopt_solver, log_yield_terms,
                    solve_ipopt, within_limits)
from .problem import AllocationProblem
from .product_reserve import ROUNDS, ProductReserve, settled
from .zone_products import ZoneProducts
from .result import SolveResult
from .statistical import solve_statistical

SOLVERS = {"ipopt": IpoptBackend, "clarabel": ClarabelBackend}
"""The solver backends by name, one interface: ``Backend.of(problem).solve(**arguments) -> SolveResult`` (every
solve here goes through it: :func:`backend`)."""


def solve(problem: AllocationProblem, solver: str = "ipopt", cross_check: bool = True, settings=None, idle=None):
    """Solve with the named backend; IPOPT is cross-checked against Clarabel. The lines the parts make together
    are budgeted as a reserve of every RMS requirement (:mod:`allocator.allocation.product_reserve`): solved
    without cross-check until the reserve used covers the solution's, then solved once more with the
    cross-check; their lines in the coupled bands are checked at the solution (a band they break: no spec)."""
    backend(problem, solver)  # (an unknown name refused before anything runs)
    products = ProductReserve.of(problem) or ZoneProducts.of(problem)
    if products is None:
        return _solve(problem, solver, cross_check, settings, idle)
    limits = np.array([c.limit for _, c in products.rms])
    used = None
    for _ in range(ROUNDS - 1):
        result = _quick(problem, solver, settings)
        needed = products.mean_squares(result.amplitudes_um, result.kappa2)
        if settled(used, needed, limits):
            break
        used = needed if used is None else np.maximum(used, needed)
        problem.reserve = {i: float(v) for (i, _), v in zip(products.rms, used)}
    result, check = _solve(problem, solver, cross_check, settings, idle)
    needed = products.mean_squares(result.amplitudes_um, result.kappa2)
    if used is not None and not settled(used, needed, limits):
        raise SolverError(f"the lines the parts make together did not settle in {ROUNDS} solves: their share of "
                          f"{products.rms[int(np.argmax(needed - used))][1].name} keeps growing")
    for band in products.band_products(result.amplitudes_um):
        if band.ratio > 1.0 + 1e-9:
            raise SolverError(f"the product line {band.label} (of two orders together) reaches {band.value_um:.4g} um "
                              f"in the band of {band.band} ({band.direction}, {band.frequency_hz:.1f} Hz at "
                              f"{band.speed_rpm:.0f} rpm) at the allowed amplitudes, above its line limit "
                              f"{band.limit_um:.4g} um: not budgeted by the allocation; tighten the parts' orders or "
                              "raise coupling.line_limit_um")
    return replace(result, products=tuple(products.band_products(result.amplitudes_um)),
                   reserve_rms=products.reserve_record(needed)), check


def backend(problem: AllocationProblem, solver: str):
    """The named backend of ``problem`` (:data:`SOLVERS`): ``backend(problem, name).solve(**arguments)``."""
    if solver not in SOLVERS:
        raise InvalidInputError("solver", solver, f"must be one of {', '.join(SOLVERS)}")
    return SOLVERS[solver].of(problem)


def _quick(problem: AllocationProblem, solver: str, settings) -> SolveResult:
    """One solve without cross-check (the reserve's rounds)."""
    if problem.statistical:
        return _solve_statistical(problem, solver, False, settings)[0]
    return backend(problem, solver).solve(settings=settings)


def _solve(problem: AllocationProblem, solver: str, cross_check: bool, settings, idle):
    """One solve with the named backend and its cross-check (see :func:`solve`).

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
    main = backend(problem, solver)
    parallel = solver == "ipopt" and cross_check and not problem.statistical and parallel_available()
    prepared = take(CROSS_CHECK) if parallel else None
    if not parallel:
        problem.check_feasible_at_floors(settings=settings)
        if problem.statistical:
            return _solve_statistical(problem, solver, cross_check, settings)
        if solver == "clarabel" or not cross_check:
            return main.solve(settings=settings), None
        convex, failure = _convex_or_failure(problem, settings)
        warm = None if convex is None else convex.amplitudes_um
        result = main.solve(warm_start=warm, settings=settings)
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
        result = main.solve(settings=settings)
    except SolverError:
        convex, failure = pending.result()
        if convex is None:
            raise
        result = main.solve(warm_start=convex.amplitudes_um, settings=settings)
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
        return ClarabelBackend.of(problem).solve(settings=settings, kappa2=kappa2), None
    except SolverError as exc:
        return None, str(exc)


def _solve_statistical(problem: AllocationProblem, solver: str, cross_check: bool, settings):
    """The statistical mode: quantile factors calibrated by Monte Carlo, re-solved to a fixed point."""
    main = backend(problem, solver)
    warm_starts = solver != "clarabel"  # (the convex variant takes no start)

    def once(warm, kappa2):
        return main.solve(settings=settings, kappa2=kappa2, **({"warm_start": warm} if warm_starts else {}))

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
        # (the backend's own "no spec written" is about its spec; here the IPOPT spec stands)
        check = {"solver": "clarabel", "status": "failed", "message": str(failure).removesuffix("; no spec written")}
    return check


__all__ = ["CROSS_CHECK_TOLERANCE", "LIMITED_MEMORY_ITERATIONS", "ROUND_OFF", "SOLVERS", "TANGENTS",
           "YIELD_CROSS_CHECK_TOLERANCE", "ClarabelBackend", "IpoptBackend", "SolveResult", "backend", "convex_constraints",
           "convex_values", "cross_check_disagreement", "evaluator_of", "ipopt_solver", "log_yield_terms",
           "prepare_cross_check", "solve", "solve_clarabel", "solve_ipopt", "within_limits"]
"""The solvers' face: the backends (:mod:`allocator.allocation.ipopt`, :mod:`allocator.allocation.clarabel`) and
what the job needs of them."""
