"""What a surrogate answers for a set of queries (every kind of surrogate alike)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Prediction:
    """Surrogate outputs for a set of queries, micrometres.

    Attributes
    ----------
    values : dict output -> ndarray [um]
        plus ``min_ball_load_n`` [N], the predicted smallest ball load.
    uncertainty : dict output -> ndarray [um]
        Stated error (95th percentile of the hold-out validation) for each value.
    in_domain : ndarray of bool
        Inside the trained speeds and amplitudes, and the predicted smallest ball load is positive.
    """

    values: dict
    uncertainty: dict
    in_domain: np.ndarray


__all__ = ["Prediction"]
