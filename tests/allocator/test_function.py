"""Acceptance by function: the phasor model against full simulation, the two maxims on a small population,
the uncertainty and high-order bounds, and the command line."""

import json
import math
import shutil
import subprocess

import numpy as np
import pytest

from allocator.shopfloor.check import FunctionModeChecker, checker
from allocator.shopfloor.function import FunctionModel, intermodulation_coefficients, simulated_function, spec_digest
from allocator.shopfloor.population import RAYLEIGH_Q9973, synthetic_parts
from allocator.shopfloor.profiles import Profile, harmonic_coefficients
from allocator.shopfloor.results import summarise
from allocator.shopfloor.spec_mode import SpecChecker
from surrogate.errors import InvalidInputError
from surrogate.physics.assembly import Assembly
from surrogate.physics.simulate import Run, simulate
from surrogate.physics.system import RPM, Operation, System
from surrogate.physics.waviness import Waviness

WAVETOL = shutil.which("wavetol")
N = 1024
TH = np.arange(N) * 360.0 / N


def profile(name, orders, amps_um, phases=None):
    phases = phases if phases is not None else [0.4 * i for i in range(len(orders))]
    w = Waviness(tuple(orders), tuple(a * 1e-6 for a in amps_um), tuple(phases))
    return Profile(name, TH, w.height(np.radians(TH)) * 1e6), w


@pytest.fixture(scope="session")
def spec(default_allocation):
    return default_allocation[0]


@pytest.fixture(scope="session")
def model(spec):
    return FunctionModel.for_spec(spec, cache=False)


@pytest.fixture(scope="session")
def judge(spec, model):
    return FunctionModeChecker(spec, model=model)


def test_harmonic_phases_follow_the_waviness_convention():
    w = Waviness((3, 7, 9), (0.01e-6, 0.02e-6, 0.005e-6), (0.3, 2.0, -1.0))
    rng = np.random.default_rng(0)
    for angles in (np.mod(7.5 + np.arange(720) * 0.5, 360.0), np.sort(rng.uniform(0, 360, 500))):
        c = harmonic_coefficients(Profile("p", angles, w.height(np.radians(angles)) * 1e6), 10)
        np.testing.assert_allclose(c[[2, 6, 8]], np.array([0.01, 0.02, 0.005]) * np.exp(1j * np.array([0.3, 2.0, -1.0])),
                                   atol=1e-12)


def test_intermodulation_coefficients_are_the_harmonics_of_the_hertz_curvature():
    """d_n equals the harmonics of g w^2 (its order-0 term aside), computed here by brute force on a grid."""
    rng = np.random.default_rng(1)
    c = np.zeros(12, dtype=complex)
    c[1:] = rng.uniform(0, 1, 11) * np.exp(1j * rng.uniform(0, 2 * np.pi, 11))
    g = 0.7
    d = intermodulation_coefficients(c, g)
    th = np.arange(256) * 2 * np.pi / 256
    k = np.arange(1, 13)
    w = (np.abs(c)[None, :] * np.sin(np.outer(th, k) + np.angle(c)[None, :]))[:, 1:].sum(axis=1)
    f = np.fft.rfft(g * w ** 2) / 256
    expect = 2j * f[1:13]  # c_n of sum C_n sin(n theta + phi_n)
    np.testing.assert_allclose(d, expect, atol=1e-12)


def test_phasor_prediction_matches_full_simulation(spec, judge):
    """Whole process-like profiles: the functional prediction against the full model at every speed of the
    verification grid, within the guard band as a share of each limit."""
    parts = synthetic_parts(3, spec.system.bearing.ball_count, processes=("honing", "superfinishing", "grinding"),
                            seed=5)
    truth = simulated_function(spec, [p.waviness for p in parts])
    guard = judge.function.guard
    for p, t in zip(parts, truth):
        f = judge.check(p.profile()).function
        for key in ("radial", "axial"):
            assert abs(f[key]["value_um"] - t[key]["value"]) / t[key]["limit"] < guard, (p.name, key)
            assert f[key]["speed_rpm"] == pytest.approx(t[key]["speed_rpm"], abs=100)
        by = {(c["band"], c["line"], c["direction"]): c for c in t["coupling"]}
        assert {(c["band"], c["line"], c["direction"]) for c in f["coupling"]} == set(by)
        for c in f["coupling"]:
            assert abs(c["value_um"] - by[(c["band"], c["line"], c["direction"])]["value"]) / c["limit_um"] < guard


def test_a_part_that_misses_an_order_but_works_is_accepted(spec, judge):
    prof, w = profile("ok7", (7, 9, 20), (0.008, 0.002, 0.01))
    by_spec = SpecChecker(spec, predict=False).check(prof)
    assert not by_spec.accepted and 7 in by_spec.failing_orders
    res = judge.check(prof)
    assert res.accepted and res.mode == "function" and res.unchecked_orders == []
    assert 0.5 < res.function["radial"]["ratio"] < 1.0 and res.function["radial"]["top_orders"][0] == 7
    assert simulated_function(spec, [w])[0]["works"]


def test_a_high_order_part_is_judged_by_its_own_line(spec, judge):
    """Order 40 = 5Z drives the axial l = 5 line: beyond the spec's orders, inside the functional model."""
    prof, w = profile("o40", (40,), (0.35,))
    res = judge.check(prof)
    t = simulated_function(spec, [w])[0]
    assert not t["works"] and t["axial"]["ratio"] > 1
    assert not res.accepted and res.function["axial"]["top_orders"][0] == 40
    assert res.function["axial"]["value_um"] == pytest.approx(t["axial"]["value"], rel=0.015)
    assert not SpecChecker(spec, predict=False).check(prof).accepted


def test_orders_above_the_phasors_are_bounded_by_the_top_lines(spec, model, judge):
    """An order past the phasors' range (here 73 = 9Z + 1, line 9) is bounded, not ignored: the bound is
    above its simulated response and rises with its amplitude."""
    k = model.max_order + 8 * 3  # a radial line order three line groups up
    assert k % 8 in (1, 7)
    prof, w = profile("high", (k,), (0.2,))
    f = judge.check(prof).function
    sim = simulate(spec.system, [Run(w, s * RPM) for s in model.speeds_rpm[::10]]).results
    assert model.top_bound_valid
    assert f["radial"]["value_um"] >= max(r.radial_rms for r in sim) * 1e6
    f2 = judge.check(profile("high2", (k,), (0.4,))[0]).function
    assert f2["radial"]["value_um"] == pytest.approx(2 * f["radial"]["value_um"], rel=1e-6)


def test_uncertainty_widens_every_prediction(spec, model):
    prof, _ = profile("ok7", (7, 9, 20), (0.008, 0.002, 0.01))
    plain = FunctionModeChecker(spec, model=model).check(prof)
    unsure = FunctionModeChecker(spec, model=model, uncertainty_um=0.0005).check(prof)
    for key in ("radial", "axial"):
        assert unsure.function[key]["value_um"] > plain.function[key]["value_um"]
    assert unsure.uncertainty_um == 0.0005
    with pytest.raises(InvalidInputError, match="uncertainty_um"):
        FunctionModeChecker(spec, model=model, uncertainty_um=-1.0)


def test_the_two_maxims_on_a_small_population(spec, judge):
    """Truth by full simulation; no part that fails is accepted in either mode, and functional acceptance
    rejects no part that works (the benchmark measures the same on 300 parts)."""
    parts = synthetic_parts(10, spec.system.bearing.ball_count, seed=11)
    truth = simulated_function(spec, [p.waviness for p in parts])
    works = [t["works"] for t in truth]
    assert 0 < sum(works) < len(works)
    profiles = [p.profile() for p in parts]
    by_function = [judge.check(p) for p in profiles]
    by_spec = [SpecChecker(spec, predict=False).check(p) for p in profiles]
    s_f, s_s = summarise(by_function, works), summarise(by_spec, works)
    assert s_f.false_accepts == 0 and s_s.false_accepts == 0
    assert s_f.false_rejects == 0
    assert s_f.accepted >= s_s.accepted
    with pytest.raises(InvalidInputError, match="works"):
        summarise(by_function, works[:-1])


def test_a_radial_load_makes_the_response_real_linear_not_a_phase_rotation(table1):
    """With a load zone the phasor of order k at phase phi is P c + Q conj(c), recovered from phi = 0 and pi/2."""
    system = System(bearing=table1.bearing, material=table1.material,
                    operation=Operation(radial_load=200.0))
    a = 0.005e-6
    runs = [Run(Waviness.single(7, a, phase=ph), 5000 * RPM) for ph in (0.0, 0.5 * math.pi, 1.1)]
    p0, p90, p11 = (np.array([ln.phasor for ln in r.ball_pass_lines]) for r in simulate(system, runs).results)
    p, q = (p0 - 1j * p90) / 2, (p0 + 1j * p90) / 2
    c = np.exp(1.1j)
    np.testing.assert_allclose(p * c + q * np.conj(c), p11, rtol=0, atol=1e-3 * np.abs(p0).max())
    assert np.abs(q).max() > 1e-2 * np.abs(p).max()  # the load zone does break the rotation rule


def test_population_follows_its_catalog():
    parts = synthetic_parts(400, 8, processes=("honing",), severity_sigma=0.0, chatter=0.0, seed=2)
    amps = np.array([p.amplitudes_um for p in parts])
    orders = np.array(parts[0].orders)
    cap = np.where(orders <= 4, 0.01, np.where(orders <= 15, 0.004, np.where(orders <= 50, 0.002, 0.0015)))
    above = (amps > cap[None, :]).mean()
    assert above == pytest.approx(0.0027, abs=0.002)
    assert RAYLEIGH_Q9973 == pytest.approx(3.44, abs=0.01)
    assert synthetic_parts(3, 8, seed=4) == synthetic_parts(3, 8, seed=4)
    with pytest.raises(InvalidInputError, match="processes"):
        synthetic_parts(2, 8, processes=("nope",))


def test_checker_refuses_an_unknown_mode(spec):
    with pytest.raises(InvalidInputError, match="accept"):
        checker(spec, "vibes")


def test_contact_uses_the_deepest_valley(spec, judge):
    prof, w = profile("deep", (3,), (0.3,))
    f = judge.check(prof).function
    assert f["contact"]["value_um"] == pytest.approx(0.3, rel=1e-3)
    asm = Assembly.build(spec.system)
    expect = spec.limits.contact_fraction * asm.preload_deflection * 1e6 / math.cos(spec.system.bearing.contact_angle)
    assert f["contact"]["limit_um"] == pytest.approx(expect)


def test_cli_function_mode_json_and_exit_codes(tmp_path, monkeypatch, spec, model):
    monkeypatch.setenv("WAVETOL_CACHE", str(tmp_path / "cache"))
    model.save(FunctionModel.cache_path(spec))  # the subprocess finds the phasors cached
    sp = tmp_path / "spec.json"
    spec.save(sp)
    parts = tmp_path / "parts"
    parts.mkdir()
    for name, orders, amps in (("ok7", (7, 9, 20), (0.008, 0.002, 0.01)), ("bad7", (7, 9), (0.012, 0.012))):
        prof, _ = profile(name, orders, amps)
        (parts / f"{name}.csv").write_text("angle_deg,deviation_um\n" + "\n".join(
            f"{a:.6f},{d:.9f}" for a, d in zip(prof.angle_deg, prof.deviation_um)) + "\n")
    env = dict(__import__("os").environ)
    ok = subprocess.run([WAVETOL, "check", str(parts / "ok7.csv"), "--spec", str(sp), "--accept", "function",
                         "--json"], capture_output=True, text=True, env=env)
    assert ok.returncode == 0, ok.stderr
    assert "simulating" not in ok.stderr  # cached
    doc = json.loads(ok.stdout)["parts"][0]
    assert doc["mode"] == "function" and doc["accepted"] is True and doc["unchecked_orders"] == []
    assert set(doc["function"]["radial"]) >= {"value_um", "limit_um", "ratio", "speed_rpm"}
    assert isinstance(doc["function"]["coupling"], list) and doc["function"]["coupling"]
    both = subprocess.run([WAVETOL, "check", str(parts), "--spec", str(sp), "--accept", "function"],
                          capture_output=True, text=True, env=env)
    assert both.returncode == 1 and "bad7.csv: REJECT (radial_rms" in both.stdout
    assert "accepted: 1 of 2" in both.stdout
    bad = subprocess.run([WAVETOL, "check", str(parts), "--spec", str(sp), "--accept", "vibes"],
                         capture_output=True, text=True, env=env)
    assert bad.returncode == 2 and len(bad.stderr.strip().splitlines()) == 1


def test_a_damaged_or_edited_phasor_cache_is_rebuilt_never_trusted(spec, model, tmp_path, monkeypatch):
    """A truncated, flipped or empty cache file ended in BadZipFile; one rewritten as a valid file of zeros
    ACCEPTED a failing part. Each is now refused by its content hash and rebuilt, with one warning naming it."""
    from surrogate.errors import CacheWarning

    monkeypatch.setenv("WAVETOL_CACHE", str(tmp_path))
    path = FunctionModel.cache_path(spec)
    model.digest = spec_digest(spec)
    model.save(path)
    good = path.read_bytes()
    zeros = FunctionModel(model.orders, model.speeds_rpm, np.zeros_like(model.p), np.zeros_like(model.q),
                          model.line_hz, model.top_unit, model.top_bound_valid, model.max_order, model.symmetric)
    np.savez_compressed(tmp_path / "zeros.npz", **zeros._arrays(), built_from=np.array(model.digest),
                        content=np.array("0" * 64))
    damaged = {"truncated": good[: len(good) // 2], "flipped": good[:100] + bytes([good[100] ^ 0xFF]) + good[101:],
               "empty": b"", "zeros with a forged hash": (tmp_path / "zeros.npz").read_bytes()}
    calls = {"n": 0}

    def build(cls, spec_, part="outer", progress=None, location=-1):
        calls["n"] += 1
        return model

    monkeypatch.setattr(FunctionModel, "build", classmethod(build))
    for name, data in damaged.items():
        path.write_bytes(data)
        with pytest.warns(CacheWarning, match="rebuilding them"):
            got = FunctionModel.for_spec(spec)
        assert got is model, name
        assert np.array_equal(FunctionModel.load(path, model.digest).p, model.p), name  # rewritten whole
    assert calls["n"] == len(damaged)
