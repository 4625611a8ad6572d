"""Part acceptance: measured profiles against an order-resolved spec.

Per part and order: the measured amplitude C_k, the allowed one, the margin (allowed - measured), PASS/FAIL and
the governing reason (the constraints that bind the order in the spec); the worst-case roundness of the profile
against the spec's roundness tolerance; and the vibration the surrogate predicts for this part (its measured
amplitudes through the allocation's own combination rule, worst speed of the spec).
"""

from __future__ import annotations

import csv
import io
from collections import Counter
from dataclasses import dataclass, field

import numpy as np

from surrogate.errors import InvalidInputError

from ..spec import Spec
from .profiles import Profile, harmonic_amplitudes, peak_to_valley

RESULT_COLUMNS = ["part", "order", "measured_um", "allowed_um", "margin_um", "status", "reason"]


@dataclass
class PartResult:
    part: str
    rows: list[dict]
    roundness_um: float
    roundness_limit_um: float
    predicted: dict = field(default_factory=dict)

    @property
    def passed(self) -> bool:
        return all(r["status"] == "PASS" for r in self.rows)

    @property
    def failing_orders(self) -> list[int]:
        return [r["order"] for r in self.rows if r["status"] == "FAIL" and isinstance(r["order"], int)]


class SpecChecker:
    """Checks profiles against one spec (builds the vibration evaluator once)."""

    def __init__(self, spec: Spec, cutoff_upr: float | None = None, predict: bool = True):
        if cutoff_upr is not None and not cutoff_upr > 0:
            raise InvalidInputError("cutoff_upr", cutoff_upr, "must be a positive number of UPR")
        self.spec = spec
        self.cutoff = cutoff_upr
        self.orders = spec.order_numbers
        self.allowed = spec.amplitudes_um
        self.reasons = [", ".join(o.binding) for o in spec.orders]
        self.max_order = max(self.orders)
        self._evaluate = self._evaluator() if predict else None

    def _evaluator(self):
        from ..pipeline import problem_for_spec

        problem = problem_for_spec(self.spec)
        ev = problem._evaluator_cached()
        limits = problem.physical_values(problem.upper_bounds())
        lower = 1e-6

        def evaluate(amps):
            phys = problem.physical_values(np.array(ev(np.maximum(amps, lower))[0]).ravel())
            worst = problem.worst_per_kind(phys, limits)
            return {f"{kind}_rms_um": {"value": float(phys[worst[kind][0]]),
                                       "speed_rpm": float(problem.constraints[worst[kind][0]].speed_rpm),
                                       "limit": float(limits[worst[kind][0]])}
                    for kind in ("radial", "axial") if kind in worst}

        return evaluate

    def check(self, profile: Profile) -> PartResult:
        amps_all = harmonic_amplitudes(profile, self.max_order, self.cutoff)
        measured = amps_all[np.array(self.orders) - 1]
        rows = []
        for k, m, a, why in zip(self.orders, measured, self.allowed, self.reasons):
            status = "PASS" if m <= a else "FAIL"
            rows.append({"part": profile.name, "order": k, "measured_um": float(m), "allowed_um": float(a),
                         "margin_um": float(a - m), "status": status, "reason": why})
        rnd = peak_to_valley(profile, self.cutoff)
        rlim = self.spec.roundness_tolerance_um
        rows.append({"part": profile.name, "order": "roundness", "measured_um": rnd, "allowed_um": rlim,
                     "margin_um": rlim - rnd, "status": "PASS" if rnd <= rlim else "FAIL",
                     "reason": "FGC1 roundness tolerance (peak-to-valley about the least-squares centre)"})
        predicted = self._evaluate(measured) if self._evaluate else {}
        return PartResult(profile.name, rows, rnd, rlim, predicted)


def check(profiles, spec: Spec, cutoff_upr: float | None = None, predict: bool = True) -> list[PartResult]:
    """Accept or reject measured parts against a spec.

    Parameters
    ----------
    profiles : iterable of Profile or path
        Measured profiles (``allocator.shopfloor.profiles.Profile``) or their files (CSV or instrument text).
    spec : Spec
    cutoff_upr : float, optional
        ISO 16610-21 Gaussian filter cut-off [UPR] (default: no filter).
    predict : bool
        Also predict each part's vibration with the surrogate (the allocation's combination rule).

    Returns
    -------
    list of PartResult, one per profile.
    """
    from .profiles import read_profile

    if not isinstance(spec, Spec):
        raise InvalidInputError("spec", type(spec).__name__, "must be an allocator.Spec (Spec.load(path))")
    parts = [p if isinstance(p, Profile) else read_profile(p) for p in profiles]
    checker = SpecChecker(spec, cutoff_upr, predict=predict)
    return [checker.check(p) for p in parts]


def summarise(results: list[PartResult]) -> dict:
    """Yield and the orders that reject parts most often."""
    n = len(results)
    passed = sum(r.passed for r in results)
    rejecting = Counter(k for r in results for k in r.failing_orders)
    roundness_fails = sum(any(x["order"] == "roundness" and x["status"] == "FAIL" for x in r.rows) for r in results)
    return {"parts": n, "passed": passed, "failed": n - passed, "yield": passed / n if n else None,
            "rejecting_orders": [{"order": k, "parts": c} for k, c in rejecting.most_common()],
            "roundness_failures": roundness_fails}


def results_csv(results: list[PartResult]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=RESULT_COLUMNS, lineterminator="\n")
    w.writeheader()
    for r in results:
        for row in r.rows:
            w.writerow({**row, "measured_um": f"{row['measured_um']:.6g}", "allowed_um": f"{row['allowed_um']:.6g}",
                        "margin_um": f"{row['margin_um']:.6g}"})
    return buf.getvalue()
