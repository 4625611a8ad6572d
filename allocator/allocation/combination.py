"""How per-order responses combine into the value of a requirement: the one rule (docs/model.md section 7).

Both solvers (CasADi for IPOPT, cvxpy for Clarabel), the spec's budget, part acceptance, plots and the
infeasibility diagnosis call this module; nothing else decides which orders add coherently.

- :class:`Kind`: the kinds of constraint, with their unit, config key and whether they are an RMS;
- :func:`line_of`: the ball-pass line l of an order, l = max(1, round(k / Z));
- :class:`CombinationRule`: for an RMS requirement, the matrix that turns per-order responses into the vector of
  coherent line sums whose 2-norm is the RMS (orders of one line add coherently: worst case, phases aligned;
  lines at different frequencies add in mean square); for a coupling requirement the coherent sum of the
  orders' line outputs; for roundness and contact the worst-case sums of amplitudes.

The rule works on numpy arrays, CasADi expressions and cvxpy expressions alike (a matrix times a vector).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from enum import Enum

import numpy as np

from surrogate.outputs import output_direction

from ..settings import QUANTITIES


class Kind(str, Enum):
    """A kind of requirement (a ``str``, so ``Kind.RADIAL == "radial"``)."""

    RADIAL = "radial"
    AXIAL = "axial"
    RADIAL_VELOCITY = "radial_velocity"
    AXIAL_VELOCITY = "axial_velocity"
    COUPLING = "coupling"
    ROUNDNESS = "roundness"
    CONTACT = "contact"
    RIG_BAND = "rig_band"

    def __str__(self) -> str:
        return self.value

    @property
    def is_rms(self) -> bool:
        """True for the vibration limits, written as sums of squares of line amplitudes."""
        return self in RMS_KINDS

    @property
    def direction(self) -> str | None:
        """``radial`` or ``axial`` for the vibration kinds, else None."""
        return self.value.split("_")[0] if self.is_rms else None

    @property
    def is_velocity(self) -> bool:
        return self in (Kind.RADIAL_VELOCITY, Kind.AXIAL_VELOCITY)

    @property
    def unit(self) -> str:
        return "mm/s" if self.is_velocity else "um/s" if self is Kind.RIG_BAND else "um"

    @property
    def config_key(self) -> str:
        """The configuration key that sets this requirement's limit."""
        return CONFIG_KEYS[self]

    @property
    def quantity(self) -> str:
        """What the requirement measures, in words (the spec, its text and the README say it this way)."""
        return QUANTITIES[self.value]


RMS_KINDS = frozenset({Kind.RADIAL, Kind.AXIAL, Kind.RADIAL_VELOCITY, Kind.AXIAL_VELOCITY})
CONFIG_KEYS = {Kind.RADIAL: "limits.radial_limit_um", Kind.AXIAL: "limits.axial_limit_um",
               Kind.RADIAL_VELOCITY: "limits.radial_velocity_limit_mm_s",
               Kind.AXIAL_VELOCITY: "limits.axial_velocity_limit_mm_s", Kind.COUPLING: "coupling.line_limit_um",
               Kind.ROUNDNESS: "limits.roundness_limit_um", Kind.CONTACT: "limits.contact_fraction",
               Kind.RIG_BAND: "test_rig.<band>_um_s"}
RMS_OUTPUT = {"radial": "radial_rms", "axial": "axial_rms"}
"""The surrogate output that carries each direction's RMS."""


def line_of(order: int, ball_count: int) -> int:
    """The ball-pass line l (frequency l Z f_c) that outer-race order ``order`` drives most: max(1, round(k / Z))."""
    return max(1, round(int(order) / int(ball_count)))


FORWARD, BACKWARD = "forward", "backward"
WHIRLS = (FORWARD, BACKWARD)


def whirl_of(order: int, ball_count: int) -> str | None:
    """The whirl direction of the first-order radial force of outer-race order k (docs/model.md section 4.2):
    ``forward`` for k = l Z - 1, ``backward`` for k = l Z + 1 (l >= 1), None for every other order (no
    first-order radial force; its weak radial lines may whirl either way)."""
    k, z = int(order), int(ball_count)
    if k >= z - 1 and (k + 1) % z == 0:
        return FORWARD
    if k > z and (k - 1) % z == 0:
        return BACKWARD
    return None


def line_output(line: int, direction: str) -> str:
    """The surrogate output of one ball-pass line in one direction, e.g. ``l2_radial``."""
    return f"l{int(line)}_{direction}"


def _is_casadi(x) -> bool:
    return type(x).__module__.split(".")[0] == "casadi"


def _vector(y):
    """A list of scalars as one column (CasADi) or array; vectors pass through."""
    if isinstance(y, (list, tuple)):
        if any(_is_casadi(e) for e in y):
            import casadi as ca

            return ca.vertcat(*y)
        return np.asarray(y, dtype=float)
    return y


def matvec(m: np.ndarray, y):
    """m @ y for numpy, CasADi or cvxpy y."""
    y = _vector(y)
    if _is_casadi(y):
        import casadi as ca

        return ca.mtimes(ca.sparsify(ca.DM(m)), y)  # structural zeros: no 0 * y terms in the graph
    return m @ y


@dataclass(frozen=True)
class Term:
    """One response of the problem, as the rule sees it: the decision variable it follows and its lines.

    Attributes
    ----------
    column : int
        The amplitude (decision variable) that drives it; -1 for an equivalent order (intermodulation).
    key : tuple
        What the responses are asked for: ``(source, order)`` (source ``outer``, ``inner``, ``ball:<pattern>``;
        an intermodulation product ``("outer", n)`` imitates outer-race order n, ``("races", a, b)`` is the
        races' pair of its own).
    rms_hz_per_rpm : (float, float)
        Frequency per rpm [Hz/rpm] of the line its radial and its axial RMS follow (the line it drives most).
    whirl : str or None
        ``forward`` / ``backward`` for a radial line of known whirl direction, None when it may whirl either way.
    line_hz_per_rpm : dict output -> float
        Frequency per rpm of each line output (``l1_radial`` ...).
    mean_square_share : float
        Its mean square over independent random phases per worst-case square: 1, or 1 / Z for a ball phase pattern
        (docs/model.md section 4.5).
    rms_outputs : (str or None, str or None)
        The outputs that carry its share of the radial and of the axial RMS: the order's own RMS, or on a
        line-resolved surrogate one line's whirl radius or axial amplitude (:meth:`line_resolved`); None where it
        has none.
    rms_weights : (float, float)
        What that output is multiplied by in the RMS (1; 1 / sqrt(2) for an axial line's amplitude |Z|).
    """

    column: int
    key: object
    rms_hz_per_rpm: tuple[float, float]
    whirl: str | None
    line_hz_per_rpm: dict
    mean_square_share: float = 1.0
    rms_outputs: tuple = ("radial_rms", "axial_rms")
    rms_weights: tuple = (1.0, 1.0)
    conjugate: bool = False
    """True for a phasor that turns with minus its order's phase (a standing wave's e^{-i phi} half of a line,
    :meth:`line_resolved` with ``half = "minus"``): what the statistical mode's Monte Carlo draws."""

    @classmethod
    def outer(cls, column: int, order: int, ball_count: int, bpfo_per_rpm: float, lines: int = 3) -> "Term":
        """An outer-race order: its lines at l Z f_c, the RMS at its own line l (:func:`line_of`)."""
        f = line_of(order, ball_count) * bpfo_per_rpm
        return cls(column, ("outer", int(order)), (f, f), whirl_of(order, ball_count),
                   {line_output(m, d): m * bpfo_per_rpm for m in range(1, lines + 1) for d in ("radial", "axial")})


    @classmethod
    def line_resolved(cls, column: int, key: tuple, line: int, what: str, hz_per_rpm: float,
                      lines: int = 3, half: str | None = None) -> "Term":
        """One line of an order ``key`` = (source, order) on a line-resolved surrogate (a load zone, where every
        order drives every line, docs/model.md 3.4; a tilting shaft, 3.3) at ``hz_per_rpm`` (the outer race's line
        m at m Z f_c, an inner race's at its own |p Z f_c - k f_s|): ``what`` = ``forward`` or ``backward`` (that
        whirl's radius, in the radial RMS and the line's coupling) or ``axial`` (the line's axial amplitude, in the
        axial RMS at 1 / sqrt(2)). ``half`` (the statistical mode, a standing wave): its e^{+i phi} (``plus``) or
        e^{-i phi} (``minus``, a conjugate phasor) part, whose squares add to the line's mean square over the
        order's random orientation (docs/model.md 3.4)."""
        f = float(hz_per_rpm)
        name = f"l{int(line)}_{half}_{what}" if half else f"l{int(line)}_{what}"
        coupling = {name: f} if line <= lines else {}
        key = (str(key[0]), int(key[1]))
        conj = half == "minus"
        if what == "axial":
            return cls(column, key, (f, f), None, coupling, 1.0, (None, name), (1.0, 1.0 / math.sqrt(2.0)),
                       conjugate=conj)
        return cls(column, key, (f, f), what, coupling, 1.0, (name, None), conjugate=conj)

    def rms_output(self, direction: str) -> str | None:
        return self.rms_outputs[0 if direction == "radial" else 1]


LINE_RTOL = 1e-9
"""Two lines whose frequencies differ by less than this (relative) are one line: they add coherently."""


def equivalent_key_order(key: tuple):
    """Sort key of the equivalent responses: the outer-race orders they imitate first, then the races' pairs."""
    return (0 if key[0] == "outer" else 1, key)


def _canonical(values) -> dict[float, float]:
    """Each frequency per rpm -> the representative of its group (values within ``LINE_RTOL`` are one line)."""
    out, last = {}, None
    for x in sorted(set(float(v) for v in values)):
        if last is None or x > last * (1 + LINE_RTOL) + 1e-300:
            last = x
        out[x] = last
    return out


@dataclass(frozen=True)
class CombinationRule:
    """The combination rule of one problem: its responses and the intermodulation products.

    Parameters
    ----------
    terms : tuple of Term
        Every response of the problem (an outer-race order, an inner-race order, a ball order's phase pattern):
        responses that share a line (frequency and, radially, whirl) add coherently, different lines in mean
        square.
    equivalent_terms : tuple of Term
        The intermodulation products, each with the line it follows (columns of the equivalent responses).
    radial_measure : {"orbit", "transducer"}
        The radial RMS kinds as the orbit RMS (a forward and a backward sum per line, in mean square) or as one
        transducer at its worst angle (per line the semi-major axis a + b, read as (a + b) / sqrt(2)).
    """

    terms: tuple[Term, ...]
    equivalent_terms: tuple[Term, ...] = ()
    radial_measure: str = "orbit"
    _cache: dict = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self):
        every = self.terms + self.equivalent_terms
        freqs = [f for t in every for f in t.rms_hz_per_rpm] + [f for t in every for f in t.line_hz_per_rpm.values()]
        object.__setattr__(self, "_line", _canonical(freqs))
        object.__setattr__(self, "_groups", np.array(sorted(set(self._line.values()))))

    @classmethod
    def outer_race(cls, orders, ball_count: int, bpfo_per_rpm: float, equivalent_orders=(),
                   lines: int = 3) -> "CombinationRule":
        """The rule of outer-race orders alone (and the outer-race orders intermodulation imitates)."""
        return cls(tuple(Term.outer(j, k, ball_count, bpfo_per_rpm, lines) for j, k in enumerate(orders)),
                   tuple(Term.outer(-1, k, ball_count, bpfo_per_rpm, lines) for k in equivalent_orders))

    @property
    def equivalent_orders(self) -> tuple:
        """The intermodulation products' keys, in the order of their columns."""
        return tuple(t.key for t in self.equivalent_terms)

    def line_group(self, hz_per_rpm: float) -> float:
        """The representative frequency per rpm of the line at ``hz_per_rpm`` (lines within ``LINE_RTOL`` are
        one)."""
        return self._line.get(float(hz_per_rpm), float(hz_per_rpm))

    def nearest_line(self, hz_per_rpm: float, rtol: float = 1e-6) -> float | None:
        """The representative frequency per rpm of the rule's line within ``rtol`` (relative) of ``hz_per_rpm``,
        or None when no response has a line there (a simulated line is matched to the rule's this way)."""
        keys = self._groups
        if not keys.size:
            return None
        i = int(np.argmin(np.abs(keys - hz_per_rpm)))
        return float(keys[i]) if abs(keys[i] - hz_per_rpm) <= rtol * abs(hz_per_rpm) else None

    def rows(self, kind: Kind) -> list[tuple[float, str | None]]:
        """The groups of a vibration requirement, each summed coherently: (line frequency per rpm, whirl) for the
        radial kinds (a forward and a backward whirl at one frequency add in mean square whatever their phases),
        (line frequency per rpm, None) for the axial ones."""
        kind = Kind(kind)
        d = 0 if kind.direction == "radial" else 1
        lines = sorted({self._line[t.rms_hz_per_rpm[d]] for t in self.terms + self.equivalent_terms
                        if t.rms_outputs[d] is not None})
        if d == 0 and self.radial_measure == "orbit":
            return [(f, w) for f in lines for w in WHIRLS]
        return [(f, None) for f in lines]

    def _membership(self, terms, kind: Kind) -> np.ndarray:
        rows = self.rows(kind)
        index = {r: i for i, r in enumerate(rows)}
        radial = kind.direction == "radial"
        m = np.zeros((len(rows), len(terms)))
        transducer = radial and self.radial_measure == "transducer"
        d = 0 if radial else 1
        for j, t in enumerate(terms):
            if t.rms_outputs[d] is None:
                continue
            f = self._line[t.rms_hz_per_rpm[d]]
            weight = t.rms_weights[d]
            if transducer:  # the semi-major axis: a known whirl wholly, an unknown one at most sqrt(2) times
                m[index[(f, None)], j] = weight * (1.0 if t.whirl else math.sqrt(2.0))
            elif radial:
                for ww in ((t.whirl,) if t.whirl else WHIRLS):  # unknown whirl: counted in both (an upper bound)
                    m[index[(f, ww)], j] = weight
            else:
                m[index[(f, None)], j] = weight
        return m

    def _transducer_scale(self, kind: Kind) -> float:
        """1 / sqrt(2) for a radial kind read by one transducer (a sine's RMS), else 1."""
        return 1.0 / math.sqrt(2.0) if kind.direction == "radial" and self.radial_measure == "transducer" else 1.0

    def line_matrices(self, kind: Kind, speed_rpm: float) -> tuple[np.ndarray, np.ndarray]:
        """(M_orders, M_equivalent): one row per group (see :meth:`rows`), the weight of each response in it.

        The weight is 1 for displacement, 2 pi f_line [1/s] x 1e-3 for velocity (um -> mm/s).
        """
        kind = Kind(kind)
        key = (kind, float(speed_rpm))
        if key not in self._cache:
            scale = np.array([2 * math.pi * f * speed_rpm * 1e-3 if kind.is_velocity else 1.0
                              for f, _ in self.rows(kind)]) * self._transducer_scale(kind)
            self._cache[key] = (scale[:, None] * self._membership(self.terms, kind),
                                scale[:, None] * self._membership(self.equivalent_terms, kind))
        return self._cache[key]

    def coupling_weights(self, direction: str, hz_per_rpm: float | None = None,
                         output: str | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Weights of the responses' (and equivalent orders') line outputs ``output`` in a coupling requirement
        on the line at ``hz_per_rpm`` (default: every response, the outer race's one line per harmonic).

        The limited quantity is the line's amplitude along its worst direction, the semi-major axis a + b of the
        whirl ellipse (a forward, b backward radius). A response with a known whirl contributes its whole line
        output to a or to b; one without (a weak line of output sqrt(a^2 + b^2)) at most sqrt(2) times its
        output. Axially the line is a plain amplitude: weight 1. Responses whose ``output`` follows another line
        weigh 0.
        """
        def w(terms):
            out = np.array([1.0 if (direction != "radial" or t.whirl) else math.sqrt(2.0) for t in terms])
            if hz_per_rpm is not None:
                target = self._line.get(float(hz_per_rpm), float(hz_per_rpm))
                out = out * np.array([output in t.line_hz_per_rpm and self._line[t.line_hz_per_rpm[output]] == target
                                      for t in terms], dtype=float)
            return out

        return w(self.terms), w(self.equivalent_terms)

    def coupling_outputs(self, direction: str, hz_per_rpm: float) -> list[str]:
        """The line outputs in ``direction`` some response has on the line at ``hz_per_rpm`` (a ball order's
        second harmonic may share a frequency with another order's first)."""
        target = self._line.get(float(hz_per_rpm), float(hz_per_rpm))
        names = {o for t in self.terms + self.equivalent_terms for o, f in t.line_hz_per_rpm.items()
                 if output_direction(o) == direction and self._line[f] == target}
        return sorted(names, key=lambda o: int(o[1:].split("_")[0]))

    def coupling_lines(self, lines: int) -> list[tuple[float, int, str]]:
        """(frequency per rpm, harmonic, direction) of every distinct line output of harmonics 1..``lines`` of
        the responses: the lines a coupled band is checked against at every speed of the grid. (An outer-race
        equivalent order's lines are every outer order's; the races' pairs, second order, are checked where they
        cross a band, :meth:`allocator.allocation.intermodulation.Intermodulation.race_coupling_speeds`.)"""
        out = {}
        for t in self.terms:
            for o, f in t.line_hz_per_rpm.items():
                m, d = int(o[1:].split("_")[0]), output_direction(o)
                if m <= lines:
                    key = (self._line[f], d)
                    out[key] = min(out.get(key, m), m)
        return sorted((f, m, d) for (f, d), m in out.items())

    def blocks(self, kind: Kind, speed_rpm: float | None, statistical: bool = False,
               direction: str | None = None, hz_per_rpm: float | None = None, line: int | None = None):
        """([(output, M_responses, M_equivalent)], squared): a vibration or coupling requirement's vector is the
        sum over the blocks of M_responses @ y_output + M_equivalent @ y_equivalent_output, and its value that
        vector's squared 2-norm (``squared``) or its one element. RMS kinds: one block of the coherent line sums
        (:meth:`line_matrices`), or in the statistical mode each response's scaled RMS as its own row
        (:meth:`order_scales`); a coupling line: one row of weights per line output on it."""
        kind = Kind(kind)
        if kind.is_rms:
            m_o, m_e, squared = self.linear_map(kind, speed_rpm, statistical)
            return self._by_output(kind.direction, m_o, m_e), squared
        if hz_per_rpm is None:
            outputs = [line_output(line, direction)]
        else:
            outputs = self.coupling_outputs(direction, hz_per_rpm)
        out = []
        for o in outputs:
            if statistical:  # each response on the line its own row, at its mean-square share
                w_o, w_e = self.coupling_weights(direction, hz_per_rpm, o)
                share = np.sqrt([t.mean_square_share for t in self.terms])
                out.append((o, *_own_rows((w_o > 0) * share, (w_e > 0) * 1.0)))
            else:
                w_o, w_e = self.coupling_weights(direction, hz_per_rpm, o if hz_per_rpm is not None else None)
                out.append((o, w_o[None, :], w_e[None, :]))
        return out, statistical

    def _by_output(self, direction: str, m_o: np.ndarray, m_e: np.ndarray) -> list:
        """An RMS requirement's matrix split into one block per output its terms carry it in (the order's RMS; a
        line-resolved surrogate's line outputs), the equivalent orders (their RMS) in a block of their own."""
        names = [t.rms_output(direction) for t in self.terms]
        seen = list(dict.fromkeys(n for n in names if n is not None)) or [RMS_OUTPUT[direction]]
        if seen == [RMS_OUTPUT[direction]]:  # every term on its order's RMS (the selection rule's case)
            return [(seen[0], m_o, m_e)]
        out = [(name, m_o * np.array([n == name for n in names], dtype=float)[None, :], np.zeros_like(m_e))
               for name in seen]
        if m_e.size and np.any(m_e):  # the intermodulation products follow the orders they imitate: their RMS
            out.append((RMS_OUTPUT[direction], np.zeros_like(m_o), m_e))
        return out

    def linear_map(self, kind: Kind, speed_rpm: float | None, statistical: bool = False,
                   direction: str | None = None) -> tuple[np.ndarray, np.ndarray, bool]:
        """(M_orders, M_equivalent, squared) of one output: a vibration or coupling requirement's vector is
        M_orders @ y_orders + M_equivalent @ y_equivalent, and its value that vector's squared 2-norm (``squared``)
        or its one element. The worst-case RMS kinds: the coherent line sums (:meth:`line_matrices`); a coupling
        line of the outer race (``direction`` radial or axial): one row of weights (:meth:`coupling_weights`); the
        statistical mode: each response's and equivalent order's scaled response as its own row
        (:meth:`order_scales`)."""
        kind = Kind(kind)
        if statistical:
            return (*_own_rows(*self.order_scales(kind, speed_rpm)), True)
        if kind.is_rms:
            m_o, m_e = self.line_matrices(kind, speed_rpm)
            return m_o, m_e, True
        w_o, w_e = self.coupling_weights(direction)
        return w_o[None, :], w_e[None, :], False

    def _apply(self, maps, y_orders, y_equivalent):
        m_o, m_e, _ = maps
        v = matvec(m_o, y_orders)
        if y_equivalent is not None and len(self.equivalent_orders):
            v = v + matvec(m_e, y_equivalent)
        return v

    def line_vector(self, kind: Kind, speed_rpm: float, y_orders, y_equivalent=None):
        """Coherent sums per line of the per-response RMS [um] (and of the equivalent orders' responses [um]);
        the 2-norm of this vector is the requirement's value [um or mm/s]."""
        return self._apply(self.linear_map(kind, speed_rpm), y_orders, y_equivalent)

    def rms_squared(self, kind: Kind, speed_rpm: float, y_orders, y_equivalent=None):
        """The requirement's value squared: sum over lines of the squared coherent sums (numpy or CasADi)."""
        v = self.line_vector(kind, speed_rpm, y_orders, y_equivalent)
        if _is_casadi(v):
            import casadi as ca

            return ca.sumsqr(v)
        return float(np.dot(v, v))

    def coupling(self, direction: str, y_line_orders, y_line_equivalent=None):
        """One outer-race line in one direction inside a coupled band: the worst-direction amplitude of the line,
        the coherent sum of the orders' weighted line outputs (see :meth:`coupling_weights`) [um]."""
        return self._apply(self.linear_map(Kind.COUPLING, None, direction=direction), y_line_orders,
                           y_line_equivalent)[0]

    def order_scales(self, kind: Kind, speed_rpm: float) -> tuple[np.ndarray, np.ndarray]:
        """Per response (and equivalent order) the factor from its response to the requirement's unit in the
        statistical mode: 1, or 2 pi f_line x 1e-3 for a velocity limit, times the square root of its mean
        square share (1 / Z for a ball phase pattern)."""
        kind = Kind(kind)
        d = 0 if kind.direction != "axial" else 1

        def scales(terms):  # (a transducer reads a phasor's mean square over random phases as half the orbit's)
            return np.array([(2 * math.pi * t.rms_hz_per_rpm[d] * speed_rpm * 1e-3 if kind.is_velocity else 1.0)
                             * math.sqrt(t.mean_square_share) * t.rms_weights[d] * (t.rms_outputs[d] is not None)
                             for t in terms]) * self._transducer_scale(kind)

        return scales(self.terms), scales(self.equivalent_terms)

    def mean_square_vector(self, kind: Kind, speed_rpm: float, y_orders, y_equivalent=None):
        """The statistical mode's vector (each order's scaled response, then each equivalent order's): its
        squared 2-norm is the mean square of the requirement over independent uniform phases (every phasor's
        cross terms average out), [um or mm/s]. For a coupling line: the orders' line outputs."""
        return self._apply(self.linear_map(kind, speed_rpm, statistical=True), y_orders, y_equivalent)

    def mean_square(self, kind: Kind, speed_rpm: float, y_orders, y_equivalent=None):
        """Squared 2-norm of :meth:`mean_square_vector` (numpy or CasADi)."""
        v = self.mean_square_vector(kind, speed_rpm, y_orders, y_equivalent)
        if _is_casadi(v):
            import casadi as ca

            return ca.sumsqr(v)
        return float(np.dot(v, v))

    @staticmethod
    def roundness(a):
        """FGC1: the worst-case peak-to-valley of the spectrum a [um], 2 sum A_k [um]."""
        return 2.0 * matvec(np.ones((1, _length(a))), a)[0]

    @staticmethod
    def contact(a):
        """The worst-case waviness at one ball, sum A_k [um] (its limit carries the cos(alpha_0))."""
        return matvec(np.ones((1, _length(a))), a)[0]


def _own_rows(s_o: np.ndarray, s_e: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(M_responses, M_equivalent) that put every response, then every equivalent order, on a row of its own,
    scaled by ``s_o`` and ``s_e`` (the statistical mode: no two phasors add coherently)."""
    n_o, n_e = len(s_o), len(s_e)
    return (np.vstack([np.diag(s_o), np.zeros((n_e, n_o))]), np.vstack([np.zeros((n_o, n_e)), np.diag(s_e)]))


def _length(y) -> int:
    if isinstance(y, (list, tuple)):
        return len(y)
    shape = getattr(y, "shape", None)
    if shape is not None:
        return int(shape[0]) if len(shape) else 1
    return int(y.numel())
