"""What every verification shares: the dense speed grid, the coupled lines on it, the quantity a coupled line
is judged by, and the exceedance statistics of a statistical spec."""

from __future__ import annotations

import numpy as np

from surrogate.errors import InvalidInputError
from surrogate.physics.simulate import BALL_PASS_HARMONICS

from ..allocation.constraints import in_band, stepped_grid
from ..spec import Spec

DENSE_STEP_RPM = 25.0
"""Largest spacing of the verification speed grid [rpm]."""
MAX_SAMPLES = 10_000


def check_samples(samples, seed) -> None:
    """Refuse a sample count outside 1..``MAX_SAMPLES`` or a negative seed, naming the argument."""
    if isinstance(samples, bool) or not isinstance(samples, int) or not 1 <= samples <= MAX_SAMPLES:
        raise InvalidInputError("samples", samples, f"must be an integer from 1 to {MAX_SAMPLES}")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InvalidInputError("seed", seed, "must be an integer >= 0")


def verification_speeds(spec: Spec, step_rpm: float = DENSE_STEP_RPM) -> np.ndarray:
    """Every speed of the spec plus the operating range at most ``step_rpm`` apart [rpm]."""
    lo, hi = spec.limits.speed_range_rpm
    dense = stepped_grid(lo, hi, step_rpm) if hi > lo else np.array([lo])
    return np.unique(np.concatenate([dense, np.asarray(spec.speeds_rpm, dtype=float)]))


def coupled_lines(spec: Spec, speeds: np.ndarray, bpfo_per_rpm: float) -> list[tuple[int, int, str, str, float]]:
    """(speed index, line l, direction, band source, limit) of every line inside a coupled band."""
    out = []
    for i, s in enumerate(speeds):
        for b in spec.forbidden_frequencies:
            for l in range(1, min(spec.settings.coupling.lines, BALL_PASS_HARMONICS) + 1):
                if in_band(l * bpfo_per_rpm * s, b.band_hz[0], b.band_hz[1]):
                    for d in b.directions:
                        out.append((i, l, d, b.source, b.line_limit_um))
    return out


def line_value(result, line: int, direction: str) -> float:
    """The coupled quantity of one ball-pass line [um]: semi-major axis radially, amplitude axially."""
    ln = result.ball_pass_lines[line - 1]
    return (ln.radial_major if direction == "radial" else ln.axial) * 1e6


def exceedance(exceeded: dict[str, np.ndarray], yield_target: float) -> dict:
    """Fraction of samples exceeding each limit (anywhere in the speed range) and any limit, each with its 95 %
    Clopper-Pearson interval; a limit is consistent with the yield when its interval reaches down to
    1 - yield_target."""
    from scipy.stats import beta

    def ci(k: int, n: int) -> tuple[float, float]:
        lo = 0.0 if k == 0 else float(beta.ppf(0.025, k, n - k + 1))
        hi = 1.0 if k == n else float(beta.ppf(0.975, k + 1, n - k))
        return lo, hi

    allowed = 1.0 - yield_target
    out = {}
    for name, flags in exceeded.items():
        k, n = int(flags.sum()), int(flags.size)
        lo, hi = ci(k, n)
        out[name] = {"exceeded": k, "samples": n, "fraction": k / n, "ci95": [lo, hi],
                     "consistent_with_yield": bool(lo <= allowed)}
    any_flags = np.any(np.array(list(exceeded.values())), axis=0)
    k, n = int(any_flags.sum()), int(any_flags.size)
    return {"yield_target": yield_target, "allowed_fraction": allowed, "limits": out,
            "any": {"exceeded": k, "samples": n, "fraction": k / n, "ci95": list(ci(k, n))}}
