"""A surrogate in the linear regime, line by line: every order's response per unit amplitude on every ball-pass
line, at the wave's worst orientation (docs/model.md section 3.4). What a load zone (Hill's method,
:mod:`surrogate.load_zone`) and a shaft that tilts (its 5-DOF frequency response, :mod:`surrogate.tilt_surrogate`)
are allocated on, through the line-resolved rule.

Per order and speed, per unit amplitude [um/um]:

- ``radial_rms``, ``axial_rms``: the whole response's RMS (the orbit's, and z's);
- per line m = 1..``lines_``: ``l<m>_forward`` and ``l<m>_backward`` (the radii of its forward and backward whirl),
  ``l<m>_radial`` (its radial amplitude sqrt(F^2 + B^2)), ``l<m>_axial`` (|Z|). The lines above ``lines_`` are
  added to the top line's forward radius at their velocity weight (m / lines_), which bounds both what they add
  to a displacement and to a velocity RMS (Minkowski; docs/model.md 3.4).

An output is its gain times the amplitude, up to ``amplitude_max_um_`` (the linear regime, checked against the
full model: ``validation_``). Between the speed nodes a gain is interpolated linearly after the shaft's own
frequency response at its line is divided out (the resonance it carries), as the campaign surrogate does; each
builder measures that interpolation at the midpoints of the nodes.
"""

from __future__ import annotations

import math

import numpy as np

from .errors import FileInputError, InvalidInputError
from .frf import Frf
from .locking import write_document
from .outputs import output_direction
from .physics.config import system_from_document, system_hash, system_to_document
from .physics.hill import HillResponse
from .physics.system import System
from .prediction import Prediction

FORMAT = "wavetol-line-resolved-surrogate"
VERSION = 1
KINDS = ("load_zone", "tilting_shaft")
"""What a line-resolved surrogate models: a bearing with a load zone, or a shaft that tilts."""

RACES_RESOLVED = ("outer", "inner")
"""The races a line-resolved surrogate models (the inner race under a load zone: Hill's shifted harmonics)."""

TARGET_RTOL = 0.05
"""The builders' target: the full model's RMS and line sizes within this of the linear model (relative to the
order's RMS) at the top of the domain, and the speed interpolation within it at the midpoints."""

SPEED_STEP_RPM = 25.0
"""Speed nodes at least this close (and at least 5)."""


def line_outputs(lines: int) -> tuple[str, ...]:
    return tuple(f"l{m}_{w}" for m in range(1, lines + 1) for w in ("forward", "backward", "radial", "axial"))


HALVES = ("plus", "minus")
"""A standing wave's line as two counter-rotating phasors of its phase (docs/model.md 3.4, the statistical mode)."""


def half_outputs(lines: int) -> tuple[str, ...]:
    """``l<m>_plus_forward`` ...: the e^{+i phi} and e^{-i phi} parts of each line's whirl radii and axial size."""
    return tuple(f"l{m}_{h}_{w}" for m in range(1, lines + 1) for h in HALVES for w in ("forward", "backward", "axial"))


def output_line(name: str) -> int:
    """The line m of ``l<m>_...``, 0 for an RMS."""
    return int(name[1:].split("_")[0]) if name.startswith("l") else 0


def outputs_of(hill: HillResponse, lines: int) -> dict[str, np.ndarray]:
    """Every output of the surrogate (see the module docstring) from Hill's phasors, (K, S) [m/m]."""
    fwd, bwd = hill.whirls()
    axial = hill.axial()
    radial = hill.radial_lines()
    halves = hill.halves()
    out = {}
    out["radial_rms"], out["axial_rms"] = hill.rms()
    m = np.arange(1, fwd.shape[-1] + 1)
    rest = np.sqrt(((fwd[..., lines:] ** 2 + bwd[..., lines:] ** 2) * (m[lines:] / lines) ** 2).sum(axis=-1))
    for line in range(1, lines + 1):
        i = line - 1
        top = rest if line == lines else 0.0
        out[f"l{line}_forward"] = fwd[..., i] + top
        out[f"l{line}_backward"] = bwd[..., i]
        out[f"l{line}_radial"] = radial[..., i]
        out[f"l{line}_axial"] = axial[..., i]
        for (h, w), v in halves.items():  # (the rest on the top line's e^{+i phi} forward part: its mean square)
            out[f"l{line}_{h}_{w}"] = v[..., i] + (top if (h, w) == ("plus", "forward") else 0.0)
    return out


class LineResolvedSurrogate:
    """Linear-regime surrogate of race waviness, line by line (see the module docstring).

    Built by :func:`surrogate.load_zone.build_load_zone_surrogate` (``kind_ = "load_zone"``; the outer race, or
    with ``race = "inner"`` the inner race turning through the zone) or
    :func:`surrogate.tilt_surrogate.build_tilt_surrogate` (``"tilting_shaft"``, with its ``shaft_``); the
    allocation reads it as it reads a :class:`~surrogate.model.WavinessSurrogate` (its gains, domain and speeds),
    through line-resolved terms.

    Line m of an order is at ``line_hz_per_rpm_[order, m - 1]`` x rpm: m Z f_c for the outer race, for the inner
    race the order's own lines |p Z f_c - k f_s| (its ``lines`` strongest, by frequency); an RMS follows line
    ``rms_line_[order] + 1`` (the outer race's line 1, the inner race's strongest).
    """

    ball_pattern_ = None
    line_resolved_ = True

    def __init__(self, system: System, orders, speeds_rpm, lines: int, gains: dict, amplitude_max_um: float,
                 validation: dict, kind: str = "load_zone", shaft=None, race: str = "outer",
                 line_hz_per_rpm=None, rms_line=None, products=None):
        if kind not in KINDS:
            raise InvalidInputError("kind", kind, f"must be one of {', '.join(KINDS)}")
        if (kind == "tilting_shaft") != (shaft is not None):
            raise InvalidInputError("shaft", shaft, "a tilting shaft's surrogate holds its shaft, a load zone's none")
        if race not in RACES_RESOLVED:
            raise InvalidInputError("race", race, f"must be one of {', '.join(RACES_RESOLVED)}")
        if (race == "inner") != (line_hz_per_rpm is not None):
            raise InvalidInputError("line_hz_per_rpm", line_hz_per_rpm, "an inner race's lines are given, the outer "
                                    "race's are m Z f_c")
        self.race_ = race
        self.kind_ = kind
        self.shaft_ = shaft
        self.system_ = system
        self.system_hash_ = system_hash(system)
        self.orders_ = np.asarray([int(k) for k in orders])
        self.speeds_rpm_ = np.asarray([float(s) for s in speeds_rpm])
        self.lines_ = int(lines)
        self.gains_ = {name: np.asarray(v, dtype=float) for name, v in gains.items()}
        self.amplitude_max_um_ = float(amplitude_max_um)
        self.validation_ = validation
        self.frf_ = Frf.of(system)
        k, n = self.orders_.size, self.lines_
        if line_hz_per_rpm is None:
            line_hz_per_rpm = np.tile(np.arange(1, n + 1) * self.frf_.bpfo_per_rpm, (k, 1))
        self.line_hz_per_rpm_ = np.asarray(line_hz_per_rpm, dtype=float).reshape(k, n)
        self.rms_line_ = np.zeros(k, dtype=int) if rms_line is None else np.asarray(rms_line, dtype=int).reshape(k)
        self._modal = _diagonal_dynamics(system)
        self.products_ = None if products is None else _products_arrays(products, self.speeds_rpm_.size, n)
        rtol = float(validation.get("worst_relative_error", TARGET_RTOL))
        self.uncertainty_ = {name: {"relative": rtol, "absolute_um": 0.0} for name in self.gains_}
        self._index = {int(k): i for i, k in enumerate(self.orders_)}
        self._log_h = {name: self._node_log_gain(name) for name in self.gains_}

    @property
    def load_zone_(self) -> bool:
        """True for a bearing with a load zone (Hill's method)."""
        return self.kind_ == "load_zone"

    @property
    def part(self) -> str:
        return f"{self.race_}-race"

    @property
    def outputs(self) -> tuple[str, ...]:
        """The RMS, each line's sizes, and for a standing wave (outer race) its lines' two halves."""
        halves = half_outputs(self.lines_) if self.race_ == "outer" and self.halves_ else ()
        return ("radial_rms", "axial_rms") + line_outputs(self.lines_) + halves

    @property
    def halves_(self) -> bool:
        """True when the lines' e^{+i phi} and e^{-i phi} parts are held (what the statistical mode takes)."""
        return "l1_plus_forward" in self.gains_

    # ------------------------------------------------------------ evaluation
    def line_hz_per_rpm(self, order: int, name: str) -> float:
        """Frequency per rpm [Hz/rpm] of the line the output ``name`` of ``order`` follows (an RMS: the order's
        :attr:`rms_line_`)."""
        return float(self._line_hz(self._order_index(order), name))

    def _line_hz(self, i: int, name: str) -> float:
        """Frequency per rpm of order index ``i``'s line the output ``name`` follows."""
        m = output_line(name)
        return self.line_hz_per_rpm_[i, m - 1 if m else self.rms_line_[i]]

    def _log_norm(self, name: str, rpm, i: int) -> np.ndarray:
        """log of the shaft's own response at order ``i``'s line of the output: radially sqrt(|H_x|^2 + |H_y|^2)
        (a load zone makes the two radial stiffnesses differ: two resonances), axially |H_z|."""
        return self.shaft_log_response(self._line_hz(i, name) * np.asarray(rpm, dtype=float), output_direction(name))

    def shaft_log_response(self, frequency_hz, direction: str) -> np.ndarray:
        """log of the shaft's own response at ``frequency_hz`` (broadcast): what a line's size is divided by before
        it is interpolated in speed."""
        w = 2.0 * math.pi * np.asarray(frequency_hz, dtype=float)
        mass, k, c = self._modal
        axes = (2,) if direction == "axial" else (0, 1)
        h2 = sum(1.0 / ((k[i] - mass * w * w) ** 2 + (c[i] * w) ** 2) for i in axes)
        return 0.5 * np.log(h2)

    def _node_log_gain(self, name: str) -> np.ndarray:
        return np.array([self._log_norm(name, self.speeds_rpm_, i) for i in range(self.orders_.size)])

    def _order_index(self, order: int) -> int:
        try:
            return self._index[int(order)]
        except (KeyError, TypeError, ValueError):
            raise InvalidInputError("order", order, f"is not in the line-resolved surrogate (orders "
                                    f"{int(self.orders_.min())}-{int(self.orders_.max())})") from None

    def gain(self, order: int, rpm, output: str) -> np.ndarray:
        """The output's gain [um/um] at speeds ``rpm`` (inside the nodes; see the module docstring)."""
        if output not in self.gains_:
            raise InvalidInputError("output", output, "must be one of " + ", ".join(self.outputs))
        i = self._order_index(order)
        r = np.atleast_1d(np.asarray(rpm, dtype=float))
        lo, hi = self.speeds_rpm_[0], self.speeds_rpm_[-1]
        if np.any(r < lo * (1 - 1e-12)) or np.any(r > hi * (1 + 1e-12)):
            bad = float(r[(r < lo * (1 - 1e-12)) | (r > hi * (1 + 1e-12))][0])
            raise InvalidInputError("speed_rpm", bad, f"is outside the line-resolved surrogate's speeds {lo:g}-{hi:g} "
                                    "rpm")
        g = self.gains_[output][i]
        floor = 1e-12 * max(float(g.max()), 1e-300)
        rel = np.interp(r, self.speeds_rpm_, np.log(g + floor) - self._log_h[output][i])
        return np.maximum(np.exp(rel + self._log_norm(output, r, i)) - floor, 0.0)

    def max_amplitude_um(self, order: int, rpm) -> np.ndarray:
        self._order_index(order)
        return np.full(np.atleast_1d(np.asarray(rpm, dtype=float)).shape, self.amplitude_max_um_)

    def predict(self, order: int, amplitude_um, rpm, strict: bool = True):
        """Outputs [um] at amplitudes [um] and speeds [rpm] (broadcast) at the wave's worst orientation."""
        a = np.atleast_1d(np.asarray(amplitude_um, dtype=float))
        r = np.atleast_1d(np.asarray(rpm, dtype=float))
        a, r = np.broadcast_arrays(a, r)
        inside = (a >= 0) & (a <= self.amplitude_max_um_ * (1 + 1e-12))
        if strict and not inside.all():
            raise InvalidInputError("query", f"order {order}, {a[~inside].flat[0]:g} um",
                                    f"outside the line-resolved surrogate's linear regime: amplitudes up to "
                                    f"{self.amplitude_max_um_:g} um")
        values = {name: np.where(inside, self.gain(order, r.ravel(), name).reshape(r.shape) * a, np.nan)
                  for name in self.gains_}
        unc = {name: self.uncertainty_[name]["relative"] * v for name, v in values.items()}
        return Prediction(values, unc, inside)

    def sensitivity_table(self, orders, rpms) -> dict:
        rpms = [float(r) for r in rpms]
        out = {}
        for k in orders:
            g = {name: self.gain(k, rpms, name) for name in self.gains_}
            for m, r in enumerate(rpms):
                out[(int(k), r)] = {name: float(v[m]) for name, v in g.items()}
        return out

    def casadi_rows(self, amplitudes_um, columns, rows):
        """The outputs ``rows`` = (order, rpm, output) of the columns ``columns`` of the CasADi vector
        ``amplitudes_um``: gain x amplitude (the linear regime)."""
        import casadi as ca

        gains = [float(self.gain(k, s, o)[0]) for k, s, o in rows]
        return ca.DM(gains) * ca.vec(amplitudes_um[list(columns)])

    # ------------------------------------------------------------ files
    def to_document(self) -> dict:
        return {"format": FORMAT, "version": VERSION, "system": system_to_document(self.system_),
                "system_hash": self.system_hash_, "orders": self.orders_.tolist(),
                "speeds_rpm": self.speeds_rpm_.tolist(), "lines": self.lines_,
                "amplitude_max_um": self.amplitude_max_um_, "validation": self.validation_, "kind": self.kind_,
                "shaft": None if self.shaft_ is None else self.shaft_.as_document(),
                "gains_um_per_um": {name: v.tolist() for name, v in self.gains_.items()},
                **({} if self.products_ is None else {"products": {k: v.tolist() for k, v in self.products_.items()}}),
                **({} if self.race_ == "outer" else {"race": self.race_,
                                                      "line_hz_per_rpm": self.line_hz_per_rpm_.tolist(),
                                                      "rms_line": self.rms_line_.tolist()})}

    @classmethod
    def from_document(cls, doc: dict, where: str = "surrogate") -> "LineResolvedSurrogate":
        from .physics.tilt import shaft_from_document

        if not isinstance(doc, dict) or doc.get("format") != FORMAT or doc.get("version") != VERSION:
            raise FileInputError(where, f"must be a {FORMAT} document of version {VERSION}")
        try:
            system = system_from_document(doc["system"])
            shaft = None if doc.get("shaft") is None else shaft_from_document(doc["shaft"])
            model = cls(system, doc["orders"], doc["speeds_rpm"], int(doc["lines"]), doc["gains_um_per_um"],
                        float(doc["amplitude_max_um"]), dict(doc["validation"]), doc["kind"], shaft,
                        doc.get("race", "outer"), doc.get("line_hz_per_rpm"), doc.get("rms_line"),
                        doc.get("products"))
        except (KeyError, TypeError, ValueError, InvalidInputError) as exc:
            raise FileInputError(where, f"is not a readable line-resolved surrogate ({type(exc).__name__}: "
                                 f"{exc})") from None
        if model.system_hash_ != doc.get("system_hash"):
            raise FileInputError(where, "its system does not match its recorded hash (edited or damaged)")
        shape = (model.orders_.size, model.speeds_rpm_.size)
        if set(model.gains_) != set(model.outputs) or any(v.shape != shape or not np.all(np.isfinite(v))
                                                          or np.any(v < 0) for v in model.gains_.values()):
            raise FileInputError(where, f"its gains must be finite, >= 0, one {shape[0]} x {shape[1]} table per "
                                 "output")
        return model

    def save(self, path):
        """Write the surrogate's document (gzip JSON for ``.json.gz``), whole or not at all."""
        return write_document(path, self.to_document())


def ring_sum(system: System, models: list) -> "LineResolvedSurrogate":
    """The surrogate of ``system``'s several wavy rings from one surrogate per ring alone (:mod:`.physics.rings`):
    every gain and product line size the sum of the rings', a product's mean square that of the summed sizes
    ((sum of the roots)^2), the domain the smallest; the rings must share orders, speeds and lines (refused in
    one line when they do not)."""
    first = models[0]
    if len(models) == 1:
        return first
    for m in models[1:]:
        same = (np.array_equal(m.orders_, first.orders_) and np.array_equal(m.speeds_rpm_, first.speeds_rpm_)
                and np.allclose(m.line_hz_per_rpm_, first.line_hz_per_rpm_, rtol=1e-9, atol=0.0)
                and (m.products_ is None) == (first.products_ is None)
                and (m.products_ is None or np.array_equal(m.products_["pairs"], first.products_["pairs"])))
        if not same:
            raise InvalidInputError("operation.wavy_bearings", list(system.operation.wavy_bearings),
                                    "the wavy rings' line-resolved surrogates do not share their speed nodes, lines "
                                    "or products (an asymmetric pair): give one wavy bearing")
    gains = {name: sum(m.gains_[name] for m in models) for name in first.gains_}
    products = None
    if first.products_ is not None:
        products = dict(first.products_)
        products["sizes_um_per_um2"] = sum(m.products_["sizes_um_per_um2"] for m in models)
        products["mean_squares"] = sum(np.sqrt(m.products_["mean_squares"]) for m in models) ** 2
    validation = {**first.validation_, "rings": [m.validation_ for m in models],
                  "worst_relative_error": max(m.validation_.get("worst_relative_error", 0.0) for m in models)}
    return LineResolvedSurrogate(system, first.orders_, first.speeds_rpm_, first.lines_, gains,
                                 min(m.amplitude_max_um_ for m in models), validation, first.kind_, first.shaft_,
                                 first.race_, None if first.race_ == "outer" else first.line_hz_per_rpm_,
                                 None if first.race_ == "outer" else first.rms_line_, products)


PRODUCT_KEYS = {"pairs": int, "sign": int, "target": int, "matched": bool, "hz_per_rpm": float,
                "sizes_um_per_um2": float, "mean_squares": float}
"""The race's own products a load-zone surrogate holds (:func:`surrogate.physics.hill_products.products_table`)."""


def _products_arrays(doc: dict, speeds: int, lines: int) -> dict:
    """The products block as arrays, its shapes and values checked (refused in one line)."""
    if not isinstance(doc, dict) or set(doc) != set(PRODUCT_KEYS):
        raise InvalidInputError("products", type(doc).__name__, f"must hold {', '.join(sorted(PRODUCT_KEYS))}")
    out = {k: np.asarray(doc[k], dtype=t) for k, t in PRODUCT_KEYS.items()}
    n = out["sign"].shape[0]
    shapes = {"pairs": (n, 2), "target": (n,), "matched": (n,), "hz_per_rpm": (n, lines),
              "sizes_um_per_um2": (n, speeds, lines, 3), "mean_squares": (n, speeds, 4)}
    for k, shape in shapes.items():
        if out[k].shape != shape:
            raise InvalidInputError(f"products.{k}", list(out[k].shape), f"must have the shape {list(shape)}")
    for k in ("hz_per_rpm", "sizes_um_per_um2", "mean_squares"):
        if not np.all(np.isfinite(out[k])) or np.any(out[k] < 0):
            raise InvalidInputError(f"products.{k}", "a negative or non-finite value", "must be finite and >= 0")
    return out


def _diagonal_dynamics(system: System) -> tuple[float, np.ndarray, np.ndarray]:
    """(mass, diagonal stiffness, diagonal damping) of the shaft at its static equilibrium."""
    from .physics.assembly import Assembly, static_equilibrium

    eq = static_equilibrium(Assembly.build(system))
    return system.operation.shaft_mass, np.diag(eq.stiffness).copy(), np.diag(eq.damping).copy()


def speed_nodes(speed_range_rpm, step_rpm: float = SPEED_STEP_RPM) -> np.ndarray:
    """Even speed nodes over the range, at most ``step_rpm`` apart and at least 5 (a single speed: 1 % either
    side of it)."""
    lo, hi = (float(s) for s in speed_range_rpm)
    if hi <= lo:
        lo, hi = lo * 0.99, lo * 1.01
    n = max(5, int(math.ceil((hi - lo) / step_rpm)) + 1)
    return np.linspace(lo, hi, n)


# ------------------------------------------------------------------ what the builders share
def interpolation_error(model: LineResolvedSurrogate, exact: dict, speeds_rpm) -> float:
    """The largest error of ``model``'s interpolated gains at ``speeds_rpm`` against the ``exact`` outputs there
    (output -> (orders, speeds)), relative to the largest RMS gain of any order (an order that drives nothing,
    order 1's pure shift of the centre, has only round-off to be relative to)."""
    scale = max(float(exact["radial_rms"].max()), float(exact["axial_rms"].max()), 1e-300)
    return max(float(np.max(np.abs(model.gain(k, speeds_rpm, name) - v[i]))) / scale
               for name, v in exact.items() for i, k in enumerate(model.orders_))


def oriented_sizes(sine: np.ndarray, cosine: np.ndarray, phase: float, amplitude_m: float):
    """(radial RMS, axial RMS, the first two lines' radial sizes) [m] of a wave A sin(k psi + phi) from its line
    phasors per metre (H, 3) of the waves sin and cos: the linear model at one orientation, what a full
    simulation of it is checked against."""
    lines = (math.cos(phase) * sine + math.sin(phase) * cosine) * amplitude_m
    radial = math.sqrt(0.5 * float((np.abs(lines[:, :2]) ** 2).sum()))
    axial = math.sqrt(0.5 * float((np.abs(lines[:, 2]) ** 2).sum()))
    first = [math.sqrt(0.5 * float((np.abs(lines[m, :2]) ** 2).sum())) for m in range(2)]
    return radial, axial, first


def checked_domain(check, top_um: float, attempts: int, field: str, what: str) -> tuple[float, list, float]:
    """(amplitude [um], checks, worst relative error): the largest of ``top_um``, its half, ... (``attempts`` in
    all) at which ``check(amplitude_um)`` (a list of records with ``relative_error``) is within ``TARGET_RTOL``;
    refused naming ``field`` when the last one misses it too."""
    for attempt in range(attempts):
        checks = check(top_um)
        worst = max(c["relative_error"] for c in checks)
        if worst <= TARGET_RTOL:
            break
        if attempt == attempts - 1:
            raise InvalidInputError(field, f"{worst:.1%} from the linear response at {top_um:.3g} um",
                                    f"{what} needs the full model within {TARGET_RTOL:.0%} of its linear response at "
                                    "its largest amplitude")
        top_um /= 2.0
    return top_um, checks, worst


def validation_record(top_um: float, approach_um: float, checks: list, worst: float, interp: float, **extra) -> dict:
    """A builder's ``validation_``: the domain, the full-model checks, the interpolation error, the verdict."""
    return {"amplitude_max_um": top_um, "domain_fraction_of_approach": top_um / approach_um, "full_model": checks,
            "interpolation_relative_error": interp, "worst_relative_error": max(worst, interp),
            "meets_targets": max(worst, interp) <= TARGET_RTOL, "target_relative": TARGET_RTOL, **extra}
