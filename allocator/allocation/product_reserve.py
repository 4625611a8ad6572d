"""The lines the parts make together, budgeted by the allocation (docs/model.md 7.4).

The combination rule holds the outer race's own products and the races' axial pairs (a + b = l Z)
(:mod:`allocator.allocation.intermodulation`); every other product of two orders, of two parts or of one part
with itself (an outer-race order with an inner-race one at the other sign or radially, a race's order with a
ball's even order, the inner race's and the balls' own pairs) makes lines of its own
(:mod:`allocator.allocation.mixing`). They are budgeted as a *reserve*:

- in every RMS requirement, their mean square at the allowed amplitudes, each at its worst (every product at its
  full ball sum): the rule must stay within sqrt(limit^2 - reserve^2) at that speed;
- in every coupled band, each product line at its worst speed inside the band, lines at one frequency added
  coherently, must stay within the band's line limit: checked at the allowed amplitudes (no spec is stated where
  one does not).

In the statistical mode the phases are random: a line a ball takes part in has 1 / Z of its lined-up mean square
(as a ball's own lines, :mod:`allocator.allocation.statistical`), the reserve is that mean square times the
requirement's quantile factor kappa^2, and a band's product line is its yield-quantile (Rayleigh, at most the
lined-up sum).

The reserve depends on the allowed amplitudes, which depend on it: :func:`allocator.allocation.solvers.solve`
solves, takes the reserve at the solution, and solves again until the reserve it used covers the reserve of its
solution (the products are second order: twice is the rule, at most :data:`ROUNDS`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .combination import Kind
from .mixing import Mixing, ProductLines, same_lines, statistical_quantile

ROUNDS = 4
"""Solves at most, the first without a reserve."""
SETTLED = 1e-6
"""The reserve covers its solution's when every requirement's is within this share of its limit squared."""


@dataclass(frozen=True)
class BandProduct:
    """The strongest product line of one coupled band and direction at the allowed amplitudes."""

    band: str
    direction: str
    value_um: float
    limit_um: float
    speed_rpm: float
    frequency_hz: float
    label: str

    @property
    def ratio(self) -> float:
        return self.value_um / self.limit_um

    def to_document(self) -> dict:
        return {"band": self.band, "direction": self.direction, "value_um": self.value_um,
                "limit_um": self.limit_um, "ratio": self.ratio, "speed_rpm": self.speed_rpm,
                "frequency_hz": self.frequency_hz, "label": self.label}


class ProductReserve:
    """The products' share of one problem's requirements (see the module docstring); ``None`` from :meth:`of`
    when the problem has no products to budget (one part whose own products the rule holds, or a problem
    without intermodulation)."""

    def __init__(self, problem, mixing: Mixing, race_pairs: bool, outer_products: bool):
        self.problem = problem
        self.mixing = mixing
        self.race_pairs = race_pairs
        self.outer_products = outer_products
        cols = problem.columns[:problem.low_count]
        self.index = {p: np.array([j for j, (q, _) in enumerate(cols) if q == p], dtype=int) for p in problem.parts}
        self.orders = {p: np.array([cols[j][1] for j in self.index[p]], dtype=int) for p in problem.parts}
        self.rms = [(i, c) for i, c in enumerate(problem.constraints) if c.kind in RMS_KINDS]
        lim = problem.settings.limits
        self.statistical = problem.statistical
        self.quantile = statistical_quantile(lim.yield_target) if self.statistical else None

    @classmethod
    def of(cls, problem) -> "ProductReserve | None":
        lim = problem.settings.limits
        if not lim.intermodulation or problem.load_zone:
            return None  # the problem's regime has no products (the user's word, or a load zone's linear regime)
        keys = problem.intermodulation.keys
        outer_products = any(k[0] == "outer" for k in keys)
        if tuple(problem.parts) == ("outer",) and outer_products:
            return None
        mixing = Mixing(problem.system, lim.speed_range_rpm)
        return cls(problem, mixing, any(k[0] == "races" for k in keys), outer_products)

    def lines(self, amplitudes_um) -> ProductLines:
        """Every product line the parts make at amplitudes ``amplitudes_um`` (the problem's columns)."""
        a = np.asarray(amplitudes_um, dtype=float)
        mix, parts = self.mixing, list(self.problem.parts)
        car = {p: mix.carriers(p, self.orders[p], a[self.index[p]]) for p in parts}
        out = []
        for i, p in enumerate(parts):
            for q in parts[i + 1:]:
                races = {p, q} == {"outer", "inner"} and self.race_pairs
                out.append(mix.products(car[p], car[q], axial_sums=not races))
            if p != "outer" or not self.outer_products:
                out.append(mix.products(car[p], car[p], same=True))
        return ProductLines.join(out)

    def reserve_record(self, needed: np.ndarray) -> dict:
        """Requirement name -> the RMS [its unit] the products take of it (what the spec records)."""
        return {self.rms[n][1].name: float(np.sqrt(v)) for n, v in enumerate(needed)}

    def weights(self, lines: ProductLines) -> np.ndarray:
        """Each line's share of its lined-up mean square: 1, or 1 / Z for a ball's in the statistical mode."""
        if not self.statistical:
            return np.ones(len(lines.hz_per_rpm))
        return np.where(lines.free, 1.0 / self.mixing.z, 1.0)

    def mean_squares(self, amplitudes_um, kappa2=None) -> np.ndarray:
        """The reserve of each RMS requirement of the problem (in the order of ``self.rms``) [unit^2]; in the
        statistical mode times each requirement's quantile factor ``kappa2`` (one per constraint)."""
        lines = self.lines(amplitudes_um)
        w = self.weights(lines)
        transducer = self.problem.settings.limits.radial_measure == "transducer"
        out = np.zeros(len(self.rms))
        for n, (i, c) in enumerate(self.rms):
            radial = c.kind.direction == "radial"
            m = lines.radial == radial
            hz = lines.hz_per_rpm[m] * c.speed_rpm
            v = lines.normal_um[m] * self.mixing.unit_um(radial, hz)
            if c.kind.is_velocity:
                v = v * 2.0 * math.pi * hz * 1e-3  # [mm/s]
            out[n] = float((w[m] * v ** 2).sum()) / (2.0 if (transducer or not radial) else 1.0)
            if kappa2 is not None:
                out[n] *= float(kappa2[i])
        return out

    def band_products(self, amplitudes_um) -> list[BandProduct]:
        """The strongest product line of every coupled band and direction it reaches over the speed range."""
        lines = self.lines(amplitudes_um)
        lim = self.problem.settings.limits
        limit = self.problem.settings.coupling.line_limit_um
        out = []
        for b in self.problem.bands:
            for d in b["directions"]:
                value, speed = self.mixing.worst_in_band(lines, b["low_hz"], b["high_hz"], lim.speed_range_rpm,
                                                         d == "radial")
                reach = np.flatnonzero(value > 0)
                if not reach.size:
                    continue
                group, _ = same_lines(lines.hz_per_rpm[reach])
                total = np.bincount(group, weights=value[reach])
                if self.statistical:  # random phases: the line's yield-quantile, at most its lined-up sum
                    ms = np.bincount(group, weights=self.weights(lines)[reach] * value[reach] ** 2)
                    total = np.minimum(total, self.quantile * np.sqrt(ms))
                g = int(np.argmax(total))
                top = reach[group == g]
                top = top[np.argsort(-value[top])]
                s = float(speed[top[0]])
                out.append(BandProduct(b["source"], d, float(total[g]), float(limit), s,
                                       float(lines.hz_per_rpm[top[0]] * s), lines.label(int(top[0]))))
        return out


RMS_KINDS = (Kind.RADIAL, Kind.AXIAL, Kind.RADIAL_VELOCITY, Kind.AXIAL_VELOCITY)


def settled(used: np.ndarray | None, needed: np.ndarray, limits: np.ndarray) -> bool:
    """True when the reserve ``used`` in the last solve covers the one its solution ``needed`` (per requirement,
    within :data:`SETTLED` of its limit squared)."""
    if used is None:
        return not np.any(needed > SETTLED * limits ** 2)
    return bool(np.all(needed <= used + SETTLED * limits ** 2))


__all__ = ["BandProduct", "ProductReserve", "ROUNDS", "settled"]
