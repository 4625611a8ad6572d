"""Several wavy rings: each at its own orientation, bounded ring by ring (surrogate/physics/rings.py)."""

from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import surrogate
from surrogate.physics.rings import ring_systems, rings_key, simulate_rings, worst_orientation
from surrogate.physics.simulate import Run, simulate
from surrogate.physics.waviness import Waviness

TILT = Path(__file__).resolve().parents[1] / "data" / "tilt" / "table1_tilt.toml"


def with_rings(system, rings):
    return replace(system, operation=replace(system.operation, wavy_bearings=rings))


@pytest.fixture(scope="module")
def runs_by_rings():
    """Order 8 (= Z, axial) and 9 (Z + 1, radial) at 10 nm and 5000 rpm on Table 1, ring 1, ring 2, both."""
    base = surrogate.default_system()
    runs = [Run(Waviness((k,), (0.01e-6,), (0.3,)), 5000 * surrogate.RPM) for k in (8, 9)]
    return {rings: simulate(with_rings(base, rings), runs).results for rings in ((1,), (2,), (1, 2))}, runs


def test_one_ring_is_its_own_system_and_keeps_its_keys():
    base = surrogate.default_system()
    assert ring_systems(base) == (base,) and rings_key(base) == {}
    both = with_rings(base, (1, 2))
    assert [s.operation.wavy_bearings for s in ring_systems(both)] == [(1,), (2,)]
    assert rings_key(both) == {"rings": "each wavy ring alone, added over their orientations"}


def test_two_rings_in_phase_cancel_the_axial_line_their_orientations_can_double(runs_by_rings):
    """The physics the bound is for: order Z's axial lines from the two rings of a symmetric pair cancel in phase
    (1.13 nm from either alone, round-off together); half a wave apart they add. The bound is the sum."""
    by, runs = runs_by_rings
    one, two, both = by[(1,)][0], by[(2,)][0], by[(1, 2)][0]
    assert one.axial_rms == pytest.approx(1.13e-9, rel=0.01) and two.axial_rms == pytest.approx(one.axial_rms)
    assert both.axial_rms < 1e-6 * one.axial_rms
    bound = simulate_rings(with_rings(surrogate.default_system(), (1, 2)), runs).results
    assert bound[0].axial_rms == pytest.approx(one.axial_rms + two.axial_rms, rel=1e-12)
    assert bound[1].radial_rms == pytest.approx(by[(1,)][1].radial_rms + by[(2,)][1].radial_rms, rel=1e-12)


def test_the_bound_holds_the_in_phase_run_and_its_phasors_have_its_sizes(runs_by_rings):
    """Superposition: the in-phase run's lines are the rings' phasors added (linear regime), so each is at most
    the bound's line; the bound's phasor carries the summed sizes (what the verification's superposition reads)."""
    by, _ = runs_by_rings
    for i in range(2):
        bound = worst_orientation([by[(1,)][i], by[(2,)][i]])
        for l1, l2, lb, lt in zip(by[(1,)][i].ball_pass_lines, by[(2,)][i].ball_pass_lines,
                                  by[(1, 2)][i].ball_pass_lines, bound.ball_pass_lines):
            added = np.array(l1.phasor) + np.array(l2.phasor)
            assert abs(added[2]) == pytest.approx(lb.axial, rel=1e-3, abs=1e-15)
            assert lb.axial <= lt.axial * (1 + 1e-9) + 1e-15 and lb.radial <= lt.radial * (1 + 1e-9) + 1e-15
            p = np.array(lt.phasor)
            assert abs(p[2]) == pytest.approx(l1.axial + l2.axial, rel=1e-9, abs=1e-18)
            assert np.sqrt(0.5 * (abs(p[0]) ** 2 + abs(p[1]) ** 2)) == pytest.approx(lt.radial, rel=1e-9, abs=1e-18)
        assert bound.min_ball_load == min(by[(1,)][i].min_ball_load, by[(2,)][i].min_ball_load)


def test_a_tilting_shaft_with_both_rings_wavy_builds_on_each_ring_alone():
    """Refused before (the 5-DOF model of both rings in phase against its own linear response: an order whose
    response the rings cancel was compared with its round-off). Now each ring alone, checked against the
    5-DOF time-domain model, its outputs added."""
    from allocator.config import load_case
    from surrogate.tilt_surrogate import build_tilt_surrogate

    system, settings = load_case(str(TILT))
    lim = settings.limits
    orders = [7, 8, 9, 16]
    both = build_tilt_surrogate(with_rings(system, (1, 2)), settings.shaft, orders, lim.speed_range_rpm, 4)
    assert both.validation_["meets_targets"] and both.validation_["worst_relative_error"] < 0.01
    each = [build_tilt_surrogate(with_rings(system, (r,)), settings.shaft, orders, lim.speed_range_rpm, 4)
            for r in (1, 2)]
    assert np.array_equal(both.speeds_rpm_, each[0].speeds_rpm_)
    for name in ("radial_rms", "axial_rms", "l1_radial", "l2_axial"):
        np.testing.assert_allclose(both.gains_[name], each[0].gains_[name] + each[1].gains_[name], rtol=1e-9)
    assert float(both.gain(8, [5000.0], "axial_rms")[0]) > 1.9 * float(each[0].gain(8, [5000.0], "axial_rms")[0])


def test_a_campaign_of_several_rings_is_not_the_one_of_rings_in_phase(tmp_path):
    from surrogate.campaign import Grid, manifest_for
    from surrogate.physics.simulate import Options

    base = surrogate.default_system()
    grid = Grid(orders=(8,), amplitudes=(0.01e-6,), speeds=(5000 * surrogate.RPM,))
    assert "rings" not in manifest_for(base, grid, Options())["simulator"]
    assert manifest_for(with_rings(base, (1, 2)), grid, Options())["simulator"]["rings"].startswith("each wavy")


def test_acceptance_by_function_of_several_rings_is_refused_in_one_line(default_allocation):
    from allocator.shopfloor.function import FunctionChecker
    from surrogate.errors import InvalidInputError

    spec, _ = default_allocation
    spec2 = replace(spec, system=with_rings(spec.system, (1, 2)))
    with pytest.raises(InvalidInputError, match=r"operation.wavy_bearings = \[1, 2\].*--accept spec"):
        FunctionChecker(spec2)
