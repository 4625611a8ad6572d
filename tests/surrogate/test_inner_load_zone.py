"""The inner race under a load zone (docs/model.md 3.4): the ring turns through the zone, so order k drives the
lines |p Z f_c - k f_s| for every p, each with a size that does not depend on the ring's orientation. Hill's
method with every harmonic shifted by -k omega_s (surrogate.physics.hill.turning_hill_response) against the full
model's transient, and the surrogate built on it."""

import math

import numpy as np
import pytest

import surrogate
from surrogate.errors import InvalidInputError
from surrogate.linear_surrogate import LineResolvedSurrogate
from surrogate.load_zone import build_inner_load_zone_surrogate
from surrogate.physics.hill import hill_response, turning_hill_response
from surrogate.physics.system import MM, Bearing, Operation, System

AMP = 0.01e-6


@pytest.fixture(scope="module")
def system():
    """The 6205-like single deep-groove bearing of tests/data/kinds/deep_groove_load_zone.toml: 15 um clearance,
    500 N radial at 1800 rpm on a 10 kg shaft (3 of 9 balls loaded at rest)."""
    b = Bearing(kind="deep_groove", arrangement="single", ball_count=9, ball_diameter=7.94 * MM,
                pitch_diameter=39.04 * MM, inner_groove_radius=0.52 * 7.94 * MM, outer_groove_radius=0.53 * 7.94 * MM,
                bore_diameter=25 * MM, inner_ring_diameter=31.1 * MM, outer_ring_diameter=46.98 * MM,
                radial_clearance=15e-6)
    return System(bearing=b, operation=Operation(radial_load=500.0, speed=1800 * surrogate.RPM, shaft_mass=10.0))


def _strongest(res, n):
    return sorted(res.lines, key=lambda ln: -ln.radial)[:n]


def test_hills_shifted_harmonics_give_the_full_models_lines_and_rms(system):
    orders = (5, 9, 10, 17)
    rpm = system.operation.speed / surrogate.RPM
    hill = turning_hill_response(system, orders, [rpm])
    sim = surrogate.simulate(system, [surrogate.Run(surrogate.Waviness((k,), (AMP,), (0.0,), race="inner"),
                                                    system.operation.speed) for k in orders])
    rms, _ = hill.rms()
    freqs, sizes = hill.frequencies_hz()[:, 0], hill.radial_lines()[:, 0]
    for i, (k, res) in enumerate(zip(orders, sim.results)):
        assert res.radial_rms == pytest.approx(rms[i, 0] * AMP, rel=2e-3), k
        for line in _strongest(res, 3):  # every strong line of the full model is one of Hill's, same size
            p = int(np.argmin(np.abs(freqs[i] - line.frequency)))
            assert abs(freqs[i, p] - line.frequency) < 2e-3 * line.frequency, (k, line.frequency)
            assert line.radial == pytest.approx(sizes[i, p] * AMP, rel=0.02, abs=0.01 * res.radial_rms), k
    # the lines are those of the selection rule's inner race and the zone's sidebands: order 10 = Z + 1 drives
    # Z f_i + f_s most (p = 1), order 17 = 2 Z - 1 drives 2 Z f_i - f_s (p = 2)
    bpfo, fs = hill.bpfo_hz[0], hill.shaft_hz[0]
    bpfi = 9 * fs - bpfo
    top = {k: float(freqs[i, np.argmax(sizes[i])]) for i, k in enumerate(orders)}
    assert top[10] == pytest.approx(bpfi + fs, rel=1e-9) and top[17] == pytest.approx(2 * bpfi - fs, rel=1e-9)


def test_the_rings_orientation_does_not_change_its_lines(system):
    """A phase of an inner-race wave turns each line's phase only: the full model's line sizes at two phases are
    alike (an outer race's, standing with the zone, are not)."""
    runs = [surrogate.Run(surrogate.Waviness((7,), (AMP,), (phase,), race=race), system.operation.speed)
            for race in ("inner", "outer") for phase in (0.0, math.pi / 2)]
    res = surrogate.simulate(system, runs).results
    assert res[0].radial_rms == pytest.approx(res[1].radial_rms, rel=5e-3)  # (the transient window: 0.24 %)
    for a, b in zip(_strongest(res[0], 3), _strongest(res[1], 3)):
        assert a.frequency == pytest.approx(b.frequency, rel=1e-3) and a.radial == pytest.approx(b.radial, rel=0.01)
    second = [r.ball_pass_lines[1].radial for r in res[2:]]  # the outer race's line 2: 1.58 and 0.29 nm
    assert max(second) > 2 * min(second)


def test_the_inner_races_surrogate_holds_its_lines_and_is_checked(system, tmp_path):
    model = build_inner_load_zone_surrogate(system, range(2, 21), (1750, 1800), 5)
    v = model.validation_
    assert model.race_ == "inner" and model.load_zone_ and v["meets_targets"]
    assert {c["order"] for c in v["full_model"]} == {8, 9, 10} and v["worst_relative_error"] < 0.02
    hill = turning_hill_response(system, [10], [1775.0])
    assert model.gain(10, 1775.0, "radial_rms")[0] == pytest.approx(hill.rms()[0][0, 0], rel=0.01)
    # each kept line at its own frequency, by frequency; the RMS follows the strongest
    hz = model.line_hz_per_rpm_[model._order_index(10)]
    assert np.all(np.diff(hz) > 0)
    main = 9 * (1 / 60) - hill.bpfo_hz[0] / 1775.0 + 1 / 60  # (Z f_i + f_s) per rpm
    assert model.line_hz_per_rpm(10, "radial_rms") == pytest.approx(main, rel=1e-6)
    path = model.save(tmp_path / "inner.json.gz") or tmp_path / "inner.json.gz"
    back = LineResolvedSurrogate.from_document(model.to_document())
    assert back.race_ == "inner" and back.gain(13, 1760.0, "l2_forward") == pytest.approx(
        model.gain(13, 1760.0, "l2_forward"))
    with pytest.raises(InvalidInputError, match="race"):
        LineResolvedSurrogate(system, [2], [1750.0, 1800.0], 1, {}, 1.0, {}, race="ball")


def test_the_outer_races_hill_response_is_unchanged_by_the_shared_orbit_code(system):
    """hill_response and turning_hill_response share the orbit and its forcing: a wave standing still (an outer
    race) is the shift 0 of the same solve, and its first line is the one the full model shows."""
    rpm = system.operation.speed / surrogate.RPM
    outer = hill_response(system, [8], [rpm])
    res = surrogate.simulate(system, [surrogate.Run(surrogate.Waviness((8,), (AMP,), (0.0,)),
                                                    system.operation.speed)]).results[0]
    first = math.sqrt(0.5 * float((np.abs(outer.sine[0, 0, 0, :2]) ** 2).sum())) * AMP
    assert res.ball_pass_lines[0].radial == pytest.approx(first, rel=2e-3)
