"""The order-resolved tolerance spec: what a design engineer puts on the drawing, as plain data.

A :class:`Spec` holds, per part of the bearing (``parts``: ``outer``, then ``inner`` and ``ball`` where they were
allocated), its order table: per order the allowed amplitude, the kinds of requirement that bind it and its
ball-pass line; the part's roundness tolerance (FGC1: 2 sum A_k) and its forbidden orders (FGC2); beside them the
coupled bands, the uniform equivalent and the gain over it, the predicted vibration, the budget, the settings,
the system and where the surrogates came from. This module reads and writes it (``spec.json``, format
``wavetol-spec`` version 2; version 1 is still read) and validates what it reads; building one from a solved
problem is :mod:`allocator.allocation.building`, reporting it :mod:`allocator.reports.text`.
"""


from __future__ import annotations

import copy
import json
import math
from dataclasses import MISSING, dataclass, field, fields
from enum import Enum
from pathlib import Path
from typing import Any

import numpy as np

from surrogate._validate import parse_nested, read_text_file
from surrogate.locking import write_atomically
from surrogate.errors import InvalidInputError
from surrogate.physics.config import system_from_document, system_hash, system_to_document
from surrogate.physics.system import System

from .settings import Limits, Settings, settings_from_document, vibration_quantities
from .spec_blocks import need as _need, process_block, rig_block

FORMAT = "wavetol-spec"
VERSION = 2
"""Format version 2: every part's table under ``parts`` (version 1, still read, put the outer race's at the top
level and the others under ``parts`` only for a whole bearing)."""
READABLE_VERSIONS = (1, 2)
FUNCTION_GUARD = 0.02
"""Relative guard of acceptance by function [-] on every predicted requirement (each RMS with the mates, each
coupled line the part takes part in), the quantity that is limited. Sized from the whole chain's prediction
error against full simulation of the whole bearing near the limits: on 200 inner rings of the default
three-part spec (their whole profiles superposed with the mates at their converged adversarial phases, and the
21 RMS near a limit simulated with every part wavy at once) the worst shortfall of the prediction is 1.02 % of
the limit: about twice that (``benchmarks/bench_acceptance_population.py``, docs/model.md 9.1). Written into
every spec (``acceptance.function_guard``), read back from it."""
PRODUCT_GUARD = 0.07
"""Relative guard on the lines two parts make together [-] (acceptance by function): about twice the largest
shortfall of their prediction against full simulation of the whole bearing (3.5 % on 40 lines of 200 rings of
the default three-part spec, median +0.4 %; 3.2 % for inner order 15 with the balls' order 2 on a small spec).
Written into every spec (``acceptance.product_guard``)."""


MAX_AMPLITUDE_UM = 100.0
"""The largest allowed amplitude a spec may state [um] (the largest any command takes)."""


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
    stray = [src for src in value if src.split(":")[0] not in tables or src.split(":")[0] == "outer"]
    if stray:
        raise InvalidInputError("part_surrogates", stray[0], "must name a source of the spec's other parts")
    return dict(value)


# ------------------------------------------------------------------------------------------- the typed spec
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


def plain(value):
    """Dataclasses, tuples and enums as JSON-ready values."""
    if hasattr(value, "to_document"):
        return value.to_document()
    if isinstance(value, Enum):
        return value.value
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, dict):
        return {k: plain(v) for k, v in value.items()}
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
        return {f.name: plain(getattr(self, f.name)) for f in fields(self)}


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
        return {"orders": plain(self.orders), "roundness_tolerance_um": self.roundness_tolerance_um,
                "forbidden_orders": plain(self.forbidden_orders)}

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
        tried (see :mod:`allocator.allocation.routes`).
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
    test_rig: dict | None = None
    """The test rig's record when its band limits were allocated (:func:`allocator.spec_blocks.rig_block`)."""
    products: dict | None = None
    """The lines the parts make together at the allowed amplitudes, as the allocation budgeted them
    (:mod:`allocator.allocation.product_reserve`): ``rms_reserve`` per RMS requirement (its largest over the
    speeds), ``bands`` (the strongest product line per coupled band and direction); None for a spec without."""
    function_guard: float = FUNCTION_GUARD
    """Acceptance by function's guard on every predicted requirement (:data:`FUNCTION_GUARD`)."""
    product_guard: float = PRODUCT_GUARD
    """Acceptance by function's guard on the lines two parts make together (:data:`PRODUCT_GUARD`)."""

    def high_order_amplitudes_um(self, part: str = "outer") -> dict[int, float]:
        """A part's orders above its table allocated for the rig's bands: order -> amplitude [um]."""
        return {int(o["order"]): float(o["max_amplitude_um"]) for o in (self.test_rig or {}).get("high_orders", [])
                if o.get("part", "outer") == part}

    def allowed_amplitudes_um(self) -> dict[tuple[str, int], float]:
        """Every allocated amplitude by (part, order) [um]: every part's table and the rig's high orders (the
        columns of the spec's allocation problem)."""
        out = {(p, o.order): o.max_amplitude_um for p, t in self.parts.items() for o in t.orders}
        out.update({(p, k): a for p in self.parts for k, a in self.high_order_amplitudes_um(p).items()})
        return out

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
                   process=process_block(doc.get("process")),
                   products=_products_block(doc.get("products")),
                   function_guard=_guard_of(doc.get("acceptance"), "function_guard", FUNCTION_GUARD),
                   product_guard=_guard_of(doc.get("acceptance"), "product_guard", PRODUCT_GUARD),
                   part_surrogates=_part_surrogates(doc.get("part_surrogates", {}), tables),
                   test_rig=rig_block(doc.get("test_rig"), settings))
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
            "forbidden_frequencies_hz": plain(self.forbidden_frequencies),
            "uniform_equivalent_um": self.uniform_equivalent_um,
            "gain": self.gain.to_document(),
            "predicted": plain(self.predicted),
            "coupling_lines": plain(self.coupling_lines),
            "budget": {k: v.to_document() for k, v in self.budget.items()},
            "speeds_rpm": list(self.speeds_rpm),
            "limits": self.settings.as_document(),
            "cost": dict(self.cost),
            "solver": self.solver.to_document(),
            **({"process": self.process} if self.process is not None else {}),
            "part_surrogates": dict(self.part_surrogates),
            **({"test_rig": copy.deepcopy(self.test_rig)} if self.test_rig is not None else {}),
            **({"products": copy.deepcopy(self.products)} if self.products is not None else {}),
            "acceptance": {"function_guard": self.function_guard, "product_guard": self.product_guard,
                           "meaning": "acceptance by function counts every predicted requirement (each RMS with "
                                      "the mates, each coupled line) 1 + function_guard times, and the lines two "
                                      "parts make together 1 + product_guard times"},
            "quantities": self.quantities,
        }

    @property
    def quantities(self) -> dict:
        """What each of the spec's vibration requirements measures, in words (written into ``spec.json``; read
        back as derived, never as data)."""
        return vibration_quantities(self.settings.limits, bool(self.forbidden_frequencies), self.test_rig is not None)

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
            write_atomically(p, json.dumps(doc, indent=2) + "\n")  # (whole or not at all)
        except OSError as exc:
            raise InvalidInputError("path", str(p), f"cannot be written ({exc.strerror})") from None
        return p

def _products_block(doc) -> dict | None:
    if doc is None:
        return None
    if not isinstance(doc, dict) or not isinstance(doc.get("bands", []), list) or \
            not isinstance(doc.get("rms_reserve", {}), dict):
        raise InvalidInputError("products", type(doc).__name__, "must be a JSON object with rms_reserve (an "
                                "object) and bands (a list)")
    return copy.deepcopy(doc)


def _guard_of(doc, key: str, default: float) -> float:
    if doc is None:
        return default  # a spec written before the guards were stated: the guards of this version
    g = doc.get(key) if isinstance(doc, dict) else None
    if isinstance(g, bool) or not isinstance(g, (int, float)) or not 0.0 <= g < 1.0:
        raise InvalidInputError(f"acceptance.{key}", g, "must be a number in [0, 1)")
    return float(g)


def as_spec(spec, name: str = "spec") -> "Spec":
    """``spec`` as a :class:`Spec`: a Spec, or the path of a ``spec.json`` (read by :meth:`Spec.load`, whose
    content hash must match); anything else is refused naming the argument ``name``."""
    if isinstance(spec, Spec):
        return spec
    if isinstance(spec, (str, Path)):
        return Spec.load(spec)
    raise InvalidInputError(name, type(spec).__name__, "must be an allocator.Spec or the path of a spec.json "
                            "(Spec.load(path, trust_edited=True) reads an edited one)")
