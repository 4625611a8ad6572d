"""The lines a measured part makes with its mates through the Hertz curvature, for acceptance by function
(docs/model.md 7.4).

A measured part's order k at amplitude a_k (+ U) and a mate's order j at its allowed amplitude make lines at the
sum and the difference of their phases (:mod:`allocator.allocation.mixing`), whose size is a_k times a fixed
factor; two mates make lines of a fixed size; the products of a part with itself are taken here where its
phasors do not carry them (a ball; an inner ring judged by the rule; every mate but the outer race, whose own
products the allocation's rule holds). The races' axial pairs (outer a + inner b = l Z) are the rule's own
terms and are left to it.

What is budgeted, per evaluation:

- every RMS requirement: the products' mean square at every speed of the grid (each at its full ball sum, an
  upper bound for a ball's carrier, which meets one of its lines at a time), added to the rest's;
- every coupled band: each product line at its worst speed inside the band over the speed range (exact: a
  line's frequency is proportional to the speed and the compliance has one peak per direction), lines at one
  frequency per rpm added coherently (the mates' phases and the balls' orientations are free), against the
  band's line limit.

In the statistical mode the mates' phases and the balls' orientations are random: a line a ball takes part in
counts 1 / Z of its lined-up mean square, the RMS requirements take the rule's quantile factor on the total, and
a band's product line is its yield-quantile (at most its lined-up sum), as the allocation reserved them
(:mod:`allocator.allocation.product_reserve`).

The structure (which orders meet which lines, their frequencies and the compliance there) depends only on the
spec and the orders judged: it is built once; an evaluation is a few matrix-vector products.
"""

from __future__ import annotations

import numpy as np

from ..allocation.mixing import Mixing, PARTS, ProductLines, same_lines, statistical_quantile


class ProductBudget:
    """The cross-part products of one measured part of one spec (see the module docstring).

    Parameters
    ----------
    spec : Spec
    part : str
        The part measured.
    orders : ndarray
        The measured part's orders judged (>= 2).
    speeds_rpm : ndarray
        The grid the RMS requirements are judged on.
    own_products : bool
        Whether the measured part's products with itself are to be taken here (its phasors do not carry them).
    rule_has_outer_products, rule_has_race_pairs : bool
        Whether the allocation's rule already holds the outer race's own products, the races' axial pairs.
    """

    def __init__(self, spec, part: str, orders, speeds_rpm, own_products: bool,
                 rule_has_outer_products: bool, rule_has_race_pairs: bool):
        self.mixing = mix = Mixing(spec.system, spec.limits.speed_range_rpm)
        self.part = part
        self.speeds = np.asarray(speeds_rpm, dtype=float)
        self.orders = np.asarray(orders, dtype=int)
        allowed = spec.allowed_amplitudes_um()
        mates = [p for p in spec.parts if p != part]
        table = {p: (np.array([k for (q, k) in allowed if q == p], dtype=int),
                     np.array([a for (q, _), a in allowed.items() if q == p])) for p in spec.parts}
        unit = mix.carriers(part, self.orders, np.ones(len(self.orders)))
        mate_carriers = {p: mix.carriers(p, *table[p]) for p in mates}

        def races(p, q):
            return {p, q} == {"outer", "inner"} and rule_has_race_pairs

        # lines linear in the measured amplitudes: measured order x mate order (factor per um of the measured)
        linear = [mix.products(unit, mate_carriers[p], axial_sums=not races(part, p)) for p in mates]
        self.linear = ProductLines.join(linear)
        self.linear_index = self._index(self.linear.source[:, 1])
        # lines quadratic in them: the measured part with itself
        self.quadratic = ProductLines.empty()
        if own_products and len(unit.orders):
            self.quadratic = mix.products(unit, unit, same=True)
        self.quad_a = self._index(self.quadratic.source[:, 1])
        self.quad_b = self._index(self.quadratic.source[:, 3])
        # lines of a fixed size: the mates with each other and themselves
        fixed = []
        for i, p in enumerate(mates):
            for q in mates[i + 1:]:
                fixed.append(mix.products(mate_carriers[p], mate_carriers[q], axial_sums=not races(p, q)))
            if p != "outer" or not rule_has_outer_products:
                fixed.append(mix.products(mate_carriers[p], mate_carriers[p], same=True))
        self.fixed = ProductLines.join(fixed)
        self.lines = ProductLines.join([self.linear, self.quadratic, self.fixed])
        statistical = spec.limits.combination == "statistical"
        n = len(self.lines.hz_per_rpm)
        self.weight = np.where(self.lines.free, 1.0 / mix.z, 1.0) if statistical else np.ones(n)
        self.quantile = statistical_quantile(spec.limits.yield_target) if statistical else None
        n_lin, n_quad = len(self.linear.hz_per_rpm), len(self.quadratic.hz_per_rpm)
        self._parts = (slice(0, n_lin), slice(n_lin, n_lin + n_quad), slice(n_lin + n_quad, None))
        self._grid()
        self._bands(spec)

    def _index(self, orders) -> np.ndarray:
        """Positions of ``orders`` in the measured orders."""
        where = {int(k): i for i, k in enumerate(self.orders)}
        return np.array([where[int(k)] for k in orders], dtype=int)

    # ------------------------------------------------------------------------------------------- structure
    def _grid(self) -> None:
        """Per direction, speed of the grid and line of that direction: the squared unit response,
        displacement and velocity."""
        lines, mix = self.lines, self.mixing
        self.unit2, self.of_direction = {}, {}
        for radial in (True, False):
            m = np.flatnonzero(lines.radial == radial)
            hz = np.outer(self.speeds, lines.hz_per_rpm[m])  # (V, N of the direction)
            u = mix.unit_um(radial, hz)  # [um per um]
            self.of_direction[radial] = m
            self.unit2[(radial, False)] = u ** 2
            self.unit2[(radial, True)] = (u * 2.0 * np.pi * hz * 1e-3) ** 2  # [mm/s per um]

    def _bands(self, spec) -> None:
        """Per coupled band and direction: each line's worst unit response inside it over the speed range, the
        speed, and the coherent groups (one frequency per rpm)."""
        speed_range = (min(self.speeds), max(self.speeds))
        self.bands = []
        lines = self.lines
        for b in spec.forbidden_frequencies:
            for d in b.directions:
                radial = d == "radial"
                unit = np.ones(len(lines.hz_per_rpm))
                value, speed = self.mixing.worst_in_band(
                    ProductLines(lines.hz_per_rpm, lines.radial, unit, lines.source), b.band_hz[0], b.band_hz[1],
                    speed_range, radial)
                reach = np.flatnonzero(value > 0)
                if not reach.size:
                    continue
                group, groups = same_lines(lines.hz_per_rpm[reach])
                self.bands.append({"band": b, "direction": d, "lines": reach, "unit": value[reach],
                                   "speed": speed[reach], "group": group, "groups": groups})

    # ------------------------------------------------------------------------------------------- evaluate
    def normals_um(self, amplitudes_um: np.ndarray) -> np.ndarray:
        """Every line's equivalent normal amplitude [um] for the measured part's amplitudes [um] (one per order
        judged, U included)."""
        a = np.asarray(amplitudes_um, dtype=float)
        lin, quad, fixed = self._parts
        out = np.empty(len(self.lines.hz_per_rpm))
        out[lin] = self.linear.normal_um * a[self.linear_index]
        out[quad] = self.quadratic.normal_um * a[self.quad_a] * a[self.quad_b]
        out[fixed] = self.fixed.normal_um
        return out

    def mean_square(self, normals_um: np.ndarray, radial: bool, velocity: bool, transducer: bool) -> np.ndarray:
        """The products' share of one RMS requirement's mean square per speed of the grid [um^2 or (mm/s)^2]:
        a whirl of radius r adds r^2 to an orbit's (r^2 / 2 to one transducer's), an axial line a^2 / 2."""
        m = self.of_direction[radial]
        ms = self.unit2[(radial, velocity)] @ (self.weight[m] * normals_um[m] ** 2)
        return ms / 2.0 if (transducer or not radial) else ms

    def band_entries(self, normals_um: np.ndarray, guard: float) -> list[dict]:
        """Per coupled band and direction the product line at its worst speed whose guarded value is the largest:
        value and guarded value [um], speed [rpm], frequency [Hz], its label, the band, and whether the mates
        make it alone (then it is their allocated budget, unguarded: nothing measured changes it)."""
        n_measured = len(self.lines.hz_per_rpm) - len(self.fixed.hz_per_rpm)
        out = []
        for b in self.bands:
            v = normals_um[b["lines"]] * b["unit"]
            mine = b["lines"] < n_measured
            total = np.bincount(b["group"], weights=v, minlength=b["groups"])
            part = np.bincount(b["group"], weights=np.where(mine, v, 0.0), minlength=b["groups"])
            if self.quantile is not None:  # random phases: the yield-quantile, at most the lined-up sum
                ms = np.bincount(b["group"], weights=self.weight[b["lines"]] * v ** 2, minlength=b["groups"])
                total = np.minimum(total, self.quantile * np.sqrt(ms))
            alone = part <= 0.0
            guarded = np.where(alone, total, total * (1.0 + guard))
            g = int(np.argmax(guarded))
            members = np.flatnonzero(b["group"] == g)
            top = members[np.argsort(-v[members])]
            i = b["lines"][top[0]]
            speed = float(b["speed"][top[0]])
            out.append({"band": b["band"], "direction": b["direction"], "value_um": float(total[g]),
                        "guarded_um": float(guarded[g]), "mates_alone": bool(alone[g]), "speed_rpm": speed,
                        "frequency_hz": float(self.lines.hz_per_rpm[i] * speed),
                        "label": " + ".join(self.lines.label(b["lines"][j]) for j in top[:2])})
        return out

    def describe(self) -> str:
        return (f"{len(self.linear.hz_per_rpm)} lines of the {self.part} with its mates, "
                f"{len(self.quadratic.hz_per_rpm)} of it with itself, {len(self.fixed.hz_per_rpm)} of the mates")


__all__ = ["ProductBudget", "PARTS"]
