"""One result type for every solver backend."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


@dataclass(frozen=True)
class SolveResult:
    """One result type for every solver.

    Attributes
    ----------
    amplitudes_um : ndarray
        Allowed amplitude per order of ``problem.orders`` [um].
    multipliers : ndarray
        Lagrange multipliers of the normalised constraints (>= 0).
    lower_active, upper_active : ndarray of bool
        Bounds (process floor; loss-of-contact domain) that hold an order.
    """

    solver: str
    success: bool
    status: str
    message: str
    amplitudes_um: np.ndarray
    objective: float
    multipliers: np.ndarray
    lower_active: np.ndarray
    upper_active: np.ndarray
    iterations: int
    seconds: float
    stats: dict = field(default_factory=dict)
    kappa2: np.ndarray | None = None
    """The statistical factors the solve used, one per constraint (None: 1, the worst-case mode)."""
    products: tuple = ()
    """The strongest line two parts make together in each coupled band at the solution
    (:class:`allocator.allocation.product_reserve.BandProduct`), checked against the band's limit."""
    reserve_rms: dict = field(default_factory=dict)
    """RMS requirement name -> the RMS [its unit] the lines the parts make together take of it at the solution."""


def bounds_active(lower, upper, a, mult_lower=None, mult_upper=None):
    lo = (a <= lower * (1 + 1e-6) + 1e-12)
    hi = (a >= upper * (1 - 1e-6) - 1e-12)
    if mult_lower is not None:
        lo &= mult_lower > 1e-9
    if mult_upper is not None:
        hi &= mult_upper > 1e-9
    return lo, hi
