"""Part acceptance: measured profiles against an order-resolved spec, in one of two modes.

``spec`` (default): per part and order, the measured amplitude C_k, the allowed one, the margin (allowed - U -
measured), PASS/FAIL and the governing reason (the constraints that bind the order in the spec); orders outside
the spec's list against its largest-order limit; the roundness of the profile against the spec's roundness
tolerance; and the vibration the surrogate predicts for this part (its measured amplitudes through the
allocation's own combination rule, worst speed of the spec). A per-order spec is a sufficient condition: a part
that meets it works, but a part that misses it may work too.

``function``: the part's own predicted vibration, with its measured phases, against every requirement of the
spec over its whole operating range (:mod:`allocator.shopfloor.function`), plus the roundness and contact
requirements. A part is accepted when it works, whatever its per-order amplitudes.
"""

from __future__ import annotations

import csv
import math
import io
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from surrogate.errors import InvalidInputError

from ..spec import Spec, as_spec
from .profiles import (ALPHA, RESOLVE_VARIANCE, Profile, gaussian_transmission, harmonic_amplitudes,
                       harmonic_coefficients, peak_to_valley, resolved_orders)

RESULT_COLUMNS = ["part", "order", "measured_um", "allowed_um", "margin_um", "status", "reason"]
MODES = ("spec", "function")


BEYOND_LIMIT_MAX_ORDER = 500
"""Highest order read beyond the spec's orders on a uniformly sampled profile (least squares: 150)."""
SHOWN_SHARE = 0.1
"""Orders outside the spec's list get a row of their own from this share of the limit they are checked against."""
TOO_LARGE_UM = 100.0
TOO_SMALL_UM = 1e-4
"""Peak-to-valley deviations outside [TOO_SMALL_UM, TOO_LARGE_UM] um are refused as a unit mistake."""


def _plausible(profile: Profile, allowed) -> None:
    """Refuse deviations that can only be a unit mistake against a spec of ``allowed`` amplitudes [um]."""
    ptp = float(np.ptp(profile.deviation_um)) if len(profile.deviation_um) else 0.0
    if ptp > TOO_LARGE_UM:
        raise InvalidInputError(profile.name, f"deviations spanning {ptp:.4g} um",
                                f"are far above a spec of {np.min(allowed):.4g}-{np.max(allowed):.4g} "
                                "um per order: a profile written in nm? give units = 'nm'")
    if ptp < TOO_SMALL_UM:
        raise InvalidInputError(profile.name, f"deviations spanning {ptp:.3g} um",
                                "are far below any instrument's resolution: a profile written in mm? give "
                                "units = 'mm'")


def _unresolved(profile: Profile, top: int) -> list[int]:
    """The orders 2..top a profile's sampling does not resolve (:func:`resolved_orders`; order 1 is centring)."""
    resolved = resolved_orders(profile, top)
    return [k for k in range(2, top + 1) if not resolved[k - 1]]


def _top_order(profile: Profile) -> int:
    """The highest order a profile's sampling resolves (capped for least squares on non-uniform angles)."""
    n = len(profile.angle_deg)
    return min((n - 1) // 2, BEYOND_LIMIT_MAX_ORDER if profile.uniform else 150)


@dataclass
class PartResult:
    """The verdict on one part: rows per order (and roundness), the predicted vibration and what was not checked.

    ``mode`` is ``spec`` (every order against its allowed amplitude) or ``function`` (the part's predicted
    vibration against every requirement: ``function`` holds one entry per requirement); ``unchecked_orders`` lists
    the orders above the noise that no requirement could be checked on (empty for an accepted part).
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
    function: dict | None = None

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
                "function": self.function, "uncertainty_um": self.uncertainty_um, "cutoff_upr": self.cutoff_upr,
                "coverage_deg": self.coverage_deg}

    @property
    def failing_orders(self) -> list[int]:
        return [r["order"] for r in self.rows if r["status"] == "FAIL" and isinstance(r["order"], int)]


REASON_WORDS = {
    "radial": "the radial vibration limit", "axial": "the axial vibration limit",
    "radial_velocity": "the radial vibration velocity limit", "axial_velocity": "the axial vibration velocity limit",
    "coupling": "resonance: its ball-pass line {lo:.0f}-{hi:.0f} Hz meets a natural frequency",
    "roundness": "its share of the roundness tolerance", "contact": "the ball contact margin (no loss of contact)",
    "process": "the process floor",
}
"""What limits an order, in words for the shop floor (the spec's binding kinds)."""


def reason_in_words(order) -> str:
    """Why an order of the spec is held where it is: "limited by the radial vibration limit and ...", prefixed
    "critical order" when FGC2 forbids it (held far below its roundness share)."""
    lo, hi = (order.line_frequencies_hz or (0.0, 0.0))[:2] if order.line_frequencies_hz else (0.0, 0.0)
    words = [REASON_WORDS.get(b, b).format(lo=lo, hi=hi) for b in order.binding] or ["no requirement binds it"]
    text = "limited by " + " and ".join(words) if order.binding else words[0]
    return f"critical order: {text}" if order.forbidden else text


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
        from ..pipeline import problem_for_spec

        problem = problem_for_spec(self.spec)
        ev = problem._evaluator_cached()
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

    def _plausible(self, profile: Profile) -> None:
        _plausible(profile, self.allowed)

    def _roundness_row(self, profile: Profile) -> tuple[float, dict]:
        rnd = peak_to_valley(profile, self.cutoff)
        rlim, u = self.table.roundness_tolerance_um, self.uncertainty
        return rnd, {"part": profile.name, "order": "roundness", "measured_um": rnd, "allowed_um": rlim,
                     "margin_um": rlim - u - rnd, "status": "PASS" if rnd <= rlim - u else "FAIL",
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
            rows.append({"part": profile.name, "order": k, "measured_um": m, "allowed_um": a_out,
                         "margin_um": a_out - u - m, "status": "PASS" if m <= a_out - u else "FAIL",
                         "reason": reason})
        return rows

    def check(self, profile: Profile) -> PartResult:
        """The verdict on one profile (spec mode): every order it resolves is checked, those outside the spec's
        orders against the spec's largest-order limit, each limit shrunk by the measurement uncertainty. An order
        the sampling does not resolve (a partial arc: :func:`resolved_orders`) is unchecked, and the part is not
        accepted on it."""
        self._plausible(profile)
        top = max(self.max_order, _top_order(profile))
        unresolved = _unresolved(profile, top)
        if unresolved:
            return self.unresolved_result(profile, unresolved)
        amps_all = harmonic_amplitudes(profile, top, self.cutoff)
        return self._check_amplitudes(profile, amps_all)

    def unresolved_result(self, profile: Profile, unresolved: list[int], mode: str | None = None) -> PartResult:
        """The verdict on a profile whose sampling does not resolve ``unresolved`` orders: not accepted, every
        requirement that depends on them unchecked (no number is stated for what was not measured)."""
        why = (f"not resolved by the {profile.coverage_deg:.1f} deg measured: its harmonic is not told apart from "
               f"the others (least-squares variance above {RESOLVE_VARIANCE:g} x a full circle's)")
        rows = [{"part": profile.name, "order": k, "measured_um": None, "allowed_um": float(a),
                 "margin_um": None, "status": "UNCHECKED", "reason": why}
                for k, a in zip(self.orders, self.allowed) if k in set(unresolved)]
        rows.append({"part": profile.name, "order": "roundness", "measured_um": None,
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
            rows.append({"part": profile.name, "order": k, "measured_um": float(m), "allowed_um": float(a),
                         "margin_um": float(a - u - m), "status": status, "reason": why})
        rows += self._outside_rows(profile, amps_all)
        rnd, row = self._roundness_row(profile)
        rows.append(row)
        predicted = self._evaluate(measured) if self._evaluate else {}
        return PartResult(profile.name, rows, rnd, row["allowed_um"], predicted, uncertainty_um=u,
                          cutoff_upr=self.cutoff, coverage_deg=profile.coverage_deg)



class FunctionModeChecker(SpecChecker):
    """Accepts a part when it works: its predicted vibration, with its measured phases, meets every requirement
    of the spec over the operating range (:class:`allocator.shopfloor.function.FunctionChecker`), and its roundness
    and deepest valley meet the spec's roundness and contact limits."""

    def __init__(self, spec: Spec, cutoff_upr: float | None = None, uncertainty_um: float = 0.0, model=None,
                 progress=None):
        super().__init__(spec, cutoff_upr, predict=False, uncertainty_um=uncertainty_um)
        from .function import FunctionChecker

        self.function = FunctionChecker(spec, model=model, uncertainty_um=self.uncertainty, progress=progress)

    mode = "function"

    def check(self, profile: Profile) -> PartResult:
        self._plausible(profile)
        top = max(self.max_order, _top_order(profile))
        unresolved = _unresolved(profile, top)
        if unresolved:
            return self.unresolved_result(profile, unresolved)
        coef = harmonic_coefficients(profile, top, self.cutoff)
        return self.check_coefficients(profile, coef)

    def check_coefficients(self, profile: Profile, coef: np.ndarray) -> PartResult:
        """The verdict from the harmonics c_k [um] (k = 1.., index k - 1) of a profile already read."""
        f = self.function.evaluate(coef)
        guard = self.function.guard
        rows = []

        def row(label, entry, reason):
            value = entry.get("value_um", entry.get("value_mm_s"))
            limit = entry.get("limit_um", entry.get("limit_mm_s"))
            allowed = limit / (1.0 + guard) if "speed_rpm" in entry and entry["speed_rpm"] is not None else limit
            rows.append({"part": profile.name, "order": label, "measured_um": float(value),
                         "allowed_um": float(allowed), "margin_um": float(allowed - value),
                         "status": "PASS" if entry["passed"] else "FAIL", "reason": reason})

        def why(entry, what):
            tops = ", ".join(str(k) for k in entry["top_orders"])
            return (f"{what}, worst at {entry['speed_rpm']:.0f} rpm (predicted from the measured harmonics and "
                    f"phases, {100 * guard:g} % guard band)" + (f"; largest contributions: orders {tops}" if tops
                                                                 else ""))

        for key, label, what in (("radial", "radial_rms", "radial vibration RMS [um]"),
                                 ("axial", "axial_rms", "axial vibration RMS [um]"),
                                 ("radial_velocity", "radial_velocity_rms", "radial velocity RMS [mm/s]"),
                                 ("axial_velocity", "axial_velocity_rms", "axial velocity RMS [mm/s]")):
            if key in f:
                row(label, f[key], why(f[key], what))
        for c in f["coupling"]:
            row(f"coupling l{c['line']} {c['direction']}", c,
                why(c, f"ball-pass line l = {c['line']} inside the band of {c['band']}, {c['direction']} [um]"))
        row("contact", f["contact"], f["contact"]["meaning"])
        rnd, rrow = self._roundness_row(profile)
        rows.append(rrow)
        doc = {k: v for k, v in f.items() if k != "unchecked_orders"}
        return PartResult(profile.name, rows, rnd, rrow["allowed_um"], {}, mode="function",
                          unchecked_orders=f["unchecked_orders"], uncertainty_um=self.uncertainty,
                          cutoff_upr=self.cutoff, coverage_deg=profile.coverage_deg, function=doc)


def checker(spec: Spec, accept: str = "spec", cutoff_upr: float | None = None, predict: bool = True,
            uncertainty_um: float = 0.0, progress=None, part: str = "outer") -> SpecChecker:
    """The checker of one acceptance mode (``spec`` or ``function``), built once for many parts; ``part``: which
    part of a whole-bearing spec the profiles are of (``outer``, ``inner`` or ``ball``): spec mode checks its
    table, function mode the bearing it makes with conforming mates (:mod:`allocator.shopfloor.whole_function`)."""
    spec = as_spec(spec)
    if accept not in MODES:
        raise InvalidInputError("accept", accept, f"must be one of {', '.join(MODES)}")
    if accept == "function":
        if len(spec.parts) > 1:  # a part of a whole bearing, with conforming mates (amplitudes, worst phases)
            from .whole_function import WholeBearingFunctionChecker

            return WholeBearingFunctionChecker(spec, part, cutoff_upr, uncertainty_um)
        spec.part(part)  # a spec of the outer race alone judges outer rings only, by name
        return FunctionModeChecker(spec, cutoff_upr, uncertainty_um, progress=progress)
    return SpecChecker(spec, cutoff_upr, predict=predict, uncertainty_um=uncertainty_um, part=part)


def check(profiles, spec: Spec, cutoff_upr: float | None = None, predict: bool = True,
          uncertainty_um: float = 0.0, accept: str = "spec", progress=None, part: str = "outer") -> list[PartResult]:
    """Accept or reject measured parts against a spec.

    Parameters
    ----------
    profiles : Profile, path, or a list of them
        Measured profiles (``allocator.shopfloor.profiles.Profile``) or their files (CSV or instrument text).
    spec : Spec or path
        The spec, or its ``spec.json``.
    cutoff_upr : float, optional
        ISO 16610-21 Gaussian filter cut-off [UPR] (default: no filter).
    predict : bool
        Spec mode: also predict each part's vibration with the surrogate (the allocation's combination rule).
    uncertainty_um : float
        Measurement uncertainty U [um] (ISO 14253-1): a part is accepted only when every measured amplitude is
        at least U inside its limit; rejection widens by the same U. Function mode: every harmonic may be U
        larger than measured, in any phase.
    accept : {"spec", "function"}
        ``spec``: every order within its allowed amplitude (a sufficient condition); ``function``: the part's
        own predicted vibration within every requirement (accepts every part that works, see the module
        docstring).
    progress : callable(n), optional
        Function mode: called with runs done while the spec's phasors are simulated (first use of a spec only).
    part : {"outer", "inner", "ball"}
        A whole-bearing spec: the part the profiles are of (its order table and roundness; the predicted
        vibration is of a bearing whose other parts sit at their allowed amplitudes). Spec mode only.

    Returns
    -------
    list of PartResult, one per profile.
    """
    from .profiles import read_profile

    spec = as_spec(spec)
    if isinstance(profiles, (str, Path, Profile)):  # one part (a string is a path, never its characters)
        profiles = [profiles]
    try:
        profiles = list(profiles)
    except TypeError:
        raise InvalidInputError("profiles", type(profiles).__name__, "must be a Profile, a path or a list of "
                                "them") from None
    for p in profiles:
        if not isinstance(p, (str, Path, Profile)):
            raise InvalidInputError("profiles", type(p).__name__, "each must be a Profile or a path")
    parts = [p if isinstance(p, Profile) else read_profile(p) for p in profiles]
    chk = checker(spec, accept, cutoff_upr, predict, uncertainty_um, progress, part=part)
    return [chk.check(p) for p in parts]


def summarise(results: list[PartResult], works=None) -> dict:
    """Yield and the orders that reject parts most often; with ``works`` (one bool per part: the truth, e.g. by
    full simulation) also the false accepts (accepted, does not work) and false rejects (rejected, works)."""
    n = len(results)
    passed = sum(r.passed for r in results)
    accepted = passed
    rejecting = Counter(k for r in results for k in r.failing_orders)
    roundness_fails = sum(any(x["order"] == "roundness" and x["status"] == "FAIL" for x in r.rows) for r in results)
    out = {"parts": n, "passed": passed, "failed": n - passed, "accepted": accepted, "rejected": n - accepted,
           "yield": passed / n if n else None,
           "rejecting_orders": [{"order": k, "parts": c} for k, c in rejecting.most_common()],
           "roundness_failures": roundness_fails,
           "rejecting_requirements": [{"requirement": k, "parts": c} for k, c in Counter(
               x["order"] for r in results for x in r.rows
               if x["status"] == "FAIL" and not isinstance(x["order"], int)).most_common()],
           "mode": results[0].mode if results else None}
    if works is not None:
        works = [bool(w) for w in works]
        if len(works) != n:
            raise InvalidInputError("works", len(works), f"needs one truth per part ({n})")
        out["false_accepts"] = sum(r.accepted and not w for r, w in zip(results, works))
        out["false_rejects"] = sum(w and not r.accepted for r, w in zip(results, works))
        out["working_parts"] = sum(works)
    return out


def results_csv(results: list[PartResult]) -> str:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=RESULT_COLUMNS, lineterminator="\n")
    w.writeheader()
    for r in results:
        for row in r.rows:
            w.writerow({**row, "part": text_cell(row["part"]), "reason": text_cell(row["reason"]),
                        "measured_um": _cell(row["measured_um"]), "allowed_um": _cell(row["allowed_um"]),
                        "margin_um": _cell(row["margin_um"])})
    return buf.getvalue()


def _cell(value) -> str:
    """A number cell: empty for a value not measured (never ``nan``)."""
    return "" if value is None else f"{value:.6g}"


FORMULA_STARTS = ("=", "+", "-", "@", "\t", "\r")


def text_cell(value):
    """A text cell a spreadsheet will not run as a formula (a part file named ``=HYPERLINK(...).csv``): a leading
    ``'`` before =, +, -, @, tab or CR (the OWASP rule); numbers are written by the caller, unchanged."""
    text = "" if value is None else str(value)
    return "'" + text if text.startswith(FORMULA_STARTS) else text
