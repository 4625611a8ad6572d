"""Long checks, outside the default run: ``pytest -m slow``."""

import numpy as np
import pytest

from surrogate.builtin import builtin_surrogate
from surrogate.physics.simulate import Run, simulate
from surrogate.physics.system import RPM, System
from surrogate.physics.waviness import Waviness
from surrogate.train import SIGNIFICANT, TARGETS


@pytest.mark.slow
def test_builtin_surrogate_against_200_fresh_simulations():
    m = builtin_surrogate()
    rng = np.random.default_rng(7)
    pts = []
    while len(pts) < 200:
        k, rpm, a = int(rng.integers(1, 41)), float(rng.uniform(1000, 8000)), float(np.exp(rng.uniform(-4.6, -0.2)))
        if m.predict(k, a, rpm, strict=False).in_domain[0]:
            pts.append((k, a, rpm))
    sim = simulate(System(), [Run(Waviness.single(k, a * 1e-6), rpm * RPM) for k, a, rpm in pts])
    rel = []
    for (k, a, rpm), r in zip(pts, sim.results):
        got = r.radial_rms * 1e6
        pred = m.predict(k, a, rpm).values["radial_rms"][0]
        if got > SIGNIFICANT * m.validation_["outputs"]["radial_rms"]["largest_um"]:
            rel.append(abs(pred - got) / got)
    assert np.median(rel) <= TARGETS["median_rel"] and np.percentile(rel, 95) <= TARGETS["p95_rel"]


@pytest.mark.slow
def test_default_spec_verifies_with_50_samples():
    import allocator

    spec = allocator.allocate().spec
    assert allocator.verify(spec, samples=50).passed
