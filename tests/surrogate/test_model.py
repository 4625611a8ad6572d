"""The surrogate: held-out accuracy, numpy = CasADi, domain refusal, persistence, linearisation."""

import gzip
import json
import math

import casadi as ca
import numpy as np
import pytest

from surrogate.campaign import Grid, load_campaign, run_campaign
from surrogate.errors import InvalidInputError
from surrogate.model import OUTPUTS, OutOfDomainError, WavinessSurrogate
from surrogate.physics.simulate import grid_runs, simulate
from surrogate.physics.system import RPM
from surrogate.train import TARGETS, train, validate


@pytest.fixture(scope="module")
def trained(tmp_path_factory, table1):
    """A small campaign around the l = 1 severe orders, 4000-6000 rpm, with 40 hold-out runs."""
    d = tmp_path_factory.mktemp("campaign")
    amps = tuple(a * 1e-6 for a in np.geomspace(0.02, 0.3, 5))
    speeds = tuple(s * RPM for s in np.linspace(4000, 6000, 9))
    run_campaign(table1, Grid((7, 8, 9), amps, speeds, holdout=40, seed=3), d, workers=1)
    model, report = train(d, d / "s.json.gz")
    return model, report, d


def test_held_out_accuracy_meets_the_targets(trained):
    _, report, _ = trained
    for name in ("radial_rms", "axial_rms"):
        s = report["outputs"][name]
        assert s["significant_runs"] >= 5
        assert s["median_rel"] <= TARGETS["median_rel"], (name, s)
        assert s["p95_rel"] <= TARGETS["p95_rel"], (name, s)
        assert s["max_abs_frac"] is None or s["max_abs_frac"] <= TARGETS["max_abs_frac"]
    assert report["in_domain"] >= 35


def test_parity_plot_is_written(trained):
    _, report, d = trained
    png = d / "s_parity.png"
    assert report["parity_plot"] == str(png)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_parity_figure_shows_the_relative_error_against_its_targets(trained):
    """The +/- 5 % lines must be readable: a relative-error axis of tens of per cent, not ten decades."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    from surrogate.train import parity_figure

    model, _, d = trained
    report = validate(model, load_campaign(d))
    fig = parity_figure(report)
    FigureCanvasAgg(fig).draw()
    for ax in fig.axes:
        lo, hi = ax.get_ylim()
        assert -50 <= lo <= -6 and 6 <= hi <= 50 and "[%]" in ax.get_ylabel() and "[um]" in ax.get_xlabel()
        levels = sorted({round(abs(line.get_ydata()[0]), 6) for line in ax.get_lines()
                         if len(set(line.get_ydata())) == 1})
        assert {2.0, 5.0} <= set(levels)
        box = ax.get_tightbbox(fig.canvas.get_renderer())
        assert fig.bbox.x0 - 1 <= box.x0 and box.x1 <= fig.bbox.x1 + 1 and box.y1 <= fig.bbox.y1 + 1


def test_grid_nodes_are_reproduced(trained, table1):
    model, _, d = trained
    data = load_campaign(d)
    for row in data.rows.values():
        if row["split"] == "grid" and not row["contact_lost"]:
            p = model.predict(row["order"], row["amplitude_um"], row["speed_rpm"])
            for name in ("radial_rms", "axial_rms", "l1_radial"):
                assert p.values[name][0] == pytest.approx(row[f"{name}_um"], rel=1e-6, abs=1e-12)


def test_numpy_and_casadi_agree(trained):
    model, _, _ = trained
    rng = np.random.default_rng(0)
    a_sym = ca.MX.sym("a")
    for order in (7, 8, 9):
        for _ in range(6):
            rpm = float(rng.uniform(4000, 6000))
            amax = float(model.max_amplitude_um(order, rpm)[0])
            for a in (float(np.exp(rng.uniform(np.log(0.02), np.log(amax)))), 0.005):  # inside and below A_min
                f = ca.Function("f", [a_sym], model.casadi_outputs(order, a_sym, rpm))
                got = np.array([float(x) for x in f(a)])
                want = np.array([model.predict(order, a, rpm).values[o][0] for o in OUTPUTS])
                np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-14)


def test_vectorised_rows_agree_with_the_scalar_form(trained):
    """casadi_rows (one MX vector for many orders, speeds and outputs, what the allocation builds on) gives the
    same values and derivatives as predict, inside the grid and below A_min."""
    model, _, _ = trained
    orders = [7, 8, 9]
    a_sym = ca.MX.sym("a", len(orders))
    rows, columns = [], []
    for rpm in (4100.0, 5000.0, 5900.0):
        for j, k in enumerate(orders):
            for name in ("radial_rms", "axial_rms", "l1_radial"):
                rows.append((k, rpm, name))
                columns.append(j)
    y = model.casadi_rows(a_sym, columns, rows)
    f = ca.Function("f", [a_sym], [y, ca.jacobian(y, a_sym)])
    a = np.array([0.03, 0.005, 0.08])  # order 8 below A_min
    got, jac = (np.array(v) for v in f(a))
    want = [model.predict(k, a[orders.index(k)], rpm).values[name][0] for k, rpm, name in rows]
    np.testing.assert_allclose(got.ravel(), want, rtol=1e-9, atol=1e-14)
    h = 1e-6 * a
    for j in range(len(orders)):
        e = np.zeros(len(orders))
        e[j] = h[j]
        fd = (np.array(f(a + e)[0]) - np.array(f(a - e)[0])).ravel() / (2 * h[j])
        np.testing.assert_allclose(jac[:, j], fd, rtol=1e-5, atol=1e-9)
    assert ca.jacobian(y, a_sym).sparsity().nnz() == len(rows)  # each row depends on its own order alone


def test_casadi_gradient_is_exact(trained):
    model, _, _ = trained
    a_sym = ca.MX.sym("a")
    y = model.casadi_outputs(9, a_sym, 4700.0, outputs=("radial_rms",))[0]
    g = ca.Function("g", [a_sym], [ca.gradient(y, a_sym)])
    for a in (0.01, 0.05, 0.17):
        h = 1e-6 * a
        fd = (model.predict(9, a + h, 4700.0).values["radial_rms"][0]
              - model.predict(9, a - h, 4700.0).values["radial_rms"][0]) / (2 * h)
        assert float(g(a)) == pytest.approx(fd, rel=1e-6)


def test_whole_problem_function_shape(trained):
    model, _, _ = trained
    f = model.casadi_function(orders=[7, 8, 9], rpms=[4500.0, 5500.0])
    out = np.array(f([0.05, 0.05, 0.05]))
    assert out.shape == (4, 3)
    assert out[0, 2] == pytest.approx(model.predict(9, 0.05, 4500.0).values["radial_rms"][0], rel=1e-9)
    assert out[3, 1] == pytest.approx(model.predict(8, 0.05, 5500.0).values["axial_rms"][0], rel=1e-9)


def test_queries_outside_the_domain_are_refused_or_flagged(trained):
    model, _, _ = trained
    with pytest.raises(OutOfDomainError, match="outside the trained domain"):
        model.predict(9, 0.05, 7000.0)
    with pytest.raises(OutOfDomainError, match="outside"):
        model.predict(9, 0.5, 5000.0)
    with pytest.raises(OutOfDomainError, match="order"):
        model.predict(12, 0.05, 5000.0)
    p = model.predict(9, [0.05, 0.5], [5000.0, 5000.0], strict=False)
    assert p.in_domain.tolist() == [True, False]
    assert math.isnan(p.values["radial_rms"][1]) and not math.isnan(p.values["radial_rms"][0])
    assert isinstance(OutOfDomainError("a", 1, "b"), ValueError)


def test_small_amplitude_limit_is_linear_and_matches_the_simulator(trained, table1):
    model, _, _ = trained
    sens = model.sensitivity(9, 5000.0)["radial_rms"][0]
    sim = simulate(table1, grid_runs([9], [0.005e-6], [5000 * RPM])).results[0]
    assert sens * 0.005 == pytest.approx(sim.radial_rms * 1e6, rel=0.01)
    y1 = model.predict(9, 0.004, 5000.0).values["radial_rms"][0]
    y2 = model.predict(9, 0.008, 5000.0).values["radial_rms"][0]
    assert y2 / y1 == pytest.approx(2.0, rel=0.02)
    assert model.predict(9, 1e-9, 5000.0).values["radial_rms"][0] < 1e-8


def test_uncertainty_accompanies_every_prediction(trained):
    model, _, _ = trained
    p = model.predict(9, 0.1, 5000.0)
    for name in OUTPUTS:  # the stated hold-out error, relative plus absolute, around each value
        un = model.uncertainty_[name]
        assert p.uncertainty[name][0] == pytest.approx(un["relative"] * p.values[name][0] + un["absolute_um"],
                                                       rel=1e-12)
    assert p.uncertainty["radial_rms"][0] <= 0.05 * p.values["radial_rms"][0] + 1e-6


def test_save_load_round_trip_without_the_campaign(trained, tmp_path):
    model, _, d = trained
    path = model.save(tmp_path / "m.json")
    doc = json.loads(path.read_text())
    assert doc["format"] == "wavetol-surrogate" and doc["orders"] == [7, 8, 9]
    back = WavinessSurrogate.load(path)
    gz = WavinessSurrogate.load(d / "s.json.gz")
    for m in (back, gz):
        a, b = m.predict(8, 0.07, 5123.0), model.predict(8, 0.07, 5123.0)
        for name in OUTPUTS:
            assert a.values[name][0] == b.values[name][0]
    with gzip.open(d / "s.json.gz", "rt") as fh:
        assert json.load(fh)["validation"]["holdout_runs"] == 40


def test_damaged_or_foreign_files_are_refused(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text('{"format": "something-else"}')
    with pytest.raises(InvalidInputError, match="wavetol-surrogate"):
        WavinessSurrogate.load(bad)
    bad.write_text("not json")
    with pytest.raises(InvalidInputError, match="readable"):
        WavinessSurrogate.load(bad)
    with pytest.raises(InvalidInputError, match="not found"):
        WavinessSurrogate.load(tmp_path / "none.json")


def test_unfitted_model_refuses_to_predict():
    with pytest.raises(InvalidInputError, match="unfitted"):
        WavinessSurrogate().predict(9, 0.05, 5000.0)


def test_training_needs_hold_out_runs(tmp_path, table1):
    g = Grid((9,), tuple(a * 1e-6 for a in (0.02, 0.05, 0.1, 0.2)), tuple(s * RPM for s in (4000, 4500, 5000, 5500)))
    run_campaign(table1, g, tmp_path, workers=1)
    with pytest.raises(InvalidInputError, match="--holdout"):
        train(tmp_path, tmp_path / "s.json")


def test_training_refuses_a_grid_the_allocation_could_not_use(tmp_path, table1):
    """3 amplitudes cannot make the cubic splines the allocation's CasADi form needs: refused when training,
    not later by allocate."""
    g = Grid((9,), (0.05e-6, 0.1e-6, 0.2e-6), tuple(s * RPM for s in (4000, 4500, 5000, 5500)), holdout=2)
    run_campaign(table1, g, tmp_path, workers=1)
    with pytest.raises(InvalidInputError, match="3 amplitudes x 4 speeds.*needs at least 4 of each"):
        train(tmp_path, tmp_path / "s.json")


def _damaged(doc, path):
    import copy

    d = copy.deepcopy(doc)
    path(d)
    return d


@pytest.mark.parametrize("damage, needle", [
    (lambda d: d["spline"].update(degree=[3, 9]), "spline degree [3, 9]"),
    (lambda d: d["spline"]["knots"][0].pop(), "coefficients of shape"),
    (lambda d: d["spline"]["knots"][1].reverse(), "knot vector must be"),
    (lambda d: d["spline"]["coefficients"].update({"7": [[1.0]]}), "damaged or incomplete (ValueError"),
    (lambda d: d.update(floor_um=[0.0]), "floor_um of shape"),
    (lambda d: d["amplitude_max_index"].update({"7": [99] * len(d["speeds_rpm"])}), "amplitude_max_index"),
    (lambda d: d.update(amplitudes_um=[0.1, 0.05]), "amplitudes_um must be"),
    (lambda d: d.update(orders=[7, 7, 9]), "orders must be distinct"),
    (lambda d: d.pop("harmonic"), "damaged or incomplete"),
    (lambda d: d["config"]["bearing"].update(ball_count=2), "configuration that is refused"),
])
def test_damaged_surrogate_files_are_one_line_refusals(trained, tmp_path, damage, needle):
    model, _, _ = trained
    doc = json.loads(json.dumps(model.to_document()))
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(_damaged(doc, damage)))
    with pytest.raises(InvalidInputError) as info:
        WavinessSurrogate.load(path)
    msg = str(info.value)
    assert msg.startswith(f"{path}: ") and needle in msg and "\n" not in msg


def test_unreadable_surrogate_files_are_refused_by_name(tmp_path, monkeypatch):
    from surrogate import model as model_module

    cases = {"list.json": b"[1, 2, 3]", "null.json": b"null", "latin.json": b"\xe9\xe8",
             "zlib.json.gz": gzip.compress(b"{}" * 100)[:30] + b"\x00" * 40}
    for name, body in cases.items():
        (tmp_path / name).write_bytes(body)
        with pytest.raises(InvalidInputError, match=f"^{tmp_path / name}: "):
            WavinessSurrogate.load(tmp_path / name)
    bomb = tmp_path / "bomb.json.gz"
    bomb.write_bytes(gzip.compress(b" " * (2 * 2 ** 20)))  # 2 MiB of blanks in a few kB
    monkeypatch.setattr(model_module, "MAX_FILE_BYTES", 2 ** 20)
    with pytest.raises(InvalidInputError, match="holds more than 1 MiB of JSON"):
        WavinessSurrogate.load(bomb)
    with pytest.raises(InvalidInputError, match="is not a regular file"):
        WavinessSurrogate.load(tmp_path)


def test_symbolic_speed_path_agrees_with_numeric_speed_path(trained):
    """casadi_outputs cuts the spline at a numeric speed (SX) and uses Function.bspline for a symbolic one."""
    model, _, _ = trained
    a, r = ca.MX.sym("a"), ca.MX.sym("r")
    f_sym = ca.Function("fs", [a, r], model.casadi_outputs(9, a, r))
    for amp, rpm in ((0.005, 4100.0), (0.05, 4777.0), (0.2, 5900.0)):
        f_num = ca.Function("fn", [a], model.casadi_outputs(9, a, rpm))
        np.testing.assert_allclose([float(x) for x in f_sym(amp, rpm)], [float(x) for x in f_num(amp)],
                                   rtol=1e-10, atol=1e-15)
    x = ca.SX.sym("x")
    assert isinstance(model.casadi_outputs(8, x, 5000.0)[0], ca.SX)


def test_casadi_evaluation_is_the_fitted_scipy_spline(trained):
    """The spline is fitted by scipy and evaluated by CasADi: both evaluations of the same knots and coefficients
    agree to rounding, in the grid and for the slope below A_min; the fixed-speed tables equal scipy's cut."""
    from scipy.interpolate import BSpline, NdBSpline

    model, _, _ = trained
    rng = np.random.default_rng(5)
    tu, tv = model.knots_
    u = rng.uniform(tu[0], tu[-1], 50)
    v = rng.uniform(tv[0], tv[-1], 50)
    for i in range(len(model.orders_)):
        values, slopes = (np.asarray(x) for x in model._order_spline(i)(np.stack([u, v])))
        for o in range(model.coefficients_.shape[1]):
            ref = NdBSpline(model.knots_, model.coefficients_[i, o], model.spline_degree_)
            np.testing.assert_allclose(values[o], ref(np.stack([u, v], axis=1)), rtol=0, atol=1e-12)
            np.testing.assert_allclose(slopes[o], ref(np.stack([u, v], axis=1), nu=(1, 0)), rtol=0, atol=1e-11)
    speed = 5.123
    table = model._pp_table(speed)
    basis = BSpline.design_matrix(np.array([speed]), tv, model.spline_degree_[1]).toarray()[0]
    cut = BSpline(tu, np.moveaxis(model.coefficients_ @ basis, -1, 0), model.spline_degree_[0])
    u0 = math.log(model.amplitudes_um_[0])
    np.testing.assert_allclose(table["z_u0"], cut(u0), rtol=0, atol=1e-12)
    np.testing.assert_allclose(table["slope"], cut(u0, nu=1), rtol=0, atol=1e-11)
    x = model._breaks()
    t = np.linspace(x[0], x[-1], 17)[:, None, None] - x[0]
    power = table["power"]
    series = power[0] + power[1] * t + power[2] * t ** 2 + power[3] * t ** 3
    for j, xj in enumerate(x[1:-1]):
        series = series + power[4 + j] * np.maximum(t + x[0] - xj, 0.0) ** 3
    np.testing.assert_allclose(series, cut(np.linspace(x[0], x[-1], 17)), rtol=0, atol=1e-9)


def test_fixed_speed_tables_refuse_speeds_outside_the_grid(trained):
    model, _, _ = trained
    with pytest.raises(InvalidInputError, match="speed_rpm.*surrogate's range 4000 to 6000 rpm"):
        model._pp_table(7.0)


def test_a_save_is_whole_or_not_at_all(trained, tmp_path, monkeypatch):
    """A save that fails part way (a full disk) leaves the earlier file as it was and no temporary file beside it."""
    model = trained[0]
    path = model.save(tmp_path / "model.json.gz")
    before = path.read_bytes()

    def full_disk(self, data):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(gzip.GzipFile, "write", full_disk)
    with pytest.raises(InvalidInputError, match="cannot be written"):
        model.save(path)
    assert path.read_bytes() == before and sorted(p.name for p in tmp_path.iterdir()) == ["model.json.gz"]
    monkeypatch.undo()
    assert WavinessSurrogate.load(model.save(path)).system_hash_ == model.system_hash_
