"""Verification by full simulation of random-phase profiles at the allowed amplitudes."""

from dataclasses import replace

import pytest

from allocator import verify
from surrogate.errors import InvalidInputError


def test_default_spec_passes_verification(default_allocation):
    spec, _ = default_allocation
    res = verify(spec, samples=4, seed=1)
    assert res["passed"], res["worst"]
    assert res["runs"] == 4 * len(spec.speeds_rpm)
    assert res["contact_lost_runs"] == 0 and res["not_converged_runs"] == 0
    # the combination rule is conservative: random phases stay under the predicted worst case
    for k in ("radial", "axial"):
        assert res["worst"][k]["value_um"] <= res["predicted_peak_um"][k] * 1.01
    # but not absurdly so: forward (k = 7) and backward (k = 9) whirls add in RSS for an RMS and intermodulation
    # terms meet with random phases, so the coherent radial budget is about 1.9 x what random phases reach
    assert res["worst"]["radial"]["value_um"] >= 0.4 * res["predicted_peak_um"]["radial"]
    assert res["worst"]["axial"]["value_um"] >= 0.7 * res["predicted_peak_um"]["axial"]


def test_a_spec_with_wider_amplitudes_fails(default_allocation):
    spec, _ = default_allocation
    wide = replace(spec, orders=tuple(replace(o, max_amplitude_um=3.0 * o.max_amplitude_um) for o in spec.orders))
    res = verify(wide, samples=2, seed=0)
    assert not res["passed"]
    assert not res["worst"]["radial"]["passed"] or not res["worst"]["axial"]["passed"]


def test_bad_sample_count(default_allocation):
    with pytest.raises(InvalidInputError, match="^samples = 0"):
        verify(default_allocation[0], samples=0)
    with pytest.raises(InvalidInputError, match="^seed = -1"):
        verify(default_allocation[0], samples=1, seed=-1)
    with pytest.raises(InvalidInputError, match="^spec = 'dict'"):
        verify({"orders": []})
