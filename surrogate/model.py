"""The trained surrogate: waviness amplitude and shaft speed -> vibration, order by order.

Form (chosen from the physics)
------------------------------
For each order k and output y (radial / axial RMS, and the radial / axial lines l = 1, 2, 3: at l Z f_c for
outer-race waviness; for the inner race's, radially at l Z f_i + s f_s with s = +1 or -1 by the order
(:func:`~surrogate.physics.kinematics.inner_sideband`) and axially at l Z f_i):

    y(A, s) = exp(S_k(log A, s)) * H(n f_bp(s)) - floor

- H(f) = 1 / |k_d - m (2 pi f)^2 + i c_d 2 pi f| is the shaft's own frequency response in the output's
  direction d (radial or axial), at the harmonic n of the ball-pass frequency that carries the output (inner
  race: n BPFI + s f_s radially, n = 0 for an order whose radial RMS is mostly its f_s whirl; n = l for
  a line; for an RMS, the harmonic with most energy in the campaign). Dividing it out removes the resonance
  peaks, which a grid in speed could not resolve, and leaves a smooth remainder.
- S_k is an interpolating tensor-product cubic B-spline (not-a-knot) through the campaign's grid nodes of
  log(y + floor) - log H. In log A the linear regime is a straight line of slope 1 and the bending as balls
  approach loss of contact is gentle.
- Below the smallest trained amplitude A_min the surrogate continues as the power law y ~ A^p with p the
  spline's slope at A_min, clipped to [1, 4] (1 for a linear output, 2 for a Hertz second-order line), so that
  y -> 0 with A. Above, the domain ends at the largest trained amplitude at which no ball lost contact (per
  speed node, the smaller of the two neighbouring nodes in between); speeds must lie in the trained range.
- floor = 1e-9 of the output's largest value in the campaign keeps the logarithm finite for outputs that are
  numerically zero (a radial output of an axial order).

The spline is fitted with scipy (``make_interp_spline``) and evaluated by CasADi (``casadi.Function.bspline``
with the same knots and coefficients), numerically and symbolically: one evaluation of one spline, with exact
derivatives, and a main job that never imports scipy.interpolate (0.6 s of a cold start). Saved as gzip-compressed JSON (``FORMAT``), loadable without the campaign.
"""

from __future__ import annotations

import gzip
import json
import math
from pathlib import Path

import numpy as np

from . import fitting
from .campaign import CampaignData
from .errors import FileInputError, InvalidInputError
from .frf import Frf
from .locking import write_document
from .model_checks import MAX_FILE_BYTES, check_consistent
from .outputs import DIRECTION, LOAD, OUTPUTS, QUANTITIES, RACES
from .physics.config import system_from_document, system_hash, system_to_document
from .prediction import Prediction

FORMAT = "wavetol-surrogate"
VERSION = 1
FLOOR_REL = 1e-9
P_MIN, P_MAX = 1.0, 4.0


class OutOfDomainError(InvalidInputError):
    """A query outside the amplitudes, speeds or orders the surrogate was trained on."""


class WavinessSurrogate:
    """Order-resolved surrogate of the waviness-induced vibration (see the module docstring).

    Parameters
    ----------
    degree : int
        Spline degree in both directions (reduced where the grid has fewer nodes).
    """

    line_resolved_ = False
    """Its outputs are the RMS and first lines of an order at its own line (read by the campaign rule)."""

    def __init__(self, degree: int = 3):
        self.degree = degree

    # ------------------------------------------------------------------ fitting
    def fit(self, data: CampaignData) -> "WavinessSurrogate":
        """Fit to the grid runs of a campaign; returns self (:mod:`surrogate.fitting` does the steps).

        Raises
        ------
        InvalidInputError
            An incomplete grid, or fewer than 2 amplitudes or speeds.
        """
        if not isinstance(self.degree, int) or not 1 <= self.degree <= 5:
            raise InvalidInputError("degree", self.degree, "must be an integer in [1, 5]")
        g = data.grid
        if g.race not in RACES:
            raise InvalidInputError("campaign race", g.race, f"must be one of {', '.join(RACES)}")
        need = self.degree + 1
        if len(g.amplitudes) < need or len(g.speeds) < need:
            raise InvalidInputError("campaign grid", f"{len(g.amplitudes)} amplitudes x {len(g.speeds)} speeds",
                                    f"needs at least {need} of each for splines of degree {self.degree} (the "
                                    "allocation's CasADi form is cubic: 4 amplitudes and 4 speeds)")
        grid = fitting.grid_values(data, OUTPUTS)
        frf = Frf.of(data.system, g.race)
        reference = grid.reference_load_n  # the preload, or the least loaded ball's load at rest
        floor = FLOOR_REL * np.nanmax(grid.y.reshape(len(QUANTITIES), -1), axis=1) + 1e-30
        floor[-1] = 1e-6 * reference
        harmonic, sideband = fitting.line_selection(grid, g.race, g.ball_pattern, data.system.bearing.ball_count,
                                                    OUTPUTS, DIRECTION)
        (tu, tv), (ku, kv), coefs = fitting.spline_coefficients(grid, frf, harmonic, sideband, floor, self.degree,
                                                                QUANTITIES, DIRECTION)
        self.orders_ = np.array(grid.orders)
        self.amplitudes_um_ = grid.amplitudes_um
        self.speeds_rpm_ = grid.rpms
        self.knots_ = (tu, tv)
        self.spline_degree_ = (ku, kv)
        self.coefficients_ = coefs
        self.harmonic_ = harmonic
        self.sideband_ = sideband
        self.race_ = g.race
        self.ball_pattern_ = g.ball_pattern
        self.floor_um_ = floor
        self.amax_index_ = fitting.contact_domain(grid.valid)
        self.frf_ = frf
        self.system_ = data.system
        self.system_hash_ = system_hash(data.system)
        self.reference_load_n_ = reference
        self.uncertainty_ = {name: {"relative": math.nan, "absolute_um": math.nan} for name in OUTPUTS}
        self.validation_ = None
        self.provenance_ = {"campaign_config_hash": data.manifest["config_hash"], "grid": data.manifest["grid"]}
        self._build_numpy()
        return self

    def _build_numpy(self):
        self._np_splines = {}
        self._np_index = {int(k): i for i, k in enumerate(self.orders_)}
        self._casadi = {}

    def _check_fitted(self):
        if not hasattr(self, "coefficients_"):
            raise InvalidInputError("surrogate", "unfitted", "call fit() or load a saved surrogate first")

    def _order_spline(self, i: int):
        """Every quantity's spline of order index ``i`` and its slope in u, as one CasADi Function of a column
        (u, v) -> (values, d/du), each a column over :data:`QUANTITIES` (the B-spline with the quantities as its
        outputs: one evaluation per point for all of them). A numeric 2 x N argument evaluates N points."""
        if i not in self._np_splines:
            import casadi as ca

            tu, tv = self.knots_
            c = self.coefficients_[i]  # (quantity, u, v): the quantity varies fastest in CasADi's layout
            f = ca.Function.bspline(f"order_{i}", [tu.tolist(), tv.tolist()], c.ravel(order="F").tolist(),
                                    list(self.spline_degree_), c.shape[0], {})
            x = ca.MX.sym("x", 2)
            y = f(x)
            self._np_splines[i] = ca.Function(f"order_{i}_du", [x], [y, ca.jacobian(y, x)[:, 0]])
        return self._np_splines[i]

    # ------------------------------------------------------------------ domain
    def max_amplitude_um(self, order: int, rpm) -> np.ndarray:
        """Largest amplitude of the domain at each speed [um] (0 where no trained amplitude kept contact)."""
        self._check_fitted()
        i = self._order_index(order)
        rpm = np.atleast_1d(np.asarray(rpm, dtype=float))
        v = self.speeds_rpm_
        j = np.clip(np.searchsorted(v, rpm, side="right") - 1, 0, len(v) - 2)
        at_node_hi = np.isclose(rpm, v[j + 1], rtol=1e-12, atol=0)
        at_node_lo = np.isclose(rpm, v[j], rtol=1e-12, atol=0)
        lo = self.amax_index_[i, j]
        hi = self.amax_index_[i, j + 1]
        n = np.where(at_node_lo, lo, np.where(at_node_hi, hi, np.minimum(lo, hi)))
        return np.where(n >= 0, self.amplitudes_um_[np.maximum(n, 0)], 0.0)

    def _order_index(self, order: int) -> int:
        try:
            return self._np_index[int(order)]
        except (KeyError, TypeError, ValueError):
            raise OutOfDomainError("order", order, f"was not trained; trained orders are "
                                   f"{int(self.orders_.min())}-{int(self.orders_.max())}") from None

    def in_domain(self, order: int, amplitude_um, rpm) -> np.ndarray:
        """True where (amplitude [um], speed [rpm]) lies in the trained domain of ``order``."""
        a = np.atleast_1d(np.asarray(amplitude_um, dtype=float))
        r = np.atleast_1d(np.asarray(rpm, dtype=float))
        a, r = np.broadcast_arrays(a, r)
        lo, hi = self.speeds_rpm_[0], self.speeds_rpm_[-1]
        ok = (r >= lo * (1 - 1e-12)) & (r <= hi * (1 + 1e-12)) & (a > 0)
        amax = self.max_amplitude_um(order, np.clip(r, lo, hi))
        return ok & (a <= amax * (1 + 1e-12))

    # ------------------------------------------------------------------ numpy evaluation
    def predict(self, order: int, amplitude_um, rpm, strict: bool = True) -> Prediction:
        """Outputs at amplitudes [um] and speeds [rpm] (broadcast), for one order.

        Parameters
        ----------
        strict : bool
            Raise :class:`OutOfDomainError` for a query outside the domain; else return NaN there and
            ``in_domain`` False.
        """
        self._check_fitted()
        i = self._order_index(order)
        a = np.atleast_1d(np.asarray(amplitude_um, dtype=float))
        r = np.atleast_1d(np.asarray(rpm, dtype=float))
        a, r = np.broadcast_arrays(a, r)
        raw = self._evaluate(i, a, r)
        min_load = self.reference_load_n_ - raw[LOAD]
        inside = self.in_domain(order, a, r) & (min_load > 0.0)
        if strict and not inside.all():
            bad = int(np.argmin(inside))
            raise OutOfDomainError(
                "query", f"order {order}, {a.flat[bad]:g} um, {r.flat[bad]:g} rpm",
                f"outside the trained domain: speeds {self.speeds_rpm_[0]:g}-{self.speeds_rpm_[-1]:g} rpm, "
                f"amplitudes up to {float(self.max_amplitude_um(order, np.clip(r.flat[bad], self.speeds_rpm_[0], self.speeds_rpm_[-1]))[0]):g} um "
                "(the largest trained amplitude without loss of contact)")
        values, unc = {}, {}
        for name in OUTPUTS:
            y = np.where(inside, raw[name], np.nan)
            values[name] = y
            un = self.uncertainty_[name]
            unc[name] = un["relative"] * y + un["absolute_um"]
        values["min_ball_load_n"] = np.where(inside, min_load, np.nan)
        return Prediction(values, unc, inside)

    def _evaluate(self, i: int, a: np.ndarray, r: np.ndarray) -> dict:
        """Every modelled quantity at amplitudes a [um] and speeds r [rpm] (clamped to the grid), no checks."""
        rc = np.clip(r, self.speeds_rpm_[0], self.speeds_rpm_[-1])
        ac = np.where(a > 0, a, self.amplitudes_um_[0])
        u = np.log(ac)
        u0, u1 = math.log(self.amplitudes_um_[0]), math.log(self.amplitudes_um_[-1])
        uc = np.clip(u, u0, u1)
        v = rc / 1000.0
        below = (u < u0).ravel()
        spline = self._order_spline(i)
        if a.size:
            z_all = np.asarray(spline(np.stack([uc.ravel(), v.ravel()]))[0], dtype=float).reshape(len(QUANTITIES), -1)
        else:
            z_all = np.zeros((len(QUANTITIES), 0))
        if below.any():
            at_u0, slope_u0 = (np.asarray(r, dtype=float).reshape(len(QUANTITIES), -1) for r in
                               spline(np.stack([np.full(below.sum(), u0), v.ravel()[below]])))
            z_all[:, below] = at_u0 + np.clip(slope_u0, P_MIN, P_MAX) * (u.ravel()[below] - u0)
        out = {}
        for o, name in enumerate(QUANTITIES):
            z = z_all[o]
            lg = self.frf_.log_gain(DIRECTION[name], self.harmonic_[i, o], rc.ravel(), sideband=self.sideband_[i, o])
            y = np.maximum(np.exp(z + lg) - self.floor_um_[o], 0.0).reshape(a.shape)
            out[name] = np.where(a > 0, y, 0.0)
        return out

    @property
    def part(self) -> str:
        """What the surrogate models, in words: "outer-race", "inner-race" or "ball" (as in "... waviness")."""
        return "ball" if self.race_ == "ball" else f"{self.race_}-race"

    def line_frequency_hz(self, order: int, output: str, rpm) -> np.ndarray:
        """Frequency [Hz] of the line a line output (``l2_radial``) of ``order`` follows at speeds [rpm]: l Z f_c
        (outer race); l Z f_i + s f_s radially and l Z f_i axially (inner race); l k f_b + s f_c and l k f_b
        (balls)."""
        self._check_fitted()
        if output not in OUTPUTS or not output.startswith("l"):
            raise InvalidInputError("output", output, "must be a line output, one of "
                                    + ", ".join(o for o in OUTPUTS if o.startswith("l")))
        i, o = self._order_index(order), QUANTITIES.index(output)
        return self.frf_.line_hz_per_rpm(int(self.harmonic_[i, o]), int(self.sideband_[i, o])) \
            * np.asarray(rpm, dtype=float)

    def line_frequencies_hz_per_rpm(self, order: int, outputs) -> dict[str, tuple[float, int, int]]:
        """Per output (an RMS or a line output) of ``order``: (frequency per rpm [Hz/rpm] of the line it follows,
        its harmonic, its sideband), as the training recorded them (an RMS follows the order's strongest line)."""
        self._check_fitted()
        i = self._order_index(order)
        out = {}
        for name in outputs:
            o = QUANTITIES.index(name)
            h, sb = int(self.harmonic_[i, o]), int(self.sideband_[i, o])
            out[name] = (self.frf_.line_hz_per_rpm(h, sb), h, sb)
        return out

    def sensitivity_table(self, orders, rpms) -> dict:
        """{(order, rpm): {output: sensitivity}} for every order and speed, one vectorised call per order."""
        a0 = self.amplitudes_um_[0]
        rpms = [float(r) for r in rpms]
        out = {}
        for k in orders:
            pred = self.predict(k, np.full(len(rpms), a0), np.array(rpms))
            for m, r in enumerate(rpms):
                out[(int(k), r)] = {name: float(v[m]) / a0 for name, v in pred.values.items()}
        return out

    def sensitivity(self, order: int, rpm) -> dict:
        """Small-amplitude sensitivity dy/dA of each output [um/um] at speeds [rpm] (the linearisation).

        The secant y(A_min) / A_min from zero to the smallest trained amplitude: the slope of a linear output,
        and an upper bound on the small-amplitude slope of a faster-growing (Hertz higher-order) one.
        """
        a0 = self.amplitudes_um_[0]
        pred = self.predict(order, a0, rpm)
        return {k: v / a0 for k, v in pred.values.items()}

    # ------------------------------------------------------------------ casadi
    def casadi_outputs(self, order: int, amplitude_um, rpm, outputs=OUTPUTS):
        """CasADi expressions of the outputs [um] for symbolic amplitude [um] and numeric or symbolic speed [rpm].

        At a numeric speed the spline is cut at that speed into a cubic in log A written in the truncated-power
        basis (plain SX/MX arithmetic, shared by every output and speed of the order, see
        :meth:`casadi_outputs_at`); a symbolic speed uses ``casadi.Function.bspline`` (MX). The caller keeps the
        amplitude > 0 and inside the domain (``max_amplitude_um``): the spline is clamped to its grid and
        continued below A_min by the same power law as :meth:`predict`.
        """
        if isinstance(rpm, (int, float, np.floating, np.integer)):
            return self.casadi_outputs_at(order, amplitude_um, [float(rpm)], [tuple(outputs)])[0]
        import casadi as ca

        self._check_fitted()
        i = self._order_index(order)
        u0, u1 = math.log(self.amplitudes_um_[0]), math.log(self.amplitudes_um_[-1])
        u = ca.log(amplitude_um)
        uc = ca.fmin(ca.fmax(u, u0), u1)
        v0, v1 = self.speeds_rpm_[0] / 1000.0, self.speeds_rpm_[-1] / 1000.0
        v = ca.fmin(ca.fmax(rpm / 1000.0, v0), v1)
        spline = self._order_spline(i)
        at_u0, slope_u0 = spline(ca.vertcat(u0, v))
        inside, _ = spline(ca.vertcat(uc, v))
        out = []
        for name in outputs:
            o = OUTPUTS.index(name)
            slope = ca.fmin(ca.fmax(slope_u0[o], P_MIN), P_MAX)
            z = ca.if_else(u < u0, at_u0[o] + slope * (u - u0), inside[o])
            lg = self.frf_.log_gain(DIRECTION[name], float(self.harmonic_[i, o]), v * 1000.0, np_=ca,
                                    sideband=float(self.sideband_[i, o]))
            out.append(ca.fmax(ca.exp(z + lg) - self.floor_um_[o], 0.0))
        return out

    def casadi_outputs_at(self, order: int, amplitude_um, rpms, outputs_per_speed):
        """Outputs of one order at several numeric speeds, sharing one basis in log A.

        Parameters
        ----------
        amplitude_um : casadi SX or MX scalar  [um]
        rpms : list of float  [rpm]
        outputs_per_speed : list of tuples of output names, one per speed

        Returns
        -------
        list (per speed) of lists of expressions [um]
        """
        import casadi as ca

        rows = [(order, rpm, name) for rpm, names in zip(rpms, outputs_per_speed) for name in names]
        y = self._fixed_speed_outputs(ca.log(amplitude_um), rows)
        out, pos = [], 0
        for names in outputs_per_speed:
            out.append([y[pos + m] for m in range(len(names))])
            pos += len(names)
        return out

    def casadi_rows(self, amplitudes_um, columns, rows):
        """Many outputs of many orders as one vectorised CasADi expression (what the allocation builds on).

        Parameters
        ----------
        amplitudes_um : casadi MX or SX column  [um]
            The amplitudes of the problem's orders.
        columns : sequence of int
            For each row, the element of ``amplitudes_um`` that carries its order.
        rows : sequence of (order, rpm, output)
            The outputs wanted, each at a numeric speed.

        Returns
        -------
        casadi column (len(rows)) [um]. With MX the graph has a few dozen vector operations whatever the number
        of rows (an SX graph of the same rows has one node per row and basis term, whose exact Hessian took 2 s
        to build for the built-in problem).
        """
        import casadi as ca

        if not rows:
            return ca.MX(0, 1) if isinstance(amplitudes_um, ca.MX) else ca.SX(0, 1)
        # ca.vec: indexing a 1 x 1 MX (a single order) by a list gives a row; every row here is a column entry
        return self._fixed_speed_outputs(ca.vec(ca.log(amplitudes_um)[list(columns)]), rows)

    def _fixed_speed_outputs(self, u, rows):
        """Outputs [um] of ``rows`` = (order, rpm, output) at log-amplitudes ``u`` (a CasADi scalar shared by every
        row, or one element per row), from the spline cut at each row's speed (see :meth:`_pp_table`)."""
        import casadi as ca

        self._check_fitted()
        weights, z_u0, slope, lg, floor = [], [], [], [], []
        for order, rpm, name in rows:
            i, o = self._order_index(order), OUTPUTS.index(name)
            rc = float(np.clip(rpm, self.speeds_rpm_[0], self.speeds_rpm_[-1]))
            table = self._pp_table(rc / 1000.0)
            weights.append(table["power"][:, i, o])
            z_u0.append(table["z_u0"][i, o])
            slope.append(np.clip(table["slope"][i, o], P_MIN, P_MAX))
            lg.append(self.frf_.log_gain(DIRECTION[name], self.harmonic_[i, o], rc, sideband=self.sideband_[i, o]))
            floor.append(self.floor_um_[o])
        weights = np.array(weights)
        u0, u1 = math.log(self.amplitudes_um_[0]), math.log(self.amplitudes_um_[-1])
        x = self._breaks()
        uc = ca.fmin(ca.fmax(u, u0), u1)
        t = uc - x[0]
        basis = [None, t, t ** 2, t ** 3] + [ca.fmax(uc - xj, 0.0) ** 3 for xj in x[1:-1]]
        z_in = ca.DM(weights[:, 0])
        for b in range(1, len(basis)):
            z_in = z_in + ca.DM(weights[:, b]) * basis[b]
        z_lo = ca.DM(z_u0) + ca.DM(slope) * (u - u0)
        z = ca.if_else(u < u0, z_lo, z_in)
        return ca.fmax(ca.exp(z + ca.DM(lg)) - ca.DM(floor), 0.0)

    def _breaks(self) -> np.ndarray:
        tu = self.knots_[0]
        ku = self.spline_degree_[0]
        return np.unique(tu[ku:len(tu) - ku])

    def _pp_table(self, v: float) -> dict:
        """At speed v, for every (order, quantity): the spline in u in the truncated-power basis
        S(u) = w0 + w1 t + w2 t^2 + w3 t^3 + sum_j w_(3+j) (u - x_j)_+^3, t = u - x_0 (interior breaks x_j),
        and its value and slope at u_min. Each of these is a linear functional of the u-spline's coefficients,
        which at speed v are the tensor coefficients times the v-basis at v: one matrix product per speed.

        The B-spline bases are CasADi's (``Function.bspline`` with unit coefficients), not scipy's: the cold main
        job would otherwise import scipy.interpolate (0.6 s) for these few numbers."""
        cache = self._casadi.setdefault("pp", {})
        if v not in cache:
            tv, kv = self.knots_[1], self.spline_degree_[1]
            if not tv[kv] <= v <= tv[-kv - 1]:
                raise InvalidInputError("speed_rpm", 1000.0 * v, f"must lie in the surrogate's range "
                                        f"{1000.0 * tv[kv]:g} to {1000.0 * tv[-kv - 1]:g} rpm")
            functionals, v_basis = self._pp_functionals()
            basis = np.asarray(v_basis(v), dtype=float).ravel()
            cu = np.moveaxis(self.coefficients_ @ basis, -1, 0)  # (n_coef_u, orders, quantities)
            power, at_u0, slope_u0 = (np.tensordot(f, cu, axes=(-1, 0)) for f in functionals)
            cache[v] = {"power": power, "z_u0": at_u0, "slope": slope_u0}
        return cache[v]

    def _pp_functionals(self):
        """The rows that map u-spline coefficients to the truncated-power weights, the value and the slope at
        u_min; and the v-basis as a CasADi Function (both built once per model)."""
        if "pp_functionals" not in self._casadi:
            import casadi as ca

            tu, tv = self.knots_
            ku, kv = self.spline_degree_
            if ku != 3:
                raise InvalidInputError("spline degree", ku, "the CasADi fixed-speed form needs cubic splines")
            s = ca.MX.sym("s")

            def basis(name, knots, degree, derivatives):
                n = len(knots) - degree - 1
                f = ca.Function.bspline(name, [[float(t) for t in knots]], np.eye(n).ravel().tolist(), [degree],
                                        n, {})
                outs = [f(s)]
                for _ in range(derivatives):
                    outs.append(ca.jacobian(outs[-1], s))
                return ca.Function(name, [s], outs)

            u_basis = basis("u_basis", tu, ku, 3)

            def rows(u):
                return [np.asarray(r, dtype=float).ravel() for r in u_basis(float(u))]

            x = self._breaks()
            first = [r / math.factorial(m) for m, r in enumerate(rows(x[0]))]
            # third-derivative jumps at the interior breaks give the truncated-power weights
            jumps = [(rows(xj + 1e-9 * (1 + abs(xj)))[3] - rows(xj - 1e-9 * (1 + abs(xj)))[3]) / 6.0
                     for xj in x[1:-1]]
            at_u0 = rows(math.log(self.amplitudes_um_[0]))
            self._casadi["pp_functionals"] = ((np.stack(first + jumps), at_u0[0], at_u0[1]),
                                              basis("v_basis", tv, kv, 0))
        return self._casadi["pp_functionals"]

    def casadi_function(self, orders=None, rpms=(5000.0,), outputs=("radial_rms", "axial_rms")):
        """One CasADi (SX) Function: amplitudes [um] of ``orders`` -> outputs, shape (len(outputs) * len(rpms), n).

        Row r * len(outputs) + q holds output q at speed rpms[r] for every order (column).
        """
        import casadi as ca

        orders = list(self.orders_) if orders is None else list(orders)
        rpms = [float(r) for r in rpms]
        a = ca.SX.sym("amplitude_um", len(orders))
        per = [self.casadi_outputs_at(k, a[j], rpms, [tuple(outputs)] * len(rpms)) for j, k in enumerate(orders)]
        rows = []
        for r in range(len(rpms)):
            for q in range(len(outputs)):
                rows.append(ca.horzcat(*[per[j][r][q] for j in range(len(orders))]))
        return ca.Function("surrogate", [a], [ca.vertcat(*rows)], ["amplitude_um"], ["outputs_um"])

    # ------------------------------------------------------------------ persistence
    def to_document(self) -> dict:
        self._check_fitted()
        return {
            "format": FORMAT, "version": VERSION,
            "description": "Waviness-induced vibration surrogate; see surrogate/model.py for the form.",
            "config": system_to_document(self.system_), "config_hash": self.system_hash_,
            "outputs": list(OUTPUTS), "quantities": list(QUANTITIES), "preload_n": self.reference_load_n_,
            "units": "outputs in micrometres, load_drop in newtons, speeds in rpm",
            "orders": self.orders_.tolist(), "amplitudes_um": self.amplitudes_um_.tolist(),
            "speeds_rpm": self.speeds_rpm_.tolist(),
            "spline": {"coordinates": ["log(amplitude_um)", "speed_rpm / 1000"],
                       "degree": list(self.spline_degree_), "knots": [t.tolist() for t in self.knots_],
                       "coefficients": {str(int(k)): self.coefficients_[i].tolist()
                                        for i, k in enumerate(self.orders_)}},
            "race": self.race_,
            **({"ball_pattern": self.ball_pattern_} if self.race_ == "ball" else {}),
            "harmonic": {str(int(k)): self.harmonic_[i].tolist() for i, k in enumerate(self.orders_)},
            "sideband": {str(int(k)): self.sideband_[i].tolist() for i, k in enumerate(self.orders_)},
            "floor_um": self.floor_um_.tolist(),
            "amplitude_max_index": {str(int(k)): self.amax_index_[i].tolist() for i, k in enumerate(self.orders_)},
            "frf": self.frf_.__dict__,
            "uncertainty": self.uncertainty_,
            "validation": self.validation_,
            "provenance": self.provenance_,
        }

    def save(self, path: str | Path) -> Path:
        """Write gzip JSON (``.json.gz``) or plain JSON (``.json``), whole or not at all
        (:func:`surrogate.locking.write_document`)."""
        return write_document(path, self.to_document())

    @classmethod
    def load(cls, path: str | Path) -> "WavinessSurrogate":
        """Read a surrogate file (gzip when it ends in ``.gz``), at most ``MAX_FILE_BYTES`` of JSON once
        decompressed; anything else is one input error naming the file."""
        import stat
        import zlib

        path = Path(path)
        try:
            if not stat.S_ISREG(path.stat().st_mode):
                raise FileInputError(path, "is not a regular file (a folder, FIFO or device); give a surrogate file")
            if path.suffix == ".gz":
                with gzip.open(path, "rb") as fh:
                    raw = fh.read(MAX_FILE_BYTES + 1)  # a gzip bomb stops here, not in memory
            else:
                with open(path, "rb") as fh:
                    raw = fh.read(MAX_FILE_BYTES + 1)
            if len(raw) > MAX_FILE_BYTES:
                raise FileInputError(path, f"holds more than {MAX_FILE_BYTES // 2 ** 20} MiB of JSON (decompressed); "
                                           "a surrogate is a few MiB: not a surrogate file")
            doc = json.loads(raw.decode("utf-8"))
        except FileNotFoundError:
            raise FileInputError(path, "file not found") from None
        except OSError as exc:
            if exc.errno == __import__("errno").ELOOP:
                raise FileInputError(path, "is a loop of symbolic links") from None
            raise FileInputError(path, f"cannot be read ({exc.strerror})") from None
        except (ValueError, EOFError, zlib.error) as exc:
            raise FileInputError(path, f"is not a readable surrogate ({type(exc).__name__}: {exc})") from None
        return cls.from_document(doc, str(path))

    @classmethod
    def from_document(cls, doc: dict, where: str = "surrogate") -> "WavinessSurrogate":
        """The surrogate a document holds: a campaign surrogate, or a load zone's linear one
        (:class:`surrogate.linear_surrogate.LineResolvedSurrogate`, which the allocation reads alike)."""
        from .linear_surrogate import FORMAT as LINE_RESOLVED, LineResolvedSurrogate

        if isinstance(doc, dict) and doc.get("format") == LINE_RESOLVED:
            return LineResolvedSurrogate.from_document(doc, where)
        if not isinstance(doc, dict) or doc.get("format") != FORMAT or doc.get("version") != VERSION:
            raise FileInputError(where, f"must be a {FORMAT} document (a JSON object) of version {VERSION}")
        try:
            m = cls(degree=max(doc["spline"]["degree"]))
            m.orders_ = np.array(doc["orders"], dtype=int)
            m.amplitudes_um_ = np.array(doc["amplitudes_um"])
            m.speeds_rpm_ = np.array(doc["speeds_rpm"])
            m.spline_degree_ = tuple(doc["spline"]["degree"])
            m.knots_ = tuple(np.array(t) for t in doc["spline"]["knots"])
            m.coefficients_ = np.array([doc["spline"]["coefficients"][str(k)] for k in m.orders_])
            m.harmonic_ = np.array([doc["harmonic"][str(k)] for k in m.orders_], dtype=int)
            m.race_ = doc.get("race", "outer")  # (documents before the inner race: outer, no sidebands)
            m.ball_pattern_ = doc.get("ball_pattern")
            sb = doc.get("sideband")
            m.sideband_ = (np.zeros_like(m.harmonic_) if sb is None else
                           np.array([sb[str(k)] for k in m.orders_], dtype=int))
            m.floor_um_ = np.array(doc["floor_um"])
            m.amax_index_ = np.array([doc["amplitude_max_index"][str(k)] for k in m.orders_], dtype=int)
            m.frf_ = Frf(**doc["frf"])
            m.system_ = system_from_document(doc["config"])
            m.system_hash_ = doc["config_hash"]
            m.reference_load_n_ = float(doc["preload_n"])  # (the reference load: the preload where there is one)
            m.uncertainty_ = doc["uncertainty"]
            m.validation_ = doc["validation"]
            m.provenance_ = doc["provenance"]
        except InvalidInputError as exc:
            raise FileInputError(where, f"holds a configuration that is refused: {exc}") from None
        except (KeyError, TypeError, ValueError, AttributeError) as exc:
            raise FileInputError(where, f"is damaged or incomplete ({type(exc).__name__}: {exc})") from None
        check_consistent(m, where)
        if system_hash(m.system_) != m.system_hash_:
            raise FileInputError(where, "config_hash does not match its configuration")
        try:
            m._build_numpy()
        except (ValueError, IndexError, TypeError) as exc:
            raise FileInputError(where, f"is inconsistent ({type(exc).__name__}: {exc})") from None
        return m

