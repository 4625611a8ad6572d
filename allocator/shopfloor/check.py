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

from pathlib import Path

import numpy as np

from surrogate.errors import FileInputError, InvalidInputError

from ..settings import part_possessive
from ..spec import Spec, as_spec
from .profiles import Profile, harmonic_coefficients, read_profile
from .results import MODES, PartResult
from .spec_mode import SpecChecker


class FunctionModeChecker(SpecChecker):
    """Accepts a part when it works: the bearing it makes with conforming mates meets every requirement of the
    spec over the operating range, predicted with the part's measured phases wherever its lines are known in its
    own frame, and the worst case over what is not measured (:class:`allocator.shopfloor.function.
    FunctionChecker`); and its roundness and deepest loss of approach meet the spec's roundness and contact
    limits."""

    def __init__(self, spec: Spec, cutoff_upr: float | None = None, uncertainty_um: float = 0.0, model=None,
                 progress=None, part: str = "outer", filter_kind: str = "gaussian"):
        super().__init__(spec, cutoff_upr, predict=False, uncertainty_um=uncertainty_um, part=part,
                         filter_kind=filter_kind)
        from .function import FunctionChecker  # lazy: the simulator it imports is most of a spec-mode check's start

        # a shaft that tilts: the part judged at both bearings (its phasors per bearing), the worse one counting
        where = (0, 1) if spec.settings.shaft is not None and model is None else (getattr(model, "location", -1),)
        self.functions = [FunctionChecker(spec, part, model=model, uncertainty_um=self.uncertainty,
                                          progress=progress, location=b) for b in where]
        self.function = self.functions[0]

    mode = "function"

    def check(self, profile: Profile) -> PartResult:
        if not profile.phases_known and self.function.model is not None:
            raise FileInputError(profile.name, "is a harmonic table without phases, and acceptance by function "
                                 "predicts a ring with its phases: add the phase_deg column, or check it by spec "
                                 "(--accept spec)")
        top, unchecked = self.screen(profile)
        if unchecked is not None:
            return unchecked
        coef = harmonic_coefficients(profile, top, self.cutoff, self.filter_kind)
        return self.check_coefficients(profile, coef)

    def check_coefficients(self, profile: Profile, coef: np.ndarray) -> PartResult:
        """The verdict from the harmonics c_k [um] (k = 1.., index k - 1) of a profile already read."""
        from .function import worse_of

        f = worse_of([fc.evaluate(coef) for fc in self.functions])
        guard = self.function.guard
        measured = f["phases"] == "measured"
        mates = f["mates"]
        rows = []

        def row(label, entry, reason):
            unit = next(k[len("value_"):] for k in entry if k.startswith("value_"))
            value, allowed = entry[f"value_{unit}"], entry[f"allowed_{unit}"]
            rows.append({"part": profile.name, "order": label, "measured_um": None, "predicted_um": float(value),
                         "allowed_um": float(allowed), "margin_um": float(allowed - value),
                         "status": "PASS" if entry["passed"] else "FAIL", "reason": reason})

        how = ("predicted from the measured harmonics and phases" if measured else
               "the measured amplitudes + U at their worst phases")
        if mates:
            how += (f"; the {', '.join(mates)} at their allowed amplitudes, worst phases, and the lines the parts "
                    "make together")
        how += f"; {100 * guard:g} % guard band on the total"
        if mates:
            how += f", {100 * self.function.product_guard:g} % on the lines the parts make together"

        def why(entry, what):
            tops = ", ".join(str(k) for k in entry["top_orders"])
            return (f"{what}, worst at {entry['speed_rpm']:.0f} rpm ({how})"
                    + (f"; largest contributions: orders {tops}" if tops else ""))

        for k, a, hi in f["beyond_model"]:
            rows.append({"part": profile.name, "order": k, "measured_um": a, "predicted_um": None,
                         "allowed_um": hi, "margin_um": hi - a, "status": "FAIL",
                         "reason": f"beyond the model: the {part_possessive(self.part)} surrogate is trained up to "
                                   f"{hi:.4g} um on order {k}; a part this wavy cannot be judged by function"})
        for key, label, what in (("radial", "radial_rms", "radial vibration RMS [um]"),
                                 ("axial", "axial_rms", "axial vibration RMS [um]"),
                                 ("radial_velocity", "radial_velocity_rms", "radial velocity RMS [mm/s]"),
                                 ("axial_velocity", "axial_velocity_rms", "axial velocity RMS [mm/s]")):
            if key in f:
                row(label, f[key], why(f[key], what))
        for c in f["coupling"]:
            row(f"coupling {c['label']} {c['direction']}", c,
                why(c, f"line {c['label']} inside the band of {c['band']}, {c['direction']} [um]"))
        row("contact", f["contact"], f["contact"]["meaning"])
        for band in f.get("test_rig", ()):
            tops = ", ".join(str(k) for k in band["top_orders"])
            what = "RMS velocity [um/s]" if band["quantity"] == "velocity" else "RMS acceleration [um/s^2; limit " \
                f"{band['key']} in dB re 1 um/s^2]"
            hz = band["lines_hz"]
            span = f"{len(hz)} lines at {hz[0]:.0f}-{hz[-1]:.0f} Hz" if hz else "no line"
            reason = (f"the {band['band']} band's {what} on the test rig ({span}; the measured amplitudes + U"
                      + (" with the other parts at their allowed amplitudes" if f.get("mates") else "")
                      + ", each line's orders in step: the worst mounting angle)"
                      + (f"; largest contributions: orders {tops}" if tops else ""))
            if band["unresolved_from"] is not None:
                reason = (f"not judged: the profile resolves orders below {band['unresolved_from']}, which the "
                          f"{band['band']} band needs (sample the profile more finely)")
            row(f"rig {band['band']} band" + (" acceleration" if band["quantity"] == "acceleration" else ""),
                band, reason)
        if not measured:  # orders past the spec's: never budgeted, held as in spec mode
            rows += self._outside_rows(profile, np.abs(coef))
        rnd, rrow = self._roundness_row(profile)
        rows.append(rrow)
        doc = {k: v for k, v in f.items() if k not in ("unchecked_orders", "beyond_model")}
        doc["part"] = self.part
        doc["verdict_by"] = "function"
        failing = [r for r in rows if r["status"] != "PASS"]
        vibration = ("radial_rms", "axial_rms", "radial_velocity_rms", "axial_velocity_rms")
        if failing and all(r["order"] in vibration or str(r["order"]).startswith("coupling ") for r in failing) \
                and not f["unchecked_orders"] and not f["beyond_model"]:
            # held only by the vibration it is predicted to make (with its guard): within its table it is the
            # spec's own part
            table = self._check_amplitudes(profile, np.abs(coef))
            if table.accepted:  # within its table: what the allocation budgeted and verification simulated
                doc["verdict_by"] = "table"
                for r in table.rows:
                    r["reason"] = f"within its table (accepted as in spec mode; the prediction with its guard " \
                                  f"is in 'function'): {r['reason']}"
                return PartResult(profile.name, table.rows, table.roundness_um, table.roundness_limit_um, {},
                                  mode="function", uncertainty_um=self.uncertainty, cutoff_upr=self.cutoff,
                                  coverage_deg=profile.coverage_deg, function=doc, filter_kind=self.filter_kind,
                                  unmeasured_orders=list(table.unmeasured_orders))
        return PartResult(profile.name, rows, rnd, rrow["allowed_um"], {}, mode="function",
                          unchecked_orders=f["unchecked_orders"], uncertainty_um=self.uncertainty,
                          cutoff_upr=self.cutoff, coverage_deg=profile.coverage_deg, function=doc,
                          filter_kind=self.filter_kind)


def checker(spec: Spec, accept: str = "spec", cutoff_upr: float | None = None, predict: bool = True,
            uncertainty_um: float = 0.0, progress=None, part: str = "outer", filter_kind: str = "gaussian",
            partial_orders: bool = False) -> SpecChecker:
    """The checker of one acceptance mode (``spec`` or ``function``), built once for many parts; ``part``: which
    part of a whole-bearing spec the profiles are of (``outer``, ``inner`` or ``ball``): spec mode checks its
    table, function mode the bearing it makes with conforming mates (:mod:`allocator.shopfloor.function`).
    ``filter_kind`` and ``partial_orders``: see :func:`check`."""
    spec = as_spec(spec)
    if accept not in MODES:
        raise InvalidInputError("accept", accept, f"must be one of {', '.join(MODES)}")
    if partial_orders and cutoff_upr is None:
        raise InvalidInputError("partial_orders", True, "needs a filter cut-off (cutoff_upr): without a filter "
                                "every order is measured")
    if accept == "function":
        if partial_orders:
            raise InvalidInputError("partial_orders", True, "is for acceptance by spec: acceptance by function "
                                    "predicts the part from every order it has")
        return FunctionModeChecker(spec, cutoff_upr, uncertainty_um, progress=progress, part=part,
                                   filter_kind=filter_kind)
    return SpecChecker(spec, cutoff_upr, predict=predict, uncertainty_um=uncertainty_um, part=part,
                       filter_kind=filter_kind, partial_orders=partial_orders)


def check(profiles, spec: Spec, cutoff_upr: float | None = None, predict: bool = True,
          uncertainty_um: float = 0.0, accept: str = "spec", progress=None, part: str = "outer",
          filter_kind: str = "gaussian", partial_orders: bool = False) -> list[PartResult]:
    """Accept or reject measured parts against a spec.

    Parameters
    ----------
    profiles : Profile, path, or a list of them
        Measured profiles (``allocator.shopfloor.profiles.Profile``) or their files (CSV or instrument text).
    spec : Spec or path
        The spec, or its ``spec.json``.
    cutoff_upr : float, optional
        Filter cut-off [UPR] (default: no filter); the standard series is 15, 50, 150, 500, 1500. A cut-off that
        passes some of the spec's orders at less than 90 % of their amplitude does not measure them: refused,
        naming them and the cut-off they need, unless ``partial_orders``.
    filter_kind : {"gaussian", "2cr"}
        The ISO 16610-21 Gaussian filter (50 % at the cut-off) or the 2CR filter (75 % at the cut-off), both
        applied without phase shift.
    partial_orders : bool
        Spec mode with a cut-off: judge parts on the orders the filter measures, the others reported
        ``UNMEASURED`` (and in ``unmeasured_orders``); no vibration is predicted from such a profile.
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
        The part the profiles are of (its order table and roundness; the predicted vibration is of a bearing
        whose other parts sit at their allowed amplitudes, in both modes).

    Returns
    -------
    list of PartResult, one per profile.
    """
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
    chk = checker(spec, accept, cutoff_upr, predict, uncertainty_um, progress, part=part, filter_kind=filter_kind,
                  partial_orders=partial_orders)
    return [chk.check(p) for p in parts]


