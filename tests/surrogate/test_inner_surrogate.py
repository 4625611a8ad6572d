"""The inner race's surrogate: trained on a shot campaign, validated on its hold-out runs, its lines normalised
at l Z f_i + s f_s (radial) and l Z f_i (axial), persisted with its race (docs/model.md sections 4.6 and 6)."""

import numpy as np
import pytest

from surrogate.campaign import Grid, run_campaign
from surrogate.errors import InvalidInputError
from surrogate.model import QUANTITIES, WavinessSurrogate
from surrogate.physics.kinematics import frequencies, inner_sideband
from surrogate.physics.simulate import grid_runs, simulate
from surrogate.physics.system import RPM
from surrogate.train import TARGETS, train


@pytest.fixture(scope="module")
def inner(tmp_path_factory, table1):
    """Orders 1 and 6-10 on the inner race, 4000-6000 rpm (the 209 Hz mode's crossings by 8 f_i - f_s near
    4200 rpm lie inside), with 60 hold-out runs."""
    d = tmp_path_factory.mktemp("inner")
    amps = tuple(a * 1e-6 for a in np.geomspace(0.01, 0.5, 5))
    speeds = tuple(s * RPM for s in np.linspace(4000, 6000, 9))
    run_campaign(table1, Grid((1, 6, 7, 8, 9, 10), amps, speeds, race="inner", holdout=60, seed=5), d, workers=1)
    model, report = train(d, d / "inner.json.gz")
    return model, report, d


def test_every_output_meets_the_hold_out_targets(inner):
    model, report, _ = inner
    assert model.race_ == "inner" and report["in_domain"] >= 50
    scale = report["outputs"]["radial_rms"]["largest_um"]
    for name, s in report["outputs"].items():
        if s["largest_um"] > 1e-4 * scale:  # (l2 and l3 radial: no order here drives them, 1e-10 um of round-off)
            assert s["meets_targets"], (name, s)
    for name in ("radial_rms", "axial_rms", "l1_radial", "l1_axial"):
        assert report["outputs"][name]["significant_runs"] >= 5, name
        assert report["outputs"][name]["p95_rel"] <= TARGETS["p95_rel"]


def test_lines_are_normalised_where_the_rule_puts_them(inner, table1):
    """Order 7 (= Z - 1) follows 8 f_i - f_s, order 9 8 f_i + f_s, the axial outputs 8 f_i; order 1's radial RMS
    is its whirl at f_s (harmonic 0)."""
    model, _, _ = inner
    z = table1.bearing.ball_count
    f = frequencies(table1.bearing, 1000 * RPM)  # per 1000 rpm
    fi = f.shaft - f.cage
    assert [inner_sideband(k, z) for k in (1, 6, 7, 8, 9, 10)] == [1, -1, -1, 1, 1, 1]
    for k, want in ((7, z * fi - f.shaft), (9, z * fi + f.shaft)):
        i = model._order_index(k)
        o = list(model.harmonic_[i])
        got = model.frf_.line_hz_per_rpm(o[QUANTITIES.index("l1_radial")],
                                         model.sideband_[i, QUANTITIES.index("l1_radial")]) * 1000
        assert got == pytest.approx(want, rel=1e-12), k
        assert model.sideband_[i, QUANTITIES.index("l1_axial")] == 0
    i1 = model._order_index(1)
    assert model.harmonic_[i1, QUANTITIES.index("radial_rms")] == 0


def test_predictions_off_the_grid_match_the_simulator(inner, table1):
    """Between the grid's amplitudes and speeds, near the resonance crossing too."""
    model, _, _ = inner
    cases = [(7, 0.03, 4230.0), (9, 0.2, 5390.0), (8, 0.07, 4780.0), (1, 0.1, 5120.0)]
    runs = [r for k, a, s in cases for r in grid_runs([k], [a * 1e-6], [s * RPM], race="inner")]
    sim = simulate(table1, runs).results
    for (k, a, s), r in zip(cases, sim):
        p = model.predict(k, a, s)
        key = "axial_rms" if k == 8 else "radial_rms"
        truth = getattr(r, key) * 1e6
        assert float(p.values[key][0]) == pytest.approx(truth, rel=0.02), (k, a, s)
        line = r.ball_pass_lines[0]
        if k in (7, 9):
            assert float(p.values["l1_radial"][0]) == pytest.approx(line.radial * 1e6, rel=0.02)


def test_the_race_and_sidebands_survive_a_round_trip(inner, tmp_path):
    model, _, d = inner
    back = WavinessSurrogate.load(d / "inner.json.gz")
    assert back.race_ == "inner" and back.frf_.race == "inner"
    np.testing.assert_array_equal(back.sideband_, model.sideband_)
    p, q = model.predict(9, 0.05, 5000.0), back.predict(9, 0.05, 5000.0)
    assert float(p.values["l1_radial"][0]) == float(q.values["l1_radial"][0])


def test_the_allocator_refuses_an_inner_race_surrogate_by_name(inner, table1):
    """The outer race's surrogate of an allocation (``surrogate=``) must model the outer race: an inner-race
    model is refused, not read as an outer one (a whole bearing takes its parts' models by ``part_surrogates``)."""
    from allocator import allocate

    model, _, d = inner
    for given in (model, d / "inner.json.gz"):
        with pytest.raises(InvalidInputError, match="models inner-race waviness"):
            allocate(table1, surrogate=given)
