"""Kinematic frequencies against docs/model.md section 2 (Table 1 at 5000 rpm)."""

import math

import numpy as np
import pytest

from surrogate.physics.kinematics import frequencies
from surrogate.physics.system import RPM


def test_table1_frequencies_match_physics_notes(table1):
    f = frequencies(table1.bearing, 5000 * RPM)
    src = "docs/model.md section 2"
    assert f.shaft == pytest.approx(5000 / 60, rel=1e-12)
    assert f.cage == pytest.approx(35.70, abs=0.005), src
    assert f.bpfo == pytest.approx(285.63, abs=0.005), src
    assert f.bpfi == pytest.approx(381.03, abs=0.005), src
    assert f.ball_spin == pytest.approx(275.5, abs=0.05), src


def test_ball_pass_frequencies_add_up_to_z_times_shaft(table1):
    """BPFO + BPFI = Z f_s for any bearing (outer ring fixed)."""
    for rpm in (1000.0, 3670.0, 8000.0):
        f = frequencies(table1.bearing, rpm * RPM)
        assert f.bpfo + f.bpfi == pytest.approx(table1.bearing.ball_count * f.shaft, rel=1e-12)


def test_frequencies_scale_linearly_with_speed(table1):
    a = frequencies(table1.bearing, 1000 * RPM).as_dict()
    b = frequencies(table1.bearing, 3000 * RPM).as_dict()
    np.testing.assert_allclose([b[k] for k in a], [3 * a[k] for k in a], rtol=1e-12)
    assert math.isclose(a["cage"], a["shaft"] / 2 * (1 - table1.bearing.gamma), rel_tol=1e-12)
