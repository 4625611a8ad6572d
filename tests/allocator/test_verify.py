"""Verification by full simulation of random-phase profiles at the allowed amplitudes."""

from dataclasses import replace

import numpy as np
import pytest

from allocator import verify
from surrogate.errors import InvalidInputError


def test_default_spec_passes_verification(default_allocation):
    """Random phases over the dense grid, then adversarial phases: the budget holds and is tight."""
    from allocator.verification.grid import verification_speeds

    spec, _ = default_allocation
    res = verify(spec, samples=4, seed=1)
    assert res.passed, res.worst
    speeds = verification_speeds(spec)
    assert res.speeds_checked == len(speeds) and np.max(np.diff(speeds)) <= 25.0 + 1e-9
    assert set(spec.speeds_rpm) <= set(speeds.tolist())  # every crossing and band edge
    assert res.runs > 4 * len(speeds)
    for key in ("passed", "samples", "runs", "seed", "worst", "ratio_to_limit", "coupling", "predicted_peak_um",
                "contact_lost_runs", "min_ball_load_n", "not_converged_runs", "adversarial", "speeds_checked"):
        assert key in res.to_document(), key  # the JSON fields of earlier versions kept
    for c in res.coupling:
        assert {"constraint", "value_um", "limit_um", "predicted_um", "passed"} <= set(c)
    couplings = [k for k in res.adversarial if k.startswith("coupling")]
    assert couplings and set(res.adversarial) == set(res.worst)  # every requirement searched
    for k in ("radial", "axial", *couplings):
        a = res.adversarial[k]
        assert a["passed"] and len(a["phases_rad"]["outer"]) == len(spec.part("outer").orders)
        assert a["ratio_to_limit"] <= 1.0 + spec.surrogate.stated_relative_error["radial_rms"] + 0.01, a
        assert a["ratio_to_limit"] >= res.ratio_to_limit[k]["max"] - 1e-9
        assert a["all_at_once_um"] == a["value_um"]  # one part: its run is the bearing's, no superposition
    assert res.interaction["max_abs"] == 0.0 and res.parts == ("outer",)
    # the exact worst case leaves little room: adversarial phases come within 15 % of the limits that bind (the RMS
    # limits and the tightest coupled band; a band no allowed line nears is not tight)
    tightest = max(couplings, key=lambda k: res.adversarial[k]["ratio_to_limit"])
    for k in ("radial", "axial", tightest):
        assert res.adversarial[k]["ratio_to_limit"] >= 0.85, (k, res.adversarial[k])
    assert res.contact_lost_runs == 0 and res.not_converged_runs == 0
    # the combination rule is conservative: random phases stay under the predicted worst case
    for k in ("radial", "axial"):
        assert res.worst[k]["value_um"] <= res.predicted_peak_um[k] * 1.01
    # but not absurdly so: forward (k = 7) and backward (k = 9) whirls add in RSS for an RMS and intermodulation
    # terms meet with random phases, so the coherent radial budget is about 1.9 x what random phases reach
    assert res.worst["radial"]["value_um"] >= 0.4 * res.predicted_peak_um["radial"]
    assert res.worst["axial"]["value_um"] >= 0.7 * res.predicted_peak_um["axial"]


def test_a_spec_with_wider_amplitudes_fails(default_allocation):
    spec, _ = default_allocation
    outer = spec.part("outer")
    wide = replace(spec, parts={"outer": replace(outer, orders=tuple(
        replace(o, max_amplitude_um=3.0 * o.max_amplitude_um) for o in outer.orders))})
    res = verify(wide, samples=2, seed=0, adversarial=False)
    assert not res.passed
    assert not res.worst["radial"]["passed"] or not res.worst["axial"]["passed"]


def test_bad_sample_count(default_allocation):
    with pytest.raises(InvalidInputError, match="^samples = 100000000 is not allowed: must be an integer from 1"):
        verify(default_allocation[0], samples=100_000_000)
    with pytest.raises(InvalidInputError, match="^samples = 0"):
        verify(default_allocation[0], samples=0)
    with pytest.raises(InvalidInputError, match="^seed = -1"):
        verify(default_allocation[0], samples=1, seed=-1)
    with pytest.raises(InvalidInputError, match="^spec = 'dict'"):
        verify({"orders": []})


def test_the_band_edges_are_constrained(default_allocation):
    """The l = 2 line enters 571 Hz - 5 % at 4747.78 rpm: the spec holds a coupling constraint right there."""
    spec, problem = default_allocation
    f_lo = 571.0 * 0.95
    edge = f_lo / (2 * problem.bpfo_per_rpm)
    at_edge = [c for c in spec.coupling_lines if abs(c.speed_rpm - edge) < 1e-6 and c.line == 2]
    assert {c.direction for c in at_edge} == {"radial", "axial"}
    assert all(c.line_um <= c.limit_um * (1 + 1e-6) for c in at_edge)
