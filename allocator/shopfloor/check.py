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


BEYOND_LIMIT_MAX_ORDER = 500
"""Highest order read beyond the spec's orders on a uniformly sampled profile (least squares: 150)."""
SHOWN_SHARE = 0.1
"""Orders outside the spec's list get a row of their own from this share of the limit they are checked against."""
TOO_LARGE_UM = 100.0
TOO_SMALL_UM = 1e-4
"""Peak-to-valley deviations outside [TOO_SMALL_UM, TOO_LARGE_UM] um are refused as a unit mistake."""


@dataclass
class PartResult:
    """The verdict on one part: rows per order (and roundness), the predicted vibration and what was not checked.

    ``mode`` is ``spec`` (every order against its allowed amplitude); ``unchecked_orders`` lists the orders above
    the noise that no requirement could be checked on (empty for an accepted part).
    """

    part: str
    rows: list[dict]
    roundness_um: float
    roundness_limit_um: float
    predicted: dict = field(default_factory=dict)
    mode: str = "spec"
    unchecked_orders: list = field(default_factory=list)
    uncertainty_um: float = 0.0
    cutoff_upr: float | None = None
    coverage_deg: float = 360.0

    @property
    def passed(self) -> bool:
        return all(r["status"] == "PASS" for r in self.rows) and not self.unchecked_orders

    @property
    def accepted(self) -> bool:
        """The part is accepted (same as :attr:`passed`)."""
        return self.passed

    def to_document(self) -> dict:
        """The JSON record of ``wavetol check --json``."""
        return {"part": self.part, "mode": self.mode, "accepted": self.accepted, "passed": self.passed,
                "rows": self.rows, "predicted": self.predicted, "unchecked_orders": list(self.unchecked_orders),
                "uncertainty_um": self.uncertainty_um, "cutoff_upr": self.cutoff_upr,
                "coverage_deg": self.coverage_deg}

    @property
    def failing_orders(self) -> list[int]:
        return [r["order"] for r in self.rows if r["status"] == "FAIL" and isinstance(r["order"], int)]


class SpecChecker:
    """Checks profiles against one spec (builds the vibration evaluator once)."""

    def __init__(self, spec: Spec, cutoff_upr: float | None = None, predict: bool = True,
                 uncertainty_um: float = 0.0):
        if cutoff_upr is not None and not cutoff_upr > 0:
            raise InvalidInputError("cutoff_upr", cutoff_upr, "must be a positive number of UPR")
        if not (isinstance(uncertainty_um, (int, float)) and np.isfinite(uncertainty_um) and uncertainty_um >= 0):
            raise InvalidInputError("uncertainty_um", uncertainty_um, "must be a finite number >= 0 [um]")
        if uncertainty_um >= float(np.min(spec.amplitudes_um)):
            raise InvalidInputError("uncertainty_um", uncertainty_um,
                                    f"must be below the tightest allowed amplitude {np.min(spec.amplitudes_um):.4g} "
                                    "um, or no part can be accepted")
        self.uncertainty = float(uncertainty_um)
        self.largest_order_limit = float(spec.amplitudes_um[int(np.argmax(spec.order_numbers))])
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

    def _plausible(self, profile: Profile) -> None:
        ptp = float(np.ptp(profile.deviation_um)) if len(profile.deviation_um) else 0.0
        if ptp > TOO_LARGE_UM:
            raise InvalidInputError(profile.name, f"deviations spanning {ptp:.4g} um",
                                    f"are far above a spec of {np.min(self.allowed):.4g}-{np.max(self.allowed):.4g} "
                                    "um per order: a profile written in nm? give units = 'nm'")
        if ptp < TOO_SMALL_UM:
            raise InvalidInputError(profile.name, f"deviations spanning {ptp:.3g} um",
                                    "are far below any instrument's resolution: a profile written in mm? give "
                                    "units = 'mm'")

    def check(self, profile: Profile) -> PartResult:
        """The verdict on one profile (spec mode): every order it resolves is checked, those outside the spec's
        orders against the spec's largest-order limit, each limit shrunk by the measurement uncertainty."""
        self._plausible(profile)
        n = len(profile.angle_deg)
        top = min((n - 1) // 2, BEYOND_LIMIT_MAX_ORDER if profile.uniform else 150)
        amps_all = harmonic_amplitudes(profile, max(self.max_order, top), self.cutoff)
        measured = amps_all[np.array(self.orders) - 1]
        u = self.uncertainty
        rows = []
        for k, m, a, why in zip(self.orders, measured, self.allowed, self.reasons):
            status = "PASS" if m <= a - u else "FAIL"
            rows.append({"part": profile.name, "order": k, "measured_um": float(m), "allowed_um": float(a),
                         "margin_um": float(a - u - m), "status": status, "reason": why})
        listed = set(self.orders)
        a_out = self.largest_order_limit
        lo, hi = min(self.orders), max(self.orders)
        for k in range(2, len(amps_all) + 1):
            m = float(amps_all[k - 1])
            if k in listed or m < SHOWN_SHARE * a_out:
                continue
            where = "beyond" if k > hi else "outside"
            rows.append({"part": profile.name, "order": k, "measured_um": m, "allowed_um": a_out,
                         "margin_um": a_out - u - m, "status": "PASS" if m <= a_out - u else "FAIL",
                         "reason": f"order {where} the spec's orders ({lo}-{hi}): held to the largest-order limit"})
        rnd = peak_to_valley(profile, self.cutoff)
        rlim = self.spec.roundness_tolerance_um
        rows.append({"part": profile.name, "order": "roundness", "measured_um": rnd, "allowed_um": rlim,
                     "margin_um": rlim - u - rnd, "status": "PASS" if rnd <= rlim - u else "FAIL",
                     "reason": "FGC1 roundness tolerance (peak-to-valley about the least-squares centre)"})
        predicted = self._evaluate(measured) if self._evaluate else {}
        return PartResult(profile.name, rows, rnd, rlim, predicted, uncertainty_um=u, cutoff_upr=self.cutoff,
                          coverage_deg=profile.coverage_deg)


def check(profiles, spec: Spec, cutoff_upr: float | None = None, predict: bool = True,
          uncertainty_um: float = 0.0) -> list[PartResult]:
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
    uncertainty_um : float
        Measurement uncertainty U [um] (ISO 14253-1): a part is accepted only when every measured amplitude is
        at least U inside its limit; rejection widens by the same U.

    Returns
    -------
    list of PartResult, one per profile.
    """
    from .profiles import read_profile

    if not isinstance(spec, Spec):
        raise InvalidInputError("spec", type(spec).__name__, "must be an allocator.Spec (Spec.load(path))")
    parts = [p if isinstance(p, Profile) else read_profile(p) for p in profiles]
    checker = SpecChecker(spec, cutoff_upr, predict=predict, uncertainty_um=uncertainty_um)
    return [checker.check(p) for p in parts]


def summarise(results: list[PartResult]) -> dict:
    """Yield and the orders that reject parts most often."""
    n = len(results)
    passed = sum(r.passed for r in results)
    accepted = passed
    rejecting = Counter(k for r in results for k in r.failing_orders)
    roundness_fails = sum(any(x["order"] == "roundness" and x["status"] == "FAIL" for x in r.rows) for r in results)
    return {"parts": n, "passed": passed, "failed": n - passed, "accepted": accepted, "rejected": n - accepted,
            "yield": passed / n if n else None,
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
