"""The tolerance-allocation problem: constraints, bounds and cost over the allowed amplitudes A_k [um].

How orders combine: :mod:`allocator.combination` (the one rule; docs/model.md section 7), checked by
``wavetol verify``. Intermodulation: through the curvature of the Hertz law every pair of orders a != b acts,
to second order, like waviness of orders |a - b| and a + b with amplitude A_a A_b cos(alpha) / (4 delta_0)
(docs/model.md section 4.2). With ``limits.intermodulation`` (default on) these equivalent amplitudes, through
the small-amplitude sensitivity of the order they imitate, enter that order's line. Without them a spectrum of
many orders at their allowed amplitudes exceeds the axial limit by a few per cent in ``wavetol verify``.

Every constraint is written normalised, g_c(A) <= 1:
- vibration at a speed s: sum_l (sum_{k in l} y_k(A_k, s))^2 / limit^2;
- coupling: a line l in direction d at speed s whose frequency l f_bp(s) lies in a coupled band:
  sum_k y_k,l,d(A_k, s) / line_limit;
- roundness (FGC1): the worst-case peak-to-valley 2 sum A_k / roundness_limit;
- contact: sum A_k cos(alpha_0) / (contact_fraction delta_0).
Bounds: process floors below; above, the surrogate's domain (the largest amplitude without loss of contact)
at every speed of the range.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from surrogate.physics.assembly import Assembly, static_equilibrium
from surrogate.errors import InvalidInputError
from surrogate.model import WavinessSurrogate
from surrogate.physics.system import System

from .combination import CombinationRule, Kind, Term, equivalent_key_order, line_of
from .settings import Settings

DIRECTIONS = ("radial", "axial")


NEGLIGIBLE_UM = 1e-9
"""A response below this at every allowed amplitude [um] (a millionth of the smallest limit anyone sets) is left
out of the constraints' expressions."""

BAND_RTOL = 1e-9
"""Relative tolerance of band membership: a line computed at a band-edge speed lies on the edge to rounding."""


def in_band(frequency_hz: float, low_hz: float, high_hz: float) -> bool:
    """True when a line frequency lies inside a coupled band, its edges included (to ``BAND_RTOL``)."""
    return low_hz * (1 - BAND_RTOL) <= frequency_hz <= high_hz * (1 + BAND_RTOL)


def intermodulation_coefficient(asm: Assembly) -> float:
    """g [1/um]: two orders a, b act, to second order, like waviness of orders |a - b| and a + b of amplitude
    g A_a A_b (the Hertz curvature, docs/model.md section 4.2)."""
    return math.cos(asm.preload_contact_angle) / (4.0 * asm.preload_deflection * 1e6)


def contact_limit_um(contact_fraction: float, preload_deflection_um: float, contact_angle: float) -> float:
    """The contact requirement as the largest sum of amplitudes [um]: a waviness reaching it takes
    ``contact_fraction`` of the preload approach at the unloaded contact angle."""
    return contact_fraction * preload_deflection_um / math.cos(contact_angle)


def speed_grid(lo: float, hi: float, points: int) -> np.ndarray:
    """The even speed grid of a range [rpm]: both ends and every multiple of a 1-2-5 step at or below
    (hi - lo) / (points - 1) in between. Grids of nested ranges with the same step are nested, so a wider range
    checks every speed a narrower one did (and its cost never falls)."""
    if hi <= lo:
        return np.array([lo])
    if points <= 1:
        return np.array([lo, hi])
    return stepped_grid(lo, hi, grid_step(lo, hi, points))


def grid_step(lo: float, hi: float, points: int) -> float:
    """The 1-2-5 step [rpm] at or below (hi - lo) / (points - 1)."""
    raw = (hi - lo) / (points - 1)
    decade = 10.0 ** math.floor(math.log10(raw))
    return max(m * decade for m in (1.0, 2.0, 5.0) if m * decade <= raw * (1 + 1e-12))


def stepped_grid(lo: float, hi: float, step: float) -> np.ndarray:
    """lo, every multiple of ``step`` strictly inside (lo, hi), and hi [rpm]."""
    inner = step * np.arange(math.floor(lo / step) + 1, math.ceil(hi / step))
    inner = inner[(inner > lo * (1 + BAND_RTOL)) & (inner < hi * (1 - BAND_RTOL))]
    return np.concatenate([[lo], inner, [hi]])


def _distinct(speeds: list[float]) -> np.ndarray:
    """Sorted speeds [rpm] without near-duplicates (closer than BAND_RTOL relative): the first of each kept."""
    out: list[float] = []
    for s in speeds:
        if not out or s > out[-1] * (1 + BAND_RTOL):
            out.append(s)
    return np.array(out)


def check_covers(surrogate: WavinessSurrogate, limits, ball_count: int, name: str = "surrogate") -> None:
    """Refuse limits whose orders or speed range the surrogate ``name`` was not trained on, naming the key."""
    orders = limits.order_list(ball_count)
    trained = set(int(k) for k in surrogate.orders_)
    missing = [k for k in orders if k not in trained]
    if missing:
        raise InvalidInputError("limits.orders" if limits.orders else "limits.order_max",
                                list(limits.orders) if limits.orders else limits.top_order(ball_count),
                                f"orders {missing[0]}..{missing[-1]} are not in the {name} "
                                f"(trained {min(trained)}-{max(trained)})")
    lo, hi = limits.speed_range_rpm
    s_lo, s_hi = float(surrogate.speeds_rpm_[0]), float(surrogate.speeds_rpm_[-1])
    if lo < s_lo * (1 - 1e-12) or hi > s_hi * (1 + 1e-12):
        raise InvalidInputError("limits.speed_range_rpm", [lo, hi],
                                f"must lie inside the {name}'s trained speeds {s_lo:g}-{s_hi:g} rpm")


class InfeasibleError(InvalidInputError):
    """Requirements that no allowed spectrum can meet; the message names the constraint and the numbers."""


@dataclass(frozen=True)
class Constraint:
    """One normalised constraint g(A) <= 1."""

    name: str
    kind: Kind
    limit: float  # in the unit below
    unit: str
    speed_rpm: float | None = None
    detail: dict = field(default_factory=dict)


class LinearResponse:
    """Responses proportional to amplitude: y = g A (the surrogate's small-amplitude sensitivities).

    Parameters
    ----------
    gains : callable(order, rpm, output) -> float
        Sensitivity [um/um] of an output (``radial_rms``, ``l1_axial``, ...).
    """

    def __init__(self, gains):
        self._gains = gains
        self._cache = {}

    def gain(self, order, rpm, output) -> float:
        key = (order, float(rpm), output)
        if key not in self._cache:
            self._cache[key] = float(self._gains(order, rpm, output))
        return self._cache[key]

    def rows(self, a, columns, rows):
        """The outputs ``rows`` = (order, rpm, output) as one CasADi column: gain x amplitude (see
        :meth:`surrogate.model.WavinessSurrogate.casadi_rows`)."""
        import casadi as ca

        gains = [self.gain(order, rpm, name) for order, rpm, name in rows]
        return ca.DM(gains) * ca.vec(a[list(columns)])  # (a column also for a single order)

    @classmethod
    def of_surrogate(cls, surrogate: WavinessSurrogate, rpms=None) -> "LinearResponse":
        """Sensitivities of the surrogate; ``rpms`` precomputes every order at those speeds in one pass."""
        table = surrogate.sensitivity_table(surrogate.orders_, rpms) if rpms is not None else {}
        return cls(SurrogateGains(surrogate, table))

    def detached(self) -> "LinearResponse":
        """The same gains without the surrogate behind them (a table: what was computed so far), to pickle for
        another process; asking it for a gain outside the table is an error, not a silent value."""
        twin = LinearResponse(self._gains.detached())
        twin._cache = dict(self._cache)
        return twin


class SurrogateGains:
    """``gains(order, rpm, output)`` of a surrogate, from a table computed in one pass and filled on demand."""

    def __init__(self, surrogate: WavinessSurrogate | None, table: dict):
        self.surrogate = surrogate
        self.table = table

    def __call__(self, order, rpm, output) -> float:
        key = (int(order), float(rpm))
        if key not in self.table:
            if self.surrogate is None:
                raise KeyError(f"order {key[0]} at {key[1]:g} rpm: not in the table of a detached linear response")
            self.table.update(self.surrogate.sensitivity_table([order], [rpm]))
        return self.table[key][output]

    def detached(self) -> "SurrogateGains":
        return SurrogateGains(None, dict(self.table))


class SurrogateResponse:
    """The nonlinear surrogate, as CasADi expressions."""

    def __init__(self, surrogate: WavinessSurrogate):
        self.surrogate = surrogate

    def rows(self, a, columns, rows):
        return self.surrogate.casadi_rows(a, columns, rows)


_ATTACHED = ("surrogate", "surrogates", "_nonlinear", "_symbolic", "_nlpsol", "_evaluators", "_constraint_values",
             "_nlp_jacobian")
"""What :meth:`AllocationProblem.detached` leaves behind: the surrogates and everything CasADi built from them."""


class AllocationProblem:
    """The problem for one system, surrogate and settings (see the module docstring).

    ``hessian``: IPOPT's ``hessian_approximation``, ``exact`` (CasADi builds the Lagrangian's Hessian: 9-12
    iterations) or ``limited-memory`` (see :class:`allocator.whole_bearing.WholeBearingProblem`);
    ``yield_tol``: IPOPT's tolerance on a route's spec-yield problem (:mod:`allocator.routes`).

    Attributes
    ----------
    orders : list of int
    speeds_rpm : ndarray
        Even grid over the range plus every crossing speed of a coupled band.
    lower, upper : ndarray
        Bounds on A_k [um].
    constraints : list of Constraint
    """

    hessian = "exact"
    yield_tol = 1e-10

    def __init__(self, system: System, surrogate: WavinessSurrogate, settings: Settings):
        self.system = system
        self.surrogate = surrogate
        self.settings = settings
        lim = settings.limits
        if len(lim.parts) > 1:
            raise InvalidInputError("limits.parts", ",".join(lim.parts), "are allocated by the whole-bearing problem "
                                    "(allocator.allocate builds it); this job allocates the outer race alone: give "
                                    "limits.parts = [\"outer\"]")
        z = system.bearing.ball_count
        self.orders = lim.order_list(z)
        check_covers(surrogate, lim, z)
        self.ball_count = z
        self.line_of = {k: line_of(k, z) for k in self.orders}
        asm = Assembly.build(system)
        self.equilibrium = static_equilibrium(asm)
        self.preload_deflection_um = asm.preload_deflection * 1e6
        self.bpfo_per_rpm = surrogate.frf_.bpfo_per_rpm
        self.bands = self._bands()
        self.intermodulation_coefficient = intermodulation_coefficient(asm)  # [1/um]
        self.pairs = self._pairs() if settings.limits.intermodulation else {}
        self.rule = CombinationRule(tuple(self.orders), z, self.bpfo_per_rpm, tuple(sorted(self.pairs)))
        self.speeds_rpm = self._speeds()
        self.lower = np.array([settings.process.floor(k) for k in self.orders])
        self.upper = np.array([float(surrogate.max_amplitude_um(k, self.speeds_rpm).min()) for k in self.orders])
        self.constraints = self._constraints()
        self._linear = LinearResponse.of_surrogate(surrogate, self.speeds_rpm)
        self.statistical = lim.combination == "statistical"
        self.kappa2 = np.ones(len(self.constraints))
        """Statistical mode: per constraint, the calibrated p-quantile of value^2 over its mean square."""

    # ------------------------------------------------------------- what a whole-bearing problem changes
    parts = ("outer",)
    """The parts whose waviness the problem allocates (:class:`~allocator.whole_bearing.WholeBearingProblem`: more)."""

    @property
    def columns(self) -> list[tuple[str, int]]:
        """(part, order) of every allowed amplitude, the decision vector's order."""
        return [("outer", k) for k in self.orders]

    @property
    def terms(self) -> tuple[Term, ...]:
        """The responses the constraints combine (one per order here), see :class:`~allocator.combination.Term`."""
        return self.rule.terms

    def detached(self) -> "AllocationProblem":
        """A copy to pickle for another process (the convex cross-check's): without the surrogates and the
        CasADi graphs, its linear response a table at the problem's speeds (:meth:`LinearResponse.detached`),
        which is all the convex variant reads: 0.18 MB pickled for the outer race (1.4 MB for the whole bearing)
        against its surrogate's 10.6 MB."""
        import copy

        twin = copy.copy(self)
        twin.__dict__ = {k: v for k, v in self.__dict__.items() if k not in _ATTACHED}
        twin._linear = self._linear.detached()
        return twin

    def _term_columns(self) -> list[int]:
        return [t.column for t in self.terms]

    def main_line(self, j: int) -> tuple[int, float]:
        """(l, frequency per rpm [Hz/rpm]) of the line amplitude ``j`` drives most: l Z f_c for the outer race."""
        l = self.line_of[self.orders[j]]
        return l, l * self.bpfo_per_rpm

    def response_key(self, response) -> object:
        """What the CasADi objects built for ``response`` are cached under (on the problem): ``"surrogate"`` for
        the problem's own nonlinear responses (None or that object), else the response's identity."""
        return "surrogate" if response is None or response is self._surrogate_response() else id(response)

    def _surrogate_response(self) -> "SurrogateResponse":
        """The nonlinear responses the problem is solved on (one per problem)."""
        if "_nonlinear" not in self.__dict__:
            self._nonlinear = SurrogateResponse(self.surrogate)
        return self._nonlinear

    def _plain_row(self, c: "Constraint") -> np.ndarray:
        """Roundness (2 sum A_k) and contact (sum A_k) as one row over the amplitudes [um / um]."""
        n = len(self.orders)
        return np.full(n, 2.0) if c.kind == Kind.ROUNDNESS else np.ones(n)

    def _negligible(self, term: int, speed_rpm: float, output: str) -> bool:
        """True when response ``term``'s ``output`` stays below ``NEGLIGIBLE_UM`` at every allowed amplitude, so
        the constraints leave it out (none here; the balls' odd orders in a whole-bearing problem)."""
        return False

    def _line_label(self, hz_per_rpm: float, harmonic: int) -> str:
        """A coupling line in a constraint's name: ``l2`` (the outer race's l Z f_c)."""
        return f"l{harmonic}"

    def _intermodulating(self) -> list[int]:
        """Indices of the orders whose pairs intermodulate (budgeted through the outer race's sensitivities)."""
        return list(range(len(self.orders)))

    def _speeds(self) -> np.ndarray:
        """The even grid (or the given speeds) plus every speed where a coupling line meets a band's frequency
        or edge."""
        lim = self.settings.limits
        lo, hi = lim.speed_range_rpm
        speeds = set(lim.speeds_rpm) if lim.speeds_rpm else set(speed_grid(lo, hi, lim.speed_points).tolist())
        for band in self.bands:
            for hz_per_rpm, _, _ in self.rule.coupling_lines(self.settings.coupling.lines):
                for f in (band["frequency_hz"], band["low_hz"], band["high_hz"]):
                    s = f / hz_per_rpm
                    if lo * (1 - BAND_RTOL) <= s <= hi * (1 + BAND_RTOL):
                        speeds.add(float(min(max(s, lo), hi)))  # exact: a band edge is checked on its edge
        return _distinct(sorted(speeds))

    def contact_limit_um(self, limits) -> float:
        """The contact requirement of ``limits`` as the largest sum of amplitudes [um]."""
        return contact_limit_um(limits.contact_fraction, self.preload_deflection_um, self.system.bearing.contact_angle)

    def _pairs(self) -> dict[int, list[tuple[int, int]]]:
        """Equivalent order n -> index pairs (i, j), i < j, of allocated orders with |a - b| = n or a + b = n."""
        trained = set(int(k) for k in self.surrogate.orders_)
        out: dict[int, list[tuple[int, int]]] = {}
        cols = self._intermodulating()
        for m, i in enumerate(cols):
            a = self.orders[i]
            for j in cols[m + 1:]:
                b = self.orders[j]
                for n in {b - a, a + b}:
                    if n in trained:
                        out.setdefault(n, []).append((i, j))
        return out

    def _pair_matrix(self):
        """(pair indices I, J, equivalent orders, matrix E): equivalent amplitudes = E @ (a[I] * a[J])."""
        if "_pair_matrix_cache" not in self.__dict__:
            pairs = sorted({p for ps in self.pairs.values() for p in ps})
            index = {p: m for m, p in enumerate(pairs)}
            eq_orders = sorted(self.pairs, key=equivalent_key_order)
            e = np.zeros((len(eq_orders), len(pairs)))
            for r, n in enumerate(eq_orders):
                for p in self.pairs[n]:
                    e[r, index[p]] += self.intermodulation_coefficient
            self._pair_matrix_cache = ([p[0] for p in pairs], [p[1] for p in pairs], eq_orders, e)
        return self._pair_matrix_cache

    def equivalent_amplitudes(self, a, np_=np) -> dict[int, object]:
        """Intermodulation: equivalent amplitude [um] of each imitated order n (expressions or floats)."""
        if not self.pairs:
            return {}
        i, j, eq_orders, e = self._pair_matrix()
        if isinstance(a, np.ndarray):
            vec = e @ (a[i] * a[j])
            return {n: float(x) for n, x in zip(eq_orders, vec)}
        import casadi as ca

        vec = ca.mtimes(ca.DM(e), a[i] * a[j])
        return {n: vec[r] for r, n in enumerate(eq_orders)}

    def equivalent_gains(self, speed_rpm: float, output: str) -> np.ndarray:
        """Small-amplitude sensitivities [um/um] of the orders imitated by intermodulation, for one output."""
        _, _, eq_orders, _ = self._pair_matrix()
        return np.array([self._linear.gain(n, speed_rpm, output) for n in eq_orders])

    # ---------------------------------------------------------------- structure
    def _bands(self) -> list[dict]:
        c = self.settings.coupling
        out = []
        if c.natural_margin > 0:
            for d in DIRECTIONS:
                f = self.equilibrium.natural_frequency(d)
                out.append({"source": f"natural {d} mode", "frequency_hz": f, "margin": c.natural_margin,
                            "directions": (d,)})
        for i, b in enumerate(c.avoid):
            out.append({"source": f"coupling.avoid[{i}]", "frequency_hz": b.frequency_hz, "margin": b.margin,
                        "directions": DIRECTIONS})
        for b in out:
            b["low_hz"] = b["frequency_hz"] * (1 - b["margin"])
            b["high_hz"] = b["frequency_hz"] * (1 + b["margin"])
        return out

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
        for hz_per_rpm, m, d in self.rule.coupling_lines(cp.lines):
            lines.setdefault(hz_per_rpm, (m, []))[1].append(d)
        for b in self.bands:
            for hz_per_rpm, (l, dirs) in lines.items():
                for s in self.speeds_rpm:
                    f = hz_per_rpm * s
                    if in_band(f, b["low_hz"], b["high_hz"]):
                        for d in b["directions"]:
                            if d not in dirs:
                                continue
                            out.append(Constraint(
                                f"coupling:{b['frequency_hz']:.1f}Hz:{self._line_label(hz_per_rpm, l)}:{d}@{s:.0f}rpm",
                                Kind.COUPLING, cp.line_limit_um, "um", s,
                                {"line": l, "direction": d, "frequency_hz": f, "band": b["source"],
                                 "band_hz": [b["low_hz"], b["high_hz"]], "hz_per_rpm": hz_per_rpm,
                                 "label": self._line_label(hz_per_rpm, l)}))
        out.extend(self._plain_constraints())
        return out

    def _plain_constraints(self) -> list[Constraint]:
        lim = self.settings.limits
        return [Constraint("roundness", Kind.ROUNDNESS, lim.roundness_limit_um, "um"),
                Constraint("contact", Kind.CONTACT, self.contact_limit_um(lim), "um", None,
                           {"meaning": "largest sum of amplitudes"})]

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
        for c in self.constraints:
            part = (c.detail or {}).get("part") if c.kind == Kind.ROUNDNESS else None
            ratio = (lim.roundness_um(part) if part else values[c.kind]) / c.limit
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
        return c.kind.is_rms or (self.statistical and c.kind == Kind.COUPLING)

    def constraint_vector(self, a, response, kappa2=None):
        """Normalised constraints g(A) as one CasADi column (same order as ``self.constraints``), by the one
        combination rule (:meth:`~allocator.combination.CombinationRule.linear_map`), vectorised: every response
        the constraints use is one expression ``y`` (:meth:`SurrogateResponse.rows`), every requirement's vector
        a block of rows of V = R_y y + R_p (a_i a_j) + R_a a (intermodulation products and amplitudes), and
        g = S_sq (V o V) + S_lin V. A few dozen vector operations whatever the size of the problem: the exact
        Hessian is built in about 0.2 s and evaluated in a few milliseconds. ``kappa2``: the statistical
        mode's calibrated quantile factors, one per constraint (a CasADi symbol or numbers)."""
        import casadi as ca

        n = len(self.orders)
        plain = (Kind.ROUNDNESS, Kind.CONTACT)
        terms = self.terms
        term_columns = self._term_columns()
        # y holds, per (speed, output), the responses some constraint weighs (a coupling line weighs only those
        # on it): index[(speed, output)] maps a response to its row of y
        blocks_of = {i_c: self._blocks(c) for i_c, c in enumerate(self.constraints) if c.kind not in plain}
        needed: dict[tuple[float, str], set] = {}
        for i_c, (blocks, _) in blocks_of.items():
            for key, m_o, _ in blocks:
                speed = float(self.constraints[i_c].speed_rpm)
                needed.setdefault((speed, key), set()).update(
                    t for t in np.flatnonzero(np.any(m_o != 0, axis=0)).tolist() if not self._negligible(t, speed, key))
        index: dict[tuple[float, str], dict[int, int]] = {}
        rows, columns = [], []
        for (speed, key), used in needed.items():
            index[(speed, key)] = {t: len(rows) + m for m, t in enumerate(sorted(used))}
            rows.extend((terms[t].key, speed, key) for t in sorted(used))
            columns.extend(term_columns[t] for t in sorted(used))
        if self.pairs:
            i_idx, j_idx, _, e = self._pair_matrix()
        trip = {"y": ([], [], []), "p": ([], [], []), "a": ([], [], [])}
        owner, squared_row = [], []  # per row of V: its constraint, and whether it enters squared

        def put(name, block, col0=0):
            r, q = np.nonzero(block)
            trip[name][0].extend(r + len(owner))
            trip[name][1].extend(q + col0)
            trip[name][2].extend(block[r, q])

        for i_c, c in enumerate(self.constraints):
            if c.kind in plain:
                block = self._plain_row(c)[None, :] / c.limit
                put("a", block)
                squared = False
            else:
                blocks, squared = blocks_of[i_c]
                for key, m_o, m_e in blocks:
                    where = index[(float(c.speed_rpm), key)]
                    for r, q in zip(*np.nonzero(m_o)):
                        if q in where:  # not a negligible response
                            trip["y"][0].append(r + len(owner))
                            trip["y"][1].append(where[q])
                            trip["y"][2].append(m_o[r, q] / c.limit)
                    if self.pairs:
                        put("p", (m_e * self.equivalent_gains(c.speed_rpm, key)) @ e / c.limit)
                block = blocks[0][1]
            owner.extend([i_c] * block.shape[0])
            squared_row.extend([squared] * block.shape[0])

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
            mask = ca.DM([0.0 if c.kind in plain else 1.0 for c in self.constraints])
            g = g * (mask * kappa2 + (1.0 - mask))
        return g

    def _blocks(self, c: "Constraint"):
        """The rule's blocks of a vibration or coupling constraint (:meth:`CombinationRule.blocks`)."""
        return self.rule.blocks(c.kind, c.speed_rpm, self.statistical, c.detail.get("direction"),
                                c.detail.get("hz_per_rpm"), c.detail.get("line"))

    def _normalised(self, i_c: int, c: "Constraint", a, y_of, kappa2):
        """One constraint's normalised value by the combination rule, in numpy: ``y_of(c, output, m_o)`` gives the
        responses a block weighs and the equivalent orders' (or None) for one output."""
        if c.kind in (Kind.ROUNDNESS, Kind.CONTACT):
            return float(self._plain_row(c) @ a) / c.limit
        blocks, squared = self._blocks(c)
        v = 0.0
        for key, m_o, m_e in blocks:
            y, y_eq = y_of(c, key, m_o)
            v = v + m_o @ y + (m_e @ y_eq if y_eq is not None and m_e.size else 0.0)
        if not squared:
            return float(v[0]) / c.limit
        value = float(np.dot(v, v)) / c.limit ** 2
        return kappa2[i_c] * value if self.statistical else value

    def linear_constraint_values(self, a: np.ndarray, response=None, kappa2=None) -> np.ndarray:
        """Normalised g(A) in plain numpy with linear responses (the rule evaluated without CasADi or cvxpy);
        ``kappa2``: the statistical factors to use (default the problem's own)."""
        response = response or self._linear
        kappa2 = self.kappa2 if kappa2 is None else kappa2
        a = np.asarray(a, dtype=float)
        eq = np.array(list(self.equivalent_amplitudes(a).values())) if self.pairs else None

        a_terms = a[self._term_columns()]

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
            # MX: the responses are a few vector operations, whose exact Hessian CasADi builds in about 0.2 s
            # (the per-constraint SX graph of the same problem took 2 s)
            a = ca.MX.sym("a", len(self.orders))
            kappa2 = ca.MX.sym("kappa2", len(self.constraints))
            # dense: a check whose every response is negligible (a coupled line only the balls' odd orders or
            # orders beyond the allocated ones would drive) is a structural zero IPOPT refuses in g
            g = ca.densify(self.constraint_vector(a, response, kappa2))
            cache[key] = (a, g, self.cost_expression(a), kappa2, response)
        return cache[key][:4]

    def _evaluator_cached(self, response=None):
        cache = self.__dict__.setdefault("_evaluators", {})
        key = self.response_key(response)
        if key not in cache:
            cache[key] = self.evaluator(response)
        return cache[key]

    def evaluator(self, response=None):
        """A -> (normalised g, cost, dg/dA) for reporting and diagnosis (CasADi, evaluated with the problem's
        current statistical factors ``kappa2``). Once IPOPT's problem is built its constraint Jacobian is reused
        (:func:`allocator.solvers.ipopt_solver` leaves it here; on the whole bearing differentiating the graph
        once more took 0.2 s)."""
        import casadi as ca

        a, g, f, kappa2 = self.symbolic(response)
        key = self.response_key(response)
        jacobian = self.__dict__.get("_nlp_jacobian", {}).get(key)
        if jacobian is not None:
            cost = ca.Function("cost", [a], [f])

            def evaluate(amplitudes):
                values, dg = jacobian(amplitudes, self.kappa2)
                return values, cost(amplitudes), dg

            return evaluate
        fun = ca.Function("evaluate", [a, kappa2], [g, f, ca.jacobian(g, a)], ["a", "kappa2"], ["g", "cost", "dg"])
        return lambda amplitudes: fun(amplitudes, self.kappa2)

    def constraint_values(self, response=None):
        """A -> the normalised constraints g (a numpy vector; no derivatives): what a feasibility check or a
        bisection asks, at a seventh of the evaluator's cost on the whole bearing (1 against 7 ms)."""
        import casadi as ca

        cache = self.__dict__.setdefault("_constraint_values", {})
        key = self.response_key(response)
        if key not in cache:
            a, g, _, kappa2 = self.symbolic(response)
            fun = ca.Function("constraints", [a, kappa2], [g])
            cache[key] = lambda amplitudes: np.array(fun(amplitudes, self.kappa2)).ravel()
        return cache[key]

    # ---------------------------------------------------------------- diagnosis
    def check_feasible_at_floors(self, response=None, settings: Settings | None = None) -> None:
        """Raise :class:`InfeasibleError` when even parts at the process floors break a requirement."""
        bad_bounds = np.flatnonzero(self.lower > self.upper)
        if bad_bounds.size:
            j = int(bad_bounds[0])
            k = self.orders[j]
            raise InfeasibleError(f"process.floor (order {k})", self.lower[j],
                                  f"exceeds {self.upper[j]:.3g} um, the largest amplitude at which no ball loses "
                                  "contact somewhere in the speed range")
        g = self.constraint_values(response)(self.lower)
        ubg = self.upper_bounds(settings)
        worst = int(np.argmax(g / ubg))
        if g[worst] > ubg[worst] * (1.0 + 1e-9):
            c = self.constraints[worst]
            value = self._physical(c, g[worst])
            limit = self._physical(c, ubg[worst])
            lim_s = (settings or self.settings).limits
            if c.kind == Kind.COUPLING:  # a line in a band: the speed range put it there
                band = next(b for b in self.bands if b["source"] == c.detail["band"])
                lo, hi = lim_s.speed_range_rpm
                where = ("holds the whole speed range" if self.band_covers_range(band, c.detail["hz_per_rpm"]) else
                         f"is crossed at {c.speed_rpm:.0f} rpm")
                raise InfeasibleError(
                    "limits.speed_range_rpm", f"{lo:g}:{hi:g}",
                    f"cannot be met: the {c.detail['direction']} {self._line_words(c)} meets the "
                    f"{_band_words(band)} at {band['frequency_hz']:.1f} Hz "
                    f"(band {band['low_hz']:.1f}-{band['high_hz']:.1f} Hz, which {where}) and reaches "
                    f"{value:.4g} {c.unit} there against the coupling limit {limit:.4g} {c.unit} even with every "
                    "order at its process floor; narrow the speed range, move the band, or raise "
                    "coupling.line_limit_um")
            key = c.kind.config_key
            shown = {Kind.CONTACT: lim_s.contact_fraction, Kind.ROUNDNESS: lim_s.roundness_limit_um}.get(c.kind, limit)
            part = (c.detail or {}).get("part") if c.kind == Kind.ROUNDNESS else None
            if part and dict(lim_s.part_roundness_um).get(part) is not None:
                key, shown = f"limits.part_roundness_um.{part}", lim_s.roundness_um(part)
            raise InfeasibleError(key, float(f"{shown:.6g}"),
                                  f"cannot be met: {c.name} reaches {value:.4g} {c.unit} (limit {limit:.4g} "
                                  f"{c.unit}) even with every order at its process floor")

    def _line_words(self, c: Constraint) -> str:
        """A coupling constraint's line in words: ``l = 2 ball-pass line`` (the outer race's)."""
        return f"l = {c.detail['line']} ball-pass line"

    def _physical(self, c: Constraint, g: float) -> float:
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
        return np.array([self._physical(c, x) for c, x in zip(self.constraints, g)])


def _band_words(band: dict) -> str:
    """A coupled band in words: the bearing's own natural frequency, or the component frequency of the config."""
    if band["source"].startswith("natural "):
        return f"shaft's {band['source'].split()[1]} natural frequency"
    return f"avoided frequency {band['source']}"
