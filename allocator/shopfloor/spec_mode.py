"""Acceptance by spec: per part and order the measured amplitude against the allowed one (a sufficient condition:
a part that meets it works, one that misses it may work too), the orders outside the spec's list against its
largest-order limit, the roundness, and optionally the vibration the surrogate predicts for the part."""

from __future__ import annotations

import math

import numpy as np

from surrogate.errors import InvalidInputError

from ..allocation.solvers import evaluator_of
from ..allocation.surrogates import problem_for_spec
from ..spec import Spec
from .profiles import ALPHA, RESOLVE_VARIANCE, Profile, gaussian_transmission, harmonic_amplitudes, peak_to_valley
from .results import SHOWN_SHARE, PartResult, plausible, reason_in_words, top_order, unresolved_orders

FILTER_PASS = 0.9
"""A filter cut-off must pass every order of the spec at least at this fraction of its amplitude."""
ISO_CUTOFFS = (15, 50, 150, 500, 1500, 5000, 15000, 50000, 150000, 500000)


def minimum_cutoff_upr(top_order: int) -> float:
    """The lowest Gaussian cut-off [UPR] that passes ``top_order`` at FILTER_PASS: alpha k / sqrt(-ln(p) / pi)."""
    return ALPHA * top_order / math.sqrt(-math.log(FILTER_PASS) / math.pi)


class SpecChecker:
    """Checks profiles against one spec (builds the vibration evaluator once)."""

    mode = "spec"

    def __init__(self, spec: Spec, cutoff_upr: float | None = None, predict: bool = True,
                 uncertainty_um: float = 0.0, part: str = "outer"):
        table = spec.part(part)  # a whole-bearing spec: the table of the part measured
        if cutoff_upr is not None and not (isinstance(cutoff_upr, (int, float)) and 0 < cutoff_upr < 1e6):
            raise InvalidInputError("cutoff_upr", cutoff_upr, "must be a positive number of UPR")
        if cutoff_upr is not None:
            top = max(table.order_numbers)
            passed = float(gaussian_transmission([top], cutoff_upr)[0])
            least = minimum_cutoff_upr(top)
            if passed < FILTER_PASS:
                raise InvalidInputError("cutoff_upr", cutoff_upr,
                                        f"would pass the spec's order {top} at {100 * passed:.0f} % of its amplitude "
                                        f"and so accept parts above its limit; use at least {math.ceil(least)} UPR (the "
                                        f"ISO 16610-21 series: {next(c for c in ISO_CUTOFFS if c >= least)})")
        if not (isinstance(uncertainty_um, (int, float)) and np.isfinite(uncertainty_um) and uncertainty_um >= 0):
            raise InvalidInputError("uncertainty_um", uncertainty_um, "must be a finite number >= 0 [um]")
        if uncertainty_um >= float(np.min(table.amplitudes_um)):
            raise InvalidInputError("uncertainty_um", uncertainty_um,
                                    f"must be below the tightest allowed amplitude {np.min(table.amplitudes_um):.4g} "
                                    "um, or no part can be accepted")
        self.uncertainty = float(uncertainty_um)
        self.largest_order_limit = float(table.amplitudes_um[int(np.argmax(table.order_numbers))])
        self.spec = spec
        self.part = part
        self.table = table
        self.cutoff = cutoff_upr
        self.orders = table.order_numbers
        self.allowed = table.amplitudes_um
        self.reasons = [reason_in_words(o) for o in table.orders]
        self.max_order = max(self.orders)
        self._evaluate = self._evaluator() if predict else None

    def _evaluator(self):
        problem = problem_for_spec(self.spec, build=False)
        ev = evaluator_of(problem)
        limits = problem.physical_values(problem.upper_bounds())
        lower = 1e-6
        # a whole-bearing spec: the part measured in a bearing whose other parts sit at their allowed amplitudes
        allowed = {(p, o.order): o.max_amplitude_um for p, t in self.spec.parts.items() for o in t.orders}
        base = np.array([allowed[c] for c in problem.columns])
        mine = np.array([i for i, (p, _) in enumerate(problem.columns) if p == self.part])

        def evaluate(amps):
            full = base.copy()
            full[mine] = amps
            phys = problem.physical_values(np.array(ev(np.maximum(full, lower))[0]).ravel())
            worst = problem.worst_per_kind(phys, limits)
            return {f"{kind}_rms_um": {"value": float(phys[worst[kind][0]]),
                                       "speed_rpm": float(problem.constraints[worst[kind][0]].speed_rpm),
                                       "limit": float(limits[worst[kind][0]])}
                    for kind in ("radial", "axial") if kind in worst}

        return evaluate

    def plausible(self, profile: Profile) -> None:
        plausible(profile, self.allowed)

    def _roundness_row(self, profile: Profile) -> tuple[float, dict]:
        rnd = peak_to_valley(profile, self.cutoff)
        rlim, u = self.table.roundness_tolerance_um, self.uncertainty
        return rnd, {"part": profile.name, "order": "roundness", "measured_um": rnd, "predicted_um": None,
                     "allowed_um": rlim, "margin_um": rlim - u - rnd, "status": "PASS" if rnd <= rlim - u else "FAIL",
                     "reason": "FGC1 roundness tolerance (peak-to-valley about the least-squares centre)"}

    def _outside_rows(self, profile: Profile, amps_all: np.ndarray) -> list[dict]:
        """Rows of the orders a profile resolves outside the spec's list (from ``SHOWN_SHARE`` of the limit),
        each held to the spec's largest-order limit shrunk by the uncertainty. An order the filter passes at less
        than ``FILTER_PASS`` is held on its unfiltered amplitude (the filtered ``amps_all`` divided by the
        transmission): a cut-off just above the spec's orders (88 UPR) passed a part with order 100 at twice the
        largest-order limit, read at 41 % of it."""
        listed, u = set(self.orders), self.uncertainty
        a_out = self.largest_order_limit
        lo, hi = min(self.orders), max(self.orders)
        k_all = np.arange(1, len(amps_all) + 1)
        t_all = gaussian_transmission(k_all, self.cutoff) if self.cutoff is not None else np.ones(len(k_all))
        rows = []
        for k in range(2, len(amps_all) + 1):
            t = float(t_all[k - 1])
            raw = t < FILTER_PASS and t > 1e-250
            m = float(amps_all[k - 1]) / (t if raw else 1.0)
            if k in listed or m < SHOWN_SHARE * a_out:
                continue
            where = "beyond" if k > hi else "outside"
            reason = f"order {where} the spec's orders ({lo}-{hi}): held to the largest-order limit"
            if raw:
                reason += f", unfiltered (the filter passes it at {100 * t:.0f} %)"
            rows.append({"part": profile.name, "order": k, "measured_um": m, "predicted_um": None, "allowed_um": a_out,
                         "margin_um": a_out - u - m, "status": "PASS" if m <= a_out - u else "FAIL",
                         "reason": reason})
        return rows

    def check(self, profile: Profile) -> PartResult:
        """The verdict on one profile (spec mode): every order it resolves is checked, those outside the spec's
        orders against the spec's largest-order limit, each limit shrunk by the measurement uncertainty. An order
        the sampling does not resolve (a partial arc: :func:`resolved_orders`) is unchecked, and the part is not
        accepted on it."""
        top, unchecked = self.screen(profile)
        if unchecked is not None:
            return unchecked
        amps_all = harmonic_amplitudes(profile, top, self.cutoff)
        return self._check_amplitudes(profile, amps_all)

    def screen(self, profile: Profile, mode: str | None = None) -> tuple[int, PartResult | None]:
        """What every mode checks first: plausible units, then (the highest order to read, None), or (that order,
        the verdict ``mode`` gives a profile whose sampling leaves orders unresolved: not accepted on them)."""
        self.plausible(profile)
        top = max(self.max_order, top_order(profile))
        unresolved = unresolved_orders(profile, top)
        return top, (self.unresolved_result(profile, unresolved, mode) if unresolved else None)

    def unresolved_result(self, profile: Profile, unresolved: list[int], mode: str | None = None) -> PartResult:
        """The verdict on a profile whose sampling does not resolve ``unresolved`` orders: not accepted, every
        requirement that depends on them unchecked (no number is stated for what was not measured)."""
        why = (f"not resolved by the {profile.coverage_deg:.1f} deg measured: its harmonic is not told apart from "
               f"the others (least-squares variance above {RESOLVE_VARIANCE:g} x a full circle's)")
        rows = [{"part": profile.name, "order": k, "measured_um": None, "predicted_um": None, "allowed_um": float(a),
                 "margin_um": None, "status": "UNCHECKED", "reason": why}
                for k, a in zip(self.orders, self.allowed) if k in set(unresolved)]
        rows.append({"part": profile.name, "order": "roundness", "measured_um": None, "predicted_um": None,
                     "allowed_um": float(self.table.roundness_tolerance_um), "margin_um": None,
                     "status": "UNCHECKED", "reason": "FGC1 roundness: the arc measured does not give the whole "
                                                     "profile"})
        return PartResult(profile.name, rows, float("nan"), float(self.table.roundness_tolerance_um), {},
                          mode=mode or self.mode, unchecked_orders=list(unresolved), uncertainty_um=self.uncertainty,
                          cutoff_upr=self.cutoff, coverage_deg=profile.coverage_deg)

    def _check_amplitudes(self, profile: Profile, amps_all: np.ndarray) -> PartResult:
        measured = amps_all[np.array(self.orders) - 1]
        u = self.uncertainty
        rows = []
        for k, m, a, why in zip(self.orders, measured, self.allowed, self.reasons):
            status = "PASS" if m <= a - u else "FAIL"
            rows.append({"part": profile.name, "order": k, "measured_um": float(m), "predicted_um": None,
                         "allowed_um": float(a), "margin_um": float(a - u - m), "status": status, "reason": why})
        rows += self._outside_rows(profile, amps_all)
        rnd, row = self._roundness_row(profile)
        rows.append(row)
        predicted = self._evaluate(measured) if self._evaluate else {}
        return PartResult(profile.name, rows, rnd, row["allowed_um"], predicted, uncertainty_um=u,
                          cutoff_upr=self.cutoff, coverage_deg=profile.coverage_deg)



