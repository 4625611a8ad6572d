"""The test rig's bands as requirements, and every part's orders above the surrogates' range they need
(docs/model.md sections 11.1 and 11.2: the outer race's below; the inner race's and the balls' alike, each at the
lines its own kinematics set; on a tilting shaft the outer race's through the 5-DOF response).

The rig (``[test_rig]``) reads the outer ring's radial velocity in three bands; on Table 1 at 1800 rpm its high
band (1800-10,000 Hz) holds the lines l = 18..97, driven by outer-race orders up to 777, far above the orders the
surrogates are trained on (4 Z + 2). Those orders are allocated **in the linear regime**: their amplitudes are
small against the contact approach (the rig's velocity limits hold them to nanometres), where a response is its
small-amplitude sensitivity times the amplitude, and to first order only the orders k = l Z +/- 1 (radially) and
k = l Z (axially) drive a line. So the high orders are the columns k = l Z - 1, l Z, l Z + 1 above the trained
range, up to the highest line the limited bands hold, and each enters every requirement as a fixed linear row:

- on the rig: the transducer's RMS velocity per um at its line (:class:`surrogate.physics.rig.RigResponse`), the
  orders of a line summed coherently (their phases may line up at the transducer), lines in mean square;
- in the machine: the force per unit waviness, which does not depend on the line (massless balls, quasi-static
  contacts), read from the outer surrogate's own small-amplitude sensitivity at the first line (orders Z +/- 1
  radially, Z axially) divided by the shaft's frequency response there, times that response at the order's
  line and speed: each high order alone on its line and whirl, so one row per order in every RMS requirement.

The roundness (FGC1) and contact requirements stay over the trained orders. Roundness as a roundness
instrument's filter (ISO 12181: cut-offs such as 50 or 150 UPR) leaves the short waves out; contact because the
worst case of hundreds of orders lining up at one ball (at 2 nm each, 0.6 um on Table 1: more than the contact
budget) is no part anyone makes, and a wave shorter than the contact ellipse is averaged over it. Each high
order is bounded instead by ``LINEAR_FRACTION`` of the contact approach (the linear regime), and what they add
to a ball's approach at the spec, lined up, is stated beside them (``high_orders_sum_um``); the rig's and the
machine's verification simulate them at random phases and at their worst, with the contacts' own loss checks.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import sparse

from surrogate.errors import InvalidInputError
from surrogate.physics.kinematics import frequencies, lines_hz
from surrogate.physics.rig import BANDS_HZ, RigResponse
from surrogate.physics.system import RPM
from surrogate.physics.waviness import MAX_ORDER

from .combination import Kind
from .constraints import Constraint

LINEAR_FRACTION = 0.003
"""Upper bound of a high order's amplitude, as a fraction of the smaller contact approach (the machine's and the
rig's reference): where its response is its small-amplitude one (the linear regime the rows assume), and where
the hundreds of them at random phases stay far from a loss of contact (their worst case lined up is not
budgeted, see the module docstring)."""

FORCE_SPREAD_RTOL = 0.10
"""The force per unit waviness read from the surrogate at every speed of the range must agree within this
(relative): the linear regime's premise, checked rather than assumed (Table 1: 9e-5 radially, 5e-7 axially);
the largest is used."""


def rig_limits(settings) -> dict:
    """(band, quantity) -> limit of the configuration's test rig [um/s for velocity, um/s^2 for acceleration, the
    level's dB converted], the bands without a limit left out."""
    rig = settings.test_rig
    if rig is None:
        return {}
    return {(band, quantity): value for band, quantity, value, _ in rig.requirements()}


def rig_limit(settings, c: Constraint) -> float:
    """A rig band requirement's limit in ``settings`` (a what-if may change it, not drop it)."""
    value = rig_limits(settings).get((c.detail["band"], c.detail["quantity"]))
    if value is None:
        raise InvalidInputError(c.detail["key"], None, "was set when the problem was built: a what-if may change "
                                "the limit, not drop it")
    return value


class RigBands:
    """The rig's band requirements of a problem and the high orders they need (see the module docstring).

    Attributes
    ----------
    response : RigResponse
    limits : dict (band, quantity) -> limit [um/s or um/s^2]
    high_orders : list of int
        The orders above ``order_max`` the limited bands need, in increasing order.
    """

    @classmethod
    def of(cls, system, settings, parts, order_max: int) -> "RigBands | None":
        """The rig's bands of an allocation of ``parts``, None when the settings limit none."""
        if not rig_limits(settings):
            return None
        return cls(system, settings, parts, order_max)

    def __init__(self, system, settings, parts, order_max: int):
        rig = settings.test_rig
        self.rig = rig
        self.response = RigResponse.of(system, rig)
        self.limits = rig_limits(settings)
        top = max(hi for name, _, hi in BANDS_HZ if any(band == name for band, _ in self.limits))
        self.high_orders = [(part, k) for part in parts for k in self.response.high_orders(part, order_max, top)]
        """(part, order) of every part's orders above the table the limited bands need, part by part."""
        beyond = [(p, k) for p, k in self.high_orders if k > MAX_ORDER]
        if beyond:
            raise InvalidInputError("test_rig.speed_rpm", rig.speed_rpm, f"makes the limited bands need "
                                    f"{beyond[-1][0]} orders up to {beyond[-1][1]}, beyond the {MAX_ORDER} the model "
                                    "takes (a lobe that short is averaged over the contact ellipse): raise the test "
                                    "speed or leave the high band's limit out")
        self.force_n_m: dict[str, float] = {}
        self.transducer = settings.limits.radial_measure == "transducer"  # a circle read as its radius / sqrt(2)
        self._per_rpm = frequencies(system.bearing, RPM)  # the machine's kinematics per rpm [Hz/rpm]
        self._system, self._shaft = system, settings.shaft

    def upper_um(self, machine_approach_m: float) -> float:
        """The high orders' upper bound [um]: ``LINEAR_FRACTION`` of the smaller contact approach."""
        return LINEAR_FRACTION * min(machine_approach_m, self.response.approach_m) * 1e6

    def constraints(self) -> list[Constraint]:
        """One requirement per band limit: ``rig:<band>`` (RMS velocity, um/s) and ``rig:<band>:acceleration``
        (RMS acceleration, um/s^2, from its limit in dB re 1 um/s^2)."""
        out = []
        ranges = {name: [lo, hi] for name, lo, hi in BANDS_HZ}
        for band, quantity, value, key in self.rig.requirements():
            out.append(Constraint(f"rig:{band}" + (":acceleration" if quantity == "acceleration" else ""),
                                  Kind.RIG_BAND, value, "um/s" if quantity == "velocity" else "um/s^2", None,
                                  {"band": band, "quantity": quantity, "key": key, "range_hz": ranges[band],
                                   "speed_rpm": self.rig.speed_rpm}))
        return out

    def rows(self, c: Constraint, columns) -> sparse.csr_matrix:
        """The band's rows over every column of every part [um/s or um/s^2 per um]: one per line of the band
        (orders on a line coherent, whichever part makes it)."""
        key = (c.detail["band"], c.detail["quantity"], len(columns))
        cache = self.__dict__.setdefault("_rows", {})
        if key not in cache:
            cache[key] = sparse.csr_matrix(self.response.band_rows(list(columns),
                                                                   c.detail["quantity"])[c.detail["band"]][0])
        return cache[key]

    # ------------------------------------------------------------ the machine's side of the high orders
    def calibrate(self, outer, speeds_rpm, ball_count: int, contact_angle_rad: float = 0.0) -> None:
        """Force per unit waviness [N/m] radially (orders Z +/- 1) and axially (order Z), from the outer
        surrogate's small-amplitude sensitivity over its shaft's frequency response at the first line, the largest
        over the speed range; refused when they do not agree within ``FORCE_SPREAD_RTOL`` (the premise fails). On a
        shaft that tilts the outer race's high orders take the 5-DOF response instead (the only part it holds)."""
        frf = outer.frf_
        z = ball_count
        table = outer.sensitivity_table([z - 1, z, z + 1], list(speeds_rpm))
        for direction, orders, output in (() if self._shaft is not None else
                                          (("radial", (z - 1, z + 1), "radial_rms"), ("axial", (z,), "axial_rms"))):
            ratios = np.array([table[(k, float(s))][output] * 1e-6 / math.exp(frf.log_gain(direction, 1, s))
                               for k in orders for s in speeds_rpm])
            mid = float(np.max(ratios))  # the largest: the conservative one
            if not np.all(np.abs(ratios / mid - 1.0) <= FORCE_SPREAD_RTOL):
                raise InvalidInputError("test_rig", f"{direction} force per unit waviness varies "
                                        f"{ratios.min():.4g}-{ratios.max():.4g} N/m over the speed range",
                                        "the high orders' linear regime needs it constant within "
                                        f"{FORCE_SPREAD_RTOL:.0%} (a surrogate whose first line is not linear)")
            self.force_n_m[direction] = mid
        self._frf = frf
        self._z = z
        self._ball_scale = 2.0 / math.cos(contact_angle_rad)  # a ball's diameter along the normal (RigResponse)
        # on a shaft that tilts, the outer race's high orders through its 5-DOF response, each on its own line
        self._own: dict | None = None
        if self._shaft is not None:
            self._own = {}
            self._tilted(list(speeds_rpm))

    def _tilted(self, speeds_rpm) -> None:
        """The outer race's high orders on the tilting shaft at ``speeds_rpm``, into ``_own``."""
        from surrogate.tilt_surrogate import own_line_gains

        high = [k for p, k in self.high_orders if p == "outer"]
        if high:
            gains = own_line_gains(self._system, self._shaft, high, speeds_rpm)
            self._own.update({(k, float(s)): {d: float(gains[d][i, j]) for d in ("radial", "axial")}
                              for i, k in enumerate(high) for j, s in enumerate(speeds_rpm)})

    def machine_lines_hz(self, part: str, order: int, speed_rpm: float, direction: str) -> list[float]:
        """The machine's lines [Hz] a high order of ``part`` drives in ``direction`` at ``speed_rpm`` (first order,
        the selection rules of docs/model.md sections 4.5, 4.6): races l Z +/- 1 radially, l Z axially; an even
        ball order k radially at k f_b +/- f_c (its two patterns), axially at k f_b."""
        return [hz * speed_rpm for hz in lines_hz(part, order, self._z, self._per_rpm, direction)]

    def machine_gain(self, part: str, order: int, speed_rpm: float, direction: str) -> float:
        """A high order's RMS in the machine per um of amplitude [um/um] (radial: orbit RMS of its circular whirl;
        axial: the RMS of z), 0 where it drives no line in that direction: the force per unit waviness (the same
        for every race, a ball's times 2 / cos(alpha)) times the shaft's response at its line (a ball order's two
        patterns share the set: the larger)."""
        lines = self.machine_lines_hz(part, order, speed_rpm, direction)
        if not lines:
            return 0.0
        if self._own is not None and part == "outer":
            if (order, float(speed_rpm)) not in self._own:
                self._tilted([float(speed_rpm)])
            return self._own[(order, float(speed_rpm))][direction]
        scale = self._ball_scale if part == "ball" else 1.0
        return scale * self.force_n_m[direction] * max(math.exp(self._frf.log_gain_hz(direction, hz))
                                                       for hz in lines) * 1e6

    def machine_rows(self, c: Constraint, columns, high_columns) -> sparse.csr_matrix:
        """Rows over every column of an RMS requirement at its speed: one per high order that drives it (alone
        on its line and whirl), velocity limits times 2 pi f_line (um -> mm/s)."""
        direction = c.kind.direction
        cols, values = [], []
        for j in high_columns:
            part, k = columns[j]
            g = self.machine_gain(part, k, c.speed_rpm, direction)
            if g > 0.0:
                if direction == "radial" and self.transducer:
                    g /= math.sqrt(2.0)
                if c.kind.is_velocity:
                    g *= 2.0 * math.pi * max(self.machine_lines_hz(part, k, c.speed_rpm, direction)) * 1e-3
                cols.append(j)
                values.append(g)
        return sparse.csr_matrix((values, (np.arange(len(cols)), cols)), shape=(len(cols), len(columns)))
