"""Solvers: Lagrange closed form, agreement where the convex variant is exact, monotonicity, failures."""

import os
from dataclasses import replace

import numpy as np
import pytest

from allocator.allocation.problem import AllocationProblem
from allocator.allocation.responses import LinearResponse
from allocator.allocation.solvers import solve, solve_clarabel, solve_ipopt
from allocator.background import parallel_available
from allocator.errors import InfeasibleError
from allocator.settings import CostModel, Coupling, Limits, Settings, with_overrides
from surrogate.errors import InvalidInputError, SolverError
from surrogate.physics.system import System


def single_rss_problem(builtin, p=1.0, limit=0.01, orders=(8, 16, 24, 32), direction="axial"):
    """One RMS constraint at one speed in ``direction`` (the other limit out of reach); by default orders 8, 16,
    24, 32, each on its own line (RSS)."""
    big = 1e3
    settings = Settings(
        limits=Limits(radial_limit_um=limit if direction == "radial" else big,
                      axial_limit_um=limit if direction == "axial" else big, roundness_limit_um=1e4,
                      contact_fraction=0.99, speed_range_rpm=(5000.0, 5000.0), speed_points=1, orders=orders,
                      intermodulation=False),
        coupling=Coupling(natural_margin=0.0, avoid=()), cost=CostModel(p=p))
    problem = AllocationProblem(System(), builtin, settings)
    gains = dict(zip(orders, (0.3, 0.05, 0.02, 0.011)))
    response = LinearResponse(lambda key, rpm, out: gains.get(key[1], 0.0) if out == f"{direction}_rms" else 0.0)
    return problem, response, gains


@pytest.mark.parametrize("p", [1.0, 2.0])
def test_single_rss_constraint_matches_its_lagrange_closed_form(builtin, p):
    """min sum b A_k^-p s.t. sum (g_k A_k)^2 <= L^2: A_k = L g_k^(-2/(p+2)) / sqrt(sum_j g_j^(2p/(p+2)))."""
    problem, response, gains = single_rss_problem(builtin, p)
    g = np.array(list(gains.values()))
    closed = 0.01 * g ** (-2 / (p + 2)) / np.sqrt(np.sum(g ** (2 * p / (p + 2))))
    idx = [problem.orders.index(k) for k in gains]
    for res in (solve_ipopt(problem, response=response), solve_clarabel(problem, response=response)):
        np.testing.assert_allclose(res.amplitudes_um[idx], closed, rtol=1e-4, err_msg=res.solver)


@pytest.mark.parametrize("p", [1.0, 2.0])
def test_opposite_whirls_on_one_line_match_the_rss_closed_form(builtin, p):
    """Radially, 7 (forward) and 9 (backward) share the BPFO line but add in mean square (docs/model.md 4.2):
    (g7 A7)^2 + (g9 A9)^2 <= L^2, the RSS closed form."""
    problem, response, gains = single_rss_problem(builtin, p, orders=(7, 9), direction="radial")
    g = np.array(list(gains.values()))
    closed = 0.01 * g ** (-2 / (p + 2)) / np.sqrt(np.sum(g ** (2 * p / (p + 2))))
    for res in (solve_ipopt(problem, response=response), solve_clarabel(problem, response=response)):
        np.testing.assert_allclose(res.amplitudes_um, closed, rtol=1e-4, err_msg=res.solver)


@pytest.mark.parametrize("p", [1.0, 2.0])
def test_coherent_line_matches_its_lagrange_closed_form(builtin, p):
    """Axially, orders 7 and 9 on the BPFO line add coherently: (g7 A7 + g9 A9)^2 <= L^2 gives
    A_k = L g_k^(-1/(p+1)) / sum g^(p/(p+1))."""
    problem, response, gains = single_rss_problem(builtin, p, orders=(7, 9))
    g = np.array(list(gains.values()))
    closed = 0.01 * g ** (-1 / (p + 1)) / np.sum(g ** (p / (p + 1)))
    for res in (solve_ipopt(problem, response=response), solve_clarabel(problem, response=response)):
        np.testing.assert_allclose(res.amplitudes_um, closed, rtol=1e-4, err_msg=res.solver)


def test_solvers_agree_where_the_convex_variant_is_exact(builtin):
    """With linear responses (and no bilinear intermodulation) both solve the same convex problem."""
    settings = replace(Settings(), limits=replace(Settings().limits, intermodulation=False))
    problem = AllocationProblem(System(), builtin, settings)
    lin = problem.linear
    a = solve_ipopt(problem, response=lin)
    b = solve_clarabel(problem, response=lin)
    np.testing.assert_allclose(a.amplitudes_um, b.amplitudes_um, rtol=1e-4)
    assert a.objective == pytest.approx(b.objective, rel=1e-6)


def test_ipopt_is_cross_checked_beside_or_warm_started(builtin, monkeypatch):
    """The cross-check runs in a process beside IPOPT (which then starts cold) or, serially, first (and IPOPT
    starts from it): the same spec either way."""
    idle_calls = []
    monkeypatch.setenv("WAVETOL_SERIAL", "1")
    serial, check_serial = solve(AllocationProblem(System(), builtin, Settings()), idle=lambda r: idle_calls.append(0))
    assert serial.stats["warm_started"] and check_serial["status"] == "optimal"
    assert idle_calls == []  # nothing ran beside: nothing to wait for
    monkeypatch.delenv("WAVETOL_SERIAL")
    problem = AllocationProblem(System(), builtin, Settings())
    if parallel_available():
        res, check = solve(problem, idle=lambda r: idle_calls.append((os.getpid(), r.status)))
        assert idle_calls == [(os.getpid(), res.status)]  # once, here, with IPOPT's result, while the check ran
    else:
        res, check = solve(problem)
    assert res.solver == "ipopt" and res.status == "Solve_Succeeded" and not res.stats["warm_started"]
    np.testing.assert_allclose(res.amplitudes_um, serial.amplitudes_um, rtol=1e-8)
    assert check["max_relative_difference"] == pytest.approx(check_serial["max_relative_difference"], rel=1e-6)
    assert check["solver"] == "clarabel" and check["status"] == "optimal"
    assert check["max_relative_difference"] < 0.1  # the surrogate's mild nonlinearity at these amplitudes
    ev = problem.evaluator()
    g = np.array(ev(res.amplitudes_um)[0]).ravel()
    assert np.all(g <= problem.upper_bounds() * (1 + 1e-6))


def test_a_prepared_cross_check_gets_the_detached_problem_and_agrees(builtin):
    """The cross-check's process prepared before the problem exists (prepare_cross_check) is sent the problem
    without its surrogate (pickled): the same cross-check as the process forked with the whole problem."""
    import pickle

    from allocator.allocation.solvers import CROSS_CHECK, prepare_cross_check
    from allocator.background import release, take

    problem = AllocationProblem(System(), builtin, Settings())
    detached = pickle.loads(pickle.dumps(problem.detached()))
    assert not hasattr(detached, "surrogate") and len(pickle.dumps(problem.detached())) < 1_000_000
    alone = solve_clarabel(problem)
    np.testing.assert_array_equal(solve_clarabel(detached).amplitudes_um, alone.amplitudes_um)
    with pytest.raises(KeyError, match="not in the table"):
        detached.linear.gain(("outer", problem.orders[0]), 1234.5, "radial_rms")  # a speed the problem never asked for
    forked, check_forked = solve(problem)
    try:
        prepare_cross_check()
        res, check = solve(AllocationProblem(System(), builtin, Settings()))
        assert take(CROSS_CHECK) is None  # used
    finally:
        release()
    np.testing.assert_array_equal(res.amplitudes_um, forked.amplitudes_um)
    assert check["objective"] == pytest.approx(check_forked["objective"], rel=1e-12)
    assert check["max_relative_difference"] == pytest.approx(check_forked["max_relative_difference"], rel=1e-9)


def test_tighter_limits_never_allow_more(builtin):
    problem = AllocationProblem(System(), builtin, Settings())
    prev = None
    for radial in (0.05, 0.03, 0.02, 0.012):
        st = with_overrides(Settings(), radial_limit_um=radial)
        res = solve_ipopt(problem, settings=st)
        if prev is not None:
            assert res.objective >= prev.objective * (1 - 1e-9)
            assert res.amplitudes_um.sum() <= prev.amplitudes_um.sum() * (1 + 1e-9)
            j7, j9 = problem.orders.index(7), problem.orders.index(9)
            assert res.amplitudes_um[j7] <= prev.amplitudes_um[j7] * (1 + 1e-7)
            assert res.amplitudes_um[j9] <= prev.amplitudes_um[j9] * (1 + 1e-7)
        prev = res
    # without a binding sum or coupling constraint every order is monotone (a coupling line shared by orders of
    # several whirls may give 15 and 17 room when tighter RMS limits shrink their neighbours)
    loose = Settings(limits=Limits(roundness_limit_um=1e3, contact_fraction=0.99),
                     coupling=Coupling(natural_margin=0.0, avoid=()))
    p2 = AllocationProblem(System(), builtin, loose)
    a = solve_ipopt(p2, settings=loose)
    b = solve_ipopt(p2, settings=with_overrides(loose, radial_limit_um=0.01, axial_limit_um=0.001))
    assert np.all(b.amplitudes_um <= a.amplitudes_um * (1 + 1e-7))


def test_infeasible_requirements_are_named_with_numbers(builtin):
    tight = with_overrides(Settings(), radial_limit_um=1e-5)
    problem = AllocationProblem(System(), builtin, tight)
    with pytest.raises(InfeasibleError) as info:
        solve(problem)
    msg = str(info.value)
    assert "limits.radial_limit_um" in msg and "process floor" in msg and "radial@" in msg
    # a component frequency whose margin holds the l = 1 line over the whole range, with a tiny line limit
    st = replace(Settings(), coupling=Coupling(line_limit_um=1e-6, avoid=({"frequency_hz": 285.0, "margin": 0.5},)))
    with pytest.raises(InfeasibleError, match="whole speed range"):
        solve(AllocationProblem(System(), builtin, st))


def test_a_failed_solve_raises(builtin):
    problem = AllocationProblem(System(), builtin, Settings())
    from allocator.allocation import solvers

    solvers.ipopt_solver(problem, response=problem.linear, max_iter=1)  # cached: the next solve uses it
    with pytest.raises(SolverError, match="IPOPT failed"):
        solve_ipopt(problem, response=problem.linear)
    with pytest.raises(InvalidInputError, match="^solver = 'gurobi'"):
        solve(problem, "gurobi")


def test_cost_models(builtin):
    for cost in (CostModel(model="exponential", scale_um=0.02), CostModel(p=2.0),
                 CostModel(model="table", table=((0.002, 100.0), (0.01, 20.0), (0.05, 5.0), (1.0, 1.0)))):
        st = replace(Settings(), cost=cost)
        problem = AllocationProblem(System(), builtin, st)
        res, _ = solve(problem, cross_check=False)
        assert np.all(res.amplitudes_um >= problem.lower * (1 - 1e-9))
    with pytest.raises(InvalidInputError, match="not convex"):
        st = replace(Settings(), cost=CostModel(model="table", table=((0.002, 100.0), (0.01, 99.0), (0.02, 10.0), (1.0, 1.0))))
        solve(AllocationProblem(System(), builtin, st), "clarabel")


def test_the_evaluator_reuses_ipopts_jacobian_and_the_constraints_come_alone(builtin):
    """After IPOPT the problem's evaluator takes its constraint Jacobian from the nlpsol (no second derivation):
    the same g, cost and dg/dA as the evaluator that differentiates the graph itself; constraint_values gives g
    alone, equal to both. The solver's caches live in its backend, beside the problem, not in it."""
    from allocator.allocation.solvers import IpoptBackend, evaluator_of

    problem = AllocationProblem(System(), builtin, Settings())
    own = problem.evaluator()  # differentiates the graph
    res = solve_ipopt(problem)
    assert "surrogate" in IpoptBackend.of(problem).jacobians
    assert not any(k.startswith("_nlp") for k in vars(problem))
    reused = evaluator_of(problem)
    for a in (res.amplitudes_um, problem.lower, np.sqrt(problem.lower * problem.upper)):
        g1, f1, d1 = (np.array(x) for x in own(a))
        g2, f2, d2 = (np.array(x) for x in reused(a))
        np.testing.assert_allclose(g2, g1, rtol=1e-12, atol=1e-15)
        np.testing.assert_allclose(d2, d1, rtol=1e-10, atol=1e-13)
        assert f2.item() == pytest.approx(f1.item(), rel=1e-14)
        np.testing.assert_allclose(problem.constraint_values()(a), g1.ravel(), rtol=1e-12, atol=1e-15)


@pytest.mark.parametrize("orders", [(9,), (1,), (8,)])
def test_a_single_order_is_a_problem_like_any_other(builtin, orders):
    """One order is a valid allocation (it ended in a CasADi dimension error: indexing a 1 x 1 MX by a list gives a
    row): both solvers agree, and the order sits where its binding requirement is met exactly."""
    settings = with_overrides(Settings(), orders=orders)
    problem = AllocationProblem(System(), builtin, settings)
    ipopt, check = solve(problem)
    convex = solve_clarabel(problem)
    assert ipopt.success and convex.success and len(ipopt.amplitudes_um) == 1
    assert check["within_tolerance"]
    np.testing.assert_allclose(ipopt.amplitudes_um, convex.amplitudes_um, rtol=1e-3)  # one order: linear enough
    g = problem.constraint_values()(ipopt.amplitudes_um)
    ub = problem.upper_bounds()
    at_bound = ipopt.upper_active[0] or ipopt.lower_active[0]
    assert at_bound or np.max(g / ub) == pytest.approx(1.0, abs=1e-6)  # a requirement binds, else a bound
    assert np.all(g <= ub)
