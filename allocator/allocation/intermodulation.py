"""Intermodulation: the products of two orders' amplitudes that act like a waviness of their own.

Through the curvature of the Hertz law every pair of outer-race orders a != b acts, to second order, like
waviness of orders |a - b| and a + b with amplitude g A_a A_b, g = cos(alpha_0) / (4 delta_0) (docs/model.md
section 4.2); these equivalent amplitudes, through the small-amplitude sensitivity of the order they imitate,
enter that order's line. An outer-race order a and an inner-race order b with a + b = l Z drive an axial line of
their own at |l Z f_c - b f_s| (the ball sum selects it, section 7.2). Without them a spectrum of many orders at
their allowed amplitudes exceeds the axial limit by a few per cent in ``wavetol verify``.

Keys: ``("outer", n)`` for a product imitating outer-race order n, ``("races", a, b)`` for the races' pair.
"""

from __future__ import annotations

import math

import numpy as np

from surrogate.model import OUTPUTS, WavinessSurrogate
from surrogate.physics.assembly import Reference

from .combination import Kind, Term, equivalent_key_order
from .constraints import Constraint, in_band
from .responses import LINE_OUTPUTS


def intermodulation_coefficient(reference: Reference) -> float:
    """g [1/um]: two orders a, b act, to second order, like waviness of orders |a - b| and a + b of amplitude
    g A_a A_b (the Hertz curvature at the reference approach, docs/model.md sections 4.2 and 3.1)."""
    return math.cos(reference.contact_angle) / (4.0 * reference.deflection * 1e6)


class Intermodulation:
    """The intermodulation products of one problem's columns.

    Parameters
    ----------
    columns : list of (part, order)
    ball_count : int
    bpfo_per_rpm : float
    outer : WavinessSurrogate
        The outer race's: its trained orders are the ones a product may imitate, its axial FRF moves a races'
        pair to its own frequency.
    reference : Reference
        The bearing's reference ball state (its approach sets the coefficient).
    enabled : bool
        ``limits.intermodulation``; without it there are no products.
    """

    def __init__(self, columns, ball_count: int, bpfo_per_rpm: float, outer: WavinessSurrogate, reference: Reference,
                 enabled: bool):
        self.columns = list(columns)
        self.ball_count = ball_count
        self.bpfo_per_rpm = bpfo_per_rpm
        self.coefficient = intermodulation_coefficient(reference)  # [1/um]
        self.outer_trained = frozenset(int(k) for k in outer.orders_)
        self.axial_frf = outer.frf_
        self.pairs = {**self._outer_pairs(), **self._race_pairs()} if enabled else {}
        self.keys = tuple(sorted(self.pairs, key=equivalent_key_order))
        self.linear = None
        self._matrix = None

    def attach(self, linear) -> None:
        """The problem's linear response, through which the products' gains are read."""
        self.linear = linear

    def detached(self, linear) -> "Intermodulation":
        import copy

        twin = copy.copy(self)
        twin.linear = linear
        return twin

    def _of(self, part: str) -> list[int]:
        return [j for j, (p, _) in enumerate(self.columns) if p == part]

    def _outer_pairs(self) -> dict:
        """("outer", n) -> column pairs (i, j), i < j, of outer-race orders with |a - b| = n or a + b = n."""
        out: dict = {}
        cols = self._of("outer")
        for m, i in enumerate(cols):
            a = self.columns[i][1]
            for j in cols[m + 1:]:
                b = self.columns[j][1]
                for n in {b - a, a + b}:
                    if n in self.outer_trained:
                        out.setdefault(("outer", n), []).append((i, j))
        return out

    def _race_pairs(self) -> dict:
        """("races", a, b) -> [(i, j)]: each outer-race order a and inner-race order b with a + b = l Z."""
        z, out = self.ball_count, {}
        for i in self._of("outer"):
            a = self.columns[i][1]
            for j in self._of("inner"):
                b = self.columns[j][1]
                if (a + b) % z == 0 and self.race_line_hz_per_rpm(a, b) > 0:
                    out[("races", a, b)] = [(i, j)]
        return out

    def race_line_hz_per_rpm(self, a: int, b: int) -> float:
        """|l Z f_c - b f_s| per rpm [Hz/rpm] of the races' pair (a, b), a + b = l Z."""
        return abs((a + b) // self.ball_count * self.bpfo_per_rpm - b / 60.0)

    def terms(self, lines: int, labels: dict) -> tuple[Term, ...]:
        """The line each product follows: an outer-race order's, or for the races' pair its own axial line (no
        radial response; a line output l{l}_axial whatever l: the pair's line lies low). ``labels``: frequency
        per rpm -> a line's name in constraint names, filled with the races' lines."""
        z, out = self.ball_count, []
        for key in self.keys:
            if key[0] == "outer":
                out.append(Term.outer(-1, key[1], z, self.bpfo_per_rpm, lines))
                continue
            _, a, b = key
            l, hz = (a + b) // z, self.race_line_hz_per_rpm(a, b)
            labels.setdefault(hz, f"races:{l}Zfc-{b}fs")
            out.append(Term(-1, key, (hz, hz), None, {f"l{l}_axial": hz}))
        return tuple(out)

    def pair_matrix(self):
        """(pair indices I, J, keys, matrix E): equivalent amplitudes = E @ (a[I] * a[J])."""
        if self._matrix is None:
            pairs = sorted({p for ps in self.pairs.values() for p in ps})
            index = {p: m for m, p in enumerate(pairs)}
            e = np.zeros((len(self.keys), len(pairs)))
            for r, n in enumerate(self.keys):
                for p in self.pairs[n]:
                    e[r, index[p]] += self.coefficient
            self._matrix = ([p[0] for p in pairs], [p[1] for p in pairs], list(self.keys), e)
        return self._matrix

    def equivalent_amplitudes(self, a) -> dict:
        """Equivalent amplitude [um] of each product (numpy floats or CasADi expressions), by key."""
        if not self.pairs:
            return {}
        i, j, keys, e = self.pair_matrix()
        if isinstance(a, np.ndarray):
            return {n: float(x) for n, x in zip(keys, e @ (a[i] * a[j]))}
        import casadi as ca

        vec = ca.mtimes(ca.DM(e), a[i] * a[j])
        return {n: vec[r] for r, n in enumerate(keys)}

    def gains(self, speed_rpm: float, output: str) -> np.ndarray:
        """Sensitivities [um/um] of the products' equivalent amplitudes for one output: an outer order's own; for
        the races' pair (a, b) the outer race's order l Z on its line l (the same selection by the ball sum),
        moved from l Z f_c to the pair's frequency f_ab through the axial frequency response:
        gain(l Z) |H_ax(f_ab)| / |H_ax(l Z f_c)| (above the outer surrogate's orders, its highest multiple of Z:
        :meth:`gauge`). A pair drives the axial direction only."""
        return np.array([self.gain(key, speed_rpm, output) for key in self.keys])

    def gain(self, key, speed_rpm: float, output: str) -> float:
        """One product's sensitivity (see :meth:`gains`)."""
        if key[0] == "outer":  # an outer order has no output on a pair's line (l4_axial, ...)
            return self.linear.gain(key, speed_rpm, output) if output in OUTPUTS else 0.0
        _, a, b = key
        l = (a + b) // self.ball_count
        if output not in ("axial_rms", f"l{l}_axial"):
            return 0.0
        gauge, frf = self.gauge(l), self.axial_frf
        move = math.exp(frf.log_gain_hz("axial", self.race_line_hz_per_rpm(a, b) * speed_rpm)
                        - frf.log_gain_hz("axial", gauge // self.ball_count * self.bpfo_per_rpm * speed_rpm))
        if output == "axial_rms" or (gauge == a + b and output in LINE_OUTPUTS):
            return self.linear.gain(("outer", gauge), speed_rpm, output) * move
        # a line the surrogate has no output for: the gauge's one line, sqrt(2) times its RMS
        return math.sqrt(2.0) * self.linear.gain(("outer", gauge), speed_rpm, "axial_rms") * move

    def gauge(self, l: int) -> int:
        """The outer-race order that gauges a races' pair of line l: l Z where the outer surrogate knows it, else
        the highest multiple of Z it knows. The ball sum's axial force per unit waviness, the response over the
        axial FRF at the line, is the same for every l (to four digits on the built-in case, docs/model.md
        section 7.2), so the highest known one carries it to the lines above."""
        z = self.ball_count
        if l * z in self.outer_trained:
            return l * z
        return max(m * z for m in range(1, l) if m * z in self.outer_trained)

    # ---------------------------------------------------------------- the races' pair lines in coupled bands
    def race_coupling_speeds(self, hz_per_rpm: float, band: dict, speed_range_rpm) -> list[float]:
        """Where a races' pair line at ``hz_per_rpm`` is checked in ``band``: at the band's frequency (a natural
        mode's peak) and edges where the line meets them inside the speed range, and at the range's ends when it
        is in the band there. Not at every speed of the grid: each pair's line is a second-order line of its
        own, and a grid speed for each would multiply the problem's speeds."""
        lo, hi = speed_range_rpm
        out = set()
        for f in (band["frequency_hz"], band["low_hz"], band["high_hz"]):
            s = f / hz_per_rpm
            if lo <= s <= hi:
                out.add(float(s))
        for s in (lo, hi):
            if in_band(hz_per_rpm * s, band["low_hz"], band["high_hz"]):
                out.add(float(s))
        return sorted(out)

    def race_coupling_constraints(self, bands, settings, labels: dict) -> list[tuple[tuple, Constraint]]:
        """(key, constraint): the coupling requirement on the races' pair lines in every band with an axial
        direction (a pair drives no radial line), at :meth:`race_coupling_speeds`."""
        cp, out = settings.coupling, []
        for key in self.keys:
            if key[0] != "races":
                continue
            _, a, b = key
            l, hz_per_rpm = (a + b) // self.ball_count, self.race_line_hz_per_rpm(a, b)
            label = labels[hz_per_rpm]
            for band in bands:
                if "axial" not in band["directions"]:
                    continue
                for s in self.race_coupling_speeds(hz_per_rpm, band, settings.limits.speed_range_rpm):
                    out.append((key, Constraint(
                        f"coupling:{band['frequency_hz']:.1f}Hz:{label}:axial@{s:.0f}rpm", Kind.COUPLING,
                        cp.line_limit_um, "um", s,
                        {"line": l, "direction": "axial", "frequency_hz": hz_per_rpm * s, "band": band["source"],
                         "band_hz": [band["low_hz"], band["high_hz"]], "hz_per_rpm": hz_per_rpm,
                         "label": label})))
        return out

    def can_bind(self, key: tuple, c: Constraint, contact_limit_um: float) -> bool:
        """False when the line of the races' pair ``key`` provably stays below its limit in ``c``: the contact
        requirement holds A_a + A_b within its limit C, so A_a A_b <= C^2 / 4 and the line within gain g C^2 / 4
        (on the built-in case this drops the checks in the 571 Hz band and keeps those at the axial mode)."""
        gain = self.gain(key, c.speed_rpm, f"l{c.detail['line']}_axial")
        return gain * self.coefficient * contact_limit_um ** 2 / 4.0 >= c.limit
