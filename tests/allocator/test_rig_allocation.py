"""The ISO 15242 test rig's bands as requirements (docs/model.md section 11.1): allocated beside the machine's
limits with the high orders they need, recorded in the spec, checked by full simulation on the rig."""

import json
import math
from pathlib import Path

import numpy as np
import pytest

import allocator
from allocator.cli import main
from allocator.config import load_case
from allocator.spec import Spec
from allocator.verification.rig import verify_rig
from surrogate.errors import InvalidInputError
from surrogate.physics.assembly import Assembly, static_equilibrium
from surrogate.physics.kinematics import frequencies
from surrogate.physics.rig import BANDS_HZ, rig_system

CONFIG = Path(__file__).parents[1] / "data" / "rig" / "table1_rig.toml"


@pytest.fixture(scope="module")
def job():
    return allocator.allocate(*load_case(str(CONFIG)))


def closed_form_bands(system, rig, spectrum):
    """Each band's worst-case RMS velocity from the rig's linear model written out here: order k = l Z +/- 1
    whirls the outer ring on a circle A K / |K - m w^2 + i c w| at w = 2 pi l Z f_c; one line's two orders in step
    at the transducer; lines in mean square; a sine's RMS is its amplitude / sqrt(2)."""
    rs = rig_system(system, rig)
    eq = static_equilibrium(Assembly.build(rs))
    k, c, m = eq.stiffness[0, 0], eq.damping[0, 0], rig.outer_ring_mass_kg
    z = rs.bearing.ball_count
    f_bp = frequencies(rs.bearing, rs.operation.speed).bpfo
    lines = {}
    for order, amp in spectrum.items():
        if order % z in (1, z - 1):
            l = round(order / z)
            w = 2 * math.pi * l * f_bp
            lines[l] = lines.get(l, 0.0) + w * amp * k / abs(k - m * w * w + 1j * c * w) / math.sqrt(2)
    return {name: math.sqrt(sum(v ** 2 for l, v in lines.items() if lo <= l * f_bp < hi))
            for name, lo, hi in BANDS_HZ}


def test_the_bands_bind_beside_the_machine_limits_and_match_the_closed_form(job):
    spec = job.spec
    rig = spec.settings.test_rig
    record = spec.test_rig
    assert [b["name"] for b in record["bands"]] == ["low", "medium", "high"]
    for b in record["bands"]:  # every band binds: the limits chosen below the uniform spec's (see the config)
        assert b["predicted_um_s"] == pytest.approx(b["limit_um_s"], rel=1e-4)
    for kind in ("radial", "axial", "roundness"):
        assert spec.budget[kind].used <= 1 + 1e-6
    spectrum = dict(zip(spec.part("outer").order_numbers, spec.part("outer").amplitudes_um))
    spectrum.update(spec.high_order_amplitudes_um())
    want = closed_form_bands(spec.system, rig, spectrum)
    for b in record["bands"]:
        assert b["predicted_um_s"] == pytest.approx(want[b["name"]], rel=1e-6)
    # the high orders: k = l Z - 1, l Z, l Z + 1 above the table's 34, up to the high band's last line (97)
    z = spec.system.bearing.ball_count
    high = [o["order"] for o in record["high_orders"]]
    assert high == [k for l in range(5, 98) for k in (l * z - 1, l * z, l * z + 1)]
    assert record["bands"][2]["lines"] == list(range(18, 98))
    # the medium band holds the orders of its lines (23, 25, 31, 33 in the table), not their neighbours
    binding = {o.order: o.binding for o in spec.part("outer").orders}
    assert all("rig_band" in binding[k] for k in (23, 25, 31, 33))
    assert not any("rig_band" in binding[k] for k in (22, 24, 26, 30, 32))
    assert all("rig_band" in o["binding"] for o in record["high_orders"] if o["order"] % z in (1, z - 1))
    # roundness over the table's orders only (a roundness filter's range)
    assert spec.part("outer").roundness_tolerance_um == pytest.approx(2 * sum(spec.part("outer").amplitudes_um))


def test_the_rig_record_survives_the_file_and_a_missing_one_is_refused(job, tmp_path):
    path = job.spec.save(tmp_path / "spec.json")
    back = Spec.load(path)
    assert back.test_rig == json.loads(json.dumps(job.spec.test_rig))
    assert "rig_band" in back.quantities
    doc = job.spec.to_document()
    del doc["test_rig"]
    with pytest.raises(InvalidInputError, match="test_rig"):
        Spec.from_document(doc)
    doc = job.spec.to_document()
    doc["test_rig"]["high_orders"][3]["max_amplitude_um"] = -1.0
    with pytest.raises(InvalidInputError) as info:
        Spec.from_document(doc)
    assert info.value.field.startswith("test_rig.high_orders[order ")


def test_the_rig_verifies_by_full_simulation(job):
    verdict = verify_rig(job.spec, samples=1)
    assert verdict["passed"] and verdict["converged"] and not verdict["contact_lost"]
    assert verdict["orders"] == 33 + 279
    for b in verdict["bands"]:
        # the in-step phases are the worst case the allocation budgets: the simulation reaches the limit
        assert 0.9 <= b["ratio_to_limit"] <= 1.05, b
        assert b["phases"].startswith("outer: in step")


def test_allocate_takes_the_bands_from_the_command_line(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["allocate", "--config", str(CONFIG), "--rig-bands-um-s", "none,200,none", "--out", str(out),
                 "--no-plots"]) == 0
    text = capsys.readouterr().out
    assert "test rig (ISO 15242-3, 1800 rpm, 100 N axial)" in text
    doc = json.loads((out / "spec.json").read_text())
    limits = [b["limit_um_s"] for b in doc["test_rig"]["bands"]]
    assert limits == [None, 200.0, None]
    assert doc["test_rig"]["high_orders"][-1]["order"] == 137  # the medium band's last line, l = 17
    for args, words in ((["--rig-bands-um-s", "1,2"], "must be three limits"),
                        (["--rig-bands-um-s", "1,x,3"], "--rig-bands-um-s"),
                        (["--rig-bands-um-s", "1,2,3", "--config", None], "needs a [test_rig] section")):
        argv = ["allocate", "--config", str(CONFIG), "--out", str(out)] + args
        if None in argv:
            argv = ["allocate", "--out", str(out), "--rig-bands-um-s", "1,2,3"]
        assert main(argv) == 2
        err = capsys.readouterr().err
        assert words in err and err.count("\n") == 1, err


def closed_form_parts(system, rig, amplitudes):
    """Each band's worst-case RMS velocity on the rig of every part, written out here from the rig's kinematics:
    outer race k = l Z +/- 1 at l Z f_c; inner race k = l Z +/- 1 at |l Z f_i +/- f_s| (f_i = f_s - f_c); an even
    ball order k at k f_b + f_c and |k f_b - f_c| with 2 A / cos(alpha) (both contacts, along the normal; a band
    holding both lines takes the larger); each line A K / |K - m w^2 + i c w|, its orders in step; lines in mean
    square."""
    rs = rig_system(system, rig)
    eq = static_equilibrium(Assembly.build(rs))
    k, c, m = eq.stiffness[0, 0], eq.damping[0, 0], rig.outer_ring_mass_kg
    alpha = float(np.mean(eq.contact_angles[eq.ball_loads > 0]))
    z = rs.bearing.ball_count
    f = frequencies(rs.bearing, rs.operation.speed)

    def gain(hz):
        w = 2 * math.pi * hz
        return w * k / abs(k - m * w * w + 1j * c * w) / math.sqrt(2)

    out = {}
    for name, lo, hi in BANDS_HZ:
        lines = {}
        for (part, order), amp in amplitudes.items():
            if part in ("outer", "inner") and order % z in (1, z - 1) and order > 1:
                l = round(order / z)
                side = 1 if order % z == 1 else -1
                hz = l * f.bpfo if part == "outer" else abs(l * f.bpfi + side * f.shaft)
                options = [(hz, amp * gain(hz))]
            elif part == "ball" and order % 2 == 0:
                options = [(hz, 2 * amp / math.cos(alpha) * gain(hz))
                           for hz in (order * f.ball_spin + f.cage, abs(order * f.ball_spin - f.cage))]
            else:
                continue
            inside = [o for o in options if lo <= o[0] < hi]
            if inside:
                hz, v = max(inside, key=lambda o: o[1])
                key = round(hz, 6)
                lines[key] = lines.get(key, 0.0) + v
        out[name] = math.sqrt(sum(v ** 2 for v in lines.values()))
    return out


def whole_case():
    from dataclasses import replace

    system, settings = load_case(str(CONFIG))
    return system, replace(settings, limits=replace(settings.limits, parts=("outer", "inner", "ball")))


@pytest.fixture(scope="module")
def whole():
    """The rig's bands with the whole bearing: every part's lines reach the transducer (618 amplitudes, a
    minute's allocation)."""
    return allocator.allocate(*whole_case())


def test_the_rig_rows_of_every_part_are_the_closed_form():
    """The problem's band rows at the floors and at a spectrum of its own against the closed form above; every
    part's high orders, the balls' even ones only."""
    from allocator.allocation.problem import AllocationProblem
    from allocator.allocation.responses import builtin_part_surrogates

    system, settings = whole_case()
    problem = AllocationProblem(system, builtin_part_surrogates(settings.limits.parts), settings)
    rng = np.random.default_rng(3)
    high = {(p, k) for p, k in problem.rig.high_orders}
    assert {p for p, _ in high} == {"outer", "inner", "ball"}
    assert all(k % 2 == 0 for p, k in high if p == "ball")
    for a in (problem.lower, problem.lower * rng.uniform(1.0, 3.0, len(problem.lower))):
        want = closed_form_parts(system, settings.test_rig, dict(zip(problem.columns, a)))
        for c in problem.constraints:
            if c.kind.name == "RIG_BAND" and c.detail["quantity"] == "velocity":
                got = float(np.linalg.norm(problem.rig.rows(c, problem.columns) @ a))
                assert got == pytest.approx(want[c.detail["band"]], rel=1e-9)


@pytest.mark.slow
def test_the_rig_bands_budget_every_part_as_the_closed_form(whole):
    spec = whole.spec
    record = spec.test_rig
    want = closed_form_parts(spec.system, spec.settings.test_rig, spec.allowed_amplitudes_um())
    for b in record["bands"]:
        assert b["predicted_um_s"] == pytest.approx(want[b["name"]], rel=1e-6)
        assert b["predicted_um_s"] <= b["limit_um_s"] * (1 + 1e-6)
    parts = {o.get("part", "outer") for o in record["high_orders"]}
    assert parts == {"outer", "inner", "ball"}
    ball_high = [o["order"] for o in record["high_orders"] if o.get("part") == "ball"]
    assert ball_high and all(k % 2 == 0 for k in ball_high)
    # the inner race's lines sit beside the outer race's: some inner-race orders bind by a band
    binding = {o.order: o.binding for o in spec.part("inner").orders}
    assert any("rig_band" in b for b in binding.values())
    assert spec.solver.status == "Solve_Succeeded"
    assert spec.solver.cross_check["within_tolerance"]
    # the spec's file keeps every part's high orders apart
    back = Spec.from_document(json.loads(json.dumps(spec.to_document())))
    assert back.high_order_amplitudes_um("inner") == spec.high_order_amplitudes_um("inner")


def test_every_parts_lines_on_the_rig_are_its_full_simulation():
    """The rig's linear response of each part against the full model on the rig (one order alone)."""
    from surrogate.physics.rig import RigResponse
    from surrogate.physics.simulate import Run, simulate
    from surrogate.physics.system import RPM
    from surrogate.physics.waviness import Waviness

    system, settings = whole_case()
    rig = settings.test_rig
    response = RigResponse.of(system, rig)
    a = 0.01e-6
    runs = [Run(Waviness((9,), (a,), (0.0,), "inner"), rig.speed_rpm * RPM),
            Run(Waviness((15,), (a,), (0.0,), "inner"), rig.speed_rpm * RPM),
            Run(Waviness.single(4, a, "ball", ball_pattern="forward"), rig.speed_rpm * RPM),
            Run(Waviness.single(4, a, "ball", ball_pattern="backward"), rig.speed_rpm * RPM)]
    results = simulate(rig_system(system, rig), runs).results
    for run, res, pick in zip(runs, results, (0, 0, 0, 1)):
        hz, g = response.part_lines(run.waviness.race, run.waviness.orders[0])[pick]
        line = min(res.lines, key=lambda ln: abs(ln.frequency - hz))
        assert line.frequency == pytest.approx(hz, rel=1e-6)
        assert line.radial_major == pytest.approx(g * a, rel=2e-3)


@pytest.mark.slow
def test_the_whole_bearings_rig_bands_verify_by_full_simulation(whole):
    verdict = verify_rig(whole.spec, samples=1)
    assert verdict["passed"] and verdict["parts"] == ["outer", "inner", "ball"]
    for b in verdict["bands"]:
        assert 0.85 <= b["ratio_to_limit"] <= 1.05, b


@pytest.mark.slow
def test_the_rig_figure_is_drawn_and_readable(job, tmp_path):
    """As the other figures: nothing outside the canvas, every axis named with its unit; written beside them."""
    from allocator.reports.plots import figure, figure_names, write_figures

    assert figure_names(job.spec)[-1] == "rig"
    fig = figure(job.spec, "rig")
    fig.canvas.draw()
    renderer = fig.canvas.get_renderer()
    for ax in fig.axes:
        box = ax.get_tightbbox(renderer)
        assert (box.x0 >= fig.bbox.x0 - 1 and box.x1 <= fig.bbox.x1 + 1 and box.y0 >= fig.bbox.y0 - 1
                and box.y1 <= fig.bbox.y1 + 1), ax.get_title()
        for label in (ax.get_xlabel(), ax.get_ylabel()):
            assert "[" in label and "]" in label, label
    files = write_figures(job.spec, tmp_path)
    rig_png = [f for f in files if f.name == "rig.png"]
    assert rig_png and rig_png[0].stat().st_size > 10_000
    assert job.spec.test_rig["natural_radial_hz"] == pytest.approx(4101, rel=0.01)


def test_check_by_function_judges_the_rig_beside_the_machine(job):
    """An outer ring whose order 145 (l = 18, the high band) is well inside the machine's limits but breaks the
    rig's high band is rejected by that band alone, with the value the rig's linear model and a full simulation on
    the rig give; a profile too coarse for the band's orders is not judged on it."""
    from allocator.shopfloor.check import FunctionModeChecker
    from allocator.shopfloor.profiles import Profile
    from surrogate.physics.rig import band_velocities_um_s
    from surrogate.physics.simulate import Run, simulate
    from surrogate.physics.system import RPM
    from surrogate.physics.waviness import Waviness

    spec = job.spec
    rig = spec.settings.test_rig
    judge = FunctionModeChecker(spec)

    def ring(n, orders, amps):
        th = np.arange(n) * 360.0 / n
        w = Waviness(tuple(orders), tuple(a * 1e-6 for a in amps), tuple(0.3 * i for i in range(len(orders))))
        return Profile(f"ring{n}", th, w.height(np.radians(th)) * 1e6), w

    prof, w = ring(2048, (7, 20, 145), (0.002, 0.01, 0.4))
    res = judge.check(prof)
    rows = {r["order"]: r for r in res.rows}
    assert rows["rig high band"]["status"] == "FAIL" and rows["rig low band"]["status"] == "PASS"
    assert rows["radial_rms"]["status"] == "PASS" and not res.accepted
    want = closed_form_bands(spec.system, rig, {7: 0.002, 20: 0.01, 145: 0.4})
    assert rows["rig high band"]["predicted_um"] == pytest.approx(want["high"], rel=1e-6)
    sim = simulate(rig_system(spec.system, rig), [Run(w, rig.speed_rpm * RPM)])
    from allocator.verification.rig import RIG_TOLERANCE
    simulated = band_velocities_um_s(sim.results[0].lines, rig.transducer_angle_deg)["high"]
    assert simulated == pytest.approx(want["high"], rel=RIG_TOLERANCE)
    coarse, _ = ring(1024, (7, 20), (0.002, 0.01))  # resolves orders up to 511: the high band needs 777
    rows = {r["order"]: r for r in judge.check(coarse).rows}
    assert rows["rig high band"]["status"] == "FAIL" and "not judged" in rows["rig high band"]["reason"]
    assert rows["rig medium band"]["status"] == "PASS"


def test_a_process_route_allocates_the_rigs_bands_too(job):
    """A route's capability reaches every order the model takes (the built-in catalog's last band, 51-1000 UPR):
    the rig's high orders get the route's floors like the others, and the route that holds every band is chosen;
    the bands still bind as they do without a route."""
    routed = allocator.allocate(*load_case(str(CONFIG)), process="auto")
    spec, problem = routed.spec, routed.problem
    block = spec.process
    assert routed.result.success and block["spec_yield"] > 0.99
    table = spec.parts["outer"].orders
    assert len(block["floors_um"]) == len(table)  # the table's orders; the high orders apart
    high = {int(k): v for k, v in block["high_order_floors_um"].items()}
    assert sorted(high) == [problem.orders[j] for j in problem.high_columns] and max(high) > 500
    a = dict(zip(problem.orders[problem.low_count:], routed.result.amplitudes_um[problem.low_count:]))
    assert all(a[k] >= high[k] * (1 - 1e-9) for k in high)  # every high order at or above its route's floor
    bands = {b["name"]: b for b in spec.test_rig["bands"]}
    assert all(b["predicted_um_s"] <= b["limit_um_s"] * (1 + 1e-6) for b in bands.values() if b["limit_um_s"])
    # the poorer routes cannot hold the high orders' linear-regime bound: named in the route table
    reasons = [r["reason"] for r in block["routes"] if not r["feasible"]]
    assert any("high orders' linear-regime bound" in (r or "") for r in reasons)


@pytest.mark.slow
def test_an_acceleration_grade_in_db_is_a_requirement_too(tmp_path, capsys):
    """A level in dB re 1 um/s^2 (ISO 1683's reference) limits the band's RMS acceleration 10^(L/20) um/s^2:
    each line's velocity times its 2 pi f; binding, recorded and verified on the rig within 20 log10(1.05) dB."""
    from surrogate.physics.rig import acceleration_db, db_to_um_s2

    assert db_to_um_s2(120.0) == pytest.approx(1e6) and acceleration_db(1e6) == pytest.approx(120.0)
    out = tmp_path / "out"
    assert main(["allocate", "--config", str(CONFIG), "--rig-bands-db", "none,none,158", "--out", str(out),
                 "--no-plots"]) == 0
    assert "dB re 1 um/s^2" in capsys.readouterr().out
    spec = Spec.load(out / "spec.json")
    high = spec.test_rig["bands"][2]
    assert high["limit_db"] == 158.0 and high["predicted_db"] == pytest.approx(158.0, abs=1e-5)
    # the level from the closed form, written out: sqrt(sum over lines of (w sum_k |H_k| A_k)^2 w^2 / 2)
    rig = spec.settings.test_rig
    rs = rig_system(spec.system, rig)
    eq = static_equilibrium(Assembly.build(rs))
    k, c, m, z = eq.stiffness[0, 0], eq.damping[0, 0], rig.outer_ring_mass_kg, rs.bearing.ball_count
    f_bp = frequencies(rs.bearing, rs.operation.speed).bpfo
    spectrum = dict(zip(spec.part("outer").order_numbers, spec.part("outer").amplitudes_um))
    spectrum.update(spec.high_order_amplitudes_um())
    lines = {}
    for order, amp in spectrum.items():
        if order % z in (1, z - 1) and 1800 <= round(order / z) * f_bp < 10000:
            w = 2 * math.pi * round(order / z) * f_bp
            lines[w] = lines.get(w, 0.0) + w * w * amp * k / abs(k - m * w * w + 1j * c * w) / math.sqrt(2)
    assert acceleration_db(math.sqrt(sum(v * v for v in lines.values()))) == pytest.approx(158.0, abs=1e-4)
    verdict = verify_rig(spec, samples=0)
    assert verdict["passed"] and verdict["bands"][2]["db_over_limit"] <= 20 * math.log10(1.05)
    assert main(["allocate", "--config", str(CONFIG), "--rig-bands-db", "none,none,20", "--out", str(out)]) == 2
    err = capsys.readouterr().err
    assert "test_rig.high_db" in err and "dB re 1 um/s^2" in err and err.count("\n") == 1


@pytest.mark.slow
def test_check_by_spec_holds_the_high_orders_to_their_own_limits(job):
    from allocator.shopfloor.check import checker
    from allocator.shopfloor.profiles import Profile
    from surrogate.physics.waviness import Waviness

    spec = job.spec
    high = spec.high_order_amplitudes_um()
    n = 2048
    th = np.arange(n) * 360.0 / n
    for factor, status in ((0.8, "PASS"), (1.5, "FAIL")):
        w = Waviness((20, 145), (0.005e-6, factor * high[145] * 1e-6), (0.0, 0.0))
        prof = Profile("p", th, w.height(np.radians(th)) * 1e6)
        for mode in ("spec", "function"):
            rows = {r["order"]: r for r in checker(spec, mode).check(prof).rows}
            if mode == "spec":
                assert rows[145]["status"] == status and rows[145]["allowed_um"] == pytest.approx(high[145])
                assert "own limit" in rows[145]["reason"]
    res = checker(spec, "spec").check(prof)
    assert not res.accepted


def test_a_rig_too_slow_for_the_model_is_refused_in_one_line():
    """At 600 rpm the high band holds lines up to l = 233 (orders up to 1865): beyond the waviness model."""
    from dataclasses import replace

    system, settings = load_case(str(CONFIG))
    slow = replace(settings, test_rig=replace(settings.test_rig, speed_rpm=600.0))
    with pytest.raises(InvalidInputError) as info:
        allocator.allocate(system, slow)
    assert info.value.field == "test_rig.speed_rpm" and "beyond the 1000" in str(info.value)


def test_process_routes_lay_each_rings_capability_over_its_own_high_orders():
    """The races with the rig's bands: the inner ring's high orders are not the outer ring's (207 against 279 on
    Table 1), so each ring's routes run over its own orders (a shape mismatch once)."""
    from dataclasses import replace

    from allocator.allocation.problem import AllocationProblem
    from allocator.allocation.responses import builtin_part_surrogates
    from allocator.allocation.routes import _candidates

    system, settings = load_case(str(CONFIG))
    settings = replace(settings, limits=replace(settings.limits, parts=("outer", "inner")))
    problem = AllocationProblem(system, builtin_part_surrogates(("outer", "inner")), settings)
    per_ring, _, candidates = _candidates(problem, "auto", None)
    assert len(per_ring["outer"][0].capability_um) != len(per_ring["inner"][0].capability_um)
    assert candidates and all(len(c.capability_um) == len(problem.columns) for c in candidates)


@pytest.mark.slow
def test_a_process_route_allocates_the_races_with_the_rigs_bands():
    from dataclasses import replace

    system, settings = load_case(str(CONFIG))
    settings = replace(settings, limits=replace(settings.limits, parts=("outer", "inner")))
    spec = allocator.allocate(system, settings, process="auto").spec
    assert spec.process["route"] and spec.solver.status == "Solve_Succeeded"
    assert any(k.startswith("inner ") for k in spec.process["high_order_floors_um"])
