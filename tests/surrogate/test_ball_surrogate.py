"""Ball surrogates: one per phase pattern that bounds every set of ball phases (docs/model.md 4.5), trained on a
shot campaign, validated on its hold-out runs, their lines normalised at l k f_b + s f_c (radial) and l k f_b
(axial)."""

import numpy as np
import pytest

from surrogate.campaign import Grid, run_campaign
from surrogate.errors import InvalidInputError
from surrogate.model import QUANTITIES, WavinessSurrogate
from surrogate.physics.kinematics import frequencies
from surrogate.physics.simulate import Run, simulate
from surrogate.physics.system import RPM
from surrogate.physics.waviness import Waviness
from surrogate.train import train

AMPS = tuple(a * 1e-6 for a in np.geomspace(0.01, 0.5, 5))
SPEEDS = tuple(s * RPM for s in np.linspace(4000, 6000, 9))


@pytest.fixture(scope="module")
def patterns(tmp_path_factory, table1):
    """Orders 1-6 on the balls, one campaign per pattern, 40 hold-out runs each."""
    out = {}
    for pattern in ("in_phase", "forward", "backward"):
        d = tmp_path_factory.mktemp(pattern)
        run_campaign(table1, Grid(tuple(range(1, 7)), AMPS, SPEEDS, race="ball", holdout=40, seed=2,
                                  ball_pattern=pattern), d, workers=1)
        out[pattern] = (*train(d, d / "ball.json.gz"), d)
    return out


def test_each_pattern_meets_the_targets_on_the_line_it_bounds(patterns):
    """in_phase: the axial line and RMS; forward and backward: the radial whirl and RMS. What a pattern does not
    excite is reported as such (the axial outputs of a whirl: 3e-6 of its radial one)."""
    wanted = {"in_phase": ("axial_rms", "l1_axial"), "forward": ("radial_rms", "l1_radial"),
              "backward": ("radial_rms", "l1_radial")}
    for pattern, (model, report, _) in patterns.items():
        assert model.race_ == "ball" and model.ball_pattern_ == pattern
        for name in wanted[pattern]:
            s = report["outputs"][name]
            assert s["excited"] and s["significant_runs"] >= 5 and s["meets_targets"], (pattern, name, s)
        other = "radial_rms" if pattern == "in_phase" else "axial_rms"
        assert not report["outputs"][other]["excited"], pattern


def test_lines_follow_k_fb_and_the_pattern_s_side_of_it(patterns, table1):
    fr = frequencies(table1.bearing, 1000 * RPM)
    for pattern, side in (("forward", 1), ("backward", -1)):
        model = patterns[pattern][0]
        for k in (2, 4):
            got = model.line_frequency_hz(k, "l1_radial", 1000.0)
            assert got == pytest.approx(k * fr.ball_spin + side * fr.cage, rel=1e-12), (pattern, k)
            assert model.line_frequency_hz(k, "l2_axial", 1000.0) == pytest.approx(2 * k * fr.ball_spin, rel=1e-12)
    i = patterns["forward"][0]._order_index(4)
    assert patterns["forward"][0].harmonic_[i, QUANTITIES.index("l3_radial")] == 12


def test_predictions_off_the_grid_match_the_simulator(patterns, table1):
    cases = [("forward", 2, 0.03, 4630.0, "radial_rms"), ("backward", 4, 0.2, 5210.0, "radial_rms"),
             ("in_phase", 2, 0.07, 4370.0, "axial_rms"), ("in_phase", 6, 0.12, 5880.0, "axial_rms")]
    runs = [Run(Waviness.single(k, a * 1e-6, "ball", ball_pattern=p), s * RPM) for p, k, a, s, _ in cases]
    for (p, k, a, s, key), r in zip(cases, simulate(table1, runs).results):
        pred = float(patterns[p][0].predict(k, a, s).values[key][0])
        assert pred == pytest.approx(getattr(r, key) * 1e6, rel=0.02), (p, k, a, s)


def test_odd_ball_orders_predict_nothing(patterns):
    for pattern, (model, _, _) in patterns.items():
        p = model.predict(3, 0.1, 5000.0)
        assert float(p.values["radial_rms"][0]) < 1e-6 and float(p.values["axial_rms"][0]) < 1e-6, pattern


def test_the_pattern_survives_a_round_trip_and_is_required(patterns, tmp_path):
    model, _, d = patterns["backward"]
    back = WavinessSurrogate.load(d / "ball.json.gz")
    assert back.ball_pattern_ == "backward" and back.race_ == "ball"
    np.testing.assert_array_equal(back.sideband_, model.sideband_)
    with pytest.raises(InvalidInputError, match="ball_pattern"):
        Grid((2,), AMPS, SPEEDS, race="ball")
    with pytest.raises(InvalidInputError, match="ball_pattern"):
        Grid((2,), AMPS, SPEEDS, race="outer", ball_pattern="forward")


def test_the_allocator_refuses_a_ball_surrogate(patterns, table1):
    from allocator import allocate

    with pytest.raises(InvalidInputError, match="models ball waviness"):
        allocate(table1, surrogate=patterns["forward"][0])
