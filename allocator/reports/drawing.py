"""The spec as a drawing carries it: orders grouped into UPR bands with one limit each, rounded to an
instrument's resolution, and checked again against the requirements after rounding.

Banding: forbidden orders keep rows of their own; the other orders are grouped, in order, into runs whose single
limit (the smallest allowed amplitude of the run) costs no order more than ``max_loss`` of its own allowed
amplitude. Every limit is rounded down to a multiple of ``resolution_um`` (what the roundness instrument reads),
so the drawing never allows more than the spec; it is then evaluated by the allocation's own rule (every
vibration, coupling, roundness and contact requirement at every speed of the spec) and refused, with the number,
when a limit rounds to zero or falls below the process floor the spec was allocated above.
"""

from __future__ import annotations

import csv
import io
import math
from dataclasses import dataclass

import numpy as np

from surrogate.errors import InvalidInputError

from ..allocation.solvers import evaluator_of
from ..allocation.surrogates import problem_for_spec
from ..settings import PART_WORDS
from ..spec import Spec

DRAWING_COLUMNS = ["first_order", "last_order", "max_amplitude_um", "forbidden", "reason"]


@dataclass(frozen=True)
class DrawingBand:
    """Orders first_order..last_order [UPR] held to one amplitude limit [um]."""

    first_order: int
    last_order: int
    max_amplitude_um: float
    forbidden: bool
    reason: str

    @property
    def upr(self) -> str:
        return str(self.first_order) if self.first_order == self.last_order else f"{self.first_order}-{self.last_order}"


PART_TITLES = {**PART_WORDS, "ball": "balls (every ball)"}


@dataclass(frozen=True)
class Drawing:
    """The drawing's waviness callout: bands, the rounded roundness tolerance, and the check after rounding.

    ``parts``: part -> (bands, roundness tolerance [um]), the outer race first (each part has a drawing of its
    own: the outer ring's, the inner ring's, the balls'). ``used`` holds, per kind of requirement, the largest
    share of its limit the drawing's amplitudes use (<= 1: every requirement still met), every part at its
    drawing's limits at once."""

    parts: dict
    resolution_um: float
    used: dict

    def amplitude(self, order: int, part: str = "outer") -> float:
        """The drawing's limit for one order of one part [um]."""
        for b in self.parts[part][0]:
            if b.first_order <= order <= b.last_order:
                return b.max_amplitude_um
        raise KeyError(order)

    def table(self) -> str:
        """The callout a drafter copies (one per part: each part has a drawing of its own)."""
        digits = max(0, -int(math.floor(math.log10(self.resolution_um))))
        out = []
        for part, (bands, roundness) in self.parts.items():
            head = f"waviness per UPR band (limits rounded down to {self.resolution_um:g} um)"
            out += [f"{PART_TITLES[part]}: {head}",
                    f"{'UPR':>9} {'max amplitude um':>17}  note"]
            for b in bands:
                note = f"FORBIDDEN: {b.reason}" if b.forbidden else b.reason
                out.append(f"{b.upr:>9} {b.max_amplitude_um:>17.{digits}f}  {note}")
            out.append(f"{'roundness':>9} {roundness:>17.{digits}f}  peak-to-valley (FGC1)")
        out.append("checked after rounding (every part at its limits at once): "+ ", ".join(f"{k} {100 * v:.0f} %" for k, v in self.used.items()) + " of the limits used")
        return "\n".join(out) + "\n"

    def csv(self) -> str:
        """One row per part's band and one per part for its roundness (columns ``part`` and ``DRAWING_COLUMNS``)."""
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["part"] + DRAWING_COLUMNS)
        for part, (bands, roundness) in self.parts.items():
            first = [part]
            for b in bands:
                w.writerow(first + [b.first_order, b.last_order, f"{b.max_amplitude_um:.6g}",
                                    "true" if b.forbidden else "false", b.reason])
            w.writerow(first + ["roundness", "", f"{roundness:.6g}", "false", "peak-to-valley (FGC1)"])
        return buf.getvalue()


def _round_down(x: float, resolution: float) -> float:
    return math.floor(x / resolution * (1 + 1e-12)) * resolution


def drawing(spec: Spec, resolution_um: float = 0.001, max_loss: float = 0.25, problem=None) -> Drawing:
    """Band and round a spec for the drawing, and check the result (see the module docstring).

    Parameters
    ----------
    spec : Spec
    resolution_um : float
        Instrument resolution [um]: every limit is a multiple of it, rounded down.
    max_loss : float
        Largest share of an order's allowed amplitude that banding may take from it, in [0, 1) [-].
    problem : AllocationProblem, optional
        The problem the spec was solved on (default: rebuilt from the spec).
    """
    if not (isinstance(resolution_um, (int, float)) and math.isfinite(resolution_um) and resolution_um > 0):
        raise InvalidInputError("resolution_um", resolution_um, "must be a positive number [um]")
    if not (isinstance(max_loss, (int, float)) and 0.0 <= max_loss < 1.0):
        raise InvalidInputError("max_loss", max_loss, "must lie in [0, 1)")
    tables = spec.parts
    per_part = {}
    for part, t in tables.items():
        bands = _bands(t.orders, resolution_um, max_loss)
        zero = [b for b in bands if b.max_amplitude_um <= 0]
        if zero:
            b = zero[0]
            allowed = next(o.max_amplitude_um for o in t.orders if o.order == b.first_order)
            raise InvalidInputError("resolution_um", resolution_um,
                                    f"rounds the limit of {_whose(part)}UPR {b.upr} ({allowed:.4g} um) down to "
                                    "0: give a finer instrument resolution")
        per_part[part] = (tuple(bands), _round_down(t.roundness_tolerance_um, resolution_um))
    if problem is None:
        problem = problem_for_spec(spec, build=False)
    columns = problem.columns

    def limit(part, k):
        return next(b.max_amplitude_um for b in per_part[part][0] if b.first_order <= k <= b.last_order)

    a = np.array([limit(p, k) for p, k in columns])
    below = np.flatnonzero(a < problem.lower * (1 - 1e-9))
    if below.size:
        j = int(below[0])
        raise InvalidInputError("resolution_um", resolution_um,
                                f"banding and rounding hold {_whose(columns[j][0])}order {columns[j][1]} to "
                                f"{a[j]:.4g} um, below its process floor {problem.lower[j]:.4g} um: give a finer "
                                "resolution or a smaller max_loss")
    g = np.array(evaluator_of(problem)(a)[0]).ravel()
    ubg = problem.upper_bounds(spec.settings)
    phys, lim = problem.physical_values(g), problem.physical_values(ubg)
    used = {str(kind): float(share) for kind, (_, share) in problem.worst_per_kind(phys, lim).items()}
    broken = {k: v for k, v in used.items() if v > 1 + 1e-9}
    for part, (_, roundness) in per_part.items():  # each part's own drawing: its limits within its roundness
        total = 2 * sum(a[j] for j, (p, _) in enumerate(columns) if p == part)
        if not broken and total > roundness * (1 + 1e-9) + resolution_um:
            broken = {f"{_whose(part)}roundness".strip(): total / roundness}
    if broken:
        kind, share = max(broken.items(), key=lambda kv: kv[1])
        raise InvalidInputError("resolution_um", resolution_um,
                                f"the banded, rounded limits break the {kind} requirement ({100 * share:.1f} % of it)")
    return Drawing(per_part, float(resolution_um), used)


def _whose(part: str) -> str:
    """``"inner race "`` before an order or UPR in a drawing's messages."""
    return f"{PART_WORDS[part]} "


def _bands(orders, resolution_um: float, max_loss: float) -> list[DrawingBand]:
    """One part's orders in UPR bands (see the module docstring)."""
    bands, run = [], []

    def close(run):
        if not run:
            return
        limit = _round_down(min(o.max_amplitude_um for o in run), resolution_um)
        kinds = sorted({k for o in run for k in o.binding[:1]})
        bands.append(DrawingBand(run[0].order, run[-1].order, limit, False, "held by " + ", ".join(kinds)))

    for o in orders:
        if o.forbidden:
            close(run)
            run = []
            bands.append(DrawingBand(o.order, o.order, _round_down(o.max_amplitude_um, resolution_um), True,
                                     o.reason or "forbidden"))
            continue
        trial = run + [o]
        low = min(x.max_amplitude_um for x in trial)
        contiguous = not run or o.order == run[-1].order + 1
        if contiguous and all(low >= (1 - max_loss) * x.max_amplitude_um for x in trial):
            run = trial
        else:
            close(run)
            run = [o]
    close(run)
    return bands
