"""The spec of the built-in case: contents, binding, FGC1/FGC2, the conventional equivalent, files."""

import csv
import io
import json

import numpy as np
import pytest

from allocator.allocate import write_outputs
from allocator.spec import CSV_COLUMNS, load_spec, spec_csv, uniform_equivalent

KINDS = {"radial", "axial", "coupling", "roundness", "contact", "process", "radial_velocity", "axial_velocity"}


def test_spec_holds_the_promised_fields(default_allocation):
    spec, _ = default_allocation
    for key in ("orders", "roundness_tolerance_um", "forbidden_orders", "uniform_equivalent_um", "predicted",
                "limits", "cost", "solver"):
        assert key in spec
    assert [o["order"] for o in spec["orders"]] == list(range(2, 35))  # 2 .. 4Z + 2
    for o in spec["orders"]:
        assert o["max_amplitude_um"] > 0 and set(o["binding"]) <= KINDS and o["binding"]
        assert o["line_frequencies_hz"][0] < o["line_frequencies_hz"][1]
    assert set(spec["solver"]) >= {"name", "status", "iterations", "seconds"}
    assert spec["solver"]["status"] == "Solve_Succeeded"


def test_the_default_case_is_not_trivial(default_allocation):
    """Some orders are held by vibration or coupling, the rest by roundness."""
    spec, _ = default_allocation
    by = {o["order"]: set(o["binding"]) for o in spec["orders"]}
    assert "radial" in by[7] and "radial" in by[9]
    assert "axial" in by[8]
    assert "coupling" in by[15] and "coupling" in by[17]
    assert sum("roundness" in b for b in by.values()) > 20


def test_fgc2_forbids_the_radially_severe_orders(default_allocation):
    spec, _ = default_allocation
    forbidden = {f["order"]: f for f in spec["forbidden_orders"]}
    assert set(forbidden) == {7, 9}, "k = Z +/- 1 (seed paper, FGC2)"
    assert "radial" in forbidden[7]["reason"]
    for f in forbidden.values():
        assert f["max_amplitude_um"] < spec["limits"]["limits"]["forbid_ratio"] * f["roundness_alone_um"]


def test_fgc1_roundness_is_the_worst_case_peak_to_valley(default_allocation):
    spec, _ = default_allocation
    amps = np.array([o["max_amplitude_um"] for o in spec["orders"]])
    assert spec["roundness_tolerance_um"] == pytest.approx(2 * amps.sum(), rel=1e-12)
    assert spec["roundness_tolerance_um"] <= spec["limits"]["limits"]["roundness_limit_um"] * (1 + 1e-6)


def test_predicted_vibration_respects_every_limit(default_allocation):
    spec, _ = default_allocation
    for p in spec["predicted"]:
        assert p["radial_rms_um"] <= p["radial_limit_um"] * (1 + 1e-6)
        assert p["axial_rms_um"] <= p["axial_limit_um"] * (1 + 1e-6)
    for c in spec["coupling_lines"]:
        assert c["line_um"] <= c["limit_um"] * (1 + 1e-6)
        assert c["band_hz"][0] <= c["frequency_hz"] <= c["band_hz"][1]
    assert max(b["used"] for b in spec["budget"].values()) == pytest.approx(1.0, abs=1e-5)


def test_uniform_equivalent_is_the_largest_single_cap(default_allocation):
    spec, problem = default_allocation
    u = spec["uniform_equivalent_um"]
    ev = problem._evaluator_cached()
    ubg = problem.upper_bounds()
    n = len(problem.orders)
    assert np.all(np.array(ev(np.full(n, u))[0]).ravel() <= ubg * (1 + 1e-9))
    assert not np.all(np.array(ev(np.full(n, u * 1.01))[0]).ravel() <= ubg)
    assert u == pytest.approx(uniform_equivalent(problem), rel=1e-12)
    gain = spec["gain"]
    assert gain["cost_ratio_uniform_over_allocated"] > 2.0  # the paper's point, in numbers
    assert gain["median_widening_factor"] > 3.0
    for o in spec["orders"]:
        assert o["widening_factor"] == pytest.approx(o["max_amplitude_um"] / u, rel=1e-12)


def test_spec_files_json_csv_and_plots(default_allocation, tmp_path):
    spec, problem = default_allocation
    files = write_outputs(spec, problem, tmp_path)
    names = {f.name for f in files}
    assert {"spec.json", "spec.csv", "amplitudes.png", "amplitudes.svg", "campbell.png", "campbell.svg",
            "budget.png", "budget.svg"} <= names
    back = load_spec(tmp_path / "spec.json")
    assert back["orders"] == json.loads(json.dumps(spec["orders"]))
    rows = list(csv.DictReader(io.StringIO(spec_csv(spec))))
    assert list(rows[0]) == CSV_COLUMNS and len(rows) == len(spec["orders"])
    assert (tmp_path / "amplitudes.png").read_bytes()[:4] == b"\x89PNG"
    assert b"<svg" in (tmp_path / "campbell.svg").read_bytes()[:400]
