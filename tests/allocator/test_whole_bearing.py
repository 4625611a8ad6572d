"""The whole bearing: outer race, inner race and balls allocated together under one set of limits."""

import json
import math

import numpy as np
import pytest

from allocator.allocation.building import build_spec
from allocator.allocation.combination import BACKWARD, FORWARD, CombinationRule, Kind, Term
from allocator.allocation.amplitude_rows import contact_weight
from allocator.allocation.problem import AllocationProblem
from allocator.allocation.responses import builtin_part_surrogates
from allocator.allocation.solvers import convex_values, evaluator_of, solve
from allocator.reports.drawing import drawing
from allocator.reports.text import spec_csv, spec_table
from allocator.settings import Settings, with_overrides
from allocator.spec import Spec
from surrogate.errors import InvalidInputError
from surrogate.physics.system import System

PARTS = ("outer", "inner", "ball")


@pytest.fixture(scope="module")
def whole():
    settings = with_overrides(Settings(), parts=PARTS)
    problem = AllocationProblem(System(), builtin_part_surrogates(PARTS), settings)
    result, check = solve(problem)
    return problem, result, check


def test_lines_of_different_parts_add_in_mean_square_and_one_line_coherently():
    """Two responses on one frequency and whirl add coherently, whatever part they come from; an inner-race line
    beside an outer-race line of another frequency adds in mean square; an unknown whirl counts in both sums."""
    bpfo = 0.0571
    outer = Term.outer(0, 7, 8, bpfo)  # forward whirl at 8 f_c
    same = Term(1, ("inner", 7), (bpfo, bpfo), FORWARD, {"l1_radial": bpfo, "l1_axial": bpfo})
    other = Term(2, ("inner", 9), (0.0833, 0.0762), BACKWARD, {"l1_radial": 0.0833, "l1_axial": 0.0762})
    weak = Term(3, ("ball:in_phase", 2), (0.12, 0.11), None, {"l1_radial": 0.12, "l1_axial": 0.11})
    rule = CombinationRule((outer, same, other, weak))
    y = np.array([1.0, 2.0, 4.0, 0.5])
    # (1 + 2) coherent, 4 alone, 0.5 in both whirls of its own line
    assert rule.rms_squared(Kind.RADIAL, 5000.0, y) == pytest.approx(3.0 ** 2 + 4.0 ** 2 + 2 * 0.5 ** 2)
    # axially 7's and the first inner order's lines coincide too; the others are separate lines
    assert rule.rms_squared(Kind.AXIAL, 5000.0, y) == pytest.approx(3.0 ** 2 + 4.0 ** 2 + 0.5 ** 2)
    # a coupling line takes only the responses on it
    blocks, squared = rule.blocks(Kind.COUPLING, 5000.0, direction="radial", hz_per_rpm=bpfo)
    assert not squared and [b[0] for b in blocks] == ["l1_radial"]
    np.testing.assert_allclose(blocks[0][1], [[1.0, 1.0, 0.0, 0.0]])
    blocks, _ = rule.blocks(Kind.COUPLING, 5000.0, direction="radial", hz_per_rpm=0.12)
    np.testing.assert_allclose(blocks[0][1], [[0.0, 0.0, 0.0, math.sqrt(2.0)]])


def test_the_races_intermodulation_is_budgeted_on_its_own_axial_lines(whole):
    """An outer order a and an inner order b with a + b = l Z drive an axial line at |l Z f_c - b f_s| (the ball
    sum selects it; docs/model.md 7.2): each pair is an intermodulation product of its own, g A_a A_b, gauged by
    the outer race's order l Z on line l and moved to the pair's frequency by the axial FRF. For a = b = 8 at
    4900 rpm and 0.02 um: the 93.5 Hz line of 0.000454 um that the closed form gives (the simulation: 0.000485,
    section 7.2), in mean square beside every other line, and nothing radial."""
    problem, _, _ = whole
    z = problem.ball_count
    key = ("races", 8, 8)
    assert key in problem.pairs and all((a + b) % z == 0 for _, a, b in
                                        (k for k in problem.pairs if k[0] == "races"))
    keys = problem.pair_matrix()[2]
    r = keys.index(key)
    hz_per_rpm = abs(2 * problem.bpfo_per_rpm - 8 / 60.0)
    term = problem.rule.equivalent_terms[list(problem.rule.equivalent_orders).index(key)]
    assert term.rms_hz_per_rpm == (hz_per_rpm, hz_per_rpm) and term.line_hz_per_rpm == {"l2_axial": hz_per_rpm}
    assert 4900 * hz_per_rpm == pytest.approx(93.5, abs=0.1)
    g = problem.intermodulation.coefficient
    line = problem.equivalent_gains(4900.0, "l2_axial")[r] * g * 0.02 * 0.02
    assert line == pytest.approx(0.000454, rel=0.005)
    frf = problem.surrogate.frf_
    move = math.exp(frf.log_gain_hz("axial", 4900 * hz_per_rpm) - frf.log_gain_hz("axial", 4900 * 2 * problem.bpfo_per_rpm))
    assert problem.equivalent_gains(4900.0, "axial_rms")[r] == pytest.approx(
        problem.linear.gain(("outer", 16), 4900.0, "axial_rms") * move, rel=1e-12)
    assert problem.equivalent_gains(4900.0, "radial_rms")[r] == 0.0
    # in a coupled axial band its line is checked where it meets the band's frequency (the mode's peak) and
    # edges: at the allowed spectrum it uses about a ninth of the line limit at the 81.7 Hz axial mode
    _, result, _ = whole
    checks = [(i, c) for i, c in enumerate(problem.constraints) if c.kind == Kind.COUPLING
              and c.detail["label"] == "races:2Zfc-8fs"]
    natural = [(i, c) for i, c in checks if c.detail["band"] == "natural axial mode"]
    band = next(b for b in problem.bands if b["source"] == "natural axial mode")
    assert sorted(round(c.detail["frequency_hz"], 6) for _, c in natural) == sorted(
        round(f, 6) for f in (band["low_hz"], band["frequency_hz"], band["high_hz"]))
    a = result.amplitudes_um
    (i8, j8), = problem.pairs[key]
    values = problem.linear_constraint_values(a)
    for i, c in natural:
        line = problem.equivalent_gains(c.speed_rpm, "l2_axial")[r] * g * a[i8] * a[j8]
        assert values[i] == pytest.approx(line / c.limit, rel=1e-9)
    assert 0.05 < max(values[i] for i, _ in natural) < 0.2
    assert not any(c.detail.get("label", "").startswith("races") and c.speed_rpm in problem.speeds_rpm[1:-1]
                   and c.detail["frequency_hz"] not in (band["low_hz"], band["frequency_hz"], band["high_hz"])
                   for c in problem.constraints)  # no grid speed of their own
    # beyond the outer surrogate's orders (1-40) a pair is gauged by its highest multiple of Z, 40: the axial
    # force per unit waviness, response over FRF at the line, is the same for every l
    assert ("races", 31, 25) in problem.pairs and problem.intermodulation.gauge(7) == 40
    r7 = keys.index(("races", 31, 25))
    f7 = abs(7 * problem.bpfo_per_rpm - 25 / 60.0) * 5000.0
    force = {l: problem.linear.gain(("outer", l * z), 5000.0, "axial_rms") / math.exp(frf.log_gain_hz(
        "axial", l * problem.bpfo_per_rpm * 5000.0)) for l in (4, 5)}
    assert force[4] == pytest.approx(force[5], rel=1e-3)
    assert problem.equivalent_gains(5000.0, "axial_rms")[r7] == pytest.approx(
        force[5] * math.exp(frf.log_gain_hz("axial", f7)), rel=1e-9)
    # a check that the contact requirement keeps below its limit is not made: none in the 571 Hz band
    assert all(c.detail["band"] == "natural axial mode" for c in problem.constraints
               if c.kind == Kind.COUPLING and c.detail["label"].startswith("races"))
    # the cross-check's process gets the problem without its surrogates: the same gains, the same solution
    import pickle

    from allocator.allocation.solvers import solve_clarabel

    detached = pickle.loads(pickle.dumps(problem.detached()))
    np.testing.assert_array_equal(detached.equivalent_gains(4900.0, "l2_axial"),
                                  problem.equivalent_gains(4900.0, "l2_axial"))
    np.testing.assert_array_equal(solve_clarabel(detached).amplitudes_um, solve_clarabel(problem).amplitudes_um)
    # its own row of the axial RMS: with only this product, the axial value is its RMS squared
    m_o, m_e = problem.rule.line_matrices(Kind.AXIAL, 4900.0)
    assert m_e[:, r].sum() == 1.0 and all(m_e[np.flatnonzero(m_e[:, r]), q].sum() == 0
                                          for q in range(len(keys)) if q != r)


def test_contact_weights_follow_the_balls_diameter():
    assert [contact_weight("outer", 3), contact_weight("inner", 3)] == [1.0, 1.0]
    assert [contact_weight("ball", 2), contact_weight("ball", 3)] == [2.0, 0.0]


def test_every_backend_evaluates_the_same_whole_bearing_rule(whole):
    """CasADi (linear responses), cvxpy and numpy give the same normalised constraints of the joint problem."""
    import cvxpy as cp

    problem, _, _ = whole
    ev = problem.evaluator(problem.linear)
    rng = np.random.default_rng(7)
    a = rng.uniform(0.002, 0.02, len(problem.orders))
    g_numpy = problem.linear_constraint_values(a)
    # the CasADi form leaves out responses below 1e-9 um (the balls' odd orders): equal to that
    np.testing.assert_allclose(np.array(ev(a)[0]).ravel(), g_numpy, rtol=1e-6)
    values = convex_values(problem, cp.Constant(a), problem.linear, problem.equivalent_amplitudes(a))
    g_cvxpy = np.array([float(v.value) / c.limit for v, c in zip(values, problem.constraints)])
    g_cvxpy = np.array([x ** 2 if problem.squared(c) else x for x, c in zip(g_cvxpy, problem.constraints)])
    np.testing.assert_allclose(g_cvxpy, g_numpy, rtol=1e-9)
    assert g_numpy.max() > 0.1
    # the nonlinear surrogates agree with their sensitivities at small amplitudes
    g_nl = np.array(problem.evaluator()(np.full(len(problem.orders), 1e-3))[0]).ravel()
    g_lin = problem.linear_constraint_values(np.full(len(problem.orders), 1e-3))
    assert np.max(np.abs(g_nl - g_lin)) < 1e-3 * max(1.0, g_lin.max())


def test_the_joint_problem_holds_every_part_and_shares_the_limits(whole):
    problem, result, check = whole
    assert [p for p, _ in problem.columns][:1] == ["outer"] and set(p for p, _ in problem.columns) == set(PARTS)
    names = [c.name for c in problem.constraints]
    assert {"roundness:outer", "roundness:inner", "roundness:ball", "contact"} <= set(names)
    # the inner race's and the balls' lines cross the 571 Hz band at their own speeds
    assert any(":inner:" in n for n in names if n.startswith("coupling"))
    assert any(":ball:2fb+fc:" in n for n in names if n.startswith("coupling"))
    a = result.amplitudes_um
    g = np.array(evaluator_of(problem)(a)[0]).ravel()
    assert np.all(g <= problem.upper_bounds() * (1 + 1e-6))
    contact = next(i for i, c in enumerate(problem.constraints) if c.kind == Kind.CONTACT)
    want = sum(contact_weight(p, k) * a[j] for j, (p, k) in enumerate(problem.columns))
    assert problem.physical_values(g)[contact] == pytest.approx(want, rel=1e-9)
    ball = problem.part_columns("ball")
    even = [a[j] for j in ball if problem.orders[j] % 2 == 0]
    odd = [a[j] for j in ball if problem.orders[j] % 2 == 1]
    assert max(even) < 0.5 * min(odd)  # even ball orders move both contacts and make lines; odd ones neither
    ball_round = next(i for i, c in enumerate(problem.constraints) if c.name == "roundness:ball")
    assert g[ball_round] == pytest.approx(1.0, rel=1e-6)  # the odd orders take what roundness leaves
    assert check is not None and check["max_relative_difference"] < 0.05


def test_the_one_problem_gives_the_whole_bearing_spec_of_the_two_class_code(whole, tmp_path):
    """The default three-part spec as the code before the one problem wrote it (tests/allocator/data, format
    version 1): solved without the reserve for the lines two parts make together (which that code did not
    budget), every amplitude to 1e-9 relative; with it, the orders an RMS holds no wider, every amplitude within
    0.05 % (the reserve is 0.6 % of the axial mean square, docs/model.md 7.4); every line, binding kind and
    forbidden order unchanged."""
    import gzip
    from pathlib import Path

    from allocator.allocation.ipopt import solve_ipopt

    problem, result, check = whole
    new = build_spec(problem, result, check)
    path = tmp_path / "v1.json"
    path.write_bytes(gzip.decompress((Path(__file__).parent / "data" / "spec_v1_whole.json.gz").read_bytes()))
    old = Spec.load(path)
    reserve, problem.reserve = problem.reserve, {}
    try:
        plain = solve_ipopt(problem, warm_start=result.amplitudes_um).amplitudes_um
    finally:
        problem.reserve = reserve
    assert reserve
    assert list(new.parts) == list(old.parts) == list(PARTS)
    for part in PARTS:
        a, b = new.part(part), old.part(part)
        np.testing.assert_allclose(plain[problem.part_columns(part)], b.amplitudes_um, rtol=1e-9)
        held = np.array(["radial" in o.binding or "axial" in o.binding for o in a.orders])
        assert np.all(a.amplitudes_um[held] <= b.amplitudes_um[held] * (1 + 1e-9))  # the RMS the reserve takes
        np.testing.assert_allclose(a.amplitudes_um, b.amplitudes_um, rtol=5e-4)  # (contact shares out the rest)
        assert [(o.line, o.binding, o.forbidden) for o in a.orders] == [(o.line, o.binding, o.forbidden)
                                                                       for o in b.orders]
        assert a.forbidden_order_numbers == b.forbidden_order_numbers


def test_the_whole_bearing_spec_holds_one_table_per_part(whole, tmp_path):
    problem, result, check = whole
    spec = build_spec(problem, result, check)
    doc = spec.to_document()
    assert set(doc["parts"]) == set(PARTS) and "orders" not in doc
    assert doc["limits"]["limits"]["parts"] == list(PARTS)
    back = Spec.load(spec.save(tmp_path / "spec.json"))
    assert back.to_document() == doc
    for part, table in back.parts.items():
        cols = problem.part_columns(part)
        np.testing.assert_allclose(table.amplitudes_um, result.amplitudes_um[cols])
        assert table.roundness_tolerance_um == pytest.approx(2 * result.amplitudes_um[cols].sum())
    assert back.part("ball").order_numbers == back.part("outer").order_numbers
    with pytest.raises(InvalidInputError, match="part = 'cage'"):
        back.part("cage")
    text = spec_table(back)
    assert "inner race:" in text and "balls" in text
    rows = spec_csv(back).splitlines()
    assert rows[0].startswith("part,order") and len(rows) == 1 + len(problem.orders)
    # a part's table edited to break its roundness is refused by name
    bad = json.loads(json.dumps(doc))
    bad["parts"]["inner"]["roundness_tolerance_um"] = 9.0
    with pytest.raises(InvalidInputError, match="parts.inner.roundness_tolerance_um"):
        Spec.from_document(bad)
    bad = json.loads(json.dumps(doc))
    del bad["parts"]["ball"]
    with pytest.raises(InvalidInputError, match="parts"):
        Spec.from_document(bad)


def test_one_part_has_the_layout_of_every_bearing(builtin):
    """The outer race alone is a bearing of one wavy part: its table under parts, as every part's is."""
    from allocator import allocate

    doc = allocate(cross_check=False).spec.to_document()
    assert list(doc["parts"]) == ["outer"] and "orders" not in doc and doc["part_surrogates"] == {}
    assert doc["limits"]["limits"]["parts"] == ["outer"]


@pytest.mark.parametrize("value, needle", [
    ("inner,ball", "must include outer"),
    ("outer,cage", "must name parts among outer, inner, ball"),
    ("outer,outer", "must not repeat a part"),
])
def test_bad_parts_are_refused_by_name(value, needle):
    with pytest.raises(InvalidInputError, match=needle) as exc:
        with_overrides(Settings(), parts=value)
    assert exc.value.field == "limits.parts"


def test_a_whole_bearing_allocation_needs_a_surrogate_per_part():
    from allocator import allocate

    settings = with_overrides(Settings(), parts=PARTS)
    with pytest.raises(InvalidInputError, match="must be one of the sources"):
        allocate(settings=settings, part_surrogates={"cage": "x"})
    sur = builtin_part_surrogates(("outer", "inner"))
    with pytest.raises(InvalidInputError, match="must model inner"):
        AllocationProblem(System(), {**sur, "inner": sur["outer"]}, with_overrides(Settings(), parts="outer,inner"))


@pytest.mark.slow  # the outer race's phasors of the default three-part spec, 13 s (the small spec's: test_whole_function)
def test_acceptance_by_function_of_a_whole_bearing_spec_judges_the_part_with_its_mates(whole):
    """One checker for every part of every spec: a ring by its own lines (its measured phases) with the mates at
    their worst, a ball by the rule (its orientation in the bearing is not measured); a part the spec does not
    have is refused by name (tests/allocator/test_whole_function.py)."""
    from allocator.shopfloor.check import FunctionModeChecker, checker

    problem, result, check = whole
    spec = build_spec(problem, result, check)
    chk = checker(spec, accept="function")
    assert isinstance(chk, FunctionModeChecker) and chk.part == "outer"
    assert chk.function.model is not None and chk.function.mates == ("inner", "ball")
    ball = checker(spec, accept="function", part="ball")
    assert ball.part == "ball" and ball.function.model is None and ball.function.mates == ("outer", "inner")
    with pytest.raises(InvalidInputError, match="must be one of the spec's parts"):
        checker(spec, accept="function", part="cage")
    assert checker(spec, accept="spec") is not None  # an outer ring against the outer race's table


def test_rings_and_balls_are_checked_against_their_own_tables(whole):
    """check --part: a measured inner ring (or ball) against its part's orders and roundness; the predicted
    vibration is of a bearing whose other parts sit at their allowed amplitudes, so a part at its own allowed
    spectrum predicts what the spec allows, and a round one less."""
    from allocator.shopfloor.check import checker
    from allocator.shopfloor.profiles import Profile

    problem, result, check = whole
    spec = build_spec(problem, result, check)
    theta = np.arange(0.0, 360.0, 0.25)
    for part in ("inner", "ball"):
        table = spec.part(part)
        chk = checker(spec, accept="spec", part=part)
        at_limit = sum(0.999 * o.max_amplitude_um * np.sin(np.radians(o.order * theta) + 0.3 * o.order)
                       for o in table.orders)
        res = chk.check(Profile(f"{part} at its limits", theta, at_limit))
        rows = {r["order"]: r for r in res.rows}
        assert all(rows[o.order]["allowed_um"] == o.max_amplitude_um for o in table.orders)
        assert rows["roundness"]["allowed_um"] == table.roundness_tolerance_um
        assert all(rows[o.order]["status"] == "PASS" for o in table.orders)
        nearly = 0.02 * np.sin(np.radians(theta))  # eccentricity only: no waviness order of the spec
        perfect = chk.check(Profile(f"{part} nearly perfect", theta, nearly))
        full = res.predicted["radial_rms_um"]
        assert full["value"] <= full["limit"] * (1 + 1e-6)
        assert perfect.predicted["radial_rms_um"]["value"] <= full["value"] * (1 + 1e-9)
    with pytest.raises(InvalidInputError, match="part = 'rollers'"):
        checker(spec, accept="spec", part="rollers")


def test_a_problem_of_several_parts_refuses_to_go_without_their_surrogates(builtin):
    """One problem for any set of parts: given the outer race's surrogate alone for the whole bearing it names the
    source it lacks instead of allocating the outer race alone against limits meant for the whole bearing."""
    with pytest.raises(InvalidInputError, match="inner") as exc:
        AllocationProblem(System(), builtin, with_overrides(Settings(), parts=PARTS))
    assert exc.value.field == "surrogates"


def test_orders_past_the_built_in_part_surrogates_build_their_own(monkeypatch):
    """Orders past the built-in inner race's (1-40): the part surrogates are built for them like the outer
    race's, the parts' first, before the outer race's surrogate is resolved; a part surrogate given that cannot
    cover the orders is refused by name before any build."""
    import allocator.allocation.surrogates as pipeline
    import allocator.job as job

    class Stop(Exception):
        pass

    asked = []

    def build(system, grids, **kwargs):
        asked.append((grids[0].race, max(grids[0].orders)))
        raise Stop

    def no_outer(*args, **kwargs):
        raise AssertionError("the outer surrogate was resolved first")

    monkeypatch.setattr(pipeline, "surrogate_for_system", build)
    monkeypatch.setattr(job, "resolve_surrogate", no_outer)
    settings = with_overrides(Settings(), parts=PARTS, orders=tuple(range(1, 46)))
    with pytest.raises(Stop):
        job.allocate(settings=settings)
    assert asked == [("inner", 45)]
    inner = builtin_part_surrogates(("inner",))["inner"]
    with pytest.raises(InvalidInputError, match="orders 41..45 are not in the inner surrogate"):
        job.allocate(settings=settings, part_surrogates={"inner": inner})
    assert asked == [("inner", 45)]  # refused before any build


@pytest.fixture(scope="module")
def small_whole_spec():
    """A whole-bearing spec over orders 2-12 and 4900-5100 rpm (a verification in seconds): the default limits
    and the 571 Hz band, which the balls' order-2 lines cross near 4900 rpm."""
    settings = with_overrides(Settings(), parts=PARTS, order_max=12, speed_range_rpm=(4900.0, 5100.0))
    problem = AllocationProblem(System(), builtin_part_surrogates(PARTS), settings)
    result, check = solve(problem)
    return build_spec(problem, result, check)


@pytest.mark.slow  # full simulation of every part at once, 20-40 s: `pytest -m slow`
def test_a_whole_bearing_spec_is_verified_with_every_part_wavy_at_once(small_whole_spec):
    """The random samples superpose the parts' exact steady states; the worst sample and the adversarial phases
    of every requirement are then run with all three parts wavy at once, and those runs decide. Radially they
    agree with the superposition to a few per mille; the verdict is every check's."""
    from allocator.verification import verify

    spec = small_whole_spec
    out = verify(spec, samples=3, seed=1, sweeps=1, trials=3)
    assert out.parts == PARTS
    assert {"radial", "axial"} <= set(out.worst) and {"radial", "axial"} <= set(out.adversarial)
    assert any(k.startswith("coupling") for k in out.worst)  # the balls' order-2 lines cross 571 Hz
    assert out.passed == (all(w["passed"] for w in out.worst.values())
                             and all(c["passed"] for c in out.all_at_once))
    kinds = {(c["requirement"], c["phases"]) for c in out.all_at_once}
    assert kinds == {(k, p) for k in out.worst for p in ("worst sample", "adversarial")}
    for c in out.all_at_once:
        assert c["converged"] and c["value_um"] == pytest.approx(c["superposed_um"], rel=0.1)
        if c["requirement"] == "radial":
            assert abs(c["interaction"]) < 0.01, c
    # axially the races intermodulate (3.5-5.5 % more RMS all at once than superposed, here where the axial
    # limit binds); the allocation budgets the outer x inner pairs, so the spec holds all at once (before it
    # did not: 2.7-3.9 % over the axial limit with adversarial phases)
    axial = [c for c in out.all_at_once if c["requirement"] == "axial"]
    assert all(c["interaction"] > 0.01 for c in axial), axial
    assert out.passed and all(c["passed"] for c in out.all_at_once), out.all_at_once
    for key, a in out.adversarial.items():  # the search climbs from the random sample it starts from
        assert a["value_um"] >= out.worst[key]["value_um"] * (1 - 1e-9)
    assert out.contact_lost_runs == 0 and out.not_converged_runs == 0
    with pytest.raises(InvalidInputError, match="samples"):
        verify(spec, samples=0)


def test_the_figures_of_a_whole_bearing_spec_show_every_part(whole, tmp_path):
    """One amplitude figure per part (its own orders and forbidden orders), and the Campbell diagram with the
    other parts' checked lines at their own frequencies per rpm."""
    from allocator.reports.plots import figure, figure_names, write_figures

    problem, result, check = whole
    spec = build_spec(problem, result, check)
    assert figure_names(spec) == ["amplitudes", "campbell", "budget", "amplitudes_inner", "amplitudes_ball"]
    files = write_figures(spec, tmp_path)
    assert sorted(f.name for f in files) == sorted(f"{n}.png" for n in figure_names(spec))  # SVG on request
    for part in ("inner", "ball"):
        ax = figure(spec, f"amplitudes_{part}").axes[0]
        heights = sorted(round(b.get_height(), 12) for b in ax.patches if b.get_width() < 1)
        assert heights == sorted(round(a, 12) for a in spec.part(part).amplitudes_um)
        assert ax.get_title().endswith({"inner": "inner race", "ball": "balls"}[part])
    ax = figure(spec, "campbell").axes[0]
    checked = {c.part_line: c.frequency_hz / c.speed_rpm for c in spec.coupling_lines
               if c.part_line and not c.part_line.startswith("outer")}
    drawn = {ln.get_label(): ln.get_ydata()[-1] / ln.get_xdata()[-1] for ln in ax.get_lines()
             if ln.get_label() in checked}
    assert drawn and all(drawn[k] == pytest.approx(checked[k], rel=1e-9) for k in drawn)
    pairs = {k: v for k, v in checked.items() if k.startswith("races")}  # the races' pair lines: faint, one label
    faint = sorted(ln.get_ydata()[-1] / ln.get_xdata()[-1] for ln in ax.get_lines() if ln.get_linestyle() == ":")
    assert pairs and faint == pytest.approx(sorted(pairs.values()), rel=1e-9)
    assert [t.get_text() for t in ax.get_legend().get_texts()].count("races' intermodulation (a + b = l Z)") == 1
    with pytest.raises(ValueError, match="amplitudes_inner"):
        figure(spec, "amplitudes_rollers")


def test_balls_of_a_finer_grade_take_their_own_roundness_limit():
    """limits.part_roundness_um: the balls' roundness limit binds at its own value, the rings keep theirs; the
    limit survives the settings document and a what-if bound change."""
    from allocator.settings import settings_from_document

    settings = with_overrides(Settings(), parts=PARTS, part_roundness_um="ball=0.25")
    assert settings.limits.part_roundness_um == (("ball", 0.25),) and settings.limits.roundness_um("inner") == 1.0
    assert settings_from_document(settings.as_document()) == settings
    problem = AllocationProblem(System(), builtin_part_surrogates(PARTS), settings)
    np.testing.assert_allclose(problem.upper_bounds(), 1.0)  # every bound at its own limit
    result, check = solve(problem)
    spec = build_spec(problem, result, check)
    assert spec.part("ball").roundness_tolerance_um == pytest.approx(0.25, rel=1e-6)
    assert spec.part("outer").roundness_tolerance_um <= 1.0 + 1e-9
    assert max(spec.part("ball").amplitudes_um) < 0.25 / 2 / 16  # 33 orders share 0.125 um of sum A_k
    looser = with_overrides(settings, part_roundness_um={"ball": 0.5})
    ball_row = [i for i, c in enumerate(problem.constraints) if c.name == "roundness:ball"][0]
    assert problem.upper_bounds(looser)[ball_row] == pytest.approx(2.0)


@pytest.mark.parametrize("value, needle", [
    ("outer=0.5", "must name inner or ball"), ("rollers=0.5", "must name inner or ball"),
    ("ball=-1", "part_roundness_um.ball = -1.0 is not allowed"), ("ball", "PART=UM"),
    ("ball=x", "must be a plain decimal number"), ({"ball": 0.2, "inner": 0.4, "extra": 1}, "must name inner or ball")])
def test_bad_part_roundness_limits_are_refused_by_name(value, needle):
    with pytest.raises(InvalidInputError, match=needle):
        with_overrides(Settings(), parts=PARTS, part_roundness_um=value)


def test_a_part_roundness_limit_needs_its_part_allocated():
    with pytest.raises(InvalidInputError, match="names parts not allocated"):
        with_overrides(Settings(), part_roundness_um="ball=0.25")


def test_the_command_line_allocates_the_whole_bearing_with_its_cross_check(tmp_path, capsys):
    """wavetol allocate --parts outer,inner,ball: the cross-check's process, prepared while the problem is built,
    gets the whole-bearing problem without its surrogates and checks it (this once ended in an internal error)."""
    from allocator.cli import main

    out = tmp_path / "whole"
    assert main(["allocate", "--parts", "outer,inner,ball", "--order-max", "12", "--speed-rpm", "4900:5100",
                 "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "inner race:" in printed and "balls" in printed
    spec = Spec.load(out / "spec.json")
    assert list(spec.parts) == list(PARTS) and spec.solver.cross_check["status"] == "optimal"
    assert spec.solver.cross_check["max_relative_difference"] < 0.1
    assert sorted(p.name for p in out.glob("*.png")) == sorted(
        f"{n}.png" for n in ("amplitudes", "campbell", "budget", "amplitudes_inner", "amplitudes_ball"))


def test_the_drawing_of_a_whole_bearing_spec_has_one_callout_per_part(whole):
    """--drawing of a whole-bearing spec: each part (outer ring, inner ring, balls) in its own UPR bands and
    roundness, never above its own table, and the rounded limits of all parts checked again at once."""
    problem, result, check = whole
    spec = build_spec(problem, result, check)
    d = drawing(spec, 0.001, problem=problem)
    assert list(d.parts) == list(PARTS)
    for part, (bands, roundness) in d.parts.items():
        table = spec.part(part)
        assert roundness <= table.roundness_tolerance_um
        covered = [k for b in bands for k in range(b.first_order, b.last_order + 1)]
        assert covered == table.order_numbers
        for o in table.orders:
            assert d.amplitude(o.order, part) <= o.max_amplitude_um * (1 + 1e-12)
    a = np.array([d.amplitude(k, p) for p, k in problem.columns])
    g = np.array(evaluator_of(problem)(a)[0]).ravel()
    assert np.all(g <= problem.upper_bounds() * (1 + 1e-9)) and max(d.used.values()) <= 1 + 1e-9
    text, rows = d.table(), d.csv().splitlines()
    assert "inner race: waviness per UPR band" in text and "balls (every ball): waviness" in text
    assert "every part at its limits at once" in text
    assert rows[0].startswith("part,first_order") and {r.split(",")[0] for r in rows[1:]} == set(PARTS)
    with pytest.raises(InvalidInputError, match="resolution_um"):
        drawing(spec, 0.05, problem=problem)  # rounds some limit down to 0


def test_processes_are_selected_per_part_of_a_whole_bearing_spec(whole, tmp_path, capsys):
    """wavetol processes --part inner: the raceway routes against the inner race's own table; the balls need a
    catalog of ball processes (the built-in one is of raceway processes), and a part the spec lacks is named."""
    from allocator.cli import main
    from allocator.shopfloor.processes import chain_capability, load_catalog, select_processes

    problem, result, check = whole
    spec = build_spec(problem, result, check)
    path = spec.save(tmp_path / "spec.json")
    procs, _ = load_catalog()
    for part in ("outer", "inner"):
        res = select_processes(spec, part=part)
        table = spec.part(part)
        assert res.part == part and res.routes
        for r in res.routes:
            cap = chain_capability(procs, r["steps"], table.order_numbers)
            assert r["meets_spec"] == bool(np.all(cap <= table.amplitudes_um))
    with pytest.raises(InvalidInputError, match="part = 'ball'.*catalog of their own"):
        select_processes(spec, part="ball")
    assert main(["processes", "--spec", str(path), "--part", "inner"]) == 0
    assert capsys.readouterr().out.startswith("inner race:\n")
    assert main(["processes", "--spec", str(path), "--part", "ball"]) == 2
    assert "--catalog" in capsys.readouterr().err


def test_a_stalled_limited_memory_hessian_hands_over_to_the_exact_one(monkeypatch):
    """IPOPT with L-BFGS that does not converge within LIMITED_MEMORY_ITERATIONS is run again with the exact
    Hessian, to the exact Hessian's optimum (it stalled for 500 iterations on Table 1 at a radial limit of
    0.004 um; a spec from the failed solve would not have been written at all)."""
    from dataclasses import replace

    from allocator.allocation import ipopt, solvers

    settings = with_overrides(Settings(), parts=PARTS, order_max=12, speed_range_rpm=(4900.0, 5100.0))
    surrogates = builtin_part_surrogates(PARTS)
    exact = AllocationProblem(System(), surrogates, settings)
    assert exact.hessian == "exact"  # 55 responses: at most EXACT_HESSIAN_MAX_TERMS
    want = solvers.solve_ipopt(exact)
    assert want.stats["hessian"] == "exact"
    lbfgs = AllocationProblem(System(), surrogates, settings)
    lbfgs.hessian = "limited-memory"  # as a problem of more responses has it
    normal = solvers.solve_ipopt(lbfgs)
    assert normal.stats["hessian"] == "limited-memory" and normal.iterations > 2
    monkeypatch.setattr(ipopt, "LIMITED_MEMORY_ITERATIONS", 2)
    stalled = AllocationProblem(System(), surrogates, settings)
    stalled.hessian = "limited-memory"
    got = solvers.solve_ipopt(stalled)
    assert got.stats["hessian"] == "exact" and got.iterations == want.iterations
    np.testing.assert_allclose(got.amplitudes_um, want.amplitudes_um, rtol=1e-9)
    np.testing.assert_allclose(normal.amplitudes_um, want.amplitudes_um, rtol=1e-6)
    assert replace(settings.limits) == stalled.settings.limits  # the problem itself is unchanged


def test_the_inner_race_radial_selection_orders_follow_the_radial_mode():
    """Inner orders 7 and 9 drive the same radial force ((Z/2) k_n C cos^2 alpha) on lines 8 f_i - f_s and
    8 f_i + f_s; the response is that force over the radial mode's dynamic stiffness, so order 9 responds less by
    |1 - (f_9 / f_n)^2| / |1 - (f_7 / f_n)^2|: 7.3 at 4000 rpm, 3.8 at 5000, 3.2 at 6000 (f_n = 209.0 Hz)."""
    from surrogate.builtin import builtin_surrogate
    from surrogate.physics.kinematics import frequencies
    from surrogate.physics.system import RPM

    inner = builtin_surrogate("inner")
    bearing = System().bearing
    for rpm in (4000.0, 5000.0, 6000.0):
        f = frequencies(bearing, rpm * RPM)
        lines = {k: 8 * (f.shaft - f.cage) + s * f.shaft for k, s in ((7, -1), (9, +1))}
        closed = abs(1 - (lines[9] / 209.0) ** 2) / abs(1 - (lines[7] / 209.0) ** 2)
        s7, s9 = (inner.sensitivity(k, rpm)["radial_rms"] for k in (7, 9))
        assert s7 / s9 == pytest.approx(closed, rel=0.1), rpm


@pytest.fixture(scope="module")
def binding_whole():
    """Table 1, the whole bearing, vibration limits ten times the defaults' tightness (radial 0.002 um, axial
    0.0002 um) on a process able to hold 0.0002 um (default floor 0.002 um: those limits could not be met)."""
    from dataclasses import replace

    from allocator.settings import ProcessFloors

    settings = with_overrides(Settings(), parts=PARTS, radial_limit_um=0.002, axial_limit_um=0.0002)
    settings = replace(settings, process=ProcessFloors(floor_um=0.0002))
    problem = AllocationProblem(System(), builtin_part_surrogates(PARTS), settings)
    result, check = solve(problem, cross_check=False)
    return problem, build_spec(problem, result, check)


def test_limits_that_bind_forbid_the_inner_races_ball_pass_orders(binding_whole):
    """Inner orders 7 and 9 forbidden by the radial limit and 8 by the axial one, every forbidden inner order
    one of the selection rule's (k = l Z, l Z +/- 1), with its line at l Z f_i + s f_s; order 9 (line further
    above the radial mode) is allowed about three times order 7's amplitude."""
    from surrogate.physics.kinematics import frequencies
    from surrogate.physics.system import RPM

    problem, spec = binding_whole
    z = problem.system.bearing.ball_count
    inner = spec.parts["inner"]
    forbidden = {f.order: f.reason for f in inner.forbidden_orders}
    assert {7, 8, 9} <= set(forbidden), forbidden
    assert "radial" in forbidden[7] and "radial" in forbidden[9] and "axial" in forbidden[8], forbidden
    assert all(k % z in (0, 1, z - 1) for k in forbidden), forbidden
    by_order = {o.order: o for o in inner.orders}
    assert 2.0 < by_order[9].max_amplitude_um / by_order[7].max_amplitude_um < 5.0
    lo, hi = spec.limits.speed_range_rpm
    for k, s in ((7, -1), (8, 0), (9, +1)):
        want = [z * (f.shaft - f.cage) + s * f.shaft for f in (frequencies(problem.system.bearing, r * RPM)
                                                                for r in (lo, hi))]
        np.testing.assert_allclose(by_order[k].line_frequencies_hz, want, rtol=1e-9)
    # the outer race's 7, 8 and 9 too; orders away from every ball-pass line keep what contact leaves them
    assert {7, 8, 9} <= {f.order for f in spec.parts["outer"].forbidden_orders}
    for part in ("outer", "inner"):
        assert all(not o.forbidden for o in spec.parts[part].orders if o.order % z in range(2, z - 1))


def test_a_coupling_limit_that_binds_holds_ball_order_2_by_the_571_hz_band():
    """The balls' order 2 puts its forward whirl at 2 f_b + f_c, inside 571 Hz +/- 5 % near 5000 rpm; with a line
    limit that binds (0.0004 um) that band holds it, below every other even order; the odd orders, which change
    no diameter and drive no line, take the ball's roundness share."""
    from allocator.allocation.building import binding_of

    settings = with_overrides(Settings(), parts=PARTS, line_limit_um=0.0004)
    problem = AllocationProblem(System(), builtin_part_surrogates(PARTS), settings)
    result, _ = solve(problem, cross_check=False)
    g, _, dg = evaluator_of(problem)(result.amplitudes_um)
    kinds, worst = binding_of(problem, result, np.asarray(dg))
    j = problem.columns.index(("ball", 2))
    assert kinds[j][0] == "coupling" and worst[j].startswith("coupling:571"), (kinds[j], worst[j])
    ball = {k: result.amplitudes_um[i] for i, (p, k) in enumerate(problem.columns) if p == "ball"}
    even = [a for k, a in ball.items() if k % 2 == 0 and k != 2]
    odd = [a for k, a in ball.items() if k % 2]
    assert ball[2] < 0.6 * min(even)
    assert max(even) < 0.3 * min(odd) and min(odd) > 0.95 * max(odd)


@pytest.fixture(scope="module")
def small_statistical():
    """The small whole-bearing case (orders 2-12, 4900-5100 rpm) in the statistical mode, and its worst case."""
    out = {}
    for combination in ("worst", "statistical"):
        settings = with_overrides(Settings(), parts=PARTS, order_max=12, speed_range_rpm=(4900.0, 5100.0),
                                  combination=combination, radial_limit_um=0.01, axial_limit_um=0.001)
        problem = AllocationProblem(System(), builtin_part_surrogates(PARTS), settings)
        result, check = solve(problem, cross_check=False)
        out[combination] = (problem, result, build_spec(problem, result, check))
    return out


def test_the_statistical_mode_allocates_the_whole_bearing(small_statistical):
    """Random phases per race order and per ball: the balls' pattern responses count at 1 / Z of their worst
    case in the mean square, and their quantile factor is that of |S_1|^2 / Z for Z random ball phasors (drawn
    here independently); the statistical spec costs less than the worst-case one."""
    from allocator.allocation.statistical import calibrate

    worst, stat = small_statistical["worst"], small_statistical["statistical"]
    problem, result, spec = stat
    assert problem.statistical and spec.limits.combination == "statistical"
    assert result.objective < worst[1].objective
    # a coupling check of the balls' order-2 forward whirl alone: one ball pattern term on its line
    z = problem.ball_count
    j = problem.columns.index(("ball", 2))
    alone = [i for i, c in enumerate(problem.constraints) if c.kind == Kind.COUPLING
             and c.detail.get("label", "").startswith("ball:2fb+fc")]
    assert alone, [c.name for c in problem.constraints if c.kind == Kind.COUPLING]
    rng = np.random.default_rng(12345)
    s1 = np.exp(1j * (rng.uniform(0, 2 * np.pi, (200000, z)) + 2 * np.pi * np.arange(z) / z)).sum(axis=1)
    want = np.quantile(np.abs(s1) ** 2 / z, problem.settings.limits.yield_target)
    kappa2 = calibrate(problem, result.amplitudes_um, samples=20000, seed=7)
    for i in alone:
        assert kappa2[i] == pytest.approx(want, rel=0.05), problem.constraints[i].name
    # the balls' order 2 gets more room than in the worst case (its share of the mean square is 1 / Z)
    assert result.amplitudes_um[j] > worst[1].amplitudes_um[j]


@pytest.mark.slow  # full simulation of every part at once, 20-40 s: `pytest -m slow`
def test_a_statistical_whole_bearing_spec_is_verified_by_its_exceedance(small_statistical, tmp_path, capsys):
    """wavetol verify of a statistical whole-bearing spec: every part wavy, the exceedance of each limit over the
    random samples decides (and is printed)."""
    from allocator.cli import main

    path = small_statistical["statistical"][2].save(tmp_path / "spec.json")
    code = main(["verify", "--spec", str(path), "--samples", "3", "--seed", "2", "--no-adversarial"])
    out = capsys.readouterr().out
    exceed = [ln for ln in out.splitlines() if "exceeded by" in ln]
    assert any(ln.strip().startswith("radial:") for ln in exceed) and any(ln.strip().startswith("axial:")
                                                                            for ln in exceed), out
    assert "every part wavy at once" in out
    assert code == 0 and out.rstrip().endswith("PASSED")
    assert all("consistent with the yield" in ln and "NOT" not in ln for ln in exceed)


@pytest.fixture(scope="module")
def routed_whole():
    """The small whole-bearing case allocated per ring route (--process auto)."""
    from allocator import allocate

    settings = with_overrides(Settings(), parts=PARTS, order_max=12, speed_range_rpm=(4900.0, 5100.0))
    return allocate(settings=settings, process="auto", cross_check=False)


def test_process_aware_allocation_gives_each_ring_its_route(routed_whole):
    """One route per ring, every pair tried cheapest first: the spec sits above each ring's route floors, its cost
    per good bearing is the rings' sum of route cost / yield (recomputed here from the catalog's capabilities), a
    pair is skipped only when its route cost alone reaches the best found, the balls keep the cost model's
    allocation, and the spec is never dearer than the uniform one made by the same catalog."""
    from allocator.allocation.routes import catalog_routes

    spec, problem = routed_whole.spec, routed_whole.problem
    doc = spec.process
    assert doc["per"] == "outer race and inner race" and set(doc["parts"]) == {"outer", "inner"}
    orders = spec.part("outer").order_numbers
    routes = {r.name: r for r in catalog_routes(orders)[0]}
    total = 0.0
    for part, block in doc["parts"].items():
        amps = np.array(spec.part(part).amplitudes_um)
        route = routes[block["route"]]
        floors = np.maximum(1.33 * route.capability_um, Settings().process.floor_um)
        np.testing.assert_allclose(block["floors_um"], floors, rtol=1e-12)
        assert np.all(amps >= floors * (1 - 1e-7))
        sigma = route.capability_um / math.sqrt(-2 * math.log(1 - route.quantile))
        y = float(np.prod(1 - np.exp(-amps ** 2 / (2 * sigma ** 2))))
        assert block["spec_yield"] == pytest.approx(y, rel=1e-9)
        total += route.cost / y
    assert doc["cost_per_good_part"] == pytest.approx(total, rel=1e-9)
    # the balls (no route in a raceway catalog) keep what the cost model alone gives them
    from allocator.allocation.routes import BALL_ROOM
    from allocator.allocation.solvers import solve_ipopt

    alone = solve_ipopt(problem).amplitudes_um[problem.part_columns("ball")]
    assert np.all(np.array(spec.part("ball").amplitudes_um) >= alone * (1 - BALL_ROOM) * (1 - 1e-9))
    assert doc["cost_per_good_part"] <= doc["uniform"]["cost_per_good_part"] * (1 + 1e-9)
    for row in doc["routes"]:
        if row.get("skipped"):
            assert row["route_cost"] >= doc["cost_per_good_part"]
        elif row["feasible"]:
            assert row["cost_per_good_part"] >= doc["cost_per_good_part"]
    assert any(r.get("skipped") for r in doc["routes"])  # most pairs never need a solve
    assert Spec.from_document(json.loads(spec.to_json())).process == doc  # the spec keeps every ring's route


def test_a_named_route_makes_both_rings(routed_whole):
    from allocator import allocate

    settings = routed_whole.spec.settings
    spec = allocate(settings=settings, process="precision_grinding", cross_check=False).spec
    assert {b["route"] for b in spec.process["parts"].values()} == {"precision_grinding"}
    assert spec.process["route"] == "precision_grinding" and spec.process["steps"] == ["precision_grinding"]  # one route for both rings


def test_a_what_if_sweep_follows_the_whole_bearing():
    """wavetol sweep with limits.parts: a limit swept over the whole bearing's problem (its cost falls as the
    limit opens)."""
    from allocator.sweeps import sweep

    settings = with_overrides(Settings(), parts=PARTS, order_max=12, speed_range_rpm=(4900.0, 5100.0))
    out = sweep("axial_limit_um", [0.001, 0.002], settings=settings)
    costs = [r["cost"] for r in out.rows]
    assert all(r["status"] == "optimal" for r in out.rows) and costs[1] < costs[0]
    one = sweep("axial_limit_um", [0.001], settings=with_overrides(settings, parts=("outer",)))
    assert one.rows[0]["cost"] < costs[0]  # the outer race alone costs less than the whole bearing


@pytest.mark.slow  # five real surrogate builds, 20 s: `pytest -m slow` (the outer race's build stays in the default suite)
def test_a_whole_bearing_of_another_bearing_builds_its_part_surrogates(tmp_path, monkeypatch):
    """A 7-ball bearing (orders 2-9, 4900-5100 rpm): every part's surrogate is built and cached like the outer
    race's, the allocation runs, and a later job on the spec finds them in the cache (no campaign again)."""
    from dataclasses import replace

    import allocator.allocation.autobuild as autobuild
    from allocator import allocate
    from allocator.allocation.surrogates import problem_for_spec
    from surrogate.physics.config import system_hash

    monkeypatch.setenv("WAVETOL_CACHE", str(tmp_path / "cache"))
    system = System()
    system = replace(system, bearing=replace(system.bearing, ball_count=7))
    settings = with_overrides(Settings(), parts=PARTS, order_max=9, speed_range_rpm=(4900.0, 5100.0))
    said = []
    spec = allocate(system, settings, cross_check=False, report=said.append).spec
    assert set(spec.parts) == set(PARTS) and set(spec.part_surrogates) == {"inner", "ball:in_phase",
                                                                           "ball:forward", "ball:backward"}
    assert {r["config_hash"] for r in spec.part_surrogates.values()} == {system_hash(system)}
    builds = [m.split(": building")[0] for m in said if "building the surrogate" in m]
    assert {"inner race's surrogate", "balls' surrogate (ball:forward)"} <= set(builds) and len(builds) >= 5
    # the 7-ball selection rule: order 7 (= Z) is the outer race's axial order
    outer = {o.order: o for o in spec.part("outer").orders}
    assert "axial" in outer[7].binding

    def no_campaign(*args, **kwargs):
        raise AssertionError("a cached surrogate was simulated again")

    monkeypatch.setattr(autobuild, "run_campaign", no_campaign)
    problem = problem_for_spec(spec)
    assert problem.ball_count == 7 and list(problem.parts) == list(PARTS)
