"""The order-resolved tolerance spec: what a design engineer puts on the drawing.

Built from a solved :class:`~allocator.problem.AllocationProblem`:
- ``parts``: per part of the bearing (``outer``, ``inner``, ``ball``) its order table:
- ``orders``: per order the allowed amplitude, the constraints that bind it, and its ball-pass line;
  an order is bound by a kind of constraint when the multipliers times the gradients of that kind carry at least
  ``BINDING_SHARE`` of the order's marginal cost (KKT stationarity), listed largest share first; by ``process``
  at its floor, by ``contact`` at the surrogate's loss-of-contact domain limit;
- ``roundness_tolerance_um``: the peak-to-valley roundness of the worst-case profile of the allowed spectrum,
  2 sum A_k (FGC1);
- ``forbidden_orders`` (FGC2): orders held below ``forbid_ratio`` of what roundness alone would allow them;
- ``uniform_equivalent_um``: the conventional spec, the largest single cap for every order that meets the same
  requirements, and the gain over it.
"""

from __future__ import annotations

import csv
import io
import json
import math
from dataclasses import MISSING, dataclass, field, fields
from pathlib import Path
from typing import Any

import numpy as np

from surrogate._validate import parse_nested, read_text_file
from surrogate.errors import InvalidInputError
from surrogate.physics.config import system_from_document, system_hash, system_to_document
from surrogate.physics.system import System

from .combination import Kind
from .problem import AllocationProblem
from .settings import PART_WORDS, Limits, Settings, settings_from_document
from .solvers import SolveResult

BINDING_SHARE = 0.10
FORMAT = "wavetol-spec"
VERSION = 2
"""Format version 2: every part's table under ``parts`` (version 1, still read, put the outer race's at the top
level and the others under ``parts`` only for a whole bearing)."""
READABLE_VERSIONS = (1, 2)
PART_TITLES = {**PART_WORDS, "ball": "balls (every ball the same spectrum, any phases)"}
CSV_COLUMNS = ["order", "max_amplitude_um", "binding", "line", "line_frequency_min_hz", "line_frequency_max_hz",
               "widening_factor", "forbidden", "reason"]


def binding_of(problem: AllocationProblem, result: SolveResult, dg: np.ndarray):
    """Per order: the constraint kinds that hold it, largest KKT share first (see module docstring), and the
    name of the single constraint with the largest share (None when no constraint carries any)."""
    kinds_out, worst_out = [], []
    for j in range(len(problem.orders)):
        terms = result.multipliers * dg[:, j]
        total = float(terms[terms > 0].sum())
        share: dict[str, float] = {}
        if total > 0:
            for c, t in zip(problem.constraints, terms):
                if t > 0:
                    share[c.kind.value] = share.get(c.kind.value, 0.0) + float(t) / total
        kinds = [k for k, v in sorted(share.items(), key=lambda kv: -kv[1]) if v >= BINDING_SHARE]
        if result.lower_active[j]:
            kinds.append("process")
        if result.upper_active[j] and "contact" not in kinds:
            kinds.append("contact")
        kinds_out.append(kinds)
        worst_out.append(problem.constraints[int(np.argmax(terms))].name if total > 0 else None)
    return kinds_out, worst_out


def uniform_equivalent(problem: AllocationProblem, settings=None, iterations: int = 60) -> float | None:
    """Largest u with every order at u meeting every requirement (bisection; None if even the floors fail)."""
    values = problem.constraint_values()
    ubg = problem.upper_bounds(settings)
    n = len(problem.orders)

    def ok(u):
        return bool(np.all(values(np.full(n, u)) <= ubg * (1 + 1e-12)))

    lo = float(problem.lower.max())
    hi = float(problem.upper.min())
    if hi < lo or not ok(lo):
        return None
    if ok(hi):
        return hi
    for _ in range(iterations):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


MAX_AMPLITUDE_UM = 100.0
"""The largest allowed amplitude a spec may state [um] (the largest any command takes)."""


def build_spec(problem: AllocationProblem, result: SolveResult, cross_check: dict | None, settings=None,
               source: "SurrogateSource | None" = None, process: dict | None = None,
               uniform_um: float | None = None) -> "Spec":
    """The :class:`Spec` of a solved problem (``source``: where its surrogate came from; built-in by default;
    ``process``: the route block of a process-aware allocation)."""
    settings = settings or problem.settings
    ev = problem._evaluator_cached()
    a = result.amplitudes_um
    g, cost, dg = (np.array(x) for x in ev(a))
    g = g.ravel()
    ubg = problem.upper_bounds(settings)
    phys = problem.physical_values(g)
    limits_phys = problem.physical_values(ubg)
    binding, worst_of = binding_of(problem, result, np.asarray(dg))
    lim = settings.limits
    u = uniform_um if uniform_um is not None else uniform_equivalent(problem, settings)
    n = len(problem.orders)
    roundness_only = problem.roundness_only_um(settings)
    s_lo, s_hi = lim.speed_range_rpm
    tables = {p: {"orders": [], "forbidden_orders": []} for p in problem.parts}
    cost_model = settings.cost
    for j, (part, k) in enumerate(problem.columns):
        l, hz_per_rpm = problem.main_line(j)
        f_lo, f_hi = hz_per_rpm * s_lo, hz_per_rpm * s_hi
        is_forbidden = bool(a[j] < lim.forbid_ratio * roundness_only[j])
        reason = None
        if is_forbidden:
            why = [b for b in binding[j] if b not in ("roundness", "contact")] or binding[j]
            reason = f"held by {', '.join(why)}" + (f" ({worst_of[j]})" if worst_of[j] else "")
            tables[part]["forbidden_orders"].append({"order": k, "max_amplitude_um": float(a[j]),
                                                     "roundness_alone_um": float(roundness_only[j]),
                                                     "reason": reason})
        tables[part]["orders"].append({"order": k, "max_amplitude_um": float(a[j]), "binding": binding[j],
                                       "line": l, "line_frequencies_hz": [f_lo, f_hi],
                                       "widening_factor": (float(a[j] / u) if u else None),
                                       "forbidden": is_forbidden, "reason": reason})
    for table in tables.values():
        table["roundness_tolerance_um"] = float(2.0 * sum(o["max_amplitude_um"] for o in table["orders"]))
    predicted = []
    for s in problem.speeds_rpm:
        row = {"speed_rpm": float(s)}
        for c, val, limv in zip(problem.constraints, phys, limits_phys):
            if c.speed_rpm == s and c.kind.is_rms:
                key = {"radial": "radial_rms_um", "axial": "axial_rms_um",
                       "radial_velocity": "radial_velocity_rms_mm_s",
                       "axial_velocity": "axial_velocity_rms_mm_s"}[c.kind]
                row[key] = float(val)
                row[key.replace("_rms", "_limit")] = float(limv)
        predicted.append(row)
    coupling = [{"constraint": c.name, "band": c.detail["band"], "band_hz": c.detail["band_hz"],
                 "line": c.detail["line"], "direction": c.detail["direction"], "speed_rpm": float(c.speed_rpm),
                 "frequency_hz": c.detail["frequency_hz"], "line_um": float(val), "limit_um": float(limv),
                 **({} if c.detail["label"].startswith("l") else {"part_line": c.detail["label"]})}
                for c, val, limv in zip(problem.constraints, phys, limits_phys) if c.kind == "coupling"]
    budget = {str(kind): {"used": used, "constraint": problem.constraints[i].name, "value": float(phys[i]),
                     "limit": float(limits_phys[i])}
              for kind, (i, used) in problem.worst_per_kind(phys, limits_phys).items()}
    cost_alloc = float(np.sum(cost_model.value(a, np_=np)))
    cost_uniform = float(np.sum(cost_model.value(np.full(n, u), np_=np))) if u else None
    sur = problem.surrogate
    kind, path = ("built-in", None) if source is None else (source.kind, source.path)
    return Spec.from_document({
        "format": FORMAT, "version": VERSION,
        "system": {"config": system_to_document(problem.system), "config_hash": system_hash(problem.system)},
        "surrogate": {"kind": kind, "path": path, "config_hash": sur.system_hash_,
                      "stated_relative_error": {o: sur.uncertainty_[o]["relative"] for o in sur.uncertainty_}},
        "parts": tables,
        "forbidden_frequencies_hz": [{"source": b["source"], "frequency_hz": b["frequency_hz"],
                                      "band_hz": [b["low_hz"], b["high_hz"]],
                                      "line_limit_um": settings.coupling.line_limit_um,
                                      "directions": list(b["directions"])} for b in problem.bands],
        "uniform_equivalent_um": u,
        "gain": {"cost_allocated": cost_alloc, "cost_uniform": cost_uniform,
                 "cost_ratio_uniform_over_allocated": (cost_uniform / cost_alloc) if cost_uniform else None,
                 "median_widening_factor": (float(np.median(a / u)) if u else None),
                 "roundness_uniform_um": (2.0 * len(problem.part_columns("outer")) * u) if u else None},
        "predicted": predicted,
        "coupling_lines": coupling,
        "budget": budget,
        "speeds_rpm": problem.speeds_rpm.tolist(),
        "limits": settings.as_document(),
        "cost": {"model": cost_model.model, "total": cost_alloc},
        "part_surrogates": {src: {"config_hash": m.system_hash_, "stated_relative_error":
                                  {o: m.uncertainty_[o]["relative"] for o in m.uncertainty_}}
                            for src, m in problem.surrogates.items() if src != "outer"},
        "solver": {"name": result.solver, "status": result.status, "iterations": result.iterations,
                   "seconds": result.seconds, "cross_check": cross_check},
        **({"process": _plain(process)} if process is not None else {}),
    })


def _part_tables(doc: dict, version: int) -> dict[str, "PartTable"]:
    """Every part's table: under ``parts`` (version 2, and a version-1 whole-bearing spec), or the outer race's
    at the top level (a version-1 spec of the outer race alone)."""
    if version == 1 and "parts" not in doc:
        return {"outer": PartTable.from_document(doc, "")}
    tables = _need(doc, "parts", "")
    if not isinstance(tables, dict) or "outer" not in tables:
        raise InvalidInputError("parts", type(tables).__name__, "must be a JSON object with the outer race's "
                                "table (\"outer\") and the other parts'")
    return {p: PartTable.from_document(t, f"parts.{p}") for p, t in tables.items()}


def _part_surrogates(value, tables: dict) -> dict:
    """The other parts' surrogate records: an object with one entry per source of the other parts."""
    if not isinstance(value, dict):
        raise InvalidInputError("part_surrogates", type(value).__name__, "must be a JSON object")
    from .responses import part_of

    stray = [src for src in value if part_of(src) not in tables or part_of(src) == "outer"]
    if stray:
        raise InvalidInputError("part_surrogates", stray[0], "must name a source of the spec's other parts")
    return dict(value)


# ------------------------------------------------------------------------------------------- the typed spec
PROCESS_KEYS = ("route", "steps", "route_cost", "capability_factor", "spec_yield", "cost_per_good_part",
                "governing_order", "floors_um", "uniform", "routes")


def _process_block(block):
    """The optional ``process`` block: absent (None) or an object with every key of :data:`PROCESS_KEYS`."""
    if block is None:
        return None
    if not isinstance(block, dict):
        raise InvalidInputError("process", type(block).__name__, "must be a JSON object")
    missing = [k for k in PROCESS_KEYS if k not in block]
    if missing:
        raise InvalidInputError("process", ", ".join(missing), "keys missing from the process block")
    return block


def _content_hash(doc: dict) -> str:
    import hashlib

    return hashlib.sha256(json.dumps(doc, sort_keys=True, separators=(",", ":")).encode()).hexdigest()


def _typed(where: str, value, annotation: str):
    """``value`` checked against a field annotation (``int``, ``float``, ``str``, ``bool``, ``dict``, tuples and
    lists, ``... | None``): one line naming the key otherwise. Numbers must be finite."""
    options = [a.strip() for a in annotation.split("|")]
    if value is None:
        if "None" in options:
            return None
        raise InvalidInputError(where, None, f"must be {options[0]}, not null")
    for opt in options:
        base = opt.split("[", 1)[0]
        if base == "int" and isinstance(value, int) and not isinstance(value, bool):
            return value
        if base == "float" and isinstance(value, (int, float)) and not isinstance(value, bool):
            if not math.isfinite(value):
                raise InvalidInputError(where, value, "must be a finite number")
            return float(value)
        if base == "str" and isinstance(value, str):
            return value
        if base == "bool" and isinstance(value, bool):
            return value
        if base in ("dict", "Any") and (base == "Any" or isinstance(value, dict)):
            return value
        if base in ("tuple", "list") and isinstance(value, list):
            return value
    if any(o.split("[", 1)[0] not in ("int", "float", "str", "bool", "dict", "tuple", "list", "None", "Any")
           for o in options):
        return value  # a type this check does not know (a record of its own) is checked by its reader
    raise InvalidInputError(where, value if not isinstance(value, (dict, list)) else type(value).__name__,
                            f"must be {' or '.join(o for o in options if o != 'None')}")


def _need(doc: dict, key: str, where: str):
    if not isinstance(doc, dict):
        raise InvalidInputError(where, type(doc).__name__, "must be a JSON object")
    if key not in doc:
        raise InvalidInputError(f"{where}.{key}" if where else key, InvalidInputError.NO_VALUE,
                                "is missing from the spec")
    return doc[key]


def _plain(value):
    """Dataclasses, tuples and enums as JSON-ready values."""
    if hasattr(value, "to_document"):
        return value.to_document()
    if isinstance(value, Kind):
        return value.value
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    return value


class _Record:
    """A frozen record read from and written to one JSON object with the same keys as its fields."""

    TUPLES: tuple[str, ...] = ()

    @classmethod
    def from_document(cls, doc: dict, where: str):
        if not isinstance(doc, dict):
            raise InvalidInputError(where, type(doc).__name__, "must be a JSON object")
        values = {}
        for f in fields(cls):
            if f.name in doc:
                v = _typed(f"{where}.{f.name}", doc[f.name], str(f.type))
                values[f.name] = tuple(v) if f.name in cls.TUPLES and isinstance(v, list) else v
            elif f.default is MISSING and f.default_factory is MISSING:
                raise InvalidInputError(f"{where}.{f.name}", InvalidInputError.NO_VALUE, "is missing from the spec")
        return cls(**values)

    def to_document(self) -> dict:
        return {f.name: _plain(getattr(self, f.name)) for f in fields(self)}


@dataclass(frozen=True)
class OrderTolerance(_Record):
    """The tolerance of one waviness order.

    Attributes
    ----------
    order : int
        Waviness order k [UPR].
    max_amplitude_um : float
        Largest allowed amplitude of the order [um].
    binding : tuple of str
        Kinds of requirement that hold the order, largest KKT share first (``process``: its floor; ``contact``:
        the loss-of-contact domain).
    line : int
        Ball-pass line l the order drives (frequency l Z f_c).
    line_frequencies_hz : (float, float)
        That line's frequency over the operating range [Hz].
    widening_factor : float or None
        max_amplitude_um / the uniform equivalent [-].
    forbidden : bool
        FGC2: held below ``limits.forbid_ratio`` of what roundness alone would allow.
    reason : str or None
        Why a forbidden order is held.
    """

    order: int
    max_amplitude_um: float
    binding: tuple[str, ...]
    line: int
    line_frequencies_hz: tuple[float, float]
    widening_factor: float | None
    forbidden: bool
    reason: str | None
    TUPLES = ("binding", "line_frequencies_hz")


@dataclass(frozen=True)
class ForbiddenOrder(_Record):
    """An order forbidden by FGC2: its allowed amplitude and the one roundness alone would give it [um]."""

    order: int
    max_amplitude_um: float
    roundness_alone_um: float
    reason: str


@dataclass(frozen=True)
class PartTable:
    """One part's order table (JSON ``parts.<part>``): its orders, roundness (FGC1: 2 sum A_k of that part) and
    forbidden orders (FGC2)."""

    orders: tuple[OrderTolerance, ...]
    roundness_tolerance_um: float
    forbidden_orders: tuple[ForbiddenOrder, ...]

    @classmethod
    def from_document(cls, doc: dict, where: str) -> "PartTable":
        at = f"{where}." if where else ""

        def many(key, rec):
            items = _need(doc, key, where)
            if not isinstance(items, list):
                raise InvalidInputError(f"{at}{key}", type(items).__name__, "must be a JSON list")
            return tuple(rec.from_document(x, f"{at}{key}[{i}]") for i, x in enumerate(items))

        return cls(many("orders", OrderTolerance),
                   _typed(f"{at}roundness_tolerance_um", _need(doc, "roundness_tolerance_um", where), "float"),
                   many("forbidden_orders", ForbiddenOrder))

    def to_document(self) -> dict:
        return {"orders": _plain(self.orders), "roundness_tolerance_um": self.roundness_tolerance_um,
                "forbidden_orders": _plain(self.forbidden_orders)}

    @property
    def order_numbers(self) -> list[int]:
        return [o.order for o in self.orders]

    @property
    def amplitudes_um(self) -> np.ndarray:
        """Allowed amplitude per order [um]."""
        return np.array([o.max_amplitude_um for o in self.orders])

    @property
    def forbidden_order_numbers(self) -> list[int]:
        return [f.order for f in self.forbidden_orders]

    def tolerance(self, order: int) -> OrderTolerance:
        """The tolerance of one order (KeyError when the table does not hold it)."""
        for o in self.orders:
            if o.order == order:
                return o
        raise KeyError(order)


@dataclass(frozen=True)
class ForbiddenBand(_Record):
    """A coupled frequency band: no excited line inside frequency_hz (1 +/- margin) above line_limit_um."""

    source: str
    frequency_hz: float
    band_hz: tuple[float, float]
    line_limit_um: float
    directions: tuple[str, ...]
    TUPLES = ("band_hz", "directions")


@dataclass(frozen=True)
class CouplingLine(_Record):
    """One coupling check of the allowed spectrum: line l in one direction at one speed, inside a band."""

    constraint: str
    band: str
    band_hz: tuple[float, float]
    line: int
    direction: str
    speed_rpm: float
    frequency_hz: float
    line_um: float
    limit_um: float
    part_line: str | None = None
    TUPLES = ("band_hz",)

    def to_document(self) -> dict:
        return {k: v for k, v in super().to_document().items() if k != "part_line" or v is not None}


@dataclass(frozen=True)
class SpeedPrediction(_Record):
    """Vibration of the allowed spectrum at one speed, by the combination rule (worst case) [um, mm/s]."""

    speed_rpm: float
    radial_rms_um: float
    radial_limit_um: float
    axial_rms_um: float
    axial_limit_um: float
    radial_velocity_rms_mm_s: float | None = None
    radial_velocity_limit_mm_s: float | None = None
    axial_velocity_rms_mm_s: float | None = None
    axial_velocity_limit_mm_s: float | None = None

    def to_document(self) -> dict:
        return {k: v for k, v in super().to_document().items() if v is not None}


@dataclass(frozen=True)
class BudgetItem(_Record):
    """The most used constraint of one kind: used = value / limit."""

    used: float
    constraint: str
    value: float
    limit: float


@dataclass(frozen=True)
class Gain(_Record):
    """What the order-resolved spec gains over the uniform (conventional) one."""

    cost_allocated: float
    cost_uniform: float | None
    cost_ratio_uniform_over_allocated: float | None
    median_widening_factor: float | None
    roundness_uniform_um: float | None


SURROGATE_KINDS = ("built-in", "file", "built", "given")


@dataclass(frozen=True)
class SurrogateSource(_Record):
    """Which surrogate a spec was made with: the built-in one, a file, one built for the configuration, or a
    model handed over in Python (``given``; part acceptance then uses the built-in or a built one).

    ``path`` is the file (``file``, ``built``: the cache file), None otherwise; ``config_hash`` the
    hash of the system it was trained for; ``stated_relative_error`` its hold-out p95 per output [-].
    """

    kind: str
    path: str | None
    config_hash: str
    stated_relative_error: dict = field(default_factory=dict)

    def __post_init__(self):
        if self.kind not in SURROGATE_KINDS:
            raise InvalidInputError("surrogate.kind", self.kind, f"must be one of {', '.join(SURROGATE_KINDS)}")

    @property
    def label(self) -> str:
        """A readable description (the ``source`` of format version 1)."""
        if self.kind == "built-in":
            return "built-in"
        if self.kind == "file":
            return str(self.path)
        if self.kind == "given":
            return "given as a model"
        return f"built for this configuration ({self.path})"

    def to_document(self) -> dict:
        return {"kind": self.kind, "path": self.path, "source": self.label, "config_hash": self.config_hash,
                "stated_relative_error": dict(self.stated_relative_error)}

    @classmethod
    def from_document(cls, doc: dict, where: str = "surrogate") -> "SurrogateSource":
        h = _need(doc, "config_hash", where)
        err = doc.get("stated_relative_error", {})
        if "kind" in doc:
            return cls(doc["kind"], doc.get("path"), h, err)
        source = str(_need(doc, "source", where))  # files written before the kind was recorded
        if source == "built-in":
            return cls("built-in", None, h, err)
        if source.startswith("built for this configuration ("):
            return cls("built", source[len("built for this configuration ("):-1], h, err)
        return cls("file", source, h, err)


@dataclass(frozen=True)
class SolverRecord(_Record):
    """How the spec was solved: backend, status, iterations, seconds and the convex cross-check (or None)."""

    name: str
    status: str
    iterations: int
    seconds: float
    cross_check: dict | None = None


@dataclass(frozen=True)
class Spec:
    """The order-resolved tolerance spec (the JSON file ``spec.json``, format ``wavetol-spec`` version 1).

    Attributes
    ----------
    parts : dict of str -> PartTable
        Every part's order table (``outer``, then ``inner`` and ``ball`` where allocated): per order the allowed
        amplitude, what binds it and its line; the part's roundness tolerance (FGC1: 2 sum A_k) and its forbidden
        orders (FGC2).
    forbidden_frequencies : tuple of ForbiddenBand
        The coupled bands (JSON key ``forbidden_frequencies_hz``).
    uniform_equivalent_um : float or None
        The conventional spec: the largest single cap for every order meeting the same requirements [um].
    gain : Gain
    predicted : tuple of SpeedPrediction
    coupling_lines : tuple of CouplingLine
    budget : dict of str -> BudgetItem
        Per kind of requirement, its most used constraint.
    speeds_rpm : tuple of float
        The speeds the allocation checked [rpm].
    settings : Settings
        The limits, coupling, cost and process settings (JSON key ``limits``).
    system : System
        The bearing system (JSON key ``system.config``); ``config_hash`` its hash.
    surrogate : SurrogateSource
    cost : dict
        ``model`` and ``total`` (relative cost units).
    solver : SolverRecord
    process : dict or None
        Process-aware allocation only (``wavetol allocate --process``): the route chosen, its cost, capability
        factor, spec yield and cost per good part, its floors, the uniform spec's best route and every route
        tried (see :mod:`allocator.routes`).
    part_surrogates : dict
        The other parts' surrogates (config hash and stated error per source; empty for the outer race alone).
    """

    parts: dict[str, PartTable]
    forbidden_frequencies: tuple[ForbiddenBand, ...]
    uniform_equivalent_um: float | None
    gain: Gain
    predicted: tuple[SpeedPrediction, ...]
    coupling_lines: tuple[CouplingLine, ...]
    budget: dict[str, BudgetItem]
    speeds_rpm: tuple[float, ...]
    settings: Settings
    system: System
    config_hash: str
    surrogate: SurrogateSource
    cost: dict
    solver: SolverRecord
    process: dict | None = None
    part_surrogates: dict = field(default_factory=dict)

    # ---------------------------------------------------------------- views
    @property
    def limits(self) -> Limits:
        """The functional requirements the spec was allocated for."""
        return self.settings.limits

    def part(self, name: str) -> PartTable:
        """One part's order table (``outer``, ``inner``, ``ball``); an input error naming the spec's parts."""
        if name not in self.parts:
            raise InvalidInputError("part", name, f"must be one of the spec's parts: {', '.join(self.parts)}")
        return self.parts[name]

    @property
    def bpfo_per_rpm(self) -> float:
        """Ball-pass frequency on the outer race per shaft rpm [Hz/rpm] of the spec's bearing."""
        from surrogate.physics.kinematics import frequencies
        from surrogate.physics.system import RPM

        return frequencies(self.system.bearing, RPM).bpfo

    def peak_predicted(self, direction: str) -> float:
        """Largest predicted RMS [um] over the spec's speeds, ``direction`` radial or axial."""
        return max(getattr(p, f"{direction}_rms_um") for p in self.predicted)

    # ---------------------------------------------------------------- the file format, in one place
    @classmethod
    def from_document(cls, doc: Any) -> "Spec":
        """Read a parsed ``spec.json``; refuses another format or version with one line."""
        if not isinstance(doc, dict):
            raise InvalidInputError("spec", type(doc).__name__, f"must be a JSON object of format {FORMAT}")
        version = doc.get("version")
        if doc.get("format") != FORMAT or type(version) is not int or version not in READABLE_VERSIONS:
            # (type: True == 1 in Python)
            raise InvalidInputError("spec.format", f"{doc.get('format')!r} version {doc.get('version')!r}",
                                    f"must be {FORMAT!r} version {' or '.join(map(str, READABLE_VERSIONS))}")
        sysdoc = _need(doc, "system", "")
        try:
            settings = settings_from_document(_need(doc, "limits", ""))
            system = system_from_document(_need(sysdoc, "config", "system"))
        except InvalidInputError as exc:
            raise InvalidInputError(f"spec: {exc.field}", exc.value, exc.allowed) from None
        budget = _need(doc, "budget", "")
        if not isinstance(budget, dict):
            raise InvalidInputError("budget", type(budget).__name__, "must be a JSON object")

        def many(key, rec):
            items = _need(doc, key, "")
            if not isinstance(items, list):
                raise InvalidInputError(key, type(items).__name__, "must be a JSON list")
            return tuple(rec.from_document(x, f"{key}[{i}]") for i, x in enumerate(items))

        tables = _part_tables(doc, version)
        spec = cls(parts=tables,
                   forbidden_frequencies=many("forbidden_frequencies_hz", ForbiddenBand),
                   uniform_equivalent_um=_need(doc, "uniform_equivalent_um", ""),
                   gain=Gain.from_document(_need(doc, "gain", ""), "gain"),
                   predicted=many("predicted", SpeedPrediction),
                   coupling_lines=many("coupling_lines", CouplingLine),
                   budget={k: BudgetItem.from_document(v, f"budget.{k}") for k, v in budget.items()},
                   speeds_rpm=tuple(_need(doc, "speeds_rpm", "")),
                   settings=settings, system=system, config_hash=_need(sysdoc, "config_hash", "system"),
                   surrogate=SurrogateSource.from_document(_need(doc, "surrogate", ""), "surrogate"),
                   cost=dict(_need(doc, "cost", "")),
                   solver=SolverRecord.from_document(_need(doc, "solver", ""), "solver"),
                   process=_process_block(doc.get("process")),
                   part_surrogates=_part_surrogates(doc.get("part_surrogates", {}), tables))
        spec._check_consistent()
        return spec

    def _check_consistent(self) -> None:
        """What a spec must satisfy to be trusted: its orders are the system's, its numbers finite and positive,
        its roundness the sum of its amplitudes, its hash its system's, its coupling lines present when a ball-pass
        line crosses a coupled band."""
        lim = self.limits
        if tuple(self.parts) != tuple(lim.parts):
            raise InvalidInputError("parts", ", ".join(self.parts), f"must be the parts the limits give: "
                                    f"{', '.join(lim.parts)}")
        for name, table in self.parts.items():
            self._check_table(table, f"parts.{name}.")
        if self.uniform_equivalent_um is not None and not self.uniform_equivalent_um > 0:
            raise InvalidInputError("uniform_equivalent_um", self.uniform_equivalent_um, "must be > 0 or null")
        if self.config_hash != system_hash(self.system):
            raise InvalidInputError("system.config_hash", self.config_hash,
                                    f"does not match the system's configuration ({system_hash(self.system)})")
        if self.forbidden_frequencies and not self.coupling_lines:
            lo, hi = lim.speed_range_rpm
            for b in self.forbidden_frequencies:
                for line in range(1, self.settings.coupling.lines + 1):
                    f_lo, f_hi = line * self.bpfo_per_rpm * lo, line * self.bpfo_per_rpm * hi
                    if f_lo <= b.band_hz[1] and b.band_hz[0] <= f_hi:
                        raise InvalidInputError("coupling_lines", [], f"must hold the coupled lines: the l = {line} "
                                                f"line crosses {b.source}'s band {b.band_hz[0]:.1f}-"
                                                f"{b.band_hz[1]:.1f} Hz in the speed range")

    def _check_table(self, table: PartTable, where: str) -> None:
        """One part's table: the orders the limits give, positive amplitudes, roundness = 2 sum A_k, forbidden
        orders among its orders."""
        orders = table.order_numbers
        if not orders:
            raise InvalidInputError(f"{where}orders", [], "must list the allocated orders")
        if any(k < 1 for k in orders) or len(set(orders)) != len(orders) or orders != sorted(orders):
            raise InvalidInputError(f"{where}orders", orders, "must be distinct positive orders in rising order")
        expected = self.limits.order_list(self.system.bearing.ball_count)
        if orders != expected:
            raise InvalidInputError(f"{where}orders", f"{orders[0]}-{orders[-1]} ({len(orders)} orders)",
                                    f"must be the orders the limits give: {expected[0]}-{expected[-1]} "
                                    f"({len(expected)} orders)")
        for o in table.orders:
            if not 0 < o.max_amplitude_um <= MAX_AMPLITUDE_UM:  # (an order at 1e308 made the roundness infinite)
                raise InvalidInputError(f"{where}orders[order {o.order}].max_amplitude_um", o.max_amplitude_um,
                                        f"must be a finite amplitude in (0, {MAX_AMPLITUDE_UM:g}] [um]")
        total = 2.0 * sum(o.max_amplitude_um for o in table.orders)
        if not math.isclose(table.roundness_tolerance_um, total, rel_tol=1e-6):
            raise InvalidInputError(f"{where}roundness_tolerance_um", table.roundness_tolerance_um,
                                    f"must be 2 x the sum of the amplitudes ({total:.6g} um)")
        known = set(orders)
        for f in table.forbidden_orders:
            if f.order not in known:
                raise InvalidInputError(f"{where}forbidden_orders", f.order, "must be one of the spec's orders")

    def to_document(self) -> dict:
        """The JSON document (format version 2: every part's table under ``parts``)."""
        return {
            "format": FORMAT, "version": VERSION,
            "system": {"config": system_to_document(self.system), "config_hash": self.config_hash},
            "surrogate": self.surrogate.to_document(),
            "parts": {p: t.to_document() for p, t in self.parts.items()},
            "forbidden_frequencies_hz": _plain(self.forbidden_frequencies),
            "uniform_equivalent_um": self.uniform_equivalent_um,
            "gain": self.gain.to_document(),
            "predicted": _plain(self.predicted),
            "coupling_lines": _plain(self.coupling_lines),
            "budget": {k: v.to_document() for k, v in self.budget.items()},
            "speeds_rpm": list(self.speeds_rpm),
            "limits": self.settings.as_document(),
            "cost": dict(self.cost),
            "solver": self.solver.to_document(),
            **({"process": self.process} if self.process is not None else {}),
            "part_surrogates": dict(self.part_surrogates),
        }

    def to_json(self) -> str:
        return json.dumps(self.to_document(), indent=2) + "\n"

    def content_hash(self) -> str:
        """sha256 of the spec's document (canonical JSON, sorted keys): written into ``spec.json`` by
        :meth:`save` and checked by :meth:`load`, so a spec edited by hand is detected."""
        return _content_hash(self.to_document())

    @classmethod
    def load(cls, path: str | Path, trust_edited: bool = False) -> "Spec":
        """Read ``spec.json``; a missing, unreadable, foreign or inconsistent file is one
        :class:`InvalidInputError` naming ``spec``. A file whose content no longer matches the hash recorded when
        it was written (edited by hand), or that carries none, is refused unless ``trust_edited``."""
        text = read_text_file(path, "spec")
        try:
            doc = parse_nested(json.loads, text, "spec", str(path))
        except json.JSONDecodeError as exc:
            raise InvalidInputError("spec", str(path), f"is not readable JSON ({exc})") from None
        try:
            spec = cls.from_document(doc)
        except InvalidInputError as exc:
            inner = exc.field if exc.value is InvalidInputError.NO_VALUE else f"{exc.field} = {exc.value!r}"
            raise InvalidInputError("spec", str(path), f"{inner} {exc.allowed}") from None
        if not trust_edited:
            recorded = doc.get("content_hash")
            if recorded is None:
                raise InvalidInputError("spec", str(path), "carries no content hash (written by an older wavetol, "
                                        "or stripped): check it and give trust_edited (--trust-edited) to use it")
            body = {k: v for k, v in doc.items() if k != "content_hash"}
            if recorded != _content_hash(body):
                raise InvalidInputError("spec", str(path), "was edited after it was written (its content hash "
                                        "does not match): a hand-edited spec could loosen acceptance; give "
                                        "trust_edited (--trust-edited) if the edit is meant")
        return spec

    def save(self, path: str | Path) -> Path:
        """Write the spec as JSON to ``path`` (and nothing else); returns the path."""
        p = Path(path)
        try:
            p.parent.mkdir(parents=True, exist_ok=True)
            doc = self.to_document()
            doc["content_hash"] = _content_hash(doc)
            p.write_text(json.dumps(doc, indent=2) + "\n")
        except OSError as exc:
            raise InvalidInputError("path", str(p), f"cannot be written ({exc.strerror})") from None
        return p

    def write(self, directory: str | Path) -> list[Path]:
        """``spec.json`` and ``spec.csv`` in ``directory``."""
        d = Path(directory)
        out = self.save(d / "spec.json")
        try:
            (d / "spec.csv").write_text(self.csv())
        except OSError as exc:
            raise InvalidInputError("directory", str(d), f"cannot be written ({exc.strerror})") from None
        return [out, d / "spec.csv"]

    def drawing(self, resolution_um: float = 0.001, max_loss: float = 0.25, problem=None):
        """The spec in UPR bands, rounded down to ``resolution_um`` [um] and checked again
        (:func:`allocator.drawing.drawing`)."""
        from .drawing import drawing

        return drawing(self, resolution_um, max_loss, problem)

    # ---------------------------------------------------------------- reports
    def csv(self) -> str:
        """One row per part and order (columns ``part`` and ``CSV_COLUMNS``)."""
        buf = io.StringIO()
        w = csv.writer(buf, lineterminator="\n")
        w.writerow(["part"] + CSV_COLUMNS)
        for part, o in ((p, o) for p, t in self.parts.items() for o in t.orders):
            w.writerow([part, o.order, f"{o.max_amplitude_um:.6g}", ";".join(o.binding), o.line,
                        f"{o.line_frequencies_hz[0]:.6g}", f"{o.line_frequencies_hz[1]:.6g}",
                        "" if o.widening_factor is None else f"{o.widening_factor:.4g}",
                        "true" if o.forbidden else "false", o.reason or ""])
        return buf.getvalue()

    def table(self) -> str:
        """A readable table of the spec, part by part, and its gain over the uniform (roundness-only) spec."""
        u = self.uniform_equivalent_um
        out = []
        for part, t in self.parts.items():
            out.append(f"{PART_TITLES[part]}:")
            out.append(f"{'order':>5} {'max_amp_um':>10} {'x uniform':>9} {'line':>4} {'line_hz':>15}  binding")
            for o in t.orders:
                f = o.line_frequencies_hz
                w = "-" if o.widening_factor is None else f"{o.widening_factor:.2f}"
                mark = "  FORBIDDEN" if o.forbidden else ""
                out.append(f"{o.order:>5} {o.max_amplitude_um:>10.4f} {w:>9} {o.line:>4} "
                           f"{f[0]:>7.1f}-{f[1]:<7.1f}  {', '.join(o.binding) or '-'}{mark}")
            out.append(f"roundness tolerance (worst-case peak-to-valley of the allowed spectrum): "
                       f"{t.roundness_tolerance_um:.3f} um")
            out.append("forbidden orders (FGC2): " + ("; ".join(
                f"{x.order} ({x.max_amplitude_um:.4f} um, {x.reason})" for x in t.forbidden_orders) or "none"))
            out.append("")
        g = self.gain
        if u:
            out.append(f"conventional spec (one cap for every order, same requirements): {u:.4f} um per order, "
                       f"outer-race roundness {g.roundness_uniform_um:.3f} um")
            out.append(f"gain: median order widened {g.median_widening_factor:.2f} x; manufacturing cost "
                       f"{g.cost_allocated:.4g} against {g.cost_uniform:.4g} "
                       f"(uniform / allocated = {g.cost_ratio_uniform_over_allocated:.2f})")
        else:
            out.append("conventional spec: no single cap meets the requirements")
        lim = self.limits
        if lim.combination == "statistical":
            out.append(f"combination: statistical, every limit met by {100 * lim.yield_target:.2f} % of parts with "
                       "random phases (Monte Carlo calibrated)")
        else:
            out.append("combination: worst case (every limit met for every phase combination)")
        s = self.solver
        cc = s.cross_check
        line = f"solver: {s.name} {s.status}, {s.iterations} iterations, {s.seconds * 1e3:.0f} ms"
        if cc and cc.get("status") == "failed":
            line += f"; convex cross-check (clarabel) FAILED: {cc.get('message')}"
        elif cc and "relative_difference_yield" in cc:
            line += (f"; convex cross-check (clarabel) spec yield {100 * cc['spec_yield']:.4f} % against "
                     f"{100 * cc['ipopt_spec_yield']:.4f} % (rel. difference {cc['relative_difference_yield']:.1e})")
        elif cc:
            line += f"; convex cross-check (clarabel) max rel. difference {cc['max_relative_difference']:.2e}"
        if cc and cc.get("within_tolerance") is False:
            line += f" (BEYOND its tolerance {cc['tolerance']:g}: the spec rests on the nonlinear surrogate alone)"
        out.append(line)
        if self.process is not None:
            from .routes import comparison_line, route_table

            out.append("")
            out.append(route_table(self.process))
            out.append(comparison_line(self.process))
        return "\n".join(out) + "\n"


def as_spec(spec, name: str = "spec") -> "Spec":
    """``spec`` as a :class:`Spec`: a Spec, or the path of a ``spec.json`` (read by :meth:`Spec.load`, whose
    content hash must match); anything else is refused naming the argument ``name``."""
    if isinstance(spec, Spec):
        return spec
    if isinstance(spec, (str, Path)):
        return Spec.load(spec)
    raise InvalidInputError(name, type(spec).__name__, "must be an allocator.Spec or the path of a spec.json "
                            "(Spec.load(path, trust_edited=True) reads an edited one)")
