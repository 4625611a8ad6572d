"""A shaft that tilts in the allocation (docs/model.md section 3.3): its 5-DOF surrogate (a wave on bearing 1
drives the conical modes, the vibration taken at the bearings) and its conical modes as coupled bands."""

import warnings
from dataclasses import replace
from pathlib import Path

import pytest

import allocator
from allocator.config import load_case
from allocator.spec import Spec
from surrogate.errors import InvalidInputError

CONFIG = Path(__file__).parents[1] / "data" / "tilt" / "table1_tilt.toml"


@pytest.fixture(scope="module")
def spec():
    # (no cross-check warning: the convex variant linearises the intermodulation at its fixed point and agrees
    # with IPOPT within 1e-5; with the products as constants it was 18 % apart here)
    out = allocator.allocate(*load_case(str(CONFIG))).spec
    assert out.solver.status == "Solve_Succeeded" and out.solver.cross_check["max_relative_difference"] < 1e-4
    return out


def test_the_backward_conical_mode_is_avoided(spec, tmp_path):
    """Table 1 on its own shaft: the backward conical mode (about 332 Hz near 5800 rpm) comes within 5 % of the
    first ball-pass line at the top of the range; the 3-DOF shaft alone sees nothing there."""
    bands = [b for b in spec.forbidden_frequencies if b.source.startswith("conical mode")]
    assert [b.source.split(")")[0] for b in bands] == ["conical mode (backward whirl"]
    assert 300 < bands[0].band_hz[0] < bands[0].band_hz[1] < 360
    forbidden = {f.order: f.reason for f in spec.part("outer").forbidden_orders}
    # orders 7 and 9 (l = 1) are held where the first line meets the backward conical mode (5813 rpm): there the
    # 5-DOF shaft's vibration at the bearings is the radial limit's binding value
    assert set(forbidden) == {7, 9} and all("radial@5813rpm" in r for r in forbidden.values())
    assert spec.budget["coupling"].constraint.startswith("coupling:332.1Hz:l1:radial")
    plain = allocator.allocate(*load_case(None)).spec
    assert not any(b.source.startswith("conical") for b in plain.forbidden_frequencies)
    back = Spec.load(spec.save(tmp_path / "spec.json"))
    assert back.settings.shaft == spec.settings.shaft


def test_a_shaft_beside_a_rotor_is_refused():
    system, settings = load_case(str(CONFIG))
    from allocator.rotor import own_shaft

    with pytest.raises(InvalidInputError, match="give one"):
        replace(settings, rotor=own_shaft(system))


@pytest.mark.slow
def test_the_tilting_shafts_spec_verifies(spec):
    """By the 5-DOF shaft at its worse bearing: random and adversarial phases, every requirement."""
    result = allocator.verify(spec, samples=4)
    assert result.passed
    assert any(k.startswith("coupling conical mode") for k in result.worst)


def test_a_3dof_surrogate_does_not_see_the_tilt():
    from allocator.allocation.problem import AllocationProblem
    from surrogate.builtin import builtin_surrogate

    system, settings = load_case(str(CONFIG))
    with pytest.raises(InvalidInputError, match="does not see a shaft that tilts"):
        AllocationProblem(system, builtin_surrogate(), settings)


def test_the_tilting_shafts_surrogate_is_the_5dof_model_at_the_worse_bearing():
    """Its gains are the 5-DOF shaft's frequency response at the bearing that moves more, checked when built
    against the 5-DOF time-domain model (within 0.2 % here) and here again: order Z + 1 on bearing 1 near the
    backward conical mode, its first line at both bearings by full simulation."""
    import surrogate
    from surrogate.physics.simulate import Run
    from surrogate.physics.tilt_dynamics import simulate_tilting
    from surrogate.physics.waviness import Waviness
    from surrogate.tilt_surrogate import build_tilt_surrogate

    system, settings = load_case(str(CONFIG))
    lim = settings.limits
    model = build_tilt_surrogate(system, settings.shaft, lim.order_list(8), lim.speed_range_rpm, 6)
    assert model.kind_ == "tilting_shaft" and model.validation_["meets_targets"]
    assert model.validation_["worst_relative_error"] < 0.01
    a = 0.005e-6
    (run,) = simulate_tilting(system, settings.shaft, [Run(Waviness((9,), (a,), (0.0,)), 5790.0 * surrogate.RPM)])
    worse = max(run.line_radial(0, 1), run.line_radial(1, 1)) / a
    assert float(model.gain(9, [5790.0], "l1_radial")[0]) == pytest.approx(worse, rel=5e-3)
    assert run.line_radial(1, 1) > 5 * run.line_radial(2, 1)  # the far bearing, by the conical mode


def test_simulate_on_a_tilting_shaft_reports_the_vibration_at_the_bearings(tmp_path):
    """`wavetol simulate --config` with a [shaft]: the 5-DOF shaft, the vibration at the worse bearing, said so;
    order 9 near the backward conical mode moves the bearings 13-15 x the 3-DOF shaft's centre."""
    import json

    from allocator.cli import main

    out = tmp_path / "tilt.json"
    assert main(["simulate", "--config", str(CONFIG), "--orders", "9", "--amplitude-um", "0.01", "--speed-rpm",
                 "5800", "--out", str(out)]) == 0
    doc = json.loads(out.read_text())
    assert "5-DOF shaft" in doc["measured_at"]
    plain = tmp_path / "plain.json"
    assert main(["simulate", "--orders", "9", "--amplitude-um", "0.01", "--speed-rpm", "5800", "--out",
                 str(plain)]) == 0
    ratio = doc["runs"][0]["radial_rms_um"] / json.loads(plain.read_text())["runs"][0]["radial_rms_um"]
    assert 10 < ratio < 20
    assert main(["simulate", "--config", str(CONFIG), "--orders", "9", "--amplitude-um", "0.01", "--race",
                 "inner"]) == 2


def test_acceptance_by_function_judges_both_bearings_as_the_5dof_model_does(spec):
    """A ring on a tilting shaft is judged at both bearings (its phasors per bearing from the 5-DOF frequency
    response, the worse bearing counting): against the 5-DOF time-domain model of the whole profile at every
    verification speed (its worse bearing), the prediction less its 2 % guard is within 2.5 % on the radial and
    axial RMS, and a ring inside its table is accepted."""
    import numpy as np

    from allocator.shopfloor.check import FunctionModeChecker
    from allocator.shopfloor.function import FUNCTION_GUARD, simulated_function
    from allocator.shopfloor.profiles import Profile
    from surrogate.physics.waviness import Waviness

    allowed = {o.order: o.max_amplitude_um for o in spec.parts["outer"].orders}
    orders = sorted(allowed)
    rng = np.random.default_rng(1)
    ring = Waviness(tuple(orders), tuple(allowed[k] * rng.uniform(0.5, 1.0) * 1e-6 for k in orders),
                    tuple(rng.uniform(0, 2 * np.pi, len(orders))))
    theta = np.arange(2048) * 360.0 / 2048
    judged = FunctionModeChecker(spec).check(Profile("ring", theta, ring.height(np.radians(theta)) * 1e6))
    (truth,) = simulated_function(spec, [ring])
    assert judged.accepted and truth["works"]
    for key in ("radial", "axial"):
        assert judged.function[key]["ratio"] / (1 + FUNCTION_GUARD) == pytest.approx(truth[key]["ratio"], rel=0.025)


def test_a_tilting_shaft_beyond_the_outer_race_is_refused_before_any_build():
    system, settings = load_case(str(CONFIG))
    whole = replace(settings, limits=replace(settings.limits, parts=("outer", "inner")))
    with pytest.raises(InvalidInputError, match="shaft that tilts is allocated for the outer race alone"):
        allocator.allocate(system, whole)


@pytest.mark.slow
def test_process_routes_run_on_the_line_resolved_surrogates():
    """Process-aware allocation on the tilting pair and on the load zone's bearing: a route is chosen and
    recorded, each order at least its route's floor."""
    load_zone = Path(__file__).parents[1] / "data" / "kinds" / "deep_groove_load_zone.toml"
    for path in (CONFIG, load_zone):
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", allocator.CrossCheckWarning)
            a = allocator.allocate(*load_case(str(path)), process="auto")
        assert a.spec.process is not None and a.spec.process["route"]


RIG = Path(__file__).parents[1] / "data" / "rig" / "table1_rig.toml"


def tilt_with_rig():
    """The tilting pair of CONFIG with the rig of tests/data/rig/table1_rig.toml and its band limits."""
    text = CONFIG.read_text() + "\n" + RIG.read_text()[RIG.read_text().index("[test_rig]"):]
    return load_case(text)


def test_a_tilting_shafts_high_orders_take_its_5dof_response():
    """The rig's high orders in the machine of a shaft that tilts: each alone on its own line through the 5-DOF
    response (the table's orders: the tilting shaft's surrogate itself, to 1e-9)."""
    from surrogate.tilt_surrogate import build_tilt_surrogate, own_line_gains

    system, settings = tilt_with_rig()
    orders, speeds = [7, 8, 9, 15, 17], [4000.0, 5800.0]
    own = own_line_gains(system, settings.shaft, orders, speeds)
    model = build_tilt_surrogate(system, settings.shaft, orders, (4000.0, 6000.0), 4)
    for i, k in enumerate(orders):
        for d in ("radial", "axial"):
            want = model.gain(k, speeds, f"{d}_rms")
            assert own[d][i] == pytest.approx(want, rel=1e-6, abs=1e-12 * float(want.max()) + 1e-15)
    high = own_line_gains(system, settings.shaft, [41, 137, 777], speeds)
    assert (high["radial"] > 0).all() and high["radial"][0, 0] > high["radial"][2, 0]


@pytest.mark.slow
def test_a_tilting_shaft_with_the_rigs_bands_allocates_and_verifies():
    from allocator.verification.rig import verify_rig
    from allocator.verification.verify import verify

    spec = allocator.allocate(*tilt_with_rig()).spec
    assert spec.solver.status == "Solve_Succeeded" and spec.solver.cross_check["within_tolerance"]
    assert all(b["predicted_um_s"] <= b["limit_um_s"] * (1 + 1e-6) for b in spec.test_rig["bands"])
    assert verify_rig(spec, samples=1)["passed"]
    assert verify(spec, samples=1).passed
