"""The whole bearing: outer race, inner race and balls allocated together (docs/model.md section 8).

One optimisation over the orders of every listed part (``limits.parts``), sharing the vibration limits and the
coupling bands. Every response is a :class:`~allocator.combination.Term` of the one combination rule, with the
line it follows:

- an outer-race order k: l Z f_c (l = max(1, round(k / Z))), whirl forward for k = l Z - 1, backward for
  k = l Z + 1;
- an inner-race order k: radially l Z f_i + s f_s (s = +1 forward for k = l Z + 1, s = -1 backward for
  k = l Z - 1), axially l Z f_i; its lines as the inner-race surrogate records them;
- a ball order k: three responses, one per bounding phase pattern (in phase: the axial line at k f_b; forward:
  the radial whirl at k f_b + f_c; backward: at k f_b - f_c), each at its own pattern's worst case. Every set of
  ball phases puts at most that much into each line at once (|S_0|, |S_1|, |S_-1| <= Z, docs/model.md 4.5), so
  the worst case of the three together bounds every part with balls of that spectrum.

Responses on one line (same frequency and, radially, whirl) add coherently, different lines in mean square: an
inner-race line and an outer-race line add in mean square unless their frequencies coincide, which the rule
checks numerically (to 1e-9). Roundness is one requirement per part (FGC1 on each part's own drawing); contact
is one requirement for the bearing: the worst-case loss of approach at one ball is the sum of the outer race's
amplitudes, the inner race's and twice the ball's even orders (a ball's diameter changes by twice its even
orders and not at all by its odd ones). Intermodulation is budgeted among the outer race's orders, as for the
outer race alone.
"""

from __future__ import annotations

import math

import numpy as np

from surrogate.errors import InvalidInputError
from surrogate.model import OUTPUTS, QUANTITIES, WavinessSurrogate
from surrogate.physics.assembly import Assembly, static_equilibrium
from surrogate.physics.system import System
from surrogate.physics.waviness import BALL_PATTERNS

from .combination import BACKWARD, FORWARD, CombinationRule, Kind, Term, equivalent_key_order, line_of
from .problem import (NEGLIGIBLE_UM, AllocationProblem, Constraint, LinearResponse, SurrogateResponse,
                      check_covers, in_band, intermodulation_coefficient)
from .settings import PART_WORDS, PARTS, Settings, part_possessive

LINE_OUTPUTS = tuple(o for o in OUTPUTS if o.startswith("l"))


def sources(part: str) -> list[str]:
    """The surrogates a part needs: its own (``outer``, ``inner``), or one per ball phase pattern (``ball:P``)."""
    return [f"ball:{p}" for p in BALL_PATTERNS] if part == "ball" else [part]


def builtin_part_surrogates(parts) -> dict[str, WavinessSurrogate]:
    """The built-in Table 1 surrogate of every source of ``parts`` (see :func:`sources`)."""
    from surrogate.builtin import builtin_surrogate

    out = {}
    for part in parts:
        for src in sources(part):
            race, _, pattern = src.partition(":")
            out[src] = builtin_surrogate(race, pattern or None)
    return out


class PartResponse(SurrogateResponse):
    """The nonlinear responses of several surrogates as one CasADi column: each row ``(key, rpm, output)`` goes
    to the surrogate its key names (an int: the outer race's order; ``(source, order)`` otherwise)."""

    def __init__(self, surrogates: dict[str, WavinessSurrogate]):
        self.surrogates = surrogates
        self.surrogate = surrogates["outer"]

    def rows(self, a, columns, rows):
        import casadi as ca

        groups: dict[str, list[int]] = {}
        for i, (key, _, _) in enumerate(rows):
            groups.setdefault("outer" if isinstance(key, (int, np.integer)) else key[0], []).append(i)
        parts, order = [], []
        for src, idx in groups.items():
            sub = [(rows[i][0] if src == "outer" else rows[i][0][1], rows[i][1], rows[i][2]) for i in idx]
            parts.append(self.surrogates[src].casadi_rows(a, [columns[i] for i in idx], sub))
            order.extend(idx)
        stacked = ca.vertcat(*parts)
        n = len(rows)
        perm = ca.DM.triplet(order, list(range(n)), ca.DM.ones(n), n, n)  # row order[p] <- stacked row p
        return ca.mtimes(perm, stacked)


def _linear_of(surrogates: dict[str, WavinessSurrogate], rpms) -> LinearResponse:
    """Small-amplitude sensitivities of every source, keyed like :class:`PartResponse` rows."""
    return LinearResponse(PartGains({src: LinearResponse.of_surrogate(s, rpms) for src, s in surrogates.items()}))


class PartGains:
    """``gains(key, rpm, output)`` of every source: ``key`` an outer-race order or a (source, order) pair."""

    def __init__(self, each: dict[str, LinearResponse]):
        self.each = each

    def __call__(self, key, rpm, output) -> float:
        src, order = ("outer", key) if isinstance(key, (int, np.integer)) else key
        return self.each[src].gain(order, rpm, output)

    def detached(self) -> "PartGains":
        return PartGains({src: r.detached() for src, r in self.each.items()})


class WholeBearingProblem(AllocationProblem):
    """The allocation of every part of ``settings.limits.parts`` at once (see the module docstring).

    IPOPT approximates the Hessian (L-BFGS): with the races' 136 pair products the exact one took 0.83 s to
    build for 12 iterations in 0.49 s; the approximation builds in 0.28 s and takes 34 iterations in 0.53 s to
    the same optimum (amplitudes to 2e-13, multipliers to 1e-12 of their size; with binding vibration limits
    15 against 85 iterations, 0.62 against 1.07 s; Table 1). A route's spec yield (``--process``) is solved to
    1e-8: at 1e-10 IPOPT took 365 iterations (17 s) to stop at its acceptable level, at 1e-8 41 (1.7 s), the cost
    per good bearing 2e-6 higher (Table 1, superfinishing on both rings).

    Parameters
    ----------
    system : System
    surrogates : dict source -> WavinessSurrogate
        ``outer``, ``inner`` and ``ball:in_phase``, ``ball:forward``, ``ball:backward`` as the parts need
        (:func:`builtin_part_surrogates` for Table 1).
    settings : Settings

    Attributes
    ----------
    orders : list of int
        The order of every allowed amplitude (the outer race's, then the inner race's, then the balls').
    columns : list of (part, order)
    """

    hessian = "limited-memory"
    yield_tol = 1e-8

    def __init__(self, system: System, surrogates: dict[str, WavinessSurrogate], settings: Settings):
        self.system = system
        self.settings = settings
        lim = settings.limits
        self.parts = tuple(lim.parts)
        self.surrogates = dict(surrogates)
        for part in self.parts:
            for src in sources(part):
                if src not in self.surrogates:
                    raise InvalidInputError("surrogates", src, f"is missing: the {PART_WORDS[part]} needs "
                                            f"{', '.join(sources(part))}")
                race = src.split(":")[0]
                s = self.surrogates[src]
                if s.race_ != race or (race == "ball" and s.ball_pattern_ != src.split(":")[1]):
                    raise InvalidInputError(f"surrogates[{src!r}]", f"a {s.part} surrogate",
                                            f"must model {src.replace(':', ' waviness, pattern ')}")
        self.surrogate = self.surrogates["outer"]
        self.axial_frf = self.surrogate.frf_  # the races' pairs move through it (kept by a detached problem)
        self.outer_trained = frozenset(int(k) for k in self.surrogate.orders_)  # and are gauged by these
        z = system.bearing.ball_count
        self.ball_count = z
        part_orders = lim.order_list(z)
        self._columns = [(p, k) for p in self.parts for k in part_orders]
        self.orders = [k for _, k in self._columns]
        for src in sorted({src for p in self.parts for src in sources(p)}):
            check_covers(self.surrogates[src], lim, z, f"{src} surrogate")
        self.line_of = {k: line_of(k, z) for k in part_orders}
        asm = Assembly.build(system)
        self.equilibrium = static_equilibrium(asm)
        self.preload_deflection_um = asm.preload_deflection * 1e6
        self.bpfo_per_rpm = self.surrogate.frf_.bpfo_per_rpm
        self.bands = self._bands()
        self.intermodulation_coefficient = intermodulation_coefficient(asm)
        self._labels: dict[float, str] = {}
        self.pairs = {**self._pairs(), **self._race_pairs()} if lim.intermodulation else {}
        terms = self._make_terms(settings.coupling.lines)
        outer = [k for p, k in self._columns if p == "outer"]
        keys = tuple(sorted(self.pairs, key=equivalent_key_order))
        self.rule = CombinationRule(tuple(outer), z, self.bpfo_per_rpm, keys, terms=terms,
                                    equivalent_terms=tuple(self._equivalent_term(key, settings.coupling.lines)
                                                           for key in keys))
        self._labels = {self.rule._line[f]: name for f, name in self._labels.items()}
        self.speeds_rpm = self._speeds()
        self.lower = np.array([settings.process.floor(k) for k in self.orders])
        self.upper = np.array([min(float(self.surrogates[src].max_amplitude_um(k, self.speeds_rpm).min())
                                   for src in sources(p)) for p, k in self._columns])
        self.constraints = self._constraints()
        races = self._race_coupling_constraints()
        extra = sorted({float(c.speed_rpm) for _, c in races} - set(self.speeds_rpm.tolist()))
        self._linear = _linear_of(self.surrogates, np.concatenate([self.speeds_rpm, extra]))
        self.constraints += [c for key, c in races if self._race_check_can_bind(key, c)]
        self.statistical = lim.combination == "statistical"
        self.kappa2 = np.ones(len(self.constraints))

    # ---------------------------------------------------------------- the parts
    @property
    def columns(self) -> list[tuple[str, int]]:
        return list(self._columns)

    def part_columns(self, part: str) -> list[int]:
        """Indices of one part's amplitudes in the decision vector."""
        return [j for j, (p, _) in enumerate(self._columns) if p == part]

    def main_line(self, j: int) -> tuple[int, float]:
        """(l, frequency per rpm [Hz/rpm]) of amplitude ``j``'s main line: l Z f_c (outer race), l Z f_i +/- f_s
        (inner race, the radial line of k = l Z +/- 1 and every order off the ball-pass groups) or l Z f_i (its
        axial line, k = l Z), k f_b + f_c (a ball order k: the forward whirl; the backward one lies 2 f_c below,
        the axial line f_c below)."""
        part, k = self._columns[j]
        if part == "outer":
            return super().main_line(j)
        term = next(t for t in self.terms if t.column == j and (part != "ball" or t.key[0] == "ball:forward"))
        if part == "ball":
            return 1, term.rms_hz_per_rpm[0]
        return line_of(k, self.ball_count), term.rms_hz_per_rpm[1 if k % self.ball_count == 0 else 0]

    def roundness_only_um(self, settings: Settings | None = None) -> np.ndarray:
        """What roundness and contact alone would allow each amplitude [um] (FGC2's reference): the cost model's
        optimum under the plain requirements only (every vibration and coupling limit dropped), by IPOPT."""
        import casadi as ca

        settings = settings or self.settings
        plain = [i for i, c in enumerate(self.constraints) if c.kind in (Kind.ROUNDNESS, Kind.CONTACT)]
        rows = np.array([self._plain_row(self.constraints[i]) / self.constraints[i].limit for i in plain])
        a = ca.MX.sym("a", len(self.orders))
        nlp = {"x": a, "f": self.cost_expression(a), "g": ca.mtimes(ca.DM(rows), a)}
        solver = ca.nlpsol("roundness_only", "ipopt", nlp, {"ipopt.print_level": 0, "print_time": False,
                                                             "ipopt.sb": "yes", "ipopt.tol": 1e-10})
        ubg = self.upper_bounds(settings)[plain]
        sol = solver(x0=self.lower, lbx=self.lower, ubx=self.upper, lbg=-np.inf, ubg=ubg)
        if not solver.stats().get("success", False):
            from surrogate.errors import SolverError

            raise SolverError(f"IPOPT (roundness-only reference) failed: {solver.stats().get('return_status')}; "
                              "no spec written")
        return np.array(sol["x"]).ravel()

    def _surrogate_response(self) -> SurrogateResponse:
        if "_nonlinear" not in self.__dict__:
            self._nonlinear = PartResponse(self.surrogates)
        return self._nonlinear

    def _intermodulating(self) -> list[int]:
        return self.part_columns("outer")

    # ---------------------------------------------------------------- the races' intermodulation
    def _race_pairs(self) -> dict[tuple, list[tuple[int, int]]]:
        """("races", a, b) -> [(i, j)]: each outer-race order a and inner-race order b with a + b = l Z (columns
        i, j), whose product drives an axial line of its own at |l Z f_c - b f_s| (docs/model.md section 7.2)."""
        if "inner" not in self.parts:
            return {}
        z, out = self.ball_count, {}
        for i in self.part_columns("outer"):
            a = self._columns[i][1]
            for j in self.part_columns("inner"):
                b = self._columns[j][1]
                if (a + b) % z == 0 and self._race_line_hz_per_rpm(a, b) > 0:
                    out[("races", a, b)] = [(i, j)]
        return out

    def _race_gauge(self, l: int) -> int:
        """The outer-race order that gauges a races' pair of line l: l Z where the outer surrogate knows it, else
        the highest multiple of Z it knows. The ball sum's axial force per unit waviness, the response over the
        axial FRF at the line, is the same for every l (2.65e7 per um on Table 1 for l = 1-5, to four digits,
        at 4000-6000 rpm), so the highest known one carries it to the lines above."""
        z, trained = self.ball_count, self.outer_trained
        if l * z in trained:
            return l * z
        return max(m * z for m in range(1, l) if m * z in trained)

    def _race_line_hz_per_rpm(self, a: int, b: int) -> float:
        """|l Z f_c - b f_s| per rpm [Hz/rpm] of the races' pair (a, b), a + b = l Z."""
        return abs((a + b) // self.ball_count * self.bpfo_per_rpm - b / 60.0)

    def race_coupling_speeds(self, hz_per_rpm: float, band: dict) -> list[float]:
        """Where a races' pair line at ``hz_per_rpm`` is checked in ``band``: at the band's frequency (a natural
        mode's peak) and edges where the line meets them inside the speed range, and at the range's ends when it
        is in the band there. Not at every speed of the grid: each pair's line is a second-order line of its
        own, and a grid speed for each would multiply the problem's speeds (26 -> 71 on Table 1)."""
        lo, hi = self.settings.limits.speed_range_rpm
        out = set()
        for f in (band["frequency_hz"], band["low_hz"], band["high_hz"]):
            s = f / hz_per_rpm
            if lo <= s <= hi:
                out.add(float(s))
        for s in (lo, hi):
            if in_band(hz_per_rpm * s, band["low_hz"], band["high_hz"]):
                out.add(float(s))
        return sorted(out)

    def _race_coupling_constraints(self) -> list[tuple[tuple, Constraint]]:
        """(pair, constraint): the coupling requirement on the races' pair lines in every band with an axial
        direction (a pair drives no radial line), at :meth:`race_coupling_speeds`."""
        cp, out = self.settings.coupling, []
        for key, term in zip(self.rule.equivalent_orders, self.rule.equivalent_terms):
            if isinstance(key, int) or not term.line_hz_per_rpm:
                continue
            (output, hz_per_rpm), = term.line_hz_per_rpm.items()
            l = int(output[1:].split("_")[0])
            label = self._labels[hz_per_rpm]
            for b in self.bands:
                if "axial" not in b["directions"]:
                    continue
                for s in self.race_coupling_speeds(hz_per_rpm, b):
                    out.append((key, Constraint(
                        f"coupling:{b['frequency_hz']:.1f}Hz:{label}:axial@{s:.0f}rpm", Kind.COUPLING,
                        cp.line_limit_um, "um", s,
                        {"line": l, "direction": "axial", "frequency_hz": hz_per_rpm * s, "band": b["source"],
                         "band_hz": [b["low_hz"], b["high_hz"]], "hz_per_rpm": hz_per_rpm, "label": label})))
        return out

    def _race_check_can_bind(self, key: tuple, c: Constraint) -> bool:
        """False when the line of the races' pair ``key`` provably stays below its limit in ``c``: the contact
        requirement holds A_a + A_b within its limit C, so A_a A_b <= C^2 / 4 and the line within gain g C^2 / 4
        (on Table 1 this drops the 96 checks in the 571 Hz band, at most 0.52 of the limit, and keeps the 20 at
        the axial mode)."""
        gain = self._equivalent_gain(key, c.speed_rpm, f"l{c.detail['line']}_axial")
        bound = gain * self.intermodulation_coefficient * self.contact_limit_um(self.settings.limits) ** 2 / 4.0
        return bound >= c.limit

    def _equivalent_term(self, key, lines: int) -> Term:
        """The line an intermodulation product follows: an outer-race order's (an int key), or for the races'
        pair ("races", a, b) its own axial line (no radial response; a line output l{l}_axial for the coupled
        bands, whatever l: the pair's line lies low, |l Z f_c - b f_s|)."""
        z = self.ball_count
        if isinstance(key, int):
            return Term.outer(-1, key, z, self.bpfo_per_rpm, lines)
        _, a, b = key
        l, hz = (a + b) // z, self._race_line_hz_per_rpm(a, b)
        self._labels.setdefault(hz, f"races:{l}Zfc-{b}fs")
        return Term(-1, key, (hz, hz), None, {f"l{l}_axial": hz})

    def equivalent_gains(self, speed_rpm: float, output: str) -> np.ndarray:
        """Sensitivities [um/um] of the intermodulation products' equivalent amplitudes for one output: an outer
        order's own; for the races' pair (a, b) the outer race's order l Z on its line l (the same selection by
        the ball sum), moved from l Z f_c to the pair's frequency f_ab through the axial frequency response:
        gain(l Z) |H_ax(f_ab)| / |H_ax(l Z f_c)| (above the outer surrogate's orders, its highest multiple of Z:
        :meth:`_race_gauge`). A pair drives the axial direction only."""
        _, _, keys, _ = self._pair_matrix()
        return np.array([self._equivalent_gain(key, speed_rpm, output) for key in keys])

    def _equivalent_gain(self, key, speed_rpm: float, output: str) -> float:
        """One intermodulation product's sensitivity (see :meth:`equivalent_gains`)."""
        if isinstance(key, int):  # an outer order has no output on a pair's line (l4_axial, ...)
            return self._linear.gain(key, speed_rpm, output) if output in OUTPUTS else 0.0
        _, a, b = key
        l = (a + b) // self.ball_count
        if output not in ("axial_rms", f"l{l}_axial"):
            return 0.0
        gauge, frf = self._race_gauge(l), self.axial_frf
        move = math.exp(frf.log_gain_hz("axial", self._race_line_hz_per_rpm(a, b) * speed_rpm)
                        - frf.log_gain_hz("axial", gauge // self.ball_count * self.bpfo_per_rpm * speed_rpm))
        if output == "axial_rms" or (gauge == a + b and output in LINE_OUTPUTS):
            return self._linear.gain(gauge, speed_rpm, output) * move
        # a line the surrogate has no output for: the gauge's one line, sqrt(2) times its RMS
        return math.sqrt(2.0) * self._linear.gain(gauge, speed_rpm, "axial_rms") * move

    def _make_terms(self, lines: int) -> tuple[Term, ...]:
        z, out = self.ball_count, []
        for m in range(1, lines + 1):
            self._labels[m * self.bpfo_per_rpm] = f"l{m}"
        for j, (part, k) in enumerate(self._columns):
            if part == "outer":
                out.append(Term.outer(j, k, z, self.bpfo_per_rpm, lines))
                continue
            for src in sources(part):
                s = self.surrogates[src]
                i = s._order_index(k)
                hz = {}
                for name in ("radial_rms", "axial_rms") + LINE_OUTPUTS:
                    o = QUANTITIES.index(name)
                    h, sb = int(s.harmonic_[i, o]), int(s.sideband_[i, o])
                    hz[name] = s.frf_.line_hz_per_rpm(h, sb)
                    self._labels.setdefault(hz[name], _line_name(part, h, sb))
                if part == "inner":
                    r = k % z
                    whirl = FORWARD if r == 1 else BACKWARD if r == z - 1 else None
                    share = 1.0
                else:
                    pattern = src.split(":")[1]
                    whirl = {"forward": FORWARD, "backward": BACKWARD}.get(pattern)
                    share = 1.0 / z  # random ball phases: |S|^2 has mean Z against Z^2 for the pattern
                out.append(Term(j, (src, k), (hz["radial_rms"], hz["axial_rms"]), whirl,
                                {o: hz[o] for o in LINE_OUTPUTS if int(o[1]) <= lines}, share))
        return tuple(out)

    def _negligible(self, term: int, speed_rpm: float, output: str) -> bool:
        """A ball or inner-race response whose output stays below ``NEGLIGIBLE_UM`` both by its sensitivity and by
        the surrogate at the upper bound (a ball's odd orders change no diameter: every output is zero)."""
        t = self.terms[term]
        if isinstance(t.key, (int, np.integer)):
            return False
        top = float(self.upper[t.column])
        if self._linear.gain(t.key, speed_rpm, output) * top >= NEGLIGIBLE_UM:
            return False
        cache = self.__dict__.setdefault("_at_top", {})
        if t.key not in cache:
            src, k = t.key
            pred = self.surrogates[src].predict(k, np.full(len(self.speeds_rpm), top), self.speeds_rpm)
            cache[t.key] = {o: dict(zip(self.speeds_rpm.tolist(), v)) for o, v in pred.values.items()}
        return cache[t.key][output].get(float(speed_rpm), np.inf) < NEGLIGIBLE_UM

    def _line_label(self, hz_per_rpm: float, harmonic: int) -> str:
        return self._labels.get(hz_per_rpm, f"l{harmonic}")

    def _line_words(self, c: Constraint) -> str:
        label = c.detail.get("label", "")
        if label.startswith("l"):
            return super()._line_words(c)
        part, _, formula = label.partition(":")
        if part == "races":
            return f"races' intermodulation line {formula}"
        return f"{part_possessive(part)} line {formula}"

    def _plain_constraints(self) -> list[Constraint]:
        lim = self.settings.limits
        out = [Constraint(f"roundness:{p}", Kind.ROUNDNESS, lim.roundness_um(p), "um", None, {"part": p})
               for p in self.parts]
        out.append(Constraint("contact", Kind.CONTACT, self.contact_limit_um(lim), "um", None,
                              {"meaning": "largest loss of approach at one ball: outer + inner + 2 x the balls' "
                                          "even orders"}))
        return out

    def _plain_row(self, c: Constraint) -> np.ndarray:
        if c.kind == Kind.ROUNDNESS:
            return np.array([2.0 if p == c.detail["part"] else 0.0 for p, _ in self._columns])
        return np.array([contact_weight(p, k) for p, k in self._columns])


def contact_weight(part: str, order: int) -> float:
    """How much of an amplitude [um] of ``part``'s order reaches the approach of one ball's contacts: 1 on a race,
    2 for an even ball order (both of its contacts), 0 for an odd one (it changes no diameter)."""
    if part != "ball":
        return 1.0
    return 2.0 if order % 2 == 0 else 0.0


def _line_name(part: str, harmonic: int, sideband: int) -> str:
    """``inner:1Zfi+fs``, ``inner:2Zfi``, ``ball:2fb+fc``, ``ball:4fb``: a line in a constraint's name."""
    sign = {1: "+", -1: "-", 0: ""}[int(math.copysign(1, sideband)) if sideband else 0]
    if part == "inner":
        base = "" if harmonic == 0 else f"{harmonic}Zfi"
        side = f"{sign}fs" if sideband else ""
        return f"inner:{base}{side}".replace(":+", ":")
    side = f"{sign}fc" if sideband else ""
    return f"ball:{harmonic}fb{side}"


__all__ = ["PARTS", "WholeBearingProblem", "builtin_part_surrogates", "contact_weight", "sources"]
