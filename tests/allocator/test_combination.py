"""The one combination rule (docs/model.md section 7): every backend evaluates the same numbers."""

import numpy as np
import pytest

from allocator.combination import CombinationRule, Kind, line_of
from allocator.problem import AllocationProblem
from allocator.settings import Settings
from allocator.solvers import convex_values
from surrogate.physics.system import System


def test_line_of_an_order():
    assert [line_of(k, 8) for k in (1, 2, 7, 8, 9, 15, 16, 17, 40)] == [1, 1, 1, 1, 1, 2, 2, 2, 5]
    assert line_of(11, 10) == 1 and line_of(19, 10) == 2


def test_coherent_within_a_line_rss_across_lines():
    rule = CombinationRule((7, 9, 15), 8, 0.0571)
    # 7 and 9 on line 1 add coherently, 15 on line 2 in mean square
    assert rule.rms_squared(Kind.RADIAL, 5000.0, np.array([1.0, 2.0, 4.0])) == pytest.approx(3.0 ** 2 + 4.0 ** 2)
    # velocity: each line times 2 pi l f_bp [1/s], um -> mm/s
    f = 0.0571 * 5000.0
    want = (3.0 * 2 * np.pi * f * 1e-3) ** 2 + (4.0 * 2 * np.pi * 2 * f * 1e-3) ** 2
    assert rule.rms_squared(Kind.RADIAL_VELOCITY, 5000.0, np.array([1.0, 2.0, 4.0])) == pytest.approx(want)


def test_casadi_cvxpy_and_numpy_evaluate_the_same_rule(builtin):
    """On random amplitudes the IPOPT expressions (CasADi, linear responses), the Clarabel expressions (cvxpy)
    and a plain numpy evaluation give the same normalised constraint values, intermodulation included."""
    import cvxpy as cp

    problem = AllocationProblem(System(), builtin, Settings())
    assert problem.pairs, "the default problem budgets intermodulation"
    ev = problem.evaluator(problem._linear)
    rng = np.random.default_rng(3)
    kinds = {c.kind for c in problem.constraints}
    assert {Kind.RADIAL, Kind.AXIAL, Kind.COUPLING, Kind.ROUNDNESS, Kind.CONTACT} <= kinds
    for _ in range(3):
        a = rng.uniform(0.002, 0.02, len(problem.orders))
        g_casadi = np.array(ev(a)[0]).ravel()
        g_numpy = problem.linear_constraint_values(a)
        values = convex_values(problem, cp.Constant(a), problem._linear, problem.equivalent_amplitudes(a))
        g_cvxpy = np.array([float(v.value) / c.limit for v, c in zip(values, problem.constraints)])
        g_cvxpy = np.array([x ** 2 if c.kind.is_rms else x for x, c in zip(g_cvxpy, problem.constraints)])
        np.testing.assert_allclose(g_casadi, g_numpy, rtol=1e-10)
        np.testing.assert_allclose(g_cvxpy, g_numpy, rtol=1e-9)
        assert g_numpy.max() > 0.1  # the amplitudes load the constraints: a real comparison
