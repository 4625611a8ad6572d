"""The one combination rule (docs/model.md section 7): every backend evaluates the same numbers."""

import numpy as np
import pytest

from allocator.allocation.combination import BACKWARD, FORWARD, CombinationRule, Kind, line_of, whirl_of
from allocator.allocation.problem import AllocationProblem
from allocator.allocation.solvers import convex_values
from allocator.settings import Settings
from surrogate.physics.system import System


def test_line_of_an_order():
    assert [line_of(k, 8) for k in (1, 2, 7, 8, 9, 15, 16, 17, 40)] == [1, 1, 1, 1, 1, 2, 2, 2, 5]
    assert line_of(11, 10) == 1 and line_of(19, 10) == 2


def test_whirl_of_each_order():
    assert [whirl_of(k, 8) for k in (7, 9, 15, 17, 23, 25)] == [FORWARD, BACKWARD] * 3
    assert all(whirl_of(k, 8) is None for k in (1, 2, 4, 8, 16, 10))
    assert whirl_of(9, 10) == FORWARD and whirl_of(11, 10) == BACKWARD


def test_coherent_per_whirl_and_line_rss_across():
    """Radially: 7 (forward) and 9 (backward) in mean square, 6 (no first-order whirl) coherent with both,
    15 (line 2, forward) apart. Axially: coherent within a line, RSS across lines."""
    rule = CombinationRule.outer_race((6, 7, 9, 15), 8, 0.0571)
    y = np.array([0.5, 1.0, 2.0, 4.0])
    assert rule.rms_squared(Kind.RADIAL, 5000.0, y) == pytest.approx(1.5 ** 2 + 2.5 ** 2 + 4.0 ** 2)
    assert rule.rms_squared(Kind.AXIAL, 5000.0, y) == pytest.approx(3.5 ** 2 + 4.0 ** 2)
    # velocity: each line times 2 pi l f_bp [1/s], um -> mm/s
    w = 2 * np.pi * 0.0571 * 5000.0 * 1e-3
    want = (1.5 * w) ** 2 + (2.5 * w) ** 2 + (4.0 * 2 * w) ** 2
    assert rule.rms_squared(Kind.RADIAL_VELOCITY, 5000.0, y) == pytest.approx(want)
    # coupling: the worst-direction amplitude a + b; an order without a known whirl at most sqrt(2) x its output
    assert rule.coupling("radial", y) == pytest.approx(0.5 * np.sqrt(2) + 1.0 + 2.0 + 4.0)
    assert rule.coupling("axial", y) == pytest.approx(7.5)


def test_casadi_cvxpy_and_numpy_evaluate_the_same_rule(builtin):
    """On random amplitudes the IPOPT expressions (CasADi, linear responses), the Clarabel expressions (cvxpy)
    and a plain numpy evaluation give the same normalised constraint values, intermodulation included."""
    import cvxpy as cp

    problem = AllocationProblem(System(), builtin, Settings())
    assert problem.pairs, "the default problem budgets intermodulation"
    ev = problem.evaluator(problem.linear)
    rng = np.random.default_rng(3)
    kinds = {c.kind for c in problem.constraints}
    assert {Kind.RADIAL, Kind.AXIAL, Kind.COUPLING, Kind.ROUNDNESS, Kind.CONTACT} <= kinds
    for _ in range(3):
        a = rng.uniform(0.002, 0.02, len(problem.orders))
        g_casadi = np.array(ev(a)[0]).ravel()
        g_numpy = problem.linear_constraint_values(a)
        values = convex_values(problem, cp.Constant(a), problem.linear, problem.equivalent_amplitudes(a))
        g_cvxpy = np.array([float(v.value) / c.limit for v, c in zip(values, problem.constraints)])
        g_cvxpy = np.array([x ** 2 if c.kind.is_rms else x for x, c in zip(g_cvxpy, problem.constraints)])
        np.testing.assert_allclose(g_casadi, g_numpy, rtol=1e-10)
        np.testing.assert_allclose(g_cvxpy, g_numpy, rtol=1e-9)
        assert g_numpy.max() > 0.1  # the amplitudes load the constraints: a real comparison


def test_vectorised_constraints_match_the_rule_in_the_statistical_mode(builtin):
    """The vectorised CasADi constraints (one expression for every requirement) equal the per-requirement numpy
    evaluation of the rule in the statistical mode too, with calibrated factors kappa^2 other than 1 on the
    vibration and coupling rows and none on roundness and contact."""
    from allocator.settings import with_overrides

    problem = AllocationProblem(System(), builtin, with_overrides(Settings(), combination="statistical"))
    assert problem.statistical and problem.pairs
    rng = np.random.default_rng(5)
    kappa2 = rng.uniform(0.5, 3.0, len(problem.constraints))
    ev = problem.evaluator(problem.linear)
    a = rng.uniform(0.002, 0.02, len(problem.orders))
    g_casadi = np.array(ev(a, kappa2)[0]).ravel()
    np.testing.assert_allclose(g_casadi, problem.linear_constraint_values(a, kappa2=kappa2), rtol=1e-10)
    plain = [i for i, c in enumerate(problem.constraints) if c.kind in (Kind.ROUNDNESS, Kind.CONTACT)]
    assert plain and np.all(kappa2[plain] != 1.0)  # their factors are ignored, as the rule says
    np.testing.assert_allclose(g_casadi[plain], problem.linear_constraint_values(a)[plain], rtol=1e-12)
