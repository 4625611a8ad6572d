"""The whirl direction of outer-race orders (docs/model.md section 4.2), shown by the full simulator.

k = lZ - 1 drives a forward whirl and k = lZ + 1 a backward whirl at l Z f_c; the radial mean squares of a
forward and a backward whirl add whatever their phases, two sources of the same whirl add as phasors.
"""

from dataclasses import replace

import numpy as np
import pytest

from surrogate.physics.simulate import Run, simulate
from surrogate.physics.system import RPM, System
from surrogate.physics.waviness import Waviness

SRC = "docs/model.md section 4.2 (whirl direction of k = lZ -/+ 1)"
A = 0.05e-6


def _rms(system, waviness_list, rpm=5000.0):
    sim = simulate(system, [Run(w, rpm * RPM) for w in waviness_list])
    return np.array([r.radial_rms for r in sim.results])


@pytest.mark.parametrize("pair", [(7, 9), (15, 17)])
def test_opposite_whirls_add_in_mean_square_for_any_phase(table1, pair):
    a, b = pair
    phases = [(0.0, 0.0), (0.0, np.pi / 2), (1.0, 2.5), (0.3, np.pi)]
    runs = [Waviness.single(a, A), Waviness.single(b, A)]
    runs += [Waviness((a, b), (A, A), ph) for ph in phases]
    y = _rms(table1, runs)
    rss = np.hypot(y[0], y[1])
    np.testing.assert_allclose(y[2:], rss, rtol=2e-3, err_msg=SRC)
    assert rss < 0.8 * (y[0] + y[1])  # far from the coherent sum a phase-blind budget would assume


def test_the_same_whirl_from_two_sources_adds_coherently_at_aligned_phases(table1):
    """Order 7 on both bearings (same phase): two forward whirls at BPFO push one shaft: the RMS doubles."""
    both = System(operation=replace(table1.operation, wavy_bearings=(1, 2)))
    one = _rms(table1, [Waviness.single(7, A)])[0]
    two = _rms(both, [Waviness.single(7, A)])[0]
    assert two == pytest.approx(2.0 * one, rel=2e-3), SRC
