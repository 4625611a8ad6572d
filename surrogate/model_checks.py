"""What a loaded surrogate must satisfy before it is used: its arrays agree with each other."""

from __future__ import annotations

import numpy as np

from .errors import FileInputError
from .outputs import QUANTITIES, RACES
from .physics.waviness import BALL_PATTERNS

MAX_FILE_BYTES = 256 * 2 ** 20
"""Largest surrogate document read, decompressed (the built-in one is about 2 MiB)."""


def check_consistent(m, where: str) -> None:
    """Shapes, degrees, knots and indices of a loaded surrogate agree with each other (else one input error)."""

    def bad(what):
        return FileInputError(where, f"is inconsistent: {what}")

    n_o, n_a, n_s = len(m.orders_), len(m.amplitudes_um_), len(m.speeds_rpm_)
    if m.orders_.ndim != 1 or n_o < 1 or len(set(m.orders_.tolist())) != n_o or m.orders_.min() < 1:
        raise bad("orders must be distinct positive integers")
    for name, arr in (("amplitudes_um", m.amplitudes_um_), ("speeds_rpm", m.speeds_rpm_)):
        if arr.ndim != 1 or len(arr) < 2 or not np.all(np.isfinite(arr)) or not np.all(np.diff(arr) > 0) \
                or arr[0] <= 0:
            raise bad(f"{name} must be at least 2 rising positive numbers")
    if len(m.spline_degree_) != 2 or any(not isinstance(d, int) or not 1 <= d <= 5 for d in m.spline_degree_):
        raise bad(f"spline degree {list(m.spline_degree_)} must be two integers from 1 to 5")
    if len(m.knots_) != 2:
        raise bad("the spline needs two knot vectors")
    n_coef = []
    for t, d in zip(m.knots_, m.spline_degree_):
        if t.ndim != 1 or len(t) < 2 * (d + 1) or not np.all(np.isfinite(t)) or np.any(np.diff(t) < 0):
            raise bad(f"a knot vector must be at least {2 * (d + 1)} non-decreasing finite numbers")
        n_coef.append(len(t) - d - 1)
    want = (n_o, len(QUANTITIES), n_coef[0], n_coef[1])
    if m.coefficients_.shape != want or not np.all(np.isfinite(m.coefficients_)):
        raise bad(f"coefficients of shape {m.coefficients_.shape} (finite) expected {want}")
    if m.harmonic_.shape != (n_o, len(QUANTITIES)) or m.harmonic_.min() < 0:
        raise bad(f"harmonic of shape {m.harmonic_.shape} expected {(n_o, len(QUANTITIES))}, non-negative")
    if m.race_ not in RACES or m.frf_.race != m.race_:
        raise bad(f"race {m.race_!r} (its frequency response: {m.frf_.race!r}) must be one of {', '.join(RACES)}")
    if (m.race_ == "ball") != (m.ball_pattern_ in BALL_PATTERNS):
        raise bad(f"ball_pattern {m.ball_pattern_!r}: a ball surrogate has one of {', '.join(BALL_PATTERNS)}, "
                  "a race surrogate none")
    if m.sideband_.shape != m.harmonic_.shape or not np.all(np.isin(m.sideband_, (-1, 0, 1))) \
            or (m.race_ == "outer" and np.any(m.sideband_)):
        raise bad("sideband must be -1, 0 or +1 per order and quantity (0 throughout for the outer race)")
    if m.floor_um_.shape != (len(QUANTITIES),) or not np.all(np.isfinite(m.floor_um_)):
        raise bad(f"floor_um of shape {m.floor_um_.shape} expected ({len(QUANTITIES)},)")
    if m.amax_index_.shape != (n_o, n_s) or m.amax_index_.min() < 0 or m.amax_index_.max() >= n_a:
        raise bad(f"amplitude_max_index of shape {m.amax_index_.shape} expected {(n_o, n_s)}, indices 0..{n_a - 1}")
