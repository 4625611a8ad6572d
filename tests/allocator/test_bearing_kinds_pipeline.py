"""The whole pipeline on the new bearing kinds where every ball carries load at rest (docs/model.md 3.1):
a single angular-contact bearing seated by its axial load, and a deep-groove pair with radial clearance and an
axial spring preload. Each builds its surrogate in an empty cache, allocates, and passes verify by full
simulation; a load zone is refused with the reason."""

import warnings
from pathlib import Path

import pytest

import allocator
from allocator.config import load_case
from allocator.errors import CrossCheckWarning, UncheckedCouplingWarning
from surrogate.errors import InvalidInputError

KINDS = Path(__file__).resolve().parents[1] / "data" / "kinds"
SINGLE = (KINDS / "single_angular_contact.toml").read_text()
DEEP_GROOVE_PAIR = (KINDS / "deep_groove_pair.toml").read_text()


def _allocate(text, tmp_path, monkeypatch, cross_check_may_differ=False):
    monkeypatch.setenv("WAVETOL_CACHE", str(tmp_path / "cache"))
    system, settings = load_case(text)
    with warnings.catch_warnings():
        warnings.simplefilter("error", UncheckedCouplingWarning)  # every crossing of these ranges is budgeted
        if cross_check_may_differ:
            # order 2 drives no first-order line here (k != l Z +/- 1): its response is quadratic, which the
            # convex variant's linear sensitivity misses by about 10 % (the spec records the cross-check)
            warnings.simplefilter("ignore", CrossCheckWarning)
        return allocator.allocate(system, settings)


@pytest.mark.slow  # (a surrogate built from an empty cache: the default suite's other builds cover that path)
def test_a_single_angular_contact_bearing_seated_by_its_axial_load(tmp_path, monkeypatch):
    a = _allocate(SINGLE, tmp_path, monkeypatch)
    assert a.spec.system.bearing.arrangement == "single" and a.spec.system.operation.preload_per_ball == 0.0
    binding = {b for o in a.spec.part("outer").orders for b in o.binding}
    assert {"radial", "axial"} <= binding
    # its reference: every ball carries F_a / (Z sin alpha) at rest, which the surrogate's load drop is taken from
    assert a.problem.reference.load == pytest.approx(a.problem.equilibrium.ball_loads.min(), rel=1e-12)
    assert a.problem.surrogate.reference_load_n_ == pytest.approx(a.problem.reference.load, rel=1e-12)


@pytest.mark.slow
def test_the_single_angular_contact_bearings_spec_passes_verify(tmp_path, monkeypatch):
    a = _allocate(SINGLE, tmp_path, monkeypatch)
    result = allocator.verify(a.spec, samples=8, seed=0)
    assert result.passed, result


@pytest.mark.slow
def test_a_deep_groove_pair_with_clearance_and_a_spring_preload(tmp_path, monkeypatch):
    a = _allocate(DEEP_GROOVE_PAIR, tmp_path, monkeypatch, cross_check_may_differ=True)
    assert a.spec.system.bearing.kind == "deep_groove"
    assert a.spec.coupling_lines, "the avoided 571 Hz band is crossed by l = 3 at about 3030 rpm"
    result = allocator.verify(a.spec, samples=20, seed=0)
    assert result.passed, result


def test_a_load_zone_with_the_balls_is_refused_before_any_run(tmp_path, monkeypatch):
    """The races of a load zone allocate on their linear surrogates (tests/allocator/test_load_zone.py); the
    balls' are not built, and are refused before anything is built."""
    text = DEEP_GROOVE_PAIR.replace('arrangement = "pair"', 'arrangement = "single"').replace(
        "preload_per_ball_n = 20.0", "radial_load_n = 500.0").replace(
        "[limits]", '[limits]\nparts = ["outer", "inner", "ball"]')
    monkeypatch.setenv("WAVETOL_CACHE", str(tmp_path / "cache"))
    with pytest.raises(InvalidInputError, match="the balls under a load zone are not built"):
        allocator.allocate(*load_case(text))
    assert not any((tmp_path / "cache").rglob("*.json.gz")) and not any((tmp_path / "cache").rglob("*.csv"))


def test_a_band_crossed_by_a_line_above_coupling_lines_is_named():
    """The surrogates resolve lines 1-3: a slow bearing whose line 4 or 5 crosses a natural frequency gets that
    crossing named (verify checks it by simulation); lines 1-3 and lines above the orders' reach are not named."""
    from allocator.allocation.constraints import unchecked_crossings, warn_unchecked_crossings

    band = {"source": "natural radial mode", "frequency_hz": 612.0, "low_hz": 581.4, "high_hz": 642.6}
    bpfo_per_rpm = 107.5435 / 1800
    found = unchecked_crossings([band], (1800.0, 2200.0), bpfo_per_rpm, 3, 5)
    assert [(b, l) for b, l, _ in found] == [("natural radial mode", 5)]
    assert found[0][2] == pytest.approx(612.0 / (5 * bpfo_per_rpm), rel=1e-12)  # 2049 rpm
    assert unchecked_crossings([band], (1800.0, 2200.0), bpfo_per_rpm, 3, 4) == []
    assert unchecked_crossings([band], (1800.0, 2200.0), bpfo_per_rpm, 5, 5) == []
    with pytest.warns(UncheckedCouplingWarning, match="l = 5 crosses the natural radial mode band near 2049 rpm"):
        warn_unchecked_crossings([band], (1800.0, 2200.0), bpfo_per_rpm, 3, 5)
