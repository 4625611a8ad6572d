"""Acceptance by function of one part of a whole-bearing spec: the bearing it makes with conforming mates
(allocator.shopfloor.function)."""

import numpy as np
import pytest

from allocator.allocation.building import build_spec
from allocator.allocation.problem import AllocationProblem
from allocator.allocation.responses import builtin_part_surrogates
from allocator.allocation.solvers import solve
from allocator.settings import Settings, with_overrides
from allocator.shopfloor.check import FunctionModeChecker, checker
from allocator.shopfloor.profiles import Profile
from allocator.shopfloor.function import loss_of_approach_um
from allocator.spec import Spec
from surrogate.physics.system import System

PARTS = ("outer", "inner", "ball")
THETA = np.linspace(0.0, 360.0, 1024, endpoint=False)


@pytest.fixture(scope="module")
def small_spec():
    """Orders 2-12, 4900-5100 rpm (the balls' order-2 lines cross the 571 Hz band): verified in seconds."""
    settings = with_overrides(Settings(), parts=PARTS, order_max=12, speed_range_rpm=(4900.0, 5100.0))
    problem = AllocationProblem(System(), builtin_part_surrogates(PARTS), settings)
    result, check = solve(problem, cross_check=False)
    return build_spec(problem, result, check)


@pytest.fixture(scope="module")
def inner_checker(small_spec):
    return checker(small_spec, "function", part="inner")


def profile(name, amplitudes, phase=0.3):
    return Profile(name, THETA, sum(a * np.sin(np.radians(k * THETA) + phase * k) for k, a in amplitudes.items()))


def table(spec, part):
    return {o.order: o.max_amplitude_um for o in spec.parts[part].orders}


@pytest.mark.parametrize("part", PARTS)
def test_a_part_within_its_table_is_accepted_by_function(small_spec, part):
    """Mates within their tables and this part within its own: the allocation's own rule holds, whatever the
    phases (the spec's first maxim in function mode too). A part with every order at its limit sits on the spec's
    active requirements: its prediction, the lines the parts make together included (the allocation reserved
    their share), is within them without guard. With the guard on the total such a part may sit above its
    guarded limits: it is accepted by its table, which is what the allocation budgeted."""
    exact = FunctionModeChecker(small_spec, part=part)
    exact.function.guard = exact.function.product_guard = 0.0
    chk = checker(small_spec, "function", part=part)
    for phase in (0.0, 0.3, 2.0):
        at_limits = profile(f"{part} at its limits", {k: 0.999 * a for k, a in table(small_spec, part).items()}, phase)
        res = exact.check(at_limits)
        assert res.mode == "function" and res.accepted, [r for r in res.rows if r["status"] == "FAIL"]
        assert res.function["verdict_by"] == "function"
        labels = {r["order"] for r in res.rows}
        assert {"radial_rms", "axial_rms", "contact", "roundness"} <= labels
        inside = profile(f"{part} inside", {k: 0.999 * a for k, a in table(small_spec, part).items()}, phase)
        judged = chk.check(inside)
        assert judged.accepted and judged.function["guard"] == small_spec.function_guard
        assert judged.function["verdict_by"] in ("function", "table")


@pytest.mark.slow  # full simulation of every part at once, 20-40 s: `pytest -m slow`
def test_a_part_over_its_table_that_works_is_accepted_and_its_bearing_verified(small_spec, inner_checker):
    """Inner order 5 (no ball-pass line: held by contact alone) at 1.8 times its limit, the rest at 0.8: spec mode
    rejects the ring, function mode accepts it (the second maxim), and the bearing it makes with mates at their
    allowed amplitudes passes the full verification (every part wavy at once, random and adversarial phases)."""
    from allocator.verification import verify

    tab = table(small_spec, "inner")
    amps = {k: 0.8 * a for k, a in tab.items()}
    amps[5] = 1.8 * tab[5]
    ring = profile("inner ring, order 5 high", amps)
    assert not checker(small_spec, "spec", part="inner").check(ring).accepted
    res = inner_checker.check(ring)
    assert res.accepted, [r for r in res.rows if r["status"] == "FAIL"]
    doc = small_spec.to_document()
    for o in doc["parts"]["inner"]["orders"]:
        o["max_amplitude_um"] = amps[o["order"]]
    doc["parts"]["inner"]["roundness_tolerance_um"] = 2.0 * sum(amps.values())
    bearing = Spec.from_document(doc)
    out = verify(bearing, samples=2, seed=3, sweeps=1, trials=3)
    assert out.passed, (out.worst, out.all_at_once)


def test_a_part_over_its_table_on_a_ball_pass_order_is_rejected_by_the_requirement_it_breaks(small_spec,
                                                                                            inner_checker):
    tab = table(small_spec, "inner")
    res = inner_checker.check(profile("inner 8 high", {**{k: 0.5 * a for k, a in tab.items()}, 8: 3.0 * tab[8]}))
    fails = {r["order"] for r in res.rows if r["status"] == "FAIL"}
    assert not res.accepted and "axial_rms" in fails and "radial_rms" not in fails


def test_what_the_model_does_not_cover_is_not_accepted_by_function(small_spec):
    """A ball is judged by the rule (its orientation in the bearing is not measured): an amplitude above its
    surrogate's trained range is beyond the model, and an order beyond the spec's orders is held to the
    largest-order limit (its vibration was never budgeted)."""
    chk = checker(small_spec, "function", part="ball")
    tab = table(small_spec, "ball")
    top = float(chk.function.rule.upper[list(tab).index(6)])
    res = chk.check(profile("order 6 beyond the model", {**{k: 0.3 * a for k, a in tab.items()}, 6: 1.2 * top}))
    beyond = [r for r in res.rows if r["order"] == 6]
    assert not res.accepted and beyond and "beyond the model" in beyond[0]["reason"]
    res = chk.check(profile("order 20", {**{k: 0.3 * a for k, a in tab.items()}, 20: 3.0 * tab[12]}))
    high = [r for r in res.rows if r["order"] == 20]
    assert not res.accepted and high and high[0]["status"] == "FAIL" and "largest-order" in high[0]["reason"]


def test_a_ring_is_judged_by_its_own_lines_beyond_the_spec_orders(small_spec, inner_checker):
    """An inner ring's lines are known in its frame: an order past the spec's (20, three times the largest-order
    limit) is judged by the lines it drives, not held to a table it has no row in; its phases are used."""
    tab = table(small_spec, "inner")
    res = inner_checker.check(profile("order 20", {**{k: 0.3 * a for k, a in tab.items()}, 20: 3.0 * tab[12]}))
    assert res.function["phases"] == "measured" and not [r for r in res.rows if r["order"] == 20]
    assert {"radial_rms", "axial_rms"} <= {r["order"] for r in res.rows}


def test_the_contact_row_counts_a_balls_diameter_and_the_mates(small_spec):
    """A ball's loss of approach is the deepest valley of w(theta) + w(theta + pi): twice its even orders,
    nothing of its odd ones; the mates add their worst sum."""
    c = np.zeros(12, dtype=complex)
    c[2] = 0.01  # order 3 (odd)
    assert loss_of_approach_um(c, "ball") == pytest.approx(0.0, abs=1e-12)
    assert loss_of_approach_um(c, "outer") == pytest.approx(0.01, rel=1e-3)
    c[3] = 0.01j  # order 4 (even)
    assert loss_of_approach_um(c, "ball") == pytest.approx(0.02, rel=1e-3)
    chk = checker(small_spec, "function", part="ball")
    weights = {"outer": 1.0, "inner": 1.0}
    mates = sum(w * a for p, w in weights.items() for a in table(small_spec, p).values())
    assert chk.function.mates_contact_um == pytest.approx(mates, rel=1e-12)


def test_uncertainty_adds_to_every_amplitude(small_spec):
    tab = table(small_spec, "inner")
    ring = profile("ring", {k: 0.9 * a for k, a in tab.items()})
    plain = checker(small_spec, "function", part="inner").check(ring)
    unsure = checker(small_spec, "function", part="inner", uncertainty_um=0.2 * min(tab.values())).check(ring)
    value, more = plain.function, unsure.function
    assert more["radial"]["value_um"] > value["radial"]["value_um"]
    assert more["contact"]["value_um"] > value["contact"]["value_um"]


def test_the_command_line_accepts_a_ring_of_a_whole_bearing_by_function(small_spec, tmp_path, capsys):
    from allocator.cli import main

    path = small_spec.save(tmp_path / "spec.json")
    tab = table(small_spec, "inner")
    amps = {k: 0.8 * a for k, a in tab.items()}
    amps[5] = 1.8 * tab[5]
    w = profile("ring", amps).deviation_um
    f = tmp_path / "ring.csv"
    np.savetxt(f, np.c_[THETA, w], delimiter=",", header="angle_deg,deviation_um", comments="")
    assert main(["check", str(f), "--spec", str(path), "--part", "inner"]) == 1  # spec mode: order 5 over
    capsys.readouterr()
    assert main(["check", str(f), "--spec", str(path), "--part", "inner", "--accept", "function"]) == 0
    out = capsys.readouterr().out
    assert "ring.csv: ACCEPT" in out and "other parts (outer, ball) at their allowed amplitudes" in out


def test_a_spec_of_the_outer_race_alone_judges_outer_rings_only(default_allocation):
    """An inner ring against a spec of the outer race alone is refused by name in both modes (it was judged as an
    outer ring by function)."""
    from surrogate.errors import InvalidInputError

    spec, _ = default_allocation
    for accept in ("spec", "function"):
        with pytest.raises(InvalidInputError, match="must be one of the spec's parts: outer"):
            checker(spec, accept, part="inner")


def test_a_statistical_spec_is_judged_by_its_own_rule():
    """A statistical whole-bearing spec: the checker's quantile factors are calibrated (they were left at 1, the
    mean square alone), so the bearing's predicted values match the allocation's own at the allowed spectrum."""
    settings = with_overrides(Settings(), parts=PARTS, order_max=12, speed_range_rpm=(4900.0, 5100.0),
                              combination="statistical", radial_limit_um=0.01, axial_limit_um=0.001)
    problem = AllocationProblem(System(), builtin_part_surrogates(PARTS), settings)
    result, check = solve(problem, cross_check=False)
    spec = build_spec(problem, result, check)
    chk = checker(spec, "function", part="inner")
    rule = chk.function.rule
    rms = [k for key, k in rule.kappa2.items() if isinstance(key[0], str)]  # (kind, speed): the RMS kinds
    assert rule.statistical and rms and np.all(np.array(rms) > 1.0)
    # 3 % inside its table: the prediction (the lines the parts make together included, as the allocation
    # reserved them) is within the limit, and the limit binds
    res = chk.check(profile("inner near its limits", {k: 0.97 * a for k, a in table(spec, "inner").items()}))
    radial = res.function["radial"]
    assert res.accepted and 0.9 < radial["value_um"] / radial["limit_um"] <= 1.0


def test_an_inner_rings_phasors_predict_its_full_simulation(small_spec, inner_checker):
    """The inner race's phasors (P and Q from two runs per order: its lines run at negative frequencies of its own
    frame, so Q carries them) and its own Hertz products predict a whole inner-ring profile, orders near their
    limits with random phases, within 1 % of its full simulation at every speed, radially and axially."""
    from allocator.shopfloor.function import intermodulation_coefficients
    from surrogate.physics.simulate import Run, simulate
    from surrogate.physics.system import RPM
    from surrogate.physics.waviness import Waviness

    f = inner_checker.function
    m = f.model
    assert m.part == "inner" and np.abs(m.q).sum() > 1e3 * np.abs(m.p).sum()
    tab = table(small_spec, "inner")
    rng = np.random.default_rng(4)
    orders = sorted(tab)
    amps = np.array([0.9 * tab[k] for k in orders])
    phases = rng.uniform(0.0, 2.0 * np.pi, len(orders))
    c = np.zeros(m.max_order, dtype=complex)
    c[np.array(orders) - 1] = amps * np.exp(1j * phases)
    own = f._own_lines(c + intermodulation_coefficients(c, f.intermod))
    radial = np.sqrt((own["fwd"][0] ** 2 + own["bwd"][0] ** 2).sum(axis=(0, 2)))
    axial = np.sqrt((own["ax"][0] ** 2 / 2.0).sum(axis=1))
    w = Waviness(tuple(orders), tuple(amps * 1e-6), tuple(phases), "inner")
    sim = simulate(small_spec.system, [Run(w, s * RPM) for s in f.speeds]).results
    np.testing.assert_allclose(radial, [r.radial_rms * 1e6 for r in sim], rtol=0.01)
    np.testing.assert_allclose(axial, [r.axial_rms * 1e6 for r in sim], rtol=0.01)


def test_the_truths_superposition_of_a_ring_with_its_mates_is_the_verifications(small_spec):
    """simulated_part_function adds each ring's lines to its mates' once combined (many rings, the same mates):
    it must give what Combined gives for the three runs together, every requirement, at the same speed."""
    from allocator.verification.superposition import Combined, _Lines, _lines_of, part_waviness, requirements
    from surrogate.physics.simulate import Run, simulate
    from surrogate.physics.system import RPM

    rng = np.random.default_rng(2)
    runs = [Run(part_waviness(small_spec, p, rng.uniform(0, 2 * np.pi, len(small_spec.part(p).orders)), 0,
                              "forward" if p == "ball" else None), 5000.0 * RPM) for p in ("inner", "outer", "ball")]
    ring, *mates = simulate(small_spec.system, runs).results
    checked = requirements(small_spec)
    fast = _lines_of(Combined(mates)).with_ring(_Lines.of_run(ring), checked)
    whole = Combined([ring, *mates])
    for key, what, _, _ in checked:
        assert fast[key] == pytest.approx(whole.value(what), rel=1e-9, abs=1e-15), key


def test_a_ring_is_judged_by_its_phases_only_where_its_lines_are_known_in_its_frame(small_spec):
    """The outer race always; the inner race on an axially symmetric bearing (under a radial load its runs are
    transients without exact phasors: judged by the rule, at its worst phases); a ball never (its orientation in
    the bearing is not measured)."""
    from dataclasses import replace

    from allocator.shopfloor.phasors import FunctionModel

    loaded = replace(small_spec, system=replace(small_spec.system, operation=replace(
        small_spec.system.operation, radial_load=50.0)))
    assert FunctionModel.knows(small_spec, "outer") and FunctionModel.knows(small_spec, "inner")
    assert FunctionModel.knows(loaded, "outer") and not FunctionModel.knows(loaded, "inner")
    assert not FunctionModel.knows(small_spec, "ball")
    with pytest.raises(ValueError, match="not known in its own frame"):
        FunctionModel.plan(loaded, "inner")


def test_one_checker_for_every_part_with_its_mates(small_spec):
    """A ring by its own lines (its measured phases) with the mates at their worst, a ball by the rule; a part the
    spec does not have is refused by name (tests/allocator/test_whole_bearing.py does it on the default spec)."""
    from surrogate.errors import InvalidInputError

    outer = checker(small_spec, "function")
    assert isinstance(outer, FunctionModeChecker) and outer.part == "outer"
    assert outer.function.model is not None and outer.function.mates == ("inner", "ball")
    ball = checker(small_spec, "function", part="ball")
    assert ball.function.model is None and ball.function.mates == ("outer", "inner")
    with pytest.raises(InvalidInputError, match="must be one of the spec's parts"):
        checker(small_spec, "function", part="cage")
