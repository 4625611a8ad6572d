"""The shipped Table 1 surrogates (outer and inner race) against fresh simulations, and their refusal of other
bearings."""

import numpy as np
import pytest

from surrogate.builtin import builtin_surrogate
from surrogate.physics.simulate import Run, simulate
from surrogate.physics.system import RPM
from surrogate.train import SIGNIFICANT, TARGETS
from surrogate.physics.waviness import Waviness


SEVERE = {"outer": [(9, 0.05, 3600.0), (8, 0.1, 1500.0), (17, 0.2, 4321.0), (24, 0.03, 6500.0)],
          "inner": [(7, 0.05, 4210.0), (8, 0.1, 1500.0), (9, 0.05, 2930.0), (17, 0.2, 4321.0)]}


@pytest.mark.parametrize("race", ["outer", "inner"])
def test_builtin_covers_the_promised_domain(race):
    m = builtin_surrogate(race)
    assert m.race_ == race
    assert m.orders_.tolist() == list(range(1, 41))
    assert m.speeds_rpm_[0] == 1000.0 and m.speeds_rpm_[-1] == 8000.0
    assert m.amplitudes_um_[-1] >= 0.8
    assert m.validation_["holdout_runs"] >= 500
    for name in ("radial_rms", "axial_rms"):
        assert m.validation_["outputs"][name]["meets_targets"], m.validation_["outputs"][name]
    assert "wavetol campaign" in m.provenance_["campaign_command"]
    assert "wavetol train" in m.provenance_["train_command"]


@pytest.mark.parametrize("race", ["outer", "inner"])
def test_builtin_matches_fresh_simulations_at_its_stated_error(table1, race):
    """A random sample of in-domain points, re-simulated now with the full model."""
    m = builtin_surrogate(race)
    rng = np.random.default_rng(20261214)
    points = []
    while len(points) < 24:
        k = int(rng.integers(1, 41))
        rpm = float(rng.uniform(1000, 8000))
        a = float(np.exp(rng.uniform(np.log(0.01), np.log(0.8))))
        if m.predict(k, a, rpm, strict=False).in_domain[0]:
            points.append((k, a, rpm))
    # severe orders are where the surrogate matters: make sure the sample holds some
    points += SEVERE[race]
    sim = simulate(table1, [Run(Waviness.single(k, a * 1e-6, race), rpm * RPM) for k, a, rpm in points])
    val = m.validation_["outputs"]
    for (k, a, rpm), res in zip(points, sim.results):
        p = m.predict(k, a, rpm)
        for name, got in (("radial_rms", res.radial_rms * 1e6), ("axial_rms", res.axial_rms * 1e6)):
            pred = p.values[name][0]
            largest = val[name]["largest_um"]
            if got > SIGNIFICANT * largest:
                assert abs(pred - got) <= max(TARGETS["p95_rel"] * got, 2 * p.uncertainty[name][0]), (k, a, rpm, name)
            else:
                assert abs(pred - got) <= TARGETS["max_abs_frac"] * largest, (k, a, rpm, name)
