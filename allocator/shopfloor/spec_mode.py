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
from .profiles import (FILTER_NAMES, FILTERS, RESOLVE_VARIANCE, STANDARD_CUTOFFS_UPR, Profile, harmonic_amplitudes,
                       minimum_cutoff_upr, peak_to_valley, transmission)
from .results import SHOWN_SHARE, PartResult, plausible, reason_in_words, top_order, unresolved_orders

FILTER_PASS = 0.9
"""A filter cut-off must pass every order of the spec at least at this fraction of its amplitude to measure it."""
ISO_CUTOFFS = STANDARD_CUTOFFS_UPR + (5000, 15000, 50000, 150000, 500000)


def cutoff_refusal(table, cutoff_upr: float, filter_kind: str, partial_orders: bool,
                   mode: str = "spec") -> list[int]:
    """The spec's orders the filter does not measure (passed at less than :data:`FILTER_PASS`): refused naming
    them and the cut-off they need, unless ``partial_orders`` (spec mode: the part is then judged on the orders
    measured, the others reported unmeasured)."""
    if cutoff_upr is None:
        return []
    t = transmission(table.order_numbers, cutoff_upr, filter_kind)
    lost = [int(k) for k, x in zip(table.order_numbers, t) if x < FILTER_PASS]
    if not lost:
        return []
    top = max(lost)
    least = minimum_cutoff_upr(top, filter_kind, FILTER_PASS)
    series = next(c for c in ISO_CUTOFFS if c >= least)
    passed = float(transmission([top], cutoff_upr, filter_kind)[0])
    what = (f"a {FILTER_NAMES[filter_kind]} filter at {cutoff_upr:g} UPR passes the spec's orders {_ranges(lost)} "
            f"at less than {100 * FILTER_PASS:.0f} % of their amplitude (order {top} at {100 * passed:.0f} %), so it "
            f"cannot show them within their limits; orders {_ranges(lost)} need at least {math.ceil(least)} UPR "
            f"(the standard series: {series})")
    if mode == "function":
        raise InvalidInputError("cutoff_upr", cutoff_upr, what + ": acceptance by function predicts the part from "
                                "every order it has, so it needs them all (or judge it by spec with partial "
                                "orders, --partial-orders)")
    if not partial_orders:
        raise InvalidInputError("cutoff_upr", cutoff_upr, what + "; or give partial orders (--partial-orders) to "
                                "judge parts on the orders it measures (the others reported unmeasured)")
    return lost


def _ranges(orders) -> str:
    """2, 3, 4, 7, 9 -> '2-4, 7, 9'."""
    out, run = [], [orders[0]]
    for k in orders[1:]:
        if k == run[-1] + 1:
            run.append(k)
            continue
        out.append(f"{run[0]}-{run[-1]}" if len(run) > 1 else f"{run[0]}")
        run = [k]
    out.append(f"{run[0]}-{run[-1]}" if len(run) > 1 else f"{run[0]}")
    return ", ".join(out)


class SpecChecker:
    """Checks profiles against one spec (builds the vibration evaluator once)."""

    mode = "spec"

    def __init__(self, spec: Spec, cutoff_upr: float | None = None, predict: bool = True,
                 uncertainty_um: float = 0.0, part: str = "outer", filter_kind: str = "gaussian",
                 partial_orders: bool = False):
        table = spec.part(part)  # a whole-bearing spec: the table of the part measured
        if cutoff_upr is not None and not (isinstance(cutoff_upr, (int, float)) and 0 < cutoff_upr < 1e6):
            raise InvalidInputError("cutoff_upr", cutoff_upr, "must be a positive number of UPR")
        if filter_kind not in FILTERS:
            raise InvalidInputError("filter", filter_kind, f"must be one of {', '.join(FILTERS)}")
        self.filter_kind = filter_kind
        self.unmeasured = cutoff_refusal(table, cutoff_upr, filter_kind, partial_orders, self.mode)
        if not (isinstance(uncertainty_um, (int, float)) and np.isfinite(uncertainty_um) and uncertainty_um >= 0):
            raise InvalidInputError("uncertainty_um", uncertainty_um, "must be a finite number >= 0 [um]")
        if uncertainty_um >= float(np.min(table.amplitudes_um)):
            raise InvalidInputError("uncertainty_um", uncertainty_um,
                                    f"must be below the tightest allowed amplitude {np.min(table.amplitudes_um):.4g} "
                                    "um, or no part can be accepted")
        self.uncertainty = float(uncertainty_um)
        self.largest_order_limit = float(table.amplitudes_um[int(np.argmax(table.order_numbers))])
        self.high_limits = spec.high_order_amplitudes_um(part)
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
        allowed = self.spec.allowed_amplitudes_um()
        base = np.array([allowed[c] for c in problem.columns])  # a rig's high orders at their limits (own rows)
        mine = np.array([i for i, (p, _) in enumerate(problem.columns) if p == self.part and i < problem.low_count])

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
        rnd = peak_to_valley(profile, self.cutoff, filter_kind=self.filter_kind)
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
        t_all = transmission(k_all, self.cutoff, self.filter_kind)
        rows = []
        for k in range(2, len(amps_all) + 1):
            t = float(t_all[k - 1])
            raw = t < FILTER_PASS and t > 1e-250
            m = float(amps_all[k - 1]) / (t if raw else 1.0)
            own = self.high_limits.get(k)
            allowed = a_out if own is None else own
            if k in listed or m < SHOWN_SHARE * allowed:
                continue
            where = "beyond" if k > hi else "outside"
            reason = f"order {where} the spec's orders ({lo}-{hi}): held to the largest-order limit"
            if own is not None:
                reason = "high order for the test rig's bands: held to its own limit (spec.json test_rig)"
            if raw:
                reason += f", unfiltered (the filter passes it at {100 * t:.0f} %)"
            rows.append({"part": profile.name, "order": k, "measured_um": m, "predicted_um": None,
                         "allowed_um": allowed, "margin_um": allowed - u - m,
                         "status": "PASS" if m <= allowed - u else "FAIL", "reason": reason})
        return rows

    def check(self, profile: Profile) -> PartResult:
        """The verdict on one profile (spec mode): every order it resolves is checked, those outside the spec's
        orders against the spec's largest-order limit, each limit shrunk by the measurement uncertainty. An order
        the sampling does not resolve (a partial arc: :func:`resolved_orders`) is unchecked, and the part is not
        accepted on it."""
        top, unchecked = self.screen(profile)
        if unchecked is not None:
            return unchecked
        amps_all = harmonic_amplitudes(profile, top, self.cutoff, self.filter_kind)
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
                          cutoff_upr=self.cutoff, coverage_deg=profile.coverage_deg, filter_kind=self.filter_kind)

    def _check_amplitudes(self, profile: Profile, amps_all: np.ndarray) -> PartResult:
        measured = amps_all[np.array(self.orders) - 1]
        u = self.uncertainty
        rows = []
        lost = set(self.unmeasured)
        for k, m, a, why in zip(self.orders, measured, self.allowed, self.reasons):
            if k in lost:  # --partial-orders: judged on what the filter measures, this order reported unmeasured
                t = float(transmission([k], self.cutoff, self.filter_kind)[0])
                rows.append({"part": profile.name, "order": k, "measured_um": None, "predicted_um": None,
                             "allowed_um": float(a), "margin_um": None, "status": "UNMEASURED",
                             "reason": f"not measured: the filter at {self.cutoff:g} UPR passes it at "
                                       f"{100 * t:.0f} % (--partial-orders)"})
                continue
            status = "PASS" if m <= a - u else "FAIL"
            rows.append({"part": profile.name, "order": k, "measured_um": float(m), "predicted_um": None,
                         "allowed_um": float(a), "margin_um": float(a - u - m), "status": status, "reason": why})
        rows += self._outside_rows(profile, amps_all)
        rnd, row = self._roundness_row(profile)
        rows.append(row)
        # (no prediction from orders the filter did not measure: it would be a number for what was not read)
        predicted = self._evaluate(measured) if self._evaluate and not lost else {}
        return PartResult(profile.name, rows, rnd, row["allowed_um"], predicted, uncertainty_um=u,
                          cutoff_upr=self.cutoff, coverage_deg=profile.coverage_deg, filter_kind=self.filter_kind,
                          unmeasured_orders=list(self.unmeasured))



