"""A race's own products under a load zone, budgeted by the allocation (docs/model.md 3.4).

Two orders a, b of one race drive, through the Hertz curvature at the balls in the zone, the lines of order a + b
and |a - b| (:mod:`surrogate.physics.hill_products`; the line-resolved surrogates hold them per unit A_a A_b,
``products_``): on an inner race the lines |p Z f_c - n f_s| of that order n, coherently with its own wave; on an
outer race its lines m Z f_c, coherently with every order. The linear rule does not see them (the full model's
forbidden inner line at 1.08 of its limit on the 6205-like case with the races), so they are a *reserve*, as the
products of the parts are where every ball carries load (:mod:`allocator.allocation.product_reserve`), with the
same interface and solve:

- a coupling line: the products on its frequency, at their worst phases, added to the line: the rule gets
  limit - r (held as the mean square 2 limit r - r^2 that :meth:`AllocationProblem.upper_bounds` takes off);
- an RMS requirement: per coherent group (an inner order and the products on its lines; the outer race's lines
  and every product on them), line by line (|lin| + sum_r A_a A_b |v_r|)^2 - |lin|^2 (every phase lined up), the
  products' lines beyond the kept ones by the triangle inequality, summed over the groups;
- a product line on no line of the rule (an order beyond those allocated, or outside an order's kept lines) in a
  coupled band: checked at the allowed amplitudes over the speed range (a band it breaks: no spec).
"""

from __future__ import annotations

import math

import numpy as np

from .combination import Kind
from .constraints import in_band
from .product_reserve import BandProduct

RMS_KINDS = (Kind.RADIAL, Kind.AXIAL, Kind.RADIAL_VELOCITY, Kind.AXIAL_VELOCITY)
LINE_RTOL = 1e-6
CHECK_SPEEDS = 41
"""Speeds over the range at which a product line outside the rule is checked against the coupled bands."""


class ZoneProducts:
    """The races' own products of one load-zone problem (see the module docstring); ``None`` from :meth:`of`
    when there are none to budget."""

    def __init__(self, problem, races: dict):
        self.problem = problem
        self.races = races  # part -> surrogate with products_
        cols = problem.columns[:problem.low_count]
        self.index = {p: {k: j for j, (q, k) in enumerate(cols) if q == p} for p in races}
        self.rms = [(i, c) for i, c in enumerate(problem.constraints) if c.kind in RMS_KINDS or c.kind == Kind.COUPLING]
        self._sizes_cache: dict = {}

    @classmethod
    def of(cls, problem) -> "ZoneProducts | None":
        if not problem.load_zone or not problem.settings.limits.intermodulation:
            return None
        races = {p: problem.surrogates[p] for p in problem.parts
                 if getattr(problem.surrogates.get(p), "products_", None) is not None}
        return cls(problem, races) if races else None

    # ------------------------------------------------------------ per race
    def _rows(self, part: str, a_um: np.ndarray, rpm: float):
        """(A_a A_b per row [um^2], line sizes (N, L, 3) [um/um^2], mean squares (N, 4)) at speed ``rpm``."""
        model, idx = self.races[part], self.index[part]
        t = model.products_
        amp = np.array([a_um[idx[a]] * a_um[idx[b]] if a in idx and b in idx else 0.0 for a, b in t["pairs"]])
        nodes = model.speeds_rpm_
        sizes = self._sizes_at(model, rpm)
        ms = _interp(nodes, t["mean_squares"], rpm)
        return amp, sizes, ms

    def _sizes_at(self, model, rpm: float) -> np.ndarray:
        """The products' line sizes (N, L, 3) at ``rpm``: between the speed nodes in log after the shaft's own
        response at each line is divided out (the resonance a line carries), as the linear gains are."""
        t, nodes = model.products_, model.speeds_rpm_
        key = (id(model), float(rpm))
        if key in self._sizes_cache:
            return self._sizes_cache[key]
        if nodes.size == 1:
            return t["sizes_um_per_um2"][:, 0]
        i, u = _bracket(nodes, rpm)
        hz = t["hz_per_rpm"]  # (N, L) [Hz/rpm]

        def log_h(speed):  # (N, L, 3): forward and backward radially, then axially
            return np.stack([model.shaft_log_response(hz * speed, d) for d in ("radial", "radial", "axial")], axis=-1)

        v = t["sizes_um_per_um2"]
        floor = 1e-300
        rel = (1 - u) * (np.log(v[:, i] + floor) - log_h(nodes[i])) + u * (np.log(v[:, i + 1] + floor)
                                                                           - log_h(nodes[i + 1]))
        out = np.exp(rel + log_h(rpm))
        out = np.where((v[:, i] > 0) | (v[:, i + 1] > 0), out, 0.0)
        self._sizes_cache[key] = out
        return out

    def _linear_lines(self, part: str, a_um: np.ndarray, rpm: float) -> dict:
        """Per coherent group (an inner order; the outer race's every order): its kept lines' (forward, backward,
        axial) sizes [um] (L, 3) and frequencies [Hz] (L,) at the allowed amplitudes."""
        model, idx = self.races[part], self.index[part]
        lines = model.lines_

        def sizes(k, amp):
            return np.array([[float(model.gain(k, rpm, f"l{m}_{x}")[0]) * amp for x in ("forward", "backward", "axial")]
                             for m in range(1, lines + 1)])

        def hz(k):
            return np.array([model.line_hz_per_rpm(k, f"l{m}_radial") * rpm for m in range(1, lines + 1)])

        if part == "outer":  # one coherent group: every order on the lines m Z f_c
            k0 = next(iter(idx))
            return {"outer": (sum(sizes(k, a_um[j]) for k, j in idx.items()), hz(k0))}
        return {k: (sizes(k, a_um[j]), hz(k)) for k, j in idx.items()}

    # ------------------------------------------------------------ the reserve
    def mean_squares(self, amplitudes_um, kappa2=None) -> np.ndarray:
        """The reserve of every RMS and coupling requirement (in the order of ``self.rms``) [unit^2]."""
        a = np.asarray(amplitudes_um, dtype=float)
        out = np.zeros(len(self.rms))
        cache = {}
        for n, (_, c) in enumerate(self.rms):
            s = float(c.speed_rpm)
            if s not in cache:
                cache[s] = {p: (self._rows(p, a, s), self._linear_lines(p, a, s)) for p in self.races}
            if c.kind == Kind.COUPLING:
                r = self._on_line(cache[s], c.detail["hz_per_rpm"], c.detail["direction"])
                out[n] = 2.0 * c.limit * r - r * r
            else:
                out[n] = self._rms_reserve(cache[s], RMS_KINDS.index(c.kind), s)
        return out

    def reserve_record(self, needed: np.ndarray) -> dict:
        """Requirement name -> what the products take of it [its unit]: an RMS's share, a line's amplitude r
        (from its mean-square form 2 L r - r^2)."""
        out = {}
        for (_, c), v in zip(self.rms, needed):
            out[c.name] = float(c.limit - math.sqrt(max(c.limit ** 2 - v, 0.0))) if c.kind == Kind.COUPLING \
                else float(math.sqrt(max(v, 0.0)))
        return out

    def _on_line(self, at: dict, hz_per_rpm: float, direction: str) -> float:
        """The products' amplitude on one line (semi-major axis F + B radially, |Z| axially) [um]."""
        total = 0.0
        for part, ((amp, sizes, _), _) in at.items():
            hz = self.races[part].products_["hz_per_rpm"]
            on = np.abs(hz - hz_per_rpm) <= LINE_RTOL * hz_per_rpm
            size = sizes[..., 0] + sizes[..., 1] if direction == "radial" else sizes[..., 2]
            total += float((amp[:, None] * size * on).sum())
        return total

    def _rms_reserve(self, at: dict, which: int, rpm: float) -> float:
        """Per coherent group, line by line (|lin| + sum_r A_a A_b |v_r|)^2 - |lin|^2 on its kept lines, plus the
        products' other lines (their mean square beyond the kept ones, triangle-summed) as a group of their
        own [unit^2]."""
        radial, velocity = which in (0, 2), which >= 2
        total = 0.0
        for part, ((amp, sizes, ms), lines) in at.items():
            t = self.races[part].products_
            hz_rows = t["hz_per_rpm"] * rpm  # (N, L)
            w = (2 * math.pi * hz_rows * 1e-3) ** 2 if velocity else np.ones_like(hz_rows)
            kept = ((sizes[..., 0] ** 2 + sizes[..., 1] ** 2) if radial else 0.5 * sizes[..., 2] ** 2) * w
            rest = np.sqrt(np.maximum(ms[:, which] - kept.sum(axis=1), 0.0))
            keys = ["outer"] * len(amp) if part == "outer" else [int(n) for n in t["target"]]
            matched = t["matched"]
            groups: dict = {}
            for r in np.flatnonzero(amp > 0):
                g = groups.setdefault(keys[r], [np.zeros(sizes.shape[1:]), 0.0])
                if matched[r]:
                    g[0] += amp[r] * sizes[r]
                    g[1] += amp[r] * rest[r]
                else:  # lines of no rule order: their whole mean square, a group of their own
                    g[1] += amp[r] * math.sqrt(ms[r, which])
            for key, (extra, other) in groups.items():
                lin, hz = lines.get(key, (np.zeros_like(extra), np.zeros(extra.shape[0])))
                wl = (2 * math.pi * hz * 1e-3) ** 2 if velocity else np.ones(extra.shape[0])
                if radial:
                    both = (lin[:, 0] + extra[:, 0]) ** 2 + (lin[:, 1] + extra[:, 1]) ** 2
                    alone = lin[:, 0] ** 2 + lin[:, 1] ** 2
                else:
                    both, alone = 0.5 * (lin[:, 2] + extra[:, 2]) ** 2, 0.5 * lin[:, 2] ** 2
                total += float(((both - alone) * wl).sum()) + other ** 2
        return total

    def band_products(self, amplitudes_um) -> list[BandProduct]:
        """Every product line on no line of the rule, at its worst speed in each coupled band it reaches."""
        a = np.asarray(amplitudes_um, dtype=float)
        prob = self.problem
        lo, hi = prob.settings.limits.speed_range_rpm
        speeds = np.linspace(lo, hi, CHECK_SPEEDS) if hi > lo else np.array([lo])
        limit = prob.settings.coupling.line_limit_um
        rule_lines = np.array(sorted({float(c.detail["hz_per_rpm"]) for c in prob.constraints
                                      if c.kind == Kind.COUPLING} | set(prob.rule._groups.tolist())))
        best: dict = {}
        for s in speeds:
            for part in self.races:
                amp, sizes, _ = self._rows(part, a, float(s))
                t = self.races[part].products_
                for r in np.flatnonzero(amp > 0):
                    for m, hz in enumerate(t["hz_per_rpm"][r]):
                        if rule_lines.size and np.min(np.abs(rule_lines - hz)) <= LINE_RTOL * hz:
                            continue  # on a line of the rule: in its reserve
                        f = hz * s
                        for b in prob.bands:
                            if not in_band(f, b["low_hz"], b["high_hz"]):
                                continue
                            for d in b["directions"]:
                                v = amp[r] * (sizes[r, m, 0] + sizes[r, m, 1] if d == "radial" else sizes[r, m, 2])
                                key = (b["source"], d, round(hz, 12), float(s))
                                best[key] = best.get(key, 0.0) + float(v)
        out = {}
        for (band, d, hz, s), v in best.items():
            if (band, d) not in out or v > out[(band, d)].value_um:
                out[(band, d)] = BandProduct(band, d, v, limit, s, hz * s, f"{'/'.join(self.races)} own products")
        return list(out.values())


def _interp(nodes: np.ndarray, values: np.ndarray, rpm: float) -> np.ndarray:
    """``values`` (N, S, ...) at ``rpm`` between the speed nodes, linearly."""
    if nodes.size == 1:
        return values[:, 0]
    i, u = _bracket(nodes, rpm)
    return (1 - u) * values[:, i] + u * values[:, i + 1]


def _bracket(nodes: np.ndarray, rpm: float) -> tuple[int, float]:
    """(i, u): ``rpm`` lies a share u of the way from node i to node i + 1 (clipped to the nodes)."""
    i = int(np.clip(np.searchsorted(nodes, rpm) - 1, 0, nodes.size - 2))
    return i, float(np.clip((rpm - nodes[i]) / (nodes[i + 1] - nodes[i]), 0.0, 1.0))


__all__ = ["ZoneProducts"]
