"""The shipped Table 1 surrogates (outer and inner race) against fresh simulations, and their refusal of other
bearings."""

import numpy as np
import pytest

from surrogate.builtin import builtin_surrogate
from surrogate.physics.simulate import Run, simulate
from surrogate.physics.system import RPM
from surrogate.physics.waviness import BALL_PATTERNS, Waviness
from surrogate.train import NOT_EXCITED, SIGNIFICANT, TARGETS

SEVERE = {("outer", None): [(9, 0.05, 3600.0), (8, 0.1, 1500.0), (17, 0.2, 4321.0), (24, 0.03, 6500.0)],
          ("inner", None): [(7, 0.05, 4210.0), (8, 0.1, 1500.0), (9, 0.05, 2930.0), (17, 0.2, 4321.0)],
          **{("ball", p): [(2, 0.05, 5000.0), (2, 0.1, 2100.0), (4, 0.1, 3800.0), (6, 0.03, 7100.0)]
             for p in ("in_phase", "forward", "backward")}}
PARTS = list(SEVERE)


@pytest.mark.parametrize("part", PARTS, ids=lambda p: "-".join(x for x in p if x))
def test_builtin_covers_the_promised_domain(part):
    race, pattern = part
    m = builtin_surrogate(race, pattern)
    assert m.race_ == race and m.ball_pattern_ == pattern
    assert m.orders_.tolist() == list(range(1, 41))
    assert m.speeds_rpm_[0] == 1000.0 and m.speeds_rpm_[-1] == 8000.0
    assert m.amplitudes_um_[-1] >= 0.8
    assert m.validation_["holdout_runs"] >= 500
    for name in ("radial_rms", "axial_rms"):
        assert m.validation_["outputs"][name]["meets_targets"], m.validation_["outputs"][name]
    assert "wavetol campaign" in m.provenance_["campaign_command"]
    assert "wavetol train" in m.provenance_["train_command"]


@pytest.mark.parametrize("part", PARTS, ids=lambda p: "-".join(x for x in p if x))
def test_builtin_matches_fresh_simulations_at_its_stated_error(table1, part):
    """A random sample of in-domain points, re-simulated now with the full model."""
    race, pattern = part
    m = builtin_surrogate(race, pattern)
    rng = np.random.default_rng(20261214)
    points = []
    while len(points) < 24:
        k = int(rng.integers(1, 41))
        rpm = float(rng.uniform(1000, 8000))
        a = float(np.exp(rng.uniform(np.log(0.01), np.log(0.8))))
        if m.predict(k, a, rpm, strict=False).in_domain[0]:
            points.append((k, a, rpm))
    # severe orders are where the surrogate matters: make sure the sample holds some
    points += SEVERE[part]
    sim = simulate(table1, [Run(Waviness.single(k, a * 1e-6, race, ball_pattern=pattern), rpm * RPM)
                            for k, a, rpm in points])
    val = m.validation_["outputs"]
    scale = max(val["radial_rms"]["largest_um"], val["axial_rms"]["largest_um"])
    for (k, a, rpm), res in zip(points, sim.results):
        p = m.predict(k, a, rpm)
        for name, got in (("radial_rms", res.radial_rms * 1e6), ("axial_rms", res.axial_rms * 1e6)):
            pred = p.values[name][0]
            largest = val[name]["largest_um"]
            if not val[name].get("excited", True):  # (a ball pattern's other direction: round-off, both)
                assert abs(pred - got) <= NOT_EXCITED * scale, (k, a, rpm, name)
            elif got > SIGNIFICANT * largest:
                assert abs(pred - got) <= max(TARGETS["p95_rel"] * got, 2 * p.uncertainty[name][0]), (k, a, rpm, name)
            else:
                assert abs(pred - got) <= TARGETS["max_abs_frac"] * largest, (k, a, rpm, name)


def test_every_spelling_returns_the_one_model_even_after_every_part_was_loaded():
    """A spec records the built-in outer surrogate by identity (``surrogate is builtin_surrogate()``): loading the
    inner race's and the three ball patterns' must not evict it (a cache of five keyed by spelling did, and a
    later allocation was recorded as made with a model handed over)."""
    outer = builtin_surrogate()
    for pattern in BALL_PATTERNS:
        builtin_surrogate("ball", pattern)
        builtin_surrogate(race="ball", ball_pattern=pattern)
    builtin_surrogate("inner")
    builtin_surrogate("inner", None)
    builtin_surrogate("outer", None)
    assert builtin_surrogate() is outer and builtin_surrogate("outer") is outer
    assert builtin_surrogate(race="outer", ball_pattern=None) is outer
