"""A bearing with a load zone through the pipeline (docs/model.md section 3.4): its linear surrogate against the
full model, the line-resolved rule against a closed form written out here, the stiff and soft radial modes as two
coupled bands, the allocation, its verification by full simulation, acceptance and the refusals.

The bearing is the issue's 6205-like single deep-groove bearing with 15 um clearance under 500 N radial at
1800 rpm (tests/data/kinds/deep_groove_load_zone.toml): 3 of its 9 balls carry the load at rest.
"""

import json
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import allocator
from allocator.allocation.combination import Kind
from allocator.allocation.problem import AllocationProblem
from allocator.config import load_case
from allocator.errors import InfeasibleError
from surrogate.errors import InvalidInputError
from surrogate.linear_surrogate import LineResolvedSurrogate
from surrogate.load_zone import build_load_zone_surrogate
from surrogate.model import WavinessSurrogate
from surrogate.physics.assembly import Assembly, static_equilibrium
from surrogate.physics.simulate import Run, simulate
from surrogate.physics.system import RPM
from surrogate.physics.waviness import Waviness

CASE = Path(__file__).resolve().parents[1] / "data" / "kinds" / "deep_groove_load_zone.toml"


@pytest.fixture(scope="module")
def case():
    return load_case(CASE.read_text())


@pytest.fixture(scope="module")
def model(case):
    system, settings = case
    lim = settings.limits
    return build_load_zone_surrogate(system, lim.order_list(9), lim.speed_range_rpm, 6)


@pytest.fixture(scope="module")
def allocation(case, model):
    return allocator.allocate(*case, surrogate=model)


def whirl_radii(phasor):
    x, y = phasor[0], phasor[1]
    return abs(x + 1j * y) / 2.0, abs(x - 1j * y) / 2.0


ORIENTATION_AMPLITUDE_M, ORIENTATION_SPEED_RPM = 0.05e-6, 1775.0


@pytest.fixture(scope="module")
def orientation_fits(case):
    """Orders 8, 9 and 10 at six orientations phi of the wave against the zone, by full simulation: per (order,
    line 1-3, whirl) the coefficients (a, b, c) of |F|^2 = a + b cos 2 phi + c sin 2 phi fitted to the six radii
    [per unit amplitude] (in the linear regime a whirl radius squared is a sinusoid in 2 phi)."""
    system, _ = case
    orders, phases = (8, 9, 10), np.arange(6) * math.pi / 6
    runs = [Run(Waviness((k,), (ORIENTATION_AMPLITUDE_M,), (float(p),)), ORIENTATION_SPEED_RPM * RPM)
            for k in orders for p in phases]
    sim = simulate(system, runs)
    assert all(r.converged for r in sim.results)
    basis = np.c_[np.ones(6), np.cos(2 * phases), np.sin(2 * phases)]
    fits = {}
    for i, k in enumerate(orders):
        results = sim.results[6 * i:6 * i + 6]
        for m in (1, 2, 3):
            radii = np.array([whirl_radii(r.ball_pass_lines[m - 1].phasor) for r in results]) / ORIENTATION_AMPLITUDE_M
            for j, w in enumerate(("forward", "backward")):
                fits[(k, m, w)] = np.linalg.lstsq(basis, radii[:, j] ** 2, rcond=None)[0]
    return fits


def test_the_surrogate_is_the_full_models_worst_orientation_line_by_line(model, orientation_fits):
    """Order Z - 1 (8) and order Z (9, which drives no radial line of a bearing whose balls all carry load): the
    peak a + sqrt(b^2 + c^2) of each fitted sinusoid is the surrogate's worst-orientation radius of every line,
    forward and backward."""
    speed = ORIENTATION_SPEED_RPM
    for k in (8, 9):
        scale = float(model.gain(k, speed, "radial_rms")[0])
        for m in (1, 2, 3):
            for w in ("forward", "backward"):
                c0, c1, c2 = orientation_fits[(k, m, w)]
                peak = math.sqrt(c0 + math.hypot(c1, c2))
                want = float(model.gain(k, speed, f"l{m}_{w}")[0])
                assert peak == pytest.approx(want, rel=5e-3, abs=1e-3 * scale), (k, m, w)
    # order Z drives the first line as much as Z - 1 does (no selection rule under a load zone)
    assert float(model.gain(9, speed, "l1_radial")[0]) > 0.5 * float(model.gain(8, speed, "l1_radial")[0])


def test_the_surrogate_records_its_check_against_the_full_model_and_round_trips(model, tmp_path):
    v = model.validation_
    assert v["meets_targets"] and v["worst_relative_error"] <= 0.05
    assert {c["order"] for c in v["full_model"]} == {8, 9, 10} and len(v["full_model"]) == 6
    assert 0.19 < model.amplitude_max_um_ < 0.22  # 2 % of the most loaded ball's approach (10.4 um)
    path = model.save(tmp_path / "lz.surrogate.json.gz")
    again = WavinessSurrogate.load(path)
    assert isinstance(again, LineResolvedSurrogate)
    assert again.gain(11, [1760.0], "l2_backward") == pytest.approx(model.gain(11, [1760.0], "l2_backward"))
    doc = model.to_document()
    doc["gains_um_per_um"]["l1_forward"][0][0] = -1.0
    with pytest.raises(Exception, match="gains must be finite, >= 0"):
        LineResolvedSurrogate.from_document(doc)


def test_the_line_resolved_rule_is_the_closed_form(case, model, allocation):
    """Under a load zone the radial RMS requirement is sqrt(sum_l (sum_k A_k F_kl)^2 + (sum_k A_k B_kl)^2), each
    order's forward and backward radius of line l at its worst orientation (an upper bound: every phase
    combination of the orders meets it), written here from the surrogate's gains."""
    problem = allocation.problem
    a = allocation.result.amplitudes_um
    g = problem.linear_constraint_values(a)
    for i, c in enumerate(problem.constraints):
        if c.kind != Kind.RADIAL or c.speed_rpm not in (1750.0, 1800.0):
            continue
        s = c.speed_rpm
        total = 0.0
        for m in range(1, model.lines_ + 1):
            for w in ("forward", "backward"):
                total += sum(aj * float(model.gain(k, [s], f"l{m}_{w}")[0]) for aj, k in zip(a, problem.orders)) ** 2
        assert math.sqrt(g[i]) * c.limit == pytest.approx(math.sqrt(total), rel=1e-9)
    assert allocation.spec.budget["radial"].used == pytest.approx(1.0, abs=1e-6)


def test_the_stiff_and_the_soft_radial_mode_are_two_coupled_bands(case, allocation):
    """The load stiffens its own direction: K_xx != K_yy, two radial modes sqrt(K / m) / (2 pi), a band each."""
    system, _ = case
    eq = static_equilibrium(Assembly.build(system))
    want = sorted(math.sqrt(eq.stiffness[i, i] / system.operation.shaft_mass) / (2 * math.pi) for i in (0, 1))
    bands = {b.source: b.frequency_hz for b in allocation.spec.forbidden_frequencies}
    got = sorted(f for s, f in bands.items() if s.startswith("natural radial mode at"))
    assert got == pytest.approx(want, rel=1e-9)
    assert 255 < got[0] < 265 and 445 < got[1] < 455


def test_at_the_default_margin_line_4_meets_the_stiff_mode_and_even_floors_break_it(case, model):
    system, settings = case
    import dataclasses

    wide = dataclasses.replace(settings, coupling=dataclasses.replace(settings.coupling, natural_margin=0.05))
    problem = AllocationProblem(system, model, wide)
    with pytest.raises(InfeasibleError, match="radial l = 4 ball-pass line meets the shaft's radial natural "
                                              "frequency at 451"):
        problem.check_feasible_at_floors()


def test_the_allocation_verifies_by_full_simulation(allocation):
    from allocator.verification.verify import verify

    v = verify(allocation.spec, samples=3, sweeps=1, trials=3)
    assert v.passed and v.load_zone
    assert 0.3 < v.adversarial["radial"]["ratio_to_limit"] <= 1.0
    assert all(c["passed"] for c in v.all_at_once)


def test_a_load_zone_allocates_the_races_and_refuses_the_balls_in_one_line(case, model):
    system, settings = case

    from allocator.allocation.domain import line_resolved_equilibrium

    with pytest.raises(InvalidInputError, match="allocated for the races"):
        line_resolved_equilibrium(system, ("outer", "ball"), settings, model)
    assert line_resolved_equilibrium(system, ("outer",), settings, model).load_zone
    assert line_resolved_equilibrium(system, ("outer", "inner"), settings, model).load_zone
    import dataclasses

    balls = dataclasses.replace(settings, limits=dataclasses.replace(settings.limits, parts=("outer", "ball")))
    with pytest.raises(InvalidInputError, match="balls under a load zone are not built"):
        allocator.allocate(system, balls, surrogate=model)
    import dataclasses

    statistical = dataclasses.replace(settings, limits=dataclasses.replace(settings.limits,
                                                                           combination="statistical"))
    assert line_resolved_equilibrium(system, ("outer",), statistical, model).load_zone  # (its halves are held)
    old = LineResolvedSurrogate(system, model.orders_, model.speeds_rpm_, model.lines_,
                                {k: v for k, v in model.gains_.items() if "_plus_" not in k and "_minus_" not in k},
                                model.amplitude_max_um_, model.validation_)
    with pytest.raises(InvalidInputError, match="without its lines' halves.*remove it from the cache"):
        line_resolved_equilibrium(system, ("outer",), statistical, old)


@pytest.mark.slow
def test_the_command_line_builds_allocates_verifies_and_checks(tmp_path):
    """`wavetol allocate` with an empty cache builds the load-zone surrogate (and reuses it the second time),
    `wavetol verify` passes, `wavetol check --accept function` accepts a part at 90 % of its table."""
    env = {"WAVETOL_CACHE": str(tmp_path / "cache"), "PATH": str(Path(sys.executable).parent)}

    def wavetol(*args):
        return subprocess.run([sys.executable, "-m", "allocator", *args], capture_output=True, text=True, env=env,
                              cwd=tmp_path, timeout=600)

    first = wavetol("allocate", "--config", str(CASE), "--out", "out")
    assert first.returncode == 0, first.stderr
    assert "by Hill's method" in first.stdout + first.stderr
    second = wavetol("allocate", "--config", str(CASE), "--out", "out")
    assert second.returncode == 0 and "Hill's method" not in second.stdout + second.stderr
    ver = wavetol("verify", "--spec", "out/spec.json", "--samples", "3")
    assert ver.returncode == 0 and "PASSED" in ver.stdout and "a load zone" in ver.stdout
    spec = json.loads((tmp_path / "out" / "spec.json").read_text())
    rows = spec["parts"]["outer"]["orders"]
    rng = np.random.default_rng(2)
    theta = np.arange(1024) * 360.0 / 1024
    w = Waviness(tuple(r["order"] for r in rows), tuple(0.9 * r["max_amplitude_um"] * 1e-6 for r in rows),
                 tuple(rng.uniform(0, 2 * np.pi, len(rows))))
    np.savetxt(tmp_path / "part.csv", np.c_[theta, w.height(np.radians(theta)) * 1e6], delimiter=",",
               header="angle_deg,deviation_um", comments="")
    chk = wavetol("check", "--spec", "out/spec.json", "part.csv", "--accept", "function")
    assert chk.returncode == 0, chk.stdout + chk.stderr


@pytest.mark.slow
def test_acceptance_by_function_judges_the_unknown_mounting_angle_as_the_full_model_does(allocation):
    """A ring's orientation against the load zone is not known when it is measured: acceptance by function takes
    its lines at the worst mounting angle (and mounted either way round). Against full simulation of the same
    profile at 24 mounting angles, both ways round, its prediction (less its 2 % guard) is within 3 % of the
    worst found, on a ring whose measured orientation reaches only 40 % of the limit."""
    from allocator.shopfloor.check import FunctionModeChecker
    from allocator.shopfloor.function import FUNCTION_GUARD, FunctionModel, simulated_function
    from allocator.shopfloor.profiles import Profile

    spec = allocation.spec
    allowed = {o.order: o.max_amplitude_um for o in spec.parts["outer"].orders}
    orders = sorted(allowed)
    rng = np.random.default_rng(5)
    scale = rng.uniform(1.0, 4.0)
    amps = [allowed[k] * scale * rng.uniform(0.3, 1.0) for k in orders]
    ring = Waviness(tuple(orders), tuple(a * 1e-6 for a in amps), tuple(rng.uniform(0, 2 * np.pi, len(orders))))
    theta = np.arange(2048) * 360.0 / 2048
    judged = FunctionModeChecker(spec, model=FunctionModel.for_spec(spec, cache=False)).check(
        Profile("ring", theta, ring.height(np.radians(theta)) * 1e6))
    predicted = judged.function["radial"]["ratio"] / (1 + FUNCTION_GUARD)
    mounted = []
    for angle in np.arange(24) * 2 * np.pi / 24:
        phases = np.array(ring.phases) + np.array(ring.orders) * angle
        for way in (phases, np.pi - phases):  # turned on its seat; and mounted the other way round
            mounted.append(Waviness(ring.orders, ring.amplitudes, tuple(way)))
    truth = [t["radial"]["ratio"] for t in simulated_function(spec, mounted)]
    assert truth[0] < 0.45 < max(truth)
    assert predicted == pytest.approx(max(truth), rel=0.03)
    assert predicted >= max(truth) * 0.995  # the finer search finds at least the worst of the coarse one


# ------------------------------------------------------------------ the inner race under the zone
LINE_LIMIT_RACES_UM = 0.04
"""The races' case: the inner race's lines |p Z f_c - k f_s| fill the spectrum, so the 1.5 nm line limit is met by
no ring at its process floor (order 16's |2 Z f_c - 16 f_s| sits on the soft mode at 261 Hz); 40 nm is."""


@pytest.fixture(scope="module")
def inner_model(case):
    from surrogate.load_zone import build_inner_load_zone_surrogate

    system, settings = case
    lim = settings.limits
    return build_inner_load_zone_surrogate(system, range(2, RACES_ORDER_MAX + 1), lim.speed_range_rpm, 6)


RACES_ORDER_MAX = 22
"""The races' case allocates orders 2-22 (the default 2-38 in the slow suite's verification of section 3.5's figures):
order 16's line on the 261 Hz mode is among them, and the ring's products scale with the pairs (231, not 703)."""


@pytest.fixture(scope="module")
def races(case, model, inner_model):
    import dataclasses

    system, settings = case
    both = dataclasses.replace(settings, limits=dataclasses.replace(settings.limits, parts=("outer", "inner"),
                                                                    order_max=RACES_ORDER_MAX),
                               coupling=dataclasses.replace(settings.coupling, line_limit_um=LINE_LIMIT_RACES_UM))
    return allocator.allocate(system, both, surrogate=model, part_surrogates={"inner": inner_model})


def test_the_races_under_a_load_zone_allocate_on_every_line_each_ring_makes(case, model, inner_model, races):
    """The radial RMS is the outer race's lines summed coherently over its orders (they share the lines m Z f_c)
    plus every inner-race line in mean square on its own (|p Z f_c - k f_s| differ from order to order and from the
    outer race's), written here from the two surrogates' gains."""
    problem, result = races.problem, races.result
    check = races.spec.solver.cross_check
    assert result.status == "Solve_Succeeded" and check["within_tolerance"] and check["max_relative_difference"] < 1e-4
    a = dict(zip(problem.columns, result.amplitudes_um))
    g = problem.linear_constraint_values(result.amplitudes_um)
    seen = 0
    for i, c in enumerate(problem.constraints):
        if c.kind != Kind.RADIAL:
            continue
        s = [c.speed_rpm]
        total = 0.0
        for m in range(1, model.lines_ + 1):
            for w in ("forward", "backward"):
                total += sum(aj * float(model.gain(k, s, f"l{m}_{w}")[0])
                             for (part, k), aj in a.items() if part == "outer") ** 2
                total += sum((aj * float(inner_model.gain(k, s, f"l{m}_{w}")[0])) ** 2
                             for (part, k), aj in a.items() if part == "inner")
        assert math.sqrt(g[i]) * c.limit == pytest.approx(math.sqrt(total), rel=1e-9)
        seen += 1
    assert seen >= 2
    inner = {o.order: o for o in races.spec.parts["inner"].orders}
    assert inner[16].max_amplitude_um < 0.5 * inner[15].max_amplitude_um  # held by its line on the soft mode
    assert "coupling" in inner[16].binding
    # the ring's own products on its order-16 line at 261 Hz are reserved from the line's limit: the rule's value
    # of that line and the products' amplitude on it (surrogate.physics.hill_products) stay within it together
    reserve = races.result.reserve_rms
    line = next(i for i, c in enumerate(problem.constraints) if c.kind == Kind.COUPLING
                and c.detail["label"] == "inner:|2Zfc-16fs|" and c.speed_rpm == 1800.0)
    name = problem.constraints[line].name
    assert 0.1 * LINE_LIMIT_RACES_UM < reserve[name] < 0.4 * LINE_LIMIT_RACES_UM
    # (the reserve used is the largest of the solves', at least the solution's own)
    assert 0.9 * LINE_LIMIT_RACES_UM < g[line] * LINE_LIMIT_RACES_UM + reserve[name] <= LINE_LIMIT_RACES_UM * (1 + 1e-9)
    assert races.spec.products["rms_reserve"]["radial"] > 0


@pytest.mark.slow
def test_the_races_spec_verifies_by_full_simulation(races):
    from allocator.verification.verify import verify

    v = verify(races.spec, samples=2, sweeps=1, trials=2)
    assert v.passed and v.load_zone
    assert 0.3 < v.adversarial["radial"]["ratio_to_limit"] <= 1.0


# ------------------------------------------------------------------ the statistical mode under a load zone
def test_a_lines_two_halves_are_the_full_models_mean_over_orientations(model, orientation_fits):
    """A standing wave's line is e^{i phi} h_+ + e^{-i phi} h_-: over a uniform orientation phi its mean square is
    |h_+|^2 + |h_-|^2 (the constant of the sinusoid in 2 phi fitted to six orientations of the full model), its
    worst |h_+| + |h_-| (the surrogate's worst-orientation output)."""
    speed = ORIENTATION_SPEED_RPM
    for k in (8, 10):
        scale = float(model.gain(k, speed, "radial_rms")[0])
        for m in (1, 2):
            for w in ("forward", "backward"):
                c0 = orientation_fits[(k, m, w)][0]
                plus, minus = (float(model.gain(k, speed, f"l{m}_{h}_{w}")[0]) for h in ("plus", "minus"))
                assert math.sqrt(c0) == pytest.approx(math.hypot(plus, minus), rel=5e-3, abs=1e-3 * scale)
                assert plus + minus == pytest.approx(float(model.gain(k, speed, f"l{m}_{w}")[0]), rel=1e-9,
                                                     abs=1e-12) or m == model.lines_


@pytest.fixture(scope="module")
def statistical(case, model):
    import dataclasses

    system, settings = case
    stat = dataclasses.replace(settings, limits=dataclasses.replace(settings.limits, combination="statistical",
                                                                    order_max=RACES_ORDER_MAX))
    return allocator.allocate(system, stat, surrogate=model)


@pytest.mark.slow
def test_the_statistical_mode_takes_each_orientation_as_a_random_phase(model, allocation, statistical):
    """Each outer-race order's lines as their two halves, the e^{-i phi} one a conjugate phasor of the order's
    phase: the mean square of the radial RMS over independent orientations is sum_k A_k^2 sum_l sum_whirl
    (h_+^2 + h_-^2), written here from the surrogate's gains; the spec is wider than the worst case's and the two
    solvers agree."""
    problem, result = statistical.problem, statistical.result
    assert {t.conjugate for t in problem.terms} == {False, True}
    a = result.amplitudes_um
    g = problem.linear_constraint_values(a)  # the factors at 1: the mean squares
    for i, c in enumerate(problem.constraints):
        if c.kind != Kind.RADIAL or c.speed_rpm != 1800.0:
            continue
        ms = sum(aj ** 2 * float(model.gain(k, [1800.0], f"l{m}_{h}_{w}")[0]) ** 2
                 for aj, k in zip(a, problem.orders) for m in range(1, model.lines_ + 1)
                 for h in ("plus", "minus") for w in ("forward", "backward"))
        assert g[i] * c.limit ** 2 == pytest.approx(ms, rel=1e-9)
    assert statistical.spec.solver.cross_check["within_tolerance"]
    worst = dict(zip(allocation.problem.orders, allocation.result.amplitudes_um))
    assert np.median(a / np.array([worst[k] for k in problem.orders])) > 1.0  # wider: parts need not all line up
    kappa2 = result.kappa2[[i for i, c in enumerate(problem.constraints) if c.kind == Kind.RADIAL]]
    assert np.all((kappa2 > 1.0) & (kappa2 < 8.0))  # the 99.73 % quantile over the mean square


@pytest.mark.slow
def test_the_statistical_load_zone_spec_verifies_by_full_simulation(statistical):
    from allocator.verification.verify import verify

    v = verify(statistical.spec, samples=20, sweeps=1, trials=2)
    assert v.passed and v.load_zone
