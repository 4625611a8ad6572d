"""Capability studies (``wavetol capability``): Rayleigh estimate and its exact interval, the fit tests,
signatures, the catalog entry it writes, chain steps, refusals."""

import math
import shutil
import subprocess
import sys

import numpy as np
import pytest

from allocator.allocation.catalog import load_catalog
from allocator.shopfloor.capability import DEFAULT_CONFIDENCE, capability_study, interval_factors, parts_needed
from allocator.shopfloor.profiles import Profile
from surrogate.errors import InvalidInputError

Z = math.sqrt(-2.0 * math.log(1.0 - 0.9973))
TH = np.arange(1024) * 360.0 / 1024
WAVETOL = shutil.which("wavetol")


def parts(rng, quantiles_um, n):
    ks = np.arange(2, len(quantiles_um) + 2)
    th = np.radians(TH)
    out = []
    for i in range(n):
        a = np.asarray(quantiles_um) / Z * rng.rayleigh(1.0, ks.size)
        out.append(Profile(f"p{i}", TH, np.sin(np.outer(th, ks) + rng.uniform(0, 2 * np.pi, ks.size)) @ a))
    return out


def test_the_estimate_is_the_rayleigh_maximum_likelihood_and_the_interval_its_exact_chi_square_one():
    amps = np.array([0.001, 0.002, 0.003, 0.0015, 0.0025, 0.001, 0.002, 0.0035, 0.0012, 0.0018])
    profiles = [Profile(f"p{i}", TH, a * np.sin(np.radians(5 * TH) + i)) for i, a in enumerate(amps)]
    s = capability_study(profiles, "x", 1.0, max_order=10, confidence=0.95)
    o = next(o for o in s.orders if o.order == 5)
    sigma = math.sqrt(np.sum(amps ** 2) / (2 * len(amps)))
    assert o.sigma_um == pytest.approx(sigma, rel=1e-9) and o.quantile_um == pytest.approx(sigma * Z, rel=1e-9)
    lo, hi = interval_factors(10, 0.95)
    assert o.interval_um == pytest.approx((lo * o.quantile_um, hi * o.quantile_um), rel=1e-12)
    assert interval_factors(30, 0.95) == pytest.approx((0.8487, 1.2174), abs=1e-4)  # sqrt(60 / chi2_60(...))


def test_the_stated_intervals_cover_the_true_quantile_as_often_as_they_say():
    """Calibrated, not merely wide: a chi-square with n instead of 2n degrees of freedom covers about 70 %."""
    rng = np.random.default_rng(3)
    truth = np.full(49, 0.004)
    hits = {0.95: 0, DEFAULT_CONFIDENCE: 0}
    total = 0
    for _ in range(8):
        batch = parts(rng, truth, 30)
        for confidence in hits:
            s = capability_study(batch, "x", 1.0, confidence=confidence)
            hits[confidence] += sum(o.interval_um[0] <= q <= o.interval_um[1] for o, q in zip(s.orders, truth))
        total += len(s.orders)
    assert DEFAULT_CONFIDENCE == 0.99
    assert 0.90 <= hits[0.95] / total <= 0.99, hits[0.95] / total
    assert 0.97 <= hits[0.99] / total and hits[0.99] > hits[0.95], hits


def test_odd_lobes_and_chatter_are_recognised_and_written_as_the_catalog_reads_them(tmp_path):
    rng = np.random.default_rng(0)
    truth = np.where(np.arange(2, 51) <= 4, 0.05, 0.0015)
    truth[[1, 3, 5]] = 0.02  # odd lobes 3, 5, 7
    truth[20] = 0.012  # chatter at 22
    s = capability_study(parts(rng, truth, 30), "centreless", 1.2)
    assert s.odd_lobes[0] == (3, 5, 7) and s.chatter_orders == [22]
    path = tmp_path / "catalog.toml"
    path.write_text(s.catalog_entry())
    procs, _ = load_catalog(path)
    cap = procs["centreless"].capability(range(1, 51))
    assert cap[22 - 1] == pytest.approx(s.orders[20].quantile_um) and cap[22 - 1] > 4 * cap[30 - 1]
    assert min(cap[[2, 4, 6]]) == pytest.approx(s.odd_lobes[1])  # the odd lobes raised, the even ones not
    assert cap[0] == cap[1] and 0.04 < cap[1] < 0.065  # order 1 with the form band
    assert procs["centreless"].quantile == pytest.approx(0.9973) and procs["centreless"].relative_cost == 1.2


def test_a_flat_band_is_pooled_not_the_largest_of_its_noisy_orders():
    rng = np.random.default_rng(5)
    truth = np.full(49, 0.0035)
    s = capability_study(parts(rng, truth, 30), "flat", 2.0)
    (lo, hi, a), *rest = [b for b in s.bands if b[0] <= 20 <= b[1]]
    largest = max(o.quantile_um for o in s.orders if lo <= o.order <= hi)
    assert abs(a - 0.0035) < 0.1 * 0.0035 < largest - 0.0035  # pooled within 10 %; the largest 10 % or more off


def test_a_chain_step_keeps_the_share_of_the_incoming_waviness_measured():
    rng = np.random.default_rng(1)
    ks = np.arange(2, 31)
    before = parts(rng, np.where(ks <= 4, 0.08, 0.01), 40)
    after = parts(rng, np.where(ks <= 4, 0.04, 0.002), 40)  # keeps half the form, removes the waviness
    s = capability_study(after, "honing", 1.0, max_order=30, before=before)
    assert 0.45 <= s.residual_fraction <= 0.75 and s.before_parts == 40


def test_too_few_parts_or_partial_profiles_are_refused_with_what_is_needed():
    rng = np.random.default_rng(2)
    n = parts_needed(DEFAULT_CONFIDENCE)
    assert parts_needed(0.95) == 9 and n == 14
    with pytest.raises(InvalidInputError, match=f"6 parts.*too few.*measure at least {n} parts"):
        capability_study(parts(rng, np.full(20, 0.004), 6), "x", 1.0, max_order=21)
    arc = Profile("arc", TH[:500], np.sin(np.radians(3 * TH[:500])))
    with pytest.raises(InvalidInputError, match="arc.*part of the circle"):
        capability_study([arc] * 12, "x", 1.0)
    flat = [Profile(f"f{i}", TH, np.zeros(TH.size)) for i in range(n)]
    with pytest.raises(InvalidInputError, match="no waviness at orders 1-10.*units"):
        capability_study(flat, "x", 1.0, max_order=10)
    for kwargs, field in (({"quantile": 1.0}, "quantile"), ({"confidence": 0.3}, "confidence"),
                          ({"relative_cost": -1.0}, "relative_cost"), ({"max_order": 2}, "max_order")):
        args = {"name": "x", "relative_cost": 1.0, **kwargs}
        with pytest.raises(InvalidInputError, match=field):
            capability_study(parts(rng, np.full(20, 0.004), 10), **args)


def _run(*args):
    cmd = [WAVETOL, *args] if WAVETOL else [sys.executable, "-m", "allocator", *args]
    return subprocess.run(cmd, capture_output=True, text=True, timeout=300)


def test_the_command_writes_appends_and_never_overwrites_a_catalog(tmp_path):
    rng = np.random.default_rng(4)
    folder = tmp_path / "parts"
    folder.mkdir()
    for p in parts(rng, np.where(np.arange(2, 51) <= 4, 0.05, 0.0035), 16):
        np.savetxt(folder / f"{p.name}.csv", np.c_[p.angle_deg, p.deviation_um], delimiter=",",
                   header="angle_deg,deviation_um", comments="")
    cat = tmp_path / "cat.toml"
    first = _run("capability", str(folder), "--name", "form", "--relative-cost", "1", "--out", str(cat))
    assert first.returncode == 0, first.stderr
    again = _run("capability", str(folder), "--name", "form2", "--relative-cost", "1", "--out", str(cat))
    assert again.returncode == 2 and "give --append" in again.stderr and again.stderr.count("\n") == 1
    dup = _run("capability", str(folder), "--name", "form", "--relative-cost", "1", "--out", str(cat), "--append")
    assert dup.returncode == 2 and "already a process" in dup.stderr
    ok = _run("capability", str(folder), "--name", "precise", "--relative-cost", "2", "--out", str(cat), "--append")
    assert ok.returncode == 0, ok.stderr
    assert set(load_catalog(cat)[0]) == {"form", "precise"}
    over = _run("capability", str(folder), "--name", "x", "--relative-cost", "1", "--out", str(folder / "p0.csv"))
    assert over.returncode == 2 and "PROFILE" in over.stderr
