"""The statistical combination mode: chance constraints calibrated by Monte Carlo (docs/model.md section 7)."""

import math
from dataclasses import replace

import numpy as np
import pytest

import allocator
from allocator.allocation.problem import AllocationProblem
from allocator.allocation.responses import LinearResponse
from allocator.allocation.statistical import calibrate
from allocator.settings import CostModel, Coupling, Limits, Settings
from surrogate.physics.system import System


def statistical(settings: Settings, p: float) -> Settings:
    return replace(settings, limits=replace(settings.limits, combination="statistical", yield_target=p))


@pytest.mark.parametrize("p", [0.9, 0.99])
def test_calibration_matches_the_closed_form_of_two_phasors(builtin, p):
    """Axially 7 and 9 share the BPFO line: |g7 + g9 e^{i D}|^2 with D uniform has its p-quantile at
    g7^2 + g9^2 + 2 g7 g9 cos(pi (1 - p)), so kappa^2 = that / (g7^2 + g9^2)."""
    settings = statistical(Settings(
        limits=Limits(radial_limit_um=1e3, axial_limit_um=0.01, roundness_limit_um=1e4, contact_fraction=0.99,
                      speed_range_rpm=(5000.0, 5000.0), speed_points=1, orders=(7, 9), intermodulation=False),
        coupling=Coupling(natural_margin=0.0, avoid=()), cost=CostModel()), p)
    problem = AllocationProblem(System(), builtin, settings)
    g7, g9 = 0.3, 0.1
    problem.linear = LinearResponse(lambda key, rpm, out: {7: g7, 9: g9}[key[1]] if out == "axial_rms" else 0.0)
    kappa2 = calibrate(problem, np.array([1.0, 1.0]), samples=200_000)
    axial = [i for i, c in enumerate(problem.constraints) if c.kind == "axial"][0]
    want = (g7 ** 2 + g9 ** 2 + 2 * g7 * g9 * math.cos(math.pi * (1 - p))) / (g7 ** 2 + g9 ** 2)
    assert kappa2[axial] == pytest.approx(want, rel=5e-3)


def test_statistical_mode_widens_the_severe_orders(default_allocation):
    worst, _ = default_allocation
    a = allocator.allocate(settings=statistical(Settings(), 0.99))
    spec = a.spec
    assert spec.limits.combination == "statistical" and spec.limits.yield_target == 0.99
    for k in (7, 9):
        assert spec.part("outer").tolerance(k).max_amplitude_um >= 1.2 * worst.part("outer").tolerance(k).max_amplitude_um
    assert a.result.stats["calibration_rounds"] <= 8 and a.result.stats["calibration_change"] < 1e-3
    assert spec.solver.cross_check["status"] == "optimal"  # Clarabel solves the same calibrated cones
    assert spec.solver.cross_check["max_relative_difference"] < 0.1
    # a higher yield asks for more: never wider than at 0.99
    tighter = allocator.allocate(settings=statistical(Settings(), 0.9999)).spec
    assert tighter.part("outer").tolerance(7).max_amplitude_um <= spec.part("outer").tolerance(7).max_amplitude_um * (1 + 1e-6)
    # and verification reports every limit's exceedance with its interval
    res = allocator.verify(spec, samples=8, seed=2, adversarial=False)
    ex = res.exceedance
    assert ex["yield_target"] == 0.99 and {"radial", "axial"} <= set(ex["limits"])
    for e in ex["limits"].values():
        assert 0.0 <= e["ci95"][0] <= e["fraction"] <= e["ci95"][1] <= 1.0
        assert e["consistent_with_yield"] == (e["ci95"][0] <= 0.01 + 1e-12)
    assert res.passed == all(e["consistent_with_yield"] for e in ex["limits"].values())


def test_bad_yield():
    from surrogate.errors import InvalidInputError

    with pytest.raises(InvalidInputError, match="^limits.yield_target = 1.0"):
        Limits(combination="statistical", yield_target=1.0)
    with pytest.raises(InvalidInputError, match="^limits.combination = 'typical'"):
        Limits(combination="typical")


def test_factors_that_make_the_problem_infeasible_are_pulled_back_towards_the_last_that_solved():
    """A wide first solution can calibrate a factor the floors cannot meet (Table 1's tilting shaft with velocity
    limits: both solvers declared the statistical problem infeasible where the worst case allocated): the round's
    factors are pulled half-way back (in log) towards the last that solved until one solves."""
    from types import SimpleNamespace

    from allocator.allocation.statistical import _damped
    from surrogate.errors import SolverError

    tried = []

    def solve_once(warm, kappa2):
        tried.append(np.array(kappa2))
        if kappa2.max() > 2.0:
            raise SolverError("IPOPT failed: Infeasible_Problem_Detected")
        return SimpleNamespace(amplitudes_um=np.ones(2))

    result, used = _damped(solve_once, np.ones(2), np.array([16.0, 1.0]), np.array([1.0, 1.0]))
    assert [t[0] for t in tried] == [16.0, 4.0, 2.0] and used[0] == 2.0 and used[1] == 1.0
    with pytest.raises(SolverError):  # nothing solved before: nothing to pull towards
        _damped(solve_once, None, np.array([16.0, 1.0]), None)
