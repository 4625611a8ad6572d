"""Acceptance by function: a measured part's own vibration against the spec's requirements over the whole
operating range, in the bearing it makes with conforming mates (docs/model.md section 9).

One rule for every part of every spec: what is measured is used, what is not is taken at its worst.

1. **The part's own lines, with its measured phases**, wherever the model knows them in the part's own frame
   (an outer ring always, an inner ring on an axially symmetric bearing: :mod:`allocator.shopfloor.phasors`).
   A part with harmonics c_k moves, at first order, with the line sums sum_k (P_k c_k + Q_k conj(c_k)); on the
   outer race under a radial load the unknown mounting angle is searched, and every ring is also judged mounted
   the other way round (c -> -conj(c)).
2. **Second order, with its phases.** The Hertz curvature makes every pair of a ring's orders act like waviness
   of orders |a - b| and a + b (docs/model.md section 4.2): w^2 cos(alpha) / (4 delta_0) written as harmonics,
   d_n = g (i sum_a conj(c_a) c_{a+n} - (i/2) sum_{a+b=n} c_a c_b), which drive their lines through the same
   phasors. Against full simulation of whole process-like profiles this brings the prediction to within 0.5 %
   at every speed for parts near their limits (without it: 2 %).
3. **What is not measured, at its worst** (:mod:`allocator.shopfloor.rule_lines`): the mates at their allowed
   amplitudes with the worst phases, and a part whose lines are not known in its frame (a ball; an inner ring
   under a radial load) at its measured amplitudes with the worst phases, by the allocation's own rule. The
   part's own lines join the rule's on the same line groups: coherently where they share a line (frequency and
   whirl), in mean square elsewhere; a coupled line is the sum of the two.
   **The lines two parts make together** (:mod:`allocator.shopfloor.product_lines`): every order of the measured
   part with every order of each mate at its allowed amplitude (and the mates with each other), at the sum and
   the difference of their phases, at the mates' worst phases and the balls' worst orientations: in mean square
   in every RMS, and each such line at its worst speed in every coupled band against the band's limit.
4. **Bounds for what is not known.** The measurement uncertainty U on every harmonic adds U sum_k |P_k| to each
   own line (U to every amplitude the rule takes); orders above the phasors' range drive lines above every
   natural frequency, whose response per unit waviness falls with frequency, and are bounded by the highest
   lines computed (or reported unchecked when a natural frequency lies above those lines).
5. **One guard band, on what is limited.** Every requirement's prediction (the RMS with the mates, each coupled
   line) is counted (1 + guard) times, the guard the spec states (``FUNCTION_GUARD``, sized from the whole
   chain's error against full simulation of the whole bearing); the lines two parts make together
   (1 + product guard) times (``PRODUCT_GUARD``, sized from their own prediction error). A part within its
   table is accepted by its table (:class:`allocator.shopfloor.check.FunctionModeChecker`): there the
   prediction is the allocation's own number at its active limits, and the table is what the allocation
   budgeted and verification simulated.

The outcome does not depend on how many parts the spec has: an outer ring is judged by the same lines in a
spec of the outer race alone (no mates) and in a whole bearing's (mates at their worst).
"""

from __future__ import annotations

import math

import numpy as np

from surrogate.errors import InvalidInputError
from surrogate.physics.assembly import Assembly, static_equilibrium
from surrogate.physics.simulate import Run
from surrogate.physics.system import RPM

from ..allocation.combination import BACKWARD, FORWARD, Kind
from ..allocation.constraints import contact_limit_um, in_band
from ..allocation.intermodulation import intermodulation_coefficient
from ..allocation.line_names import line_name
from ..spec import FUNCTION_GUARD, Spec
from ..verification.grid import coupled_lines, line_value, verification_speeds
from ..verification.runs import simulate_runs
from .phasors import FunctionModel, spec_digest
from .product_lines import ProductBudget
from .rule_lines import RuleLines

MOUNT_ANGLES = 96
"""Mounting angles searched (each side) when a radial load makes the outer ring's orientation matter."""
TOP_CONTRIBUTORS = 3
PHASES = ("measured", "worst case")
MATCH_RTOL = 1e-6
"""A simulated line and the rule's are one line when their frequencies agree to this (relative)."""
RMS_KINDS = ((Kind.RADIAL, "radial", "um"), (Kind.AXIAL, "axial", "um"),
             (Kind.RADIAL_VELOCITY, "radial_velocity", "mm/s"), (Kind.AXIAL_VELOCITY, "axial_velocity", "mm/s"))


def loss_of_approach_um(coefficients_um: np.ndarray, part: str) -> float:
    """The deepest loss of approach [um] a part's harmonics c_k (index k - 1; order 1 left out) make at one
    ball: a race's deepest valley; a ball's deepest valley of its diameter w(theta) + w(theta + pi)."""
    c = np.asarray(coefficients_um, dtype=complex).copy()
    if part == "ball":
        k = np.arange(1, len(c) + 1)
        c = np.where(k % 2 == 0, 2.0 * c, 0.0)  # w(theta) + w(theta + pi): even orders twice, odd ones cancel
    return float(-np.min(profile_heights(c)))


def intermodulation_coefficients(c: np.ndarray, coefficient: float) -> np.ndarray:
    """Equivalent harmonics d_n [um], n = 1..len(c) (index n - 1), of the Hertz curvature: w^2 cos(alpha) / (4
    delta_0) written as waviness. With c_k = C_k e^{i phi_k} (order 1 excluded),
    d_n = g (i sum_a conj(c_a) c_{a+n} - (i / 2) sum_{a+b=n} c_a c_b), g = ``coefficient`` [1/um]."""
    full = np.concatenate([[0.0], np.asarray(c, dtype=complex)])
    full[1] = 0.0
    n = len(full)
    corr = np.correlate(full, full, mode="full")[n - 1:]  # index m: sum_a full[a + m] conj(full[a])
    conv = np.convolve(full, full)[:n]
    d = coefficient * (1j * corr - 0.5j * conv)
    d[0] = 0.0
    return d[1:]


class FunctionChecker:
    """Predicts and judges the function of measured parts of one part of one spec (see the module docstring).

    Parameters
    ----------
    spec : Spec
    part : str
        The part measured (one of the spec's parts).
    model : FunctionModel, optional
        The part's phasors (default: cached or simulated; none for a part judged by the rule alone).
    uncertainty_um : float
        U [um] on every measured harmonic.
    guard : float, optional
        Relative guard on every predicted requirement (default: the spec's, ``Spec.function_guard``).
    progress : callable(n), optional
        Called with runs done while the phasors are simulated.
    phases : {"measured", "worst case"}
        ``worst case``: judge the part by the rule alone, its phases unused (for comparison).
    location : int
        On a shaft that tilts, the bearing (0, 1) whose vibration is predicted (:func:`worse_of` joins the two).
    """

    def __init__(self, spec: Spec, part: str = "outer", model: FunctionModel | None = None,
                 uncertainty_um: float = 0.0, guard: float | None = None, progress=None, phases: str = "measured",
                 location: int = -1):
        spec.part(part)  # one of the spec's parts, or refused by name
        rings = spec.system.operation.wavy_bearings
        if len(rings) > 1:
            raise InvalidInputError("operation.wavy_bearings", list(rings),
                                    "acceptance by function judges a part with its mates on one bearing; with "
                                    "several wavy rings the other ring (any part that meets the spec, at any "
                                    "orientation) is not modelled yet: judge by the table (--accept spec)")
        if phases not in PHASES:
            raise InvalidInputError("phases", phases, f"must be one of {', '.join(PHASES)}")
        self.spec, self.part = spec, part
        if phases == "worst case":
            model = None
        elif model is None and FunctionModel.knows(spec, part):
            model = FunctionModel.for_spec(spec, part, progress=progress, location=location)
        self.model = model
        self.speeds = model.speeds_rpm if model is not None else verification_speeds(spec)
        self.uncertainty = float(uncertainty_um)
        self.guard = float(spec.function_guard if guard is None else guard)
        self.product_guard = float(spec.product_guard)
        system = spec.system
        asm = Assembly.build(system)
        reference = static_equilibrium(asm).reference(asm)
        self.intermod = intermodulation_coefficient(reference)  # [1/um]
        self.contact_limit_um = contact_limit_um(spec.limits.contact_fraction, reference, system.bearing)
        self.z = system.bearing.ball_count
        by_rule = [p for p in spec.parts if p != part or model is None]  # the mates, and a part without phasors
        self.rule = RuleLines(spec, part, model is not None, self.speeds) if by_rule else None
        self.mates = tuple(p for p in spec.parts if p != part)
        self.mates_contact_um = self.rule.mates_contact_um if self.rule else 0.0
        table = spec.part(part)
        self.rule_orders = np.array([k for p, k in self.rule.problem.columns if p == part] if self.rule else [],
                                    dtype=int)
        self.floor_um = 0.1 * float(np.min(table.amplitudes_um))
        if model is not None:
            self._own_structure()
        self.couplings = self._couplings()
        self.products = self._product_budget()
        self.rig = None
        if spec.test_rig is not None:
            from surrogate.physics.rig import RigResponse

            self.rig = RigResponse.of(system, spec.settings.test_rig)
            self.rig_top_order = max([k for k in table.order_numbers] + list(spec.high_order_amplitudes_um(part)))
            # the mates on the rig at their allowed amplitudes (their tables and high orders)
            self.rig_mates = sorted((c, a) for c, a in spec.allowed_amplitudes_um().items() if c[0] != part)

    # ------------------------------------------------------------------------------------------- structure
    def _own_structure(self) -> None:
        """The own lines' frequencies, uncertainty bounds and their rows among the rule's."""
        m = self.model
        self.groups = sorted(set(int(g) for g in m.sidebands))
        self.group_orders = [np.flatnonzero(m.sidebands == g) for g in self.groups]
        self._with_q = bool(np.any(m.q))
        self._p_xy = [np.ascontiguousarray(m.p[idx][..., :2]) for idx in self.group_orders]
        self._q_xy = [np.ascontiguousarray(m.q[idx][..., :2]) for idx in self.group_orders]
        self._p_z, self._q_z = np.ascontiguousarray(m.p[..., 2]), np.ascontiguousarray(m.q[..., 2])
        radial_hz = m.radial_hz()
        self.radial_hz = np.stack([radial_hz[idx[0]] for idx in self.group_orders])  # (G, V, L)
        self.axial_hz = m.line_hz  # (V, L)
        self.mag = np.abs(m.p) + np.abs(m.q)  # (K, V, L, 3): phase-free unit response
        self.bound_xy = np.stack([(self.mag[idx][..., 0] + self.mag[idx][..., 1]).sum(axis=0) / 2.0
                                  for idx in self.group_orders])  # (G, V, L) per unit U
        self.bound_z = self.mag[..., 2].sum(axis=0)  # (V, L)
        shape = self.radial_hz.shape
        self.fwd_row = np.full(shape, -1)
        self.bwd_row = np.full(shape, -1)
        self.ax_row = np.full(self.axial_hz.shape, -1)
        if self.rule is None or self.rule.statistical:
            return  # nothing to share a row with (the statistical mode puts every line on a row of its own)
        rule = self.rule.rule
        radial = {r: i for i, r in enumerate(rule.rows(Kind.RADIAL))}
        axial = {r: i for i, r in enumerate(rule.rows(Kind.AXIAL))}
        for v, s in enumerate(self.speeds):
            for g in range(shape[0]):
                for l in range(shape[2]):
                    f = rule.nearest_line(self.radial_hz[g, v, l] / s, MATCH_RTOL)
                    if f is not None:
                        self.fwd_row[g, v, l] = radial.get((f, FORWARD), radial.get((f, None), -1))
                        self.bwd_row[g, v, l] = radial.get((f, BACKWARD), radial.get((f, None), -1))
            for l in range(shape[2]):
                f = rule.nearest_line(self.axial_hz[v, l] / s, MATCH_RTOL)
                if f is not None:
                    self.ax_row[v, l] = axial.get((f, None), -1)

    def _own_label(self, direction: str, g: int, l: int) -> str:
        if self.part == "outer":
            return f"l{l}"
        return line_name(self.part, l, self.groups[g] if direction == "radial" else 0)

    def _couplings(self) -> list[dict]:
        """Every coupled line checked: its speed, band, direction, the own line on it and the rule's."""
        bands = self.spec.forbidden_frequencies
        out: dict = {}
        rule = self.rule.rule if self.rule else None

        def band_of(band_hz):
            for i, b in enumerate(bands):
                if np.allclose(b.band_hz, band_hz, rtol=1e-9):
                    return i
            raise ValueError(f"a coupled band {band_hz} Hz of the allocation is not among the spec's")

        if self.model is not None:
            lines = min(self.spec.settings.coupling.lines, self.axial_hz.shape[1])
            for v, s in enumerate(self.speeds):
                for i, b in enumerate(bands):
                    for d in b.directions:
                        if d == "radial":
                            own = [(g, l, self.radial_hz[g, v, l - 1]) for g in range(len(self.groups))
                                   for l in range(1, lines + 1)]
                        else:
                            own = [(0, l, self.axial_hz[v, l - 1]) for l in range(1, lines + 1)]
                        for g, l, f in own:
                            if not in_band(f, b.band_hz[0], b.band_hz[1]):
                                continue
                            hz = f / s
                            ref = rule.nearest_line(hz, MATCH_RTOL) if rule else None
                            key = (float(s), i, d, ref if ref is not None else round(hz, 12))
                            out[key] = {"v": v, "speed": float(s), "band": i, "direction": d, "own": (g, l),
                                        "rule_hz": ref, "line": l, "label": self._own_label(d, g, l)}
        if self.rule is not None:
            for s, d, hz, band_hz, line, label in self.rule.couplings:
                ref = rule.line_group(hz)
                key = (s, band_of(band_hz), d, ref)
                if key in out:
                    continue
                hits = np.flatnonzero(np.isclose(self.speeds, s, rtol=1e-12, atol=0.0))
                out[key] = {"v": int(hits[0]) if hits.size else None, "speed": s, "band": key[1], "direction": d,
                            "own": None, "rule_hz": ref, "line": line, "label": label}
        return list(out.values())

    def _product_budget(self) -> ProductBudget | None:
        """The lines the measured part makes with its mates and the mates with each other (and the part with
        itself where its phasors do not hold them): :mod:`allocator.shopfloor.product_lines`."""
        keys = self.rule.problem.intermodulation.keys if self.rule else ()
        outer_products = any(k[0] == "outer" for k in keys)
        race_pairs = any(k[0] == "races" for k in keys)
        own = self.model is None and not (self.part == "outer" and outer_products)
        if not self.mates and not own:
            return None  # a lone phased part: its own products are in its phasor prediction
        top = max(self.model.max_order if self.model is not None else 0, int(self.rule_orders.max(initial=0)))
        return ProductBudget(self.spec, self.part, np.arange(2, top + 1), self.speeds, own, outer_products,
                             race_pairs)

    # ------------------------------------------------------------------------------------------- evaluate
    def _own_lines(self, c: np.ndarray) -> dict:
        """The own lines over the orientations searched: forward and backward whirl radii (A, G, V, L) and the
        axial amplitude (A, V, L) [um], each with its uncertainty bound."""
        m, u = self.model, self.uncertainty
        ck = c[m.orders - 1]
        sides = (ck, -np.conj(ck))  # as measured, and the ring mounted the other way round
        if m.symmetric:
            rot = np.stack(sides)
        else:
            angles = 2.0 * np.pi * np.arange(MOUNT_ANGLES) / MOUNT_ANGLES
            rot = np.concatenate([side[None, :] * np.exp(1j * np.outer(angles, m.orders)) for side in sides])
        fwd, bwd = [], []
        with_q = self._with_q  # (P c + Q conj(c); Q is zero for a ring whose lines need one phase)
        for g, idx in enumerate(self.group_orders):  # (tensordot: one matrix product per group)
            r = np.tensordot(rot[:, idx], self._p_xy[g], axes=(1, 0))
            if with_q:
                r = r + np.tensordot(np.conj(rot[:, idx]), self._q_xy[g], axes=(1, 0))
            x, y = r[..., 0], r[..., 1]
            fwd.append(np.abs(x + 1j * y) / 2.0 + u * self.bound_xy[g])
            bwd.append(np.abs(x - 1j * y) / 2.0 + u * self.bound_xy[g])
        z = np.tensordot(rot, self._p_z, axes=(1, 0))
        if with_q:
            z = z + np.tensordot(np.conj(rot), self._q_z, axes=(1, 0))
        return {"fwd": np.stack(fwd, axis=1), "bwd": np.stack(bwd, axis=1), "ax": np.abs(z) + u * self.bound_z}

    def evaluate(self, coefficients_um: np.ndarray) -> dict:
        """Bounded prediction of every requirement for harmonics c_k [um] (index k - 1, k = 1..).

        Returns a dict per requirement (``radial``, ``axial``, optional velocities, ``coupling`` list,
        ``contact``): value, limit, the value it is allowed (the limit less the guard on the own lines), ratio
        (the guarded value over the limit), speed [rpm], passed and the top contributing orders; with
        ``unchecked_orders``, ``beyond_model`` (a rule-judged part's amplitudes past its surrogate's range) and
        ``phases`` (``measured`` or ``worst case``)."""
        u = self.uncertainty
        n = max(self.model.max_order if self.model is not None else 0, int(self.rule_orders.max(initial=0)))
        c = np.asarray(coefficients_um, dtype=complex)
        if len(c) < n:  # orders the profile does not resolve carry nothing it can see
            c = np.concatenate([c, np.zeros(n - len(c), dtype=complex)])
        amps = np.abs(c)
        amps[0] = 0.0
        state = self.rule.state(amps[self.rule_orders - 1] + u) if self.rule else None
        own = high = None
        unchecked: list[int] = []
        if self.model is not None:
            own = self._own_lines(c + intermodulation_coefficients(c, self.intermod))
            high = self._high_orders(amps)
            unchecked = high[2]
        normals = None
        if self.products is not None:
            normals = self.products.normals_um(amps[self.products.orders - 1] + u)
        out = {}
        lim = self.spec.limits
        limits = {"radial": lim.radial_limit_um, "axial": lim.axial_limit_um,
                  "radial_velocity": lim.radial_velocity_limit_mm_s, "axial_velocity": lim.axial_velocity_limit_mm_s}
        for kind, name, unit in RMS_KINDS:
            if limits[name]:
                out[name] = self._rms(kind, name, unit, limits[name], state, own, high, c, normals)
        out["coupling"] = self._coupling_entries(state, own, c, normals)
        depth = loss_of_approach_um(c, self.part) + (2.0 if self.part == "ball" else 1.0) * u
        out["contact"] = self._entry(depth + self.mates_contact_um, depth + self.mates_contact_um,
                                     self.contact_limit_um, "um", None, [])
        out["contact"]["meaning"] = (f"deepest loss of approach of the measured part ({depth:.4g} um)"
                                     + (f" plus the other parts' worst at their allowed amplitudes "
                                        f"({self.mates_contact_um:.4g} um)" if self.mates else "")
                                     + ", against the spec's contact margin")
        if self.rig is not None:
            out["test_rig"] = self._rig_entries(amps)
        out["unchecked_orders"] = unchecked
        beyond = []
        if self.rule is not None and self.model is None:
            measured = amps[self.rule_orders - 1] + u
            over = measured > self.rule.upper * (1 + 1e-9)
            beyond = [(int(k), float(a - u), float(hi - u)) for k, a, hi in
                      zip(self.rule_orders[over], measured[over], self.rule.upper[over])]
        out["beyond_model"] = beyond
        out["phases"] = "measured" if self.model is not None else "worst case"
        out["mates"] = list(self.mates)
        out["guard"] = self.guard
        out["product_guard"] = self.product_guard
        return out

    def _rms(self, kind: Kind, name: str, unit: str, limit: float, state, own, high, c, normals) -> dict:
        """One RMS requirement at its worst speed and orientation (every speed at once)."""
        radial = kind.direction == "radial"
        n_v = len(self.speeds)
        if state is not None:
            got = [state.rms(kind, s) for s in self.speeds]
            vec, kappa = np.stack([g[0] for g in got]), np.array([g[2] for g in got])  # (V, R), (V,)
        else:
            vec, kappa = np.zeros((n_v, 0)), np.ones(n_v)
        vals, rows = np.zeros((n_v, 0, 1)), np.zeros((n_v, 0), dtype=int)  # (V, M, A) own rows, their rule rows
        if own is not None:
            vals, rows, f = self._own_rows(own, radial)
            scale = 1e-3 if kind.is_velocity else 1.0
            top = high[0] if radial else high[1]  # orders above the phasors: a row of their own [um^2]
            if kind.is_velocity:  # above the resonances a line's velocity per unit waviness falls with frequency:
                # the top line group's bounds it
                vals = vals * (2.0 * np.pi * f * scale)[:, :, None]
                top = top * (2.0 * np.pi * self.axial_hz[:, self.model.max_order // self.z - 1] * scale) ** 2
            vals = np.concatenate([vals, np.broadcast_to(np.sqrt(top)[:, None, None], (n_v, 1, vals.shape[2]))],
                                  axis=1)
            rows = np.concatenate([rows, np.full((n_v, 1), -1)], axis=1)
        plain = _norm(vec, vals, rows, kappa)  # (V, A)
        if normals is not None:  # the lines the parts make together: in mean square, at their worst
            ms = self.products.mean_square(normals, radial, kind.is_velocity,
                                           radial and self.spec.limits.radial_measure == "transducer")
            share = kappa[:, None] * ms[:, None]  # (kappa: the statistical quantile)
            guarded = np.sqrt(((1.0 + self.guard) * plain) ** 2 + (1.0 + self.product_guard) ** 2 * share)
            plain = np.sqrt(plain ** 2 + share)
        else:
            guarded = plain * (1.0 + self.guard)
        v, a = np.unravel_index(int(np.argmax(guarded)), guarded.shape)
        direction = "radial" if radial else "axial"
        contributors = self._contributors(c, v, direction) if own is not None else []
        return self._entry(float(plain[v, a]), float(guarded[v, a]), limit, unit, float(self.speeds[v]),
                           contributors)

    def _own_rows(self, own: dict, radial: bool):
        """(values (V, M, A) [um], their rule rows (V, M), -1 for a row of its own, frequencies (V, M) [Hz]) of
        the own lines in one direction: radially the forward and the backward whirl of every line, axially each
        line's RMS (its amplitude / sqrt(2))."""
        if radial:
            fwd = np.moveaxis(own["fwd"], 0, -1)  # (G, V, L, A)
            bwd = np.moveaxis(own["bwd"], 0, -1)
            n_g, n_v, n_l, n_a = fwd.shape
            if self.spec.limits.radial_measure == "transducer":  # one transducer: each line's a + b, a sine
                vals = np.moveaxis((fwd + bwd) / math.sqrt(2.0), 0, 1).reshape(n_v, n_g * n_l, n_a)
                rows = np.moveaxis(self.fwd_row, 0, 1).reshape(n_v, -1)
                return vals, rows, np.moveaxis(self.radial_hz, 0, 1).reshape(n_v, -1)
            vals = np.concatenate([np.moveaxis(fwd, 0, 1).reshape(n_v, n_g * n_l, n_a),
                                   np.moveaxis(bwd, 0, 1).reshape(n_v, n_g * n_l, n_a)], axis=1)
            rows = np.concatenate([np.moveaxis(self.fwd_row, 0, 1).reshape(n_v, -1),
                                   np.moveaxis(self.bwd_row, 0, 1).reshape(n_v, -1)], axis=1)
            f = np.moveaxis(self.radial_hz, 0, 1).reshape(n_v, -1)
            return vals, rows, np.concatenate([f, f], axis=1)
        return np.moveaxis(own["ax"], 0, -1) / math.sqrt(2.0), self.ax_row, self.axial_hz

    def _mates_alone(self) -> list[float]:
        """Per coupled line, its value with the measured part left out (every amplitude of it nil): what the
        mates at their allowed amplitudes make on it by themselves, the allocation's own budget for them."""
        if "_alone" not in self.__dict__:
            state = self.rule.state(np.zeros(len(self.rule_orders))) if self.rule else None
            alone = []
            for cp in self.couplings:
                if state is None or cp["rule_hz"] is None:
                    alone.append(0.0)
                    continue
                vec, squared, kappa = state.coupling(cp["speed"], cp["direction"], cp["rule_hz"])
                alone.append(float(np.sqrt(kappa * float(vec @ vec))) if squared else float(vec.sum()))
            self._alone = alone
        return self._alone

    def _coupling_entries(self, state, own, c, normals) -> list[dict]:
        """Every coupled line at its worst speed and orientation. A line the measured part takes part in (its own
        line, its share of the rule's, a product with it) is guarded as a whole; a line the mates make by
        themselves is their allocated budget, which no part measured can change: it is reported unguarded
        (``mates_alone``), or no part could ever pass a spec whose mates' line sits on its limit."""
        worst: dict = {}
        bands = self.spec.forbidden_frequencies
        n_a = 1 if own is None else own["ax"].shape[0]
        alone = self._mates_alone()
        for n, cp in enumerate(self.couplings):
            v, d = cp["v"], cp["direction"]
            vec, squared, kappa = (state.coupling(cp["speed"], d, cp["rule_hz"]) if state and cp["rule_hz"]
                                   is not None else (np.zeros(0), False, 1.0))
            mine = np.zeros(n_a)
            if own is not None and cp["own"] is not None and v is not None:
                g, l = cp["own"]
                mine = own["fwd"][:, g, v, l - 1] + own["bwd"][:, g, v, l - 1] if d == "radial" else \
                    own["ax"][:, v, l - 1]
            if squared:
                plain = np.sqrt(kappa * (float(vec @ vec) + mine ** 2))
            else:
                plain = float(vec.sum()) + mine
            band = bands[cp["band"]]
            by_mates = bool(np.all(np.abs(plain - alone[n]) <= MATES_ALONE_RTOL * band.line_limit_um))
            guarded = plain * (1.0 if by_mates else 1.0 + self.guard)
            a = int(np.argmax(guarded))
            key = (band.source, cp["label"], d)
            ratio = float(guarded[a]) / band.line_limit_um
            if key in worst and ratio <= worst[key][0]:
                continue  # (the entry is built for the worst speed only)
            worst[key] = (ratio, cp, float(plain[a]), float(guarded[a]), by_mates)
        out = []
        for _, cp, plain, guarded, by_mates in worst.values():
            v, d, band = cp["v"], cp["direction"], bands[cp["band"]]
            contributors = (self._contributors(c, v, d, cp["own"][1]) if own is not None and cp["own"] is not None
                            and v is not None else [])
            entry = self._entry(plain, guarded, band.line_limit_um, "um", cp["speed"], contributors)
            entry.update(band=band.source, line=int(cp["line"]), label=cp["label"], direction=d,
                         mates_alone=by_mates)
            out.append(entry)
        if normals is not None:  # the strongest product line per band and direction, at its worst speed
            for p in self.products.band_entries(normals, self.product_guard):
                band = p["band"]
                entry = self._entry(p["value_um"], p["guarded_um"], band.line_limit_um, "um", p["speed_rpm"], [])
                entry.update(band=band.source, line=0, label=p["label"], direction=p["direction"],
                             frequency_hz=p["frequency_hz"], mates_alone=p["mates_alone"])
                out.append(entry)
        return sorted(out, key=lambda x: -x["ratio"])

    def _high_orders(self, amps: np.ndarray):
        """Squared radial and axial RMS bounds per speed of the orders above the phasors' range, and the orders
        that cannot be bounded (when their lines are not all above the natural frequencies)."""
        m, u, z = self.model, self.uncertainty, self.z
        n_v = len(m.speeds_rpm)
        high = np.arange(m.max_order + 1, len(amps) + 1)
        if not high.size:
            return np.zeros(n_v), np.zeros(n_v), []
        a = amps[high - 1] + u
        rest = high % z
        line = np.rint(high / z).astype(int)
        radial = np.isin(rest, (1, z - 1)) if m.symmetric else rest != 0
        axial = rest == 0 if m.symmetric else np.ones_like(radial)
        if m.symmetric:  # forward and backward whirls of one line add in power; one axial order per line
            r2, a2 = float((a[radial] ** 2).sum()), float((a[axial] ** 2).sum())
        else:  # orders of one line may add coherently
            r2 = float((np.bincount(line[radial], weights=a[radial]) ** 2).sum())
            a2 = float((np.bincount(line[axial], weights=a[axial]) ** 2).sum())
        unchecked = []
        if not m.top_bound_valid:
            unchecked = [int(k) for k, x in zip(high, amps[high - 1]) if x > self.floor_um
                         and (radial | axial)[k - high[0]]]
        return m.top_unit[:, 0] ** 2 * r2, m.top_unit[:, 1] ** 2 * a2, unchecked

    def _rig_entries(self, amps: np.ndarray) -> list[dict]:
        """The test rig's limited bands for the measured amplitudes + U (index k - 1): the allocation's own rule
        (docs/model.md section 11.1), which is also the worst over the unknown mounting angle on the rig (turning
        the ring turns a line's two orders' phases apart by twice the angle), so the phases are not used. Orders
        the profile does not resolve but the bands need are named (``unresolved_from``): the entry fails."""
        n = len(amps)
        orders = np.arange(1, max(n, self.rig_top_order) + 1)
        a = np.zeros(len(orders))
        a[:n] = amps + self.uncertainty
        a[0] = 0.0
        own = len(orders)
        a = np.concatenate([a, [x for _, x in self.rig_mates]])
        columns = [(self.part, int(k)) for k in orders] + [c for c, _ in self.rig_mates]
        out = []
        rows = self.__dict__.setdefault("_rig_rows", {})  # per profile length: the same rows for every part
        for name, quantity, limit, key in self.spec.settings.test_rig.requirements():
            if (len(orders), quantity) not in rows:
                rows[(len(orders), quantity)] = self.rig.band_rows(columns, quantity)
            m, lines = rows[(len(orders), quantity)][name]
            value = float(np.linalg.norm(m @ a))
            label = [f"{p} {k}" if p != self.part else int(k) for p, k in columns]
            entry = self._entry(value, value, limit, "um/s" if quantity == "velocity" else "um/s^2",
                                self.spec.test_rig["speed_rpm"],
                                [label[j] for j in np.argsort(-(m * a).sum(axis=0))[:TOP_CONTRIBUTORS]
                                 if (m[:, j] * a[j]).sum() > 0])
            needed = [int(k) for k in orders[np.any(m[:, :own] != 0, axis=0)] if k > n]
            entry.update(band=name, quantity=quantity, key=key, lines_hz=[float(f) for f in lines],
                         unresolved_from=needed[0] if needed else None)
            if needed:
                entry["passed"] = False
            out.append(entry)
        return out

    @staticmethod
    def _entry(value, guarded, limit, unit, speed, contributors) -> dict:
        ratio = guarded / limit
        suffix = {"um": "um", "mm/s": "mm_s", "um/s": "um_s", "um/s^2": "um_s2"}[unit]
        allowed = limit * value / guarded if guarded > 0 else limit
        return {"value_" + suffix: value, "limit_" + suffix: float(limit), "allowed_" + suffix: float(allowed),
                "ratio": float(ratio), "speed_rpm": None if speed is None else float(speed),
                "passed": bool(ratio <= 1.0 + TOLERANCE), "top_orders": contributors}

    def _contributors(self, c, v: int, direction: str, line: int | None = None) -> list[int]:
        """Orders whose own first-order response contributes most at speed index v."""
        m = self.model
        ck = np.abs(c[m.orders - 1])
        mag = self.mag[:, v]  # (K, L, 3)
        if direction == "axial":
            own = mag[..., 2] if line is None else mag[:, line - 1:line, 2]
        else:
            own = np.hypot(mag[..., 0], mag[..., 1]) if line is None else np.hypot(mag[:, line - 1:line, 0],
                                                                               mag[:, line - 1:line, 1])
        score = ck * np.sqrt((own ** 2).sum(axis=1))
        best = np.argsort(score)[::-1][:TOP_CONTRIBUTORS]
        return [int(m.orders[i]) for i in best if score[i] > 0]


TOLERANCE = 1e-9
"""Relative round-off allowed on a requirement (a spec's own optimum sits on its active limits)."""
MATES_ALONE_RTOL = 1e-9
"""A coupled line is the mates' alone when the measured part changes it by less than this share of its limit."""


def _norm(vec: np.ndarray, vals: np.ndarray, rows: np.ndarray, kappa: np.ndarray) -> np.ndarray:
    """(V, A): per speed and orientation the 2-norm of the rule's vector ``vec`` (V, R) with the own lines
    ``vals`` (V, M, A) added: on the row they share (coherently; ``rows`` (V, M) their row), or as rows of their
    own (``rows`` -1); times the quantile factor ``kappa`` (V,)."""
    n_v, n_m, n_a = vals.shape
    total = np.repeat(vec[:, :, None], n_a, axis=2)  # (V, R, A)
    shared = rows >= 0
    if shared.any():
        vi, mi = np.nonzero(shared)
        np.add.at(total, (vi, rows[vi, mi]), vals[vi, mi])
    own = np.where(shared[:, :, None], 0.0, vals)
    return np.sqrt(kappa[:, None] * ((total ** 2).sum(axis=1) + (own ** 2).sum(axis=1)))


def profile_heights(c: np.ndarray) -> np.ndarray:
    """w(theta) [um] of harmonics c_k (k = 2..) on a grid of 8 points per shortest lobe."""
    n = max(64, 16 * len(c))
    spec = np.zeros(n // 2 + 1, dtype=complex)
    spec[2:len(c) + 1] = c[1:] / 2j * n  # w = sum Im(c_k e^{i k theta}) = sum Re(c_k / i e^{i k theta})
    return np.fft.irfft(spec, n)


# -------------------------------------------------------------------------------------- full-model truth
def worse_of(evaluations: list[dict]) -> dict:
    """One verdict from the evaluations of the same part at both bearings of a shaft that tilts
    (:meth:`FunctionChecker.evaluate`): every requirement at the bearing where it is the worse (its ratio), the
    orders either leaves unchecked."""
    out = dict(evaluations[0])
    for e in evaluations[1:]:
        for key, entry in e.items():
            if isinstance(entry, dict) and "ratio" in entry and entry["ratio"] > out[key]["ratio"]:
                out[key] = entry
        index = {(c["label"], c["direction"], c["band"]): i for i, c in enumerate(out["coupling"])}
        coupling = list(out["coupling"])
        for c in e["coupling"]:
            i = index.get((c["label"], c["direction"], c["band"]))
            if i is None:
                coupling.append(c)
            elif c["ratio"] > coupling[i]["ratio"]:
                coupling[i] = c
        out["coupling"] = coupling
        out["unchecked_orders"] = sorted(set(out["unchecked_orders"]) | set(e["unchecked_orders"]))
    return out


def simulated_function(spec: Spec, wavinesses, progress=None) -> list[dict]:
    """The spec's vibration requirements evaluated by full simulation of whole profiles (the truth the
    functional prediction approximates): every profile at every speed of the verification grid.

    Parameters
    ----------
    spec : Spec
    wavinesses : sequence of surrogate.Waviness
        Outer-race spectra (orders >= 2, amplitudes [m], phases [rad]).

    Returns
    -------
    list of dict, one per profile: per requirement (``radial``, ``axial``, velocities when limited, one
    ``coupling`` entry per band, line and direction) its worst value, limit, ratio and speed; ``contact_lost``
    (any ball unloaded at any speed; None under a load zone, whose balls outside it carry nothing by design),
    ``converged`` and ``works`` (every requirement met, contact kept, every run converged).
    """
    speeds = verification_speeds(spec)
    lim = spec.limits
    wavinesses = list(wavinesses)
    runs = [Run(w, s * RPM) for w in wavinesses for s in speeds]
    results = simulate_runs(spec.system, runs, progress=progress, shaft=spec.settings.shaft)
    res = np.array(results, dtype=object).reshape(len(wavinesses), len(speeds))
    coupled = coupled_lines(spec, speeds, spec.bpfo_per_rpm)
    load_zone = static_equilibrium(Assembly.build(spec.system)).load_zone
    out = []
    for row in res:
        doc = {}
        reqs = [("radial", "radial_rms", lim.radial_limit_um, 1e6), ("axial", "axial_rms", lim.axial_limit_um, 1e6)]
        if lim.radial_velocity_limit_mm_s:
            reqs.append(("radial_velocity", "radial_velocity_rms", lim.radial_velocity_limit_mm_s, 1e3))
        if lim.axial_velocity_limit_mm_s:
            reqs.append(("axial_velocity", "axial_velocity_rms", lim.axial_velocity_limit_mm_s, 1e3))
        for key, attr, limit, scale in reqs:
            vals = np.array([getattr(r, attr) for r in row]) * scale
            if key.startswith("radial") and lim.radial_measure == "transducer":  # one transducer, worst angle
                from ..verification.superposition import run_lines, transducer_rms_um

                velocity = key == "radial_velocity"  # a line's velocity 2 pi f x its amplitude, um -> mm/s
                vals = np.array([transducer_rms_um([(f, p * (2e-3 * np.pi * f if velocity else 1.0))
                                                    for f, p in run_lines(r)], v) for r, v in zip(row, vals)])
            j = int(np.argmax(vals))
            doc[key] = {"value": float(vals[j]), "limit": float(limit), "ratio": float(vals[j] / limit),
                        "speed_rpm": float(speeds[j])}
        coupling = {}
        for i, l, d, source, limit in coupled:
            v = line_value(row[i], l, d)
            key = (source, l, d)
            if key not in coupling or v > coupling[key]["value"]:
                coupling[key] = {"band": source, "line": l, "direction": d, "value": float(v),
                                 "limit": float(limit), "ratio": float(v / limit), "speed_rpm": float(speeds[i])}
        doc["coupling"] = sorted(coupling.values(), key=lambda c: -c["ratio"])
        # under a load zone the balls outside it carry nothing by design: a run's smallest load says nothing
        doc["contact_lost"] = None if load_zone else bool(any(r.contact_lost for r in row))
        doc["converged"] = bool(all(r.converged for r in row))
        ratios = [doc[k]["ratio"] for k, *_ in reqs] + [c["ratio"] for c in doc["coupling"]]
        doc["works"] = bool(max(ratios) <= 1.0 and not doc["contact_lost"] and doc["converged"])
        out.append(doc)
    return out


__all__ = ["FunctionChecker", "FunctionModel", "FUNCTION_GUARD", "intermodulation_coefficients", "worse_of",
           "loss_of_approach_um", "profile_heights", "simulated_function", "spec_digest"]
