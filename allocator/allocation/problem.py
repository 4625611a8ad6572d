"""The tolerance-allocation problem: constraints, bounds and cost over the allowed amplitudes A [um].

One problem for any set of parts (``limits.parts``: the outer race, with the inner race and the balls), sharing
the vibration limits and the coupling bands; the outer race alone is the problem with one part. Every response
is a :class:`~allocator.allocation.combination.Term` of the one combination rule (:mod:`allocator.allocation.combination`,
docs/model.md sections 7 and 7.1), keyed (source, order), with the line it follows:

- an outer-race order k: l Z f_c (l = max(1, round(k / Z))), whirl forward for k = l Z - 1, backward for
  k = l Z + 1;
- an inner-race order k: radially l Z f_i + s f_s, axially l Z f_i, as its surrogate records them;
- a ball order k: three responses, one per bounding phase pattern (in phase: the axial line at k f_b; forward:
  the radial whirl at k f_b + f_c; backward: at k f_b - f_c), each at its own pattern's worst case, which
  together bound every set of ball phases (docs/model.md 4.5).

Every constraint is written normalised, g_c(A) <= 1:
- vibration at a speed s: sum over lines of (the coherent sum of the responses on the line)^2 / limit^2;
- coupling: a line in direction d at speed s whose frequency lies in a coupled band: the coherent sum of the
  responses' line outputs on it / line_limit;
- roundness (FGC1), one per part: the worst-case peak-to-valley 2 sum A_k of that part / its roundness limit;
- contact, one for the bearing: the worst-case loss of approach at one ball, the races' amplitudes plus twice
  the balls' even orders, cos(alpha_0) / (contact_fraction delta_0).
Intermodulation (:mod:`allocator.allocation.intermodulation`) enters the lines of the orders the products imitate. Bounds:
process floors below; above, each surrogate's domain (the largest amplitude without loss of contact) at every
speed of the range.
"""

from __future__ import annotations

import math

import numpy as np

from surrogate.errors import InvalidInputError
from surrogate.model import WavinessSurrogate
from surrogate.protocol import is_surrogate
from surrogate.physics.assembly import Assembly
from surrogate.physics.system import System

from ..settings import PART_WORDS, Settings
from .amplitude_rows import linear_rows, plain_row
from .combination import BACKWARD, FORWARD, CombinationRule, Kind, Term, line_of
from .line_names import line_name, line_resolved_name
from .constraints import (BAND_RTOL, Constraint, contact_limit_um, coupled_bands, distinct_speeds, in_band,
                          speed_grid, warn_unchecked_crossings)
from .diagnosis import check_feasible_at_floors
from .domain import check_covers, equilibrium_for
from .high_orders import RigBands, rig_limit
from .intermodulation import Intermodulation
from .responses import LINE_OUTPUTS, LinearResponse, SurrogateResponse, part_of, sources

WITHOUT_RESPONSES = (Kind.ROUNDNESS, Kind.CONTACT, Kind.RIG_BAND)
"""The requirements written on the amplitudes alone (:meth:`AllocationProblem.linear_rows`), no surrogate
response in them."""


NEGLIGIBLE_UM = 1e-9
"""A response below this at every allowed amplitude [um] (a millionth of the smallest limit anyone sets) is left
out of the constraints' expressions."""

_ATTACHED = ("surrogates", "_nonlinear", "_symbolic", "_constraint_values", "_at_top")
"""What :meth:`AllocationProblem.detached` leaves behind: the surrogates and everything CasADi built from them."""

EXACT_HESSIAN_MAX_TERMS = 64
"""IPOPT's exact Hessian up to this many responses, its L-BFGS approximation above (docs/model.md section 8): the
exact Lagrangian Hessian's graph grows with the responses times the intermodulation products, and on the whole
bearing (165 responses) it took longer to build than the approximation took to converge to the same optimum."""


class AllocationProblem:
    """The allocation of every part of ``settings.limits.parts`` at once (see the module docstring).

    Parameters
    ----------
    system : System
    surrogates : dict source -> WavinessSurrogate, or one WavinessSurrogate
        ``outer``, ``inner`` and ``ball:in_phase``, ``ball:forward``, ``ball:backward`` as the parts need
        (:func:`allocator.allocation.responses.sources`); one surrogate is the outer race's.
    settings : Settings

    Attributes
    ----------
    parts : tuple of str
    columns : list of (part, order)
        The part and order of every allowed amplitude, the decision vector's order (part by part).
    orders : list of int
        The order of every column.
    speeds_rpm : ndarray
        Even grid over the range plus every crossing speed of a coupled band.
    lower, upper : ndarray
        Bounds on A_k [um].
    constraints : list of Constraint
    hessian : str
        IPOPT's ``hessian_approximation``: ``exact`` up to ``EXACT_HESSIAN_MAX_TERMS`` responses, else
        ``limited-memory``; ``yield_tol``: IPOPT's tolerance on a route's spec-yield problem
        (:mod:`allocator.allocation.routes`), 1e-10 with the exact Hessian, 1e-8 with the approximation (at 1e-10 L-BFGS
        stalls at its acceptable level after hundreds of iterations; the cost per good part moved by 2e-6).
    """

    def __init__(self, system: System, surrogates, settings: Settings):
        self.system = system
        self.settings = settings
        lim = settings.limits
        self.parts = tuple(lim.parts)
        if is_surrogate(surrogates):
            surrogates = {"outer": surrogates}
        self.surrogates = dict(surrogates)
        for part in self.parts:
            for src in sources(part):
                if src not in self.surrogates:
                    raise InvalidInputError("surrogates", src, f"is missing: the {PART_WORDS[part]} needs "
                                            f"{', '.join(sources(part))}")
                race = part_of(src)
                s = self.surrogates[src]
                if s.race_ != race or (race == "ball" and s.ball_pattern_ != src.split(":")[1]):
                    raise InvalidInputError(f"surrogates[{src!r}]", f"a {s.part} surrogate",
                                            f"must model {src.replace(':', ' waviness, pattern ')}")
        equilibrium, self.line_resolved, self.load_zone = equilibrium_for(system, self.parts, settings,
                                                                          self.surrogates.get("outer"))
        z = system.bearing.ball_count
        self.ball_count = z
        part_orders = lim.order_list(z)
        self.columns = [(p, k) for p in self.parts for k in part_orders]
        self.rig = RigBands.of(system, settings, self.parts, max(part_orders))  # None without rig limits
        self.low_count = len(self.columns)
        self.columns += list(self.rig.high_orders if self.rig else ())
        self.high_columns = list(range(self.low_count, len(self.columns)))
        self.orders = [k for _, k in self.columns]
        for src in self.sources:
            check_covers(self.surrogates[src], lim, z, "surrogate" if src == "outer" else f"{src} surrogate")
        outer = self.surrogates["outer"]
        asm = Assembly.build(system)
        self.equilibrium = equilibrium
        self.reference = equilibrium.reference(asm)
        self.bpfo_per_rpm = outer.frf_.bpfo_per_rpm
        self.bands = coupled_bands(system, settings, equilibrium, self.bpfo_per_rpm)
        # a line-resolved surrogate resolves lines 1..L one by one: all of them are checked for coupling
        self.coupling_lines = outer.lines_ if self.line_resolved else settings.coupling.lines
        warn_unchecked_crossings(self.bands, lim.speed_range_rpm, self.bpfo_per_rpm, self.coupling_lines,
                                 line_of(max(self.orders), z) + 1)
        self._labels: dict[float, str] = {m * self.bpfo_per_rpm: f"l{m}" for m in range(1, self.coupling_lines + 1)}
        self.statistical = lim.combination == "statistical"
        terms = self._make_terms(self.coupling_lines)
        self.intermodulation = Intermodulation(self.columns[:self.low_count], z, self.bpfo_per_rpm, outer,
                                               self.reference, lim.intermodulation and not self.load_zone)
        # (high orders and a load zone's orders: the linear regime, no products; a tilting shaft's products act as
        # the orders they imitate, through its 5-DOF response)
        equivalent = self.intermodulation.terms(settings.coupling.lines, self._labels)
        self.rule = CombinationRule(terms, equivalent, lim.radial_measure)
        self._own_lines = {self.rule.line_group(f) for f in self._own_lines}
        self._labels = {self.rule.line_group(f): name for f, name in self._labels.items()}
        self.speeds_rpm = self._speeds()
        self.lower = np.array([settings.process.floor(k) for k in self.orders])
        bound = self.contact_limit_um(lim)
        self.upper = np.array([min(float(self.surrogates[src].max_amplitude_um(k, self.speeds_rpm).min())
                                   for src in sources(p)) for p, k in self.columns[:self.low_count]]
                              + [self.rig.upper_um(self.reference.deflection) if self.rig else 0.0]
                              * len(self.high_columns))  # the linear regime's bound
        if self.rig is not None:
            self.rig.calibrate(outer, self.speeds_rpm, z, self.reference.contact_angle)
        self.constraints = self._constraints()
        races = self.intermodulation.race_coupling_constraints(self.bands, settings, self._labels)
        extra = sorted({float(c.speed_rpm) for _, c in races} - set(self.speeds_rpm.tolist()))
        self.linear = LinearResponse.of_surrogates(self.surrogates, np.concatenate([self.speeds_rpm, extra]))
        self.intermodulation.attach(self.linear)
        self.constraints += [c for key, c in races if self.intermodulation.can_bind(key, c, bound)]
        self.reserve: dict[int, float] = {}
        """Constraint index -> the mean square [unit^2] the lines the parts make together take of that RMS
        requirement (:mod:`allocator.allocation.product_reserve`; set by the solve)."""
        self.hessian = "exact" if len(self.terms) <= EXACT_HESSIAN_MAX_TERMS else "limited-memory"
        self.yield_tol = 1e-10 if self.hessian == "exact" else 1e-8

    # ---------------------------------------------------------------- the parts
    @property
    def sources(self) -> list[str]:
        """The surrogates the parts need, each once, in the order of the parts."""
        return [src for p in self.parts for src in sources(p)]

    @property
    def surrogate(self) -> WavinessSurrogate:
        """The outer race's surrogate."""
        return self.surrogates["outer"]

    @property
    def terms(self) -> tuple[Term, ...]:
        """The responses the constraints combine, see :class:`~allocator.allocation.combination.Term`."""
        return self.rule.terms

    @property
    def pairs(self) -> dict:
        """Intermodulation: equivalent key -> the column pairs (i, j) whose product imitates it."""
        return self.intermodulation.pairs

    def part_columns(self, part: str) -> list[int]:
        """Indices of one part's amplitudes in the decision vector."""
        return [j for j, (p, _) in enumerate(self.columns) if p == part]

    def detached(self) -> "AllocationProblem":
        """A copy to pickle for another process (the convex cross-check's): without the surrogates and the
        CasADi graphs, its linear response a table at the problem's speeds (:meth:`LinearResponse.detached`),
        which is all the convex variant reads (a tenth of the surrogates' size; ``benchmarks/bench_allocate.py``
        prints both)."""
        import copy

        self.responses_used()  # every response's negligibility decided while the surrogates are at hand
        twin = copy.copy(self)
        twin.__dict__ = {k: v for k, v in self.__dict__.items() if k not in _ATTACHED}
        twin.linear = self.linear.detached()
        twin.intermodulation = self.intermodulation.detached(twin.linear)
        return twin

    def term_columns(self) -> list[int]:
        """The column (amplitude) of every response."""
        return [t.column for t in self.terms]

    def main_line(self, j: int) -> tuple[int, float]:
        """(l, frequency per rpm [Hz/rpm]) of amplitude ``j``'s main line: l Z f_c (outer race), l Z f_i +/- f_s
        (inner race, the radial line of k = l Z +/- 1 and every order off the ball-pass groups) or l Z f_i (its
        axial line, k = l Z), k f_b + f_c (a ball order k: the forward whirl; the backward one lies 2 f_c below,
        the axial line f_c below)."""
        part, k = self.columns[j]
        model = self.surrogates.get(part)
        if getattr(model, "line_resolved_", False) and j < self.low_count:  # the line it drives most (every one)
            mid = float(self.speeds_rpm[len(self.speeds_rpm) // 2])
            gains = [self.linear.gain((part, k), mid, f"l{m}_radial") for m in range(1, self.coupling_lines + 1)]
            l = int(np.argmax(gains)) + 1
            return l, model.line_hz_per_rpm(k, f"l{l}_radial")
        if part == "outer":
            l = line_of(k, self.ball_count)
            return l, l * self.bpfo_per_rpm
        term = next(t for t in self.terms if t.column == j and (part != "ball" or t.key[0] == "ball:forward"))
        if part == "ball":
            return 1, term.rms_hz_per_rpm[0]
        return line_of(k, self.ball_count), term.rms_hz_per_rpm[1 if k % self.ball_count == 0 else 0]

    def response_key(self, response) -> object:
        """What the CasADi objects built for ``response`` are cached under (on the problem): ``"surrogate"`` for
        the problem's own nonlinear responses (None or that object), else the response's identity."""
        return "surrogate" if response is None or response is self._surrogate_response() else id(response)

    def _surrogate_response(self) -> SurrogateResponse:
        """The nonlinear responses the problem is solved on (one per problem)."""
        if "_nonlinear" not in self.__dict__:
            self._nonlinear = SurrogateResponse(self.surrogates)
        return self._nonlinear

    def plain_row(self, c: Constraint) -> np.ndarray:
        """Roundness or contact as one row over the amplitudes
        (:func:`~allocator.allocation.amplitude_rows.plain_row`)."""
        return plain_row(self, c)

    def linear_rows(self, c: Constraint):
        """The rows a requirement takes straight from the amplitudes, or None
        (:func:`~allocator.allocation.amplitude_rows.linear_rows`)."""
        return linear_rows(self, c)

    def _negligible(self, term: int, speed_rpm: float, output: str) -> bool:
        """True when response ``term``'s ``output`` stays below ``NEGLIGIBLE_UM`` both by its sensitivity and by the
        surrogate at the upper bound (a ball's odd orders change no diameter: every output is zero), so the
        constraints leave it out (decided once per response and kept, so that a detached problem decides alike)."""
        decided = self.__dict__.setdefault("_negligible_decided", {})
        key = (term, float(speed_rpm), output)
        if key not in decided:
            t = self.terms[term]
            top = float(self.upper[t.column])
            if self.linear.gain(t.key, speed_rpm, output) * top >= NEGLIGIBLE_UM:
                decided[key] = False
            else:
                at_top = self.__dict__.setdefault("_at_top", {})
                if t.key not in at_top:
                    src, k = t.key
                    pred = self.surrogates[src].predict(k, np.full(len(self.speeds_rpm), top), self.speeds_rpm)
                    at_top[t.key] = {o: dict(zip(self.speeds_rpm.tolist(), v)) for o, v in pred.values.items()}
                decided[key] = at_top[t.key][output].get(float(speed_rpm), np.inf) < NEGLIGIBLE_UM
        return decided[key]

    def responses_used(self) -> dict[tuple[float, str], list[int]]:
        """(speed, output) -> the responses (term indices) some constraint weighs there, negligible ones left out
        (a coupling line weighs only those on it)."""
        if "_used" not in self.__dict__:
            needed: dict[tuple[float, str], set] = {}
            for c in self.constraints:
                if c.kind in WITHOUT_RESPONSES:
                    continue
                speed = float(c.speed_rpm)
                for key, m_o, _ in self.blocks(c)[0]:
                    needed.setdefault((speed, key), set()).update(
                        t for t in np.flatnonzero(np.any(m_o != 0, axis=0)).tolist()
                        if not self._negligible(t, speed, key))
            self._used = {k: sorted(v) for k, v in needed.items()}
        return self._used

    def line_label(self, hz_per_rpm: float, harmonic: int) -> str:
        """A coupling line in a constraint's name: ``l2`` (the outer race's l Z f_c), ``inner:1Zfi+fs``, ..."""
        return self._labels.get(hz_per_rpm, f"l{harmonic}")

    def _make_terms(self, lines: int) -> tuple[Term, ...]:
        """One response per column, three per ball order (its phase patterns), with the lines their surrogates
        record."""
        z, out = self.ball_count, []
        self._own_lines: set = set()
        for j, (part, k) in enumerate(self.columns[:self.low_count]):
            model = self.surrogates[part] if part != "ball" else None
            if getattr(model, "line_resolved_", False):  # every order on every line (docs/model.md 3.3, 3.4)
                # the statistical mode takes a standing wave's lines as their two halves (random orientation)
                halves = ("plus", "minus") if self.statistical and model.race_ == "outer" else (None,)
                for m in range(1, lines + 1):
                    f = model.line_hz_per_rpm(k, f"l{m}_radial")
                    if part != "outer":
                        self._labels.setdefault(f, line_resolved_name(part, k, f, self.bpfo_per_rpm))
                        self._own_lines.add(f)
                    out.extend(Term.line_resolved(j, (part, k), m, what, f, lines, half)
                               for half in halves for what in ("forward", "backward", "axial"))
                continue
            if part == "outer":
                out.append(Term.outer(j, k, z, self.bpfo_per_rpm, lines))
                continue
            for src in sources(part):
                hz = self.surrogates[src].line_frequencies_hz_per_rpm(k, ("radial_rms", "axial_rms") + LINE_OUTPUTS)
                for name, (f, h, sb) in hz.items():
                    self._labels.setdefault(f, line_name(part, h, sb))
                if part == "inner":
                    r = k % z
                    whirl = FORWARD if r == 1 else BACKWARD if r == z - 1 else None
                    share = 1.0
                else:
                    whirl = {"forward": FORWARD, "backward": BACKWARD}.get(src.split(":")[1])
                    share = 1.0 / z  # random ball phases: |S|^2 has mean Z against Z^2 for the pattern
                out.append(Term(j, (src, k), (hz["radial_rms"][0], hz["axial_rms"][0]), whirl,
                                {o: hz[o][0] for o in LINE_OUTPUTS if int(o[1]) <= lines}, share))
        return tuple(out)

    def _speeds(self) -> np.ndarray:
        """The even grid (or the given speeds) plus every speed where a coupling line meets a band's frequency
        or edge."""
        lim = self.settings.limits
        lo, hi = lim.speed_range_rpm
        speeds = set(lim.speeds_rpm) if lim.speeds_rpm else set(speed_grid(lo, hi, lim.speed_points).tolist())
        for hz_per_rpm, _, _ in self.rule.coupling_lines(self.coupling_lines):
            if hz_per_rpm not in self._own_lines:  # (an inner race's own lines under a load zone: their own speeds)
                speeds.update(self._crossings(hz_per_rpm))
        return distinct_speeds(sorted(speeds))

    def _crossings(self, hz_per_rpm: float) -> set:
        """The speeds in the range where the line at ``hz_per_rpm`` meets a band's frequency or edge [rpm]."""
        lo, hi = self.settings.limits.speed_range_rpm
        out = set()
        for band in self.bands:
            for f in (band["frequency_hz"], band["low_hz"], band["high_hz"]):
                s = f / hz_per_rpm
                if lo * (1 - BAND_RTOL) <= s <= hi * (1 + BAND_RTOL):
                    out.add(float(min(max(s, lo), hi)))  # exact: a band edge is checked on its edge
        return out

    def line_speeds(self, hz_per_rpm: float) -> np.ndarray:
        """The speeds a coupled line is checked at: the problem's, and for an inner race's own line under a load
        zone (hundreds of lines |p Z f_c - k f_s|, each crossing the bands at speeds of its own) its crossings:
        the RMS requirements stay on the problem's grid, which would otherwise take every line's crossings."""
        if hz_per_rpm not in self._own_lines:
            return self.speeds_rpm
        return distinct_speeds(sorted(set(self.speeds_rpm.tolist()) | self._crossings(hz_per_rpm)))

    def contact_limit_um(self, limits) -> float:
        """The contact requirement of ``limits`` as the largest sum of amplitudes [um]."""
        return contact_limit_um(limits.contact_fraction, self.reference, self.system.bearing)

    def pair_matrix(self):
        """(pair indices I, J, equivalent keys, matrix E): equivalent amplitudes = E @ (a[I] * a[J])."""
        return self.intermodulation.pair_matrix()

    def equivalent_amplitudes(self, a) -> dict:
        """Intermodulation: equivalent amplitude [um] of each product (expressions or floats), by key."""
        return self.intermodulation.equivalent_amplitudes(a)

    def equivalent_gains(self, speed_rpm: float, output: str) -> np.ndarray:
        """Sensitivities [um/um] of the intermodulation products' equivalent amplitudes for one output."""
        return self.intermodulation.gains(speed_rpm, output)

    # ---------------------------------------------------------------- structure
    def _constraints(self) -> list[Constraint]:
        lim, cp = self.settings.limits, self.settings.coupling
        out = []
        for s in self.speeds_rpm:
            out.append(Constraint(f"radial@{s:.0f}rpm", Kind.RADIAL, lim.radial_limit_um, "um", s))
            out.append(Constraint(f"axial@{s:.0f}rpm", Kind.AXIAL, lim.axial_limit_um, "um", s))
            if lim.radial_velocity_limit_mm_s:
                out.append(Constraint(f"radial_velocity@{s:.0f}rpm", Kind.RADIAL_VELOCITY,
                                      lim.radial_velocity_limit_mm_s, "mm/s", s))
            if lim.axial_velocity_limit_mm_s:
                out.append(Constraint(f"axial_velocity@{s:.0f}rpm", Kind.AXIAL_VELOCITY,
                                      lim.axial_velocity_limit_mm_s, "mm/s", s))
        lines: dict[float, tuple[int, list[str]]] = {}
        for hz_per_rpm, m, d in self.rule.coupling_lines(self.coupling_lines):
            lines.setdefault(hz_per_rpm, (m, []))[1].append(d)
        for b in self.bands:
            for hz_per_rpm, (l, dirs) in lines.items():
                for s in self.line_speeds(hz_per_rpm):
                    f = hz_per_rpm * s
                    if in_band(f, b["low_hz"], b["high_hz"]):
                        for d in b["directions"]:
                            if d not in dirs:
                                continue
                            out.append(Constraint(
                                f"coupling:{b['frequency_hz']:.1f}Hz:{self.line_label(hz_per_rpm, l)}:{d}@{s:.0f}rpm",
                                Kind.COUPLING, cp.line_limit_um, "um", s,
                                {"line": l, "direction": d, "frequency_hz": f, "band": b["source"],
                                 "band_hz": [b["low_hz"], b["high_hz"]], "hz_per_rpm": hz_per_rpm,
                                 "label": self.line_label(hz_per_rpm, l)}))
        out.extend(self._plain_constraints())
        if self.rig is not None:
            out.extend(self.rig.constraints())
        return out

    def _plain_constraints(self) -> list[Constraint]:
        """Roundness, one requirement per part (FGC1 on each part's own drawing), and contact, one for the
        bearing (the worst-case loss of approach at one ball)."""
        lim = self.settings.limits
        out = [Constraint(f"roundness:{p}", Kind.ROUNDNESS, lim.roundness_um(p), "um", None, {"part": p})
               for p in self.parts]
        out.append(Constraint("contact", Kind.CONTACT, self.contact_limit_um(lim), "um", None,
                              {"meaning": "largest loss of approach at one ball: the races' amplitudes + 2 x the "
                                          "balls' even orders"}))
        return out

    def upper_bounds(self, settings: Settings | None = None) -> np.ndarray:
        """ubg of the normalised constraints for (possibly changed) limit values; the structure is fixed.

        Constraints are normalised by the limits the problem was built with; a what-if with other limit values
        only changes these bounds, so a built solver is reused.
        """
        settings = settings or self.settings
        lim, cp = settings.limits, settings.coupling
        values = {Kind.RADIAL: lim.radial_limit_um, Kind.AXIAL: lim.axial_limit_um,
                  Kind.RADIAL_VELOCITY: lim.radial_velocity_limit_mm_s,
                  Kind.AXIAL_VELOCITY: lim.axial_velocity_limit_mm_s, Kind.COUPLING: cp.line_limit_um,
                  Kind.ROUNDNESS: lim.roundness_limit_um,
                  Kind.CONTACT: self.contact_limit_um(lim)}
        out = []
        for i, c in enumerate(self.constraints):
            part = (c.detail or {}).get("part") if c.kind == Kind.ROUNDNESS else None
            if c.kind == Kind.RIG_BAND:
                value = rig_limit(settings, c)
            else:
                value = lim.roundness_um(part) if part else values[c.kind]
            if i in self.reserve:  # the products' share of an RMS requirement: the rule gets the rest
                value = math.sqrt(max(value ** 2 - self.reserve[i], 0.0))
            ratio = value / c.limit
            out.append(ratio ** 2 if self.squared(c) else ratio)
        return np.array(out)

    def band_covers_range(self, band: dict, hz_per_rpm: float) -> bool:
        """True when the line at ``hz_per_rpm`` [Hz/rpm] stays inside ``band`` over the whole speed range."""
        lo, hi = self.settings.limits.speed_range_rpm
        f_lo, f_hi = hz_per_rpm * lo, hz_per_rpm * hi
        return band["low_hz"] <= f_lo and f_hi <= band["high_hz"]

    # ---------------------------------------------------------------- expressions
    def squared(self, c: Constraint) -> bool:
        """True when the constraint is written as a square (value / limit)^2 <= 1: the RMS kinds, and in the
        statistical mode the coupling lines too."""
        return c.kind.is_rms or c.kind == Kind.RIG_BAND or (self.statistical and c.kind == Kind.COUPLING)

    def constraint_vector(self, a, response, kappa2=None):
        """Normalised constraints g(A) as one CasADi column (same order as ``self.constraints``), by the one
        combination rule (:meth:`~allocator.allocation.combination.CombinationRule.linear_map`), vectorised: every response
        the constraints use is one expression ``y`` (:meth:`SurrogateResponse.rows`), every requirement's vector
        a block of rows of V = R_y y + R_p (a_i a_j) + R_a a (intermodulation products and amplitudes), and
        g = S_sq (V o V) + S_lin V. A few dozen vector operations whatever the size of the problem, so that
        CasADi's exact Hessian of it stays cheap to build and to evaluate. ``kappa2``: the statistical
        mode's calibrated quantile factors, one per constraint (a CasADi symbol or numbers)."""
        import casadi as ca

        n = len(self.orders)
        terms = self.terms
        term_columns = self.term_columns()
        # y holds, per (speed, output), the responses some constraint weighs (a coupling line weighs only those
        # on it): index[(speed, output)] maps a response to its row of y
        index: dict[tuple[float, str], dict[int, int]] = {}
        rows, columns = [], []
        for (speed, key), used in self.responses_used().items():
            index[(speed, key)] = {t: len(rows) + m for m, t in enumerate(used)}
            rows.extend((terms[t].key, speed, key) for t in used)
            columns.extend(term_columns[t] for t in used)
        if self.pairs:
            i_idx, j_idx, _, e = self.pair_matrix()
        trip = {"y": ([], [], []), "p": ([], [], []), "a": ([], [], [])}
        owner, squared_row = [], []  # per row of V: its constraint, and whether it enters squared

        def put(name, block, col0=0):
            r, q = np.nonzero(block)
            trip[name][0].extend(r + len(owner))
            trip[name][1].extend(q + col0)
            trip[name][2].extend(block[r, q])

        for i_c, c in enumerate(self.constraints):
            n_rows, squared = 0, self.squared(c)
            if c.kind not in WITHOUT_RESPONSES:
                blocks, squared = self.blocks(c)  # (one constraint's at a time: a line-resolved rule's are large)
                for key, m_o, m_e in blocks:
                    where = index[(float(c.speed_rpm), key)]
                    for r, q in zip(*np.nonzero(m_o)):
                        if q in where:  # not a negligible response
                            trip["y"][0].append(r + len(owner))
                            trip["y"][1].append(where[q])
                            trip["y"][2].append(m_o[r, q] / c.limit)
                    if self.pairs:
                        put("p", (m_e * self.equivalent_gains(c.speed_rpm, key)) @ e / c.limit)
                n_rows = blocks[0][1].shape[0]
            extra = self.linear_rows(c)
            if extra is not None and extra.shape[0]:
                coo = extra.tocoo()
                trip["a"][0].extend(coo.row + len(owner) + n_rows)
                trip["a"][1].extend(coo.col)
                trip["a"][2].extend(coo.data / c.limit)
                n_rows += extra.shape[0]
            owner.extend([i_c] * n_rows)
            squared_row.extend([squared] * n_rows)

        n_v, n_c = len(owner), len(self.constraints)

        def sparse(r, q, v, n_rows, n_cols):
            return ca.DM.triplet([int(x) for x in r], [int(x) for x in q], ca.DM([float(x) for x in v]), n_rows,
                                 n_cols)

        def summing(sq):  # S: each constraint the sum of its rows of V (or of their squares)
            picked = [r for r in range(n_v) if squared_row[r] == sq]
            return sparse([owner[r] for r in picked], picked, [1.0] * len(picked), n_c, n_v)

        v = ca.mtimes(sparse(*trip["y"], n_v, len(rows)), response.rows(a, columns, rows))
        v = v + ca.mtimes(sparse(*trip["a"], n_v, n), a)
        if self.pairs:
            v = v + ca.mtimes(sparse(*trip["p"], n_v, len(i_idx)), a[i_idx] * a[j_idx])
        g = ca.mtimes(summing(True), v * v) + ca.mtimes(summing(False), v)
        if self.statistical and kappa2 is not None:  # the calibrated factors scale every requirement but these
            mask = ca.DM([0.0 if c.kind in WITHOUT_RESPONSES else 1.0 for c in self.constraints])
            g = g * (mask * kappa2 + (1.0 - mask))
        return g

    def blocks(self, c: "Constraint"):
        """The rule's blocks of a vibration or coupling constraint (:meth:`CombinationRule.blocks`)."""
        return self.rule.blocks(c.kind, c.speed_rpm, self.statistical, c.detail.get("direction"),
                                c.detail.get("hz_per_rpm"), c.detail.get("line"))

    def _normalised(self, i_c: int, c: "Constraint", a, y_of, kappa2):
        """One constraint's normalised value by the combination rule, in numpy: ``y_of(c, output, m_o)`` gives the
        responses a block weighs and the equivalent orders' (or None) for one output."""
        if c.kind in (Kind.ROUNDNESS, Kind.CONTACT):
            return float(self.plain_row(c) @ a) / c.limit
        v, squared = np.zeros(0), True
        if c.kind != Kind.RIG_BAND:
            blocks, squared = self.blocks(c)
            v = 0.0
            for key, m_o, m_e in blocks:
                y, y_eq = y_of(c, key, m_o)
                v = v + m_o @ y + (m_e @ y_eq if y_eq is not None and m_e.size else 0.0)
        extra = self.linear_rows(c)
        if extra is not None and extra.shape[0]:
            v = np.concatenate([np.atleast_1d(v), extra @ a])
        if not squared:
            return float(v[0]) / c.limit
        value = float(np.dot(v, v)) / c.limit ** 2
        return kappa2[i_c] * value if self.statistical and c.kind != Kind.RIG_BAND else value

    def unit_factors(self) -> np.ndarray:
        """The statistical factors kappa^2 = 1 for every constraint: the mean square itself (and, in the
        worst-case mode, what every evaluation uses)."""
        return np.ones(len(self.constraints))

    def linear_constraint_values(self, a: np.ndarray, response=None, kappa2=None) -> np.ndarray:
        """Normalised g(A) in plain numpy with linear responses (the rule evaluated without CasADi or cvxpy);
        ``kappa2``: the statistical mode's calibrated factors, one per constraint (default 1: uncalibrated)."""
        response = response or self.linear
        kappa2 = self.unit_factors() if kappa2 is None else kappa2
        a = np.asarray(a, dtype=float)
        eq = np.array(list(self.equivalent_amplitudes(a).values())) if self.pairs else None

        a_terms = a[self.term_columns()]

        def y_of(c, key, m_o):
            y = self.weighed_gains(response, c, key, m_o) * a_terms
            return y, None if eq is None else self.equivalent_gains(c.speed_rpm, key) * eq

        return np.array([self._normalised(i_c, c, a, y_of, kappa2) for i_c, c in enumerate(self.constraints)],
                        dtype=float)

    def weighed_gains(self, response, c: "Constraint", output: str, m_o: np.ndarray) -> np.ndarray:
        """The responses' sensitivities for ``output`` at ``c``'s speed, one per term: those the block ``m_o``
        weighs, 0 for the others (which need not have the output: a races' pair line is no response's)."""
        g = np.zeros(len(self.terms))
        for t in np.flatnonzero(np.any(m_o != 0, axis=0)):
            if not self._negligible(int(t), c.speed_rpm, output):  # as the CasADi expressions leave it out
                g[t] = response.gain(self.terms[t].key, c.speed_rpm, output)
        return g

    def cost_expression(self, a):
        import casadi as ca

        cost = self.settings.cost
        return ca.sum1(ca.vertcat(*[cost.value(a[j], np_=ca) for j in range(len(self.orders))]))

    def symbolic(self, response=None):
        """(a, g, f): the MX decision vector, the normalised constraints and the cost, built once per response."""
        import casadi as ca

        response = response or self._surrogate_response()
        key = self.response_key(response)
        cache = self.__dict__.setdefault("_symbolic", {})
        if key not in cache:
            # MX: the responses are a few vector operations, whose exact Hessian CasADi builds ten times faster
            # than the per-constraint SX graph of the same problem
            a = ca.MX.sym("a", len(self.orders))
            kappa2 = ca.MX.sym("kappa2", len(self.constraints))
            # dense: a check whose every response is negligible (a coupled line only the balls' odd orders or
            # orders beyond the allocated ones would drive) is a structural zero IPOPT refuses in g
            g = ca.densify(self.constraint_vector(a, response, kappa2))
            cache[key] = (a, g, self.cost_expression(a), kappa2, response)
        return cache[key][:4]

    def evaluator(self, response=None):
        """(A, kappa2=None) -> (normalised g, cost, dg/dA) for reporting and diagnosis (CasADi; ``kappa2`` the
        statistical factors of the solve, default 1). :func:`allocator.allocation.solvers.evaluator_of` keeps one
        per problem and reuses the Jacobian IPOPT built."""
        import casadi as ca

        a, g, f, kappa2 = self.symbolic(response)
        fun = ca.Function("evaluate", [a, kappa2], [g, f, ca.jacobian(g, a)], ["a", "kappa2"], ["g", "cost", "dg"])
        return lambda amplitudes, factors=None: fun(amplitudes, self.unit_factors() if factors is None else factors)

    def constraint_values(self, response=None):
        """(A, kappa2=None) -> the normalised constraints g (a numpy vector; no derivatives): what a feasibility
        check or a bisection asks, at a fraction of the evaluator's cost."""
        import casadi as ca

        cache = self.__dict__.setdefault("_constraint_values", {})
        key = self.response_key(response)
        if key not in cache:
            a, g, _, kappa2 = self.symbolic(response)
            fun = ca.Function("constraints", [a, kappa2], [g])
            cache[key] = lambda amplitudes, factors=None: np.array(
                fun(amplitudes, self.unit_factors() if factors is None else factors)).ravel()
        return cache[key]

    # ---------------------------------------------------------------- diagnosis
    def check_feasible_at_floors(self, response=None, settings: Settings | None = None, lower=None, upper=None,
                                 kappa2=None) -> None:
        """Raise :class:`InfeasibleError` when even parts at the process floors (``lower``, default the problem's)
        break a requirement, naming the requirement, its key and the numbers
        (:func:`allocator.allocation.diagnosis.check_feasible_at_floors`)."""
        check_feasible_at_floors(self, response, settings, lower, upper, kappa2)

    def physical(self, c: Constraint, g: float) -> float:
        """Undo the normalisation: the constraint's value in its own unit."""
        if self.squared(c):
            return math.sqrt(max(g, 0.0)) * c.limit
        return g * c.limit

    def worst_per_kind(self, values: np.ndarray, limits: np.ndarray) -> dict[str, tuple[int, float]]:
        """For each kind of constraint, the index of its most used one and the fraction used (value / limit)."""
        out: dict[str, tuple[int, float]] = {}
        for i, (c, val, lim) in enumerate(zip(self.constraints, values, limits)):
            used = float(val / lim) if lim > 0 else math.inf
            if c.kind not in out or used > out[c.kind][1]:
                out[c.kind] = (i, used)
        return out

    def physical_values(self, g: np.ndarray) -> np.ndarray:
        return np.array([self.physical(c, x) for c, x in zip(self.constraints, g)])
