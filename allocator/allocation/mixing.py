"""Cross-part mixing: the second-order lines two parts' orders make together (docs/model.md 7.4).

Through the curvature of the Hertz law the normal approach x of a ball loads it by k_n x + k_n x^2 / (4 delta_0):
two waves x_1 cos(theta_1), x_2 cos(theta_2) at one ball add a load k_n x_1 x_2 / (4 delta_0) [cos(theta_1 -
theta_2) + cos(theta_1 + theta_2)] / 2 ... that is, they act like a wave of normal amplitude x_1 x_2 / (4 delta_0)
at the difference and at the sum of their phases. Every wave a part makes at ball j is a *carrier* cos(2 pi nu t
+ n 2 pi j / Z + phi): frequency nu and ball index n,

- outer race, order k: nu = k f_c, n = k, normal amplitude C cos(alpha) (a race's wave is radial);
- inner race, order k: nu = -k (f_s - f_c), n = k, normal amplitude C cos(alpha);
- ball, even order k: nu = k f_b, its index free (each ball's orientation is its own and is not measured: any
  pattern of phases over the balls is a legal bearing), normal amplitude 2 C (a ball's diameter changes along its
  contact line); odd ball orders change no diameter and make nothing.

A carrier that drives a line of its own moves the shaft, and the shaft's motion at that line changes every
ball's approach with the same frequency and index: the approach a carrier makes is its wave *and* that motion,
x (1 - c H(f) F), with F the force per unit approach of its line (below), H the shaft's dynamic compliance at the
line's frequency (complex) and c the projection of the motion on the contact normal (cos(alpha) radially,
sin(alpha) axially). Quasi-statically the shaft follows the wave (on a pair of bearings, half of it); above a
mode it moves against it: inner order 15 = 2 Z - 1 on Table 1 at 5100 rpm (line at 692 Hz, three times the
radial mode) makes 5 % more approach than its wave, which its products with the balls carry (against full
simulation: 5.8 %). A ball's carrier, whose line depends on its orientation, takes the largest of its options.

The ball sum then selects the lines exactly as it does for one part (docs/model.md section 4.2): a carrier
(nu, n) drives an axial line at |nu| when n = 0 (mod Z), a radial whirl at nu + f_c when n + 1 = 0 (forward for
nu + f_c > 0) and at nu - f_c when n - 1 = 0, each with the whole ball sum Z; a carrier with a free index (a ball
takes part) can meet any of them, one at a time (Parseval over the ball phases, as for one ball order). The
force per unit normal amplitude is (Z / 2) k_n cos(alpha) radially and Z k_n sin(alpha) axially, and the line is
that force through the shaft's dynamic compliance at the line's frequency.

Every frequency is proportional to the shaft speed, so a product line's worst value in a coupled band over the
speed range is where the band, the speed range's reach and the compliance's peak meet (:meth:`worst_in_band`):
no speed grid can step over it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from surrogate.frf import Frf
from surrogate.physics.assembly import Assembly, static_equilibrium

PARTS = ("outer", "inner", "ball")
FOLLOW_SPEEDS = 129
"""Speeds over the range at which a carrier's shaft motion is bounded (:meth:`Mixing.follow`)."""
FREE = -1
"""Ball index of a carrier whose phase over the balls is free (a ball takes part)."""
OPTIONS = ("none", "axial", "whirl at nu + f_c", "whirl at nu - f_c")
"""The columns of :attr:`Carriers.follow`: the line a carrier's index gives it."""


@dataclass(frozen=True)
class Carriers:
    """One part's orders as waves at the balls: frequency per rpm [Hz/rpm] (signed), ball index (``FREE`` for a
    ball), normal amplitude [um]."""

    part: str
    orders: np.ndarray
    nu_per_rpm: np.ndarray
    index: np.ndarray
    normal_um: np.ndarray
    follow: np.ndarray
    """(K, 4) the approach per unit wave with the shaft's motion at the carrier's own line (:meth:`Mixing.follow`)
    when its index is ``OPTIONS``' none, 0 (axial line), -1 (whirl at nu + f_c), +1 (at nu - f_c): a race's are
    all its one value; a ball's, whose index is chosen by its orientation, one per option."""


@dataclass(frozen=True)
class ProductLines:
    """Lines two parts' carriers make together.

    Attributes
    ----------
    hz_per_rpm : ndarray (N,)
        |frequency| per rpm [Hz/rpm].
    radial : ndarray (N,) bool
        A radial whirl (else an axial line).
    normal_um : ndarray (N,)
        The equivalent normal amplitude of the product [um].
    source : ndarray (N, 4) int
        (part a, order a, part b, order b) with parts as indices of ``PARTS``.
    """

    hz_per_rpm: np.ndarray
    radial: np.ndarray
    normal_um: np.ndarray
    source: np.ndarray

    @classmethod
    def empty(cls) -> "ProductLines":
        return cls(np.zeros(0), np.zeros(0, dtype=bool), np.zeros(0), np.zeros((0, 4), dtype=int))

    @classmethod
    def join(cls, many) -> "ProductLines":
        many = [m for m in many if len(m.hz_per_rpm)]
        if not many:
            return cls.empty()
        return cls(np.concatenate([m.hz_per_rpm for m in many]), np.concatenate([m.radial for m in many]),
                   np.concatenate([m.normal_um for m in many]), np.concatenate([m.source for m in many]))

    @property
    def free(self) -> np.ndarray:
        """Lines a ball takes part in: their ball sum follows the balls' orientations (Z lined up at worst; in
        mean square over random orientations 1 / Z of that, as for a ball's own lines)."""
        ball = PARTS.index("ball")
        return (self.source[:, 0] == ball) | (self.source[:, 2] == ball)

    def label(self, i: int) -> str:
        pa, ka, pb, kb = (int(x) for x in self.source[i])
        return f"{PARTS[pa]} {ka} x {PARTS[pb]} {kb}"


class Mixing:
    """The cross-part products of one bearing (see the module docstring).

    Parameters
    ----------
    system : surrogate.System
        A bearing whose balls are all loaded, on the rigid shaft (the selection by the ball sum holds). Under a
        load zone the loaded balls do not make a full ball sum: every product is then taken with the whole ball
        sum at the most loaded ball's stiffness (``bounded``), an upper bound whatever the orientation.
    speed_range_rpm : (float, float), optional
        The speeds over which a carrier's own-line shaft motion is bounded (:meth:`follow`; default the
        system's operating speed).
    """

    def __init__(self, system, speed_range_rpm=None):
        asm = Assembly.build(system)
        eq = static_equilibrium(asm)
        ref = eq.reference(asm)
        self.z = system.bearing.ball_count
        self.alpha = ref.contact_angle
        self.delta0_um = ref.deflection * 1e6
        self.k_n = 1.5 * asm.hertz_constant * math.sqrt(ref.deflection)  # [N/m]
        self.bounded = bool(eq.load_zone)
        self.frf = Frf.of(system)
        self.cage = self.frf.cage_per_rpm
        self.inner = self.frf.bpfi_per_rpm / self.z  # f_s - f_c per rpm
        self.spin = self.frf.ball_spin_per_rpm
        self.force_per_um = {True: 0.5 * self.z * self.k_n * math.cos(self.alpha) * 1e-6,
                             False: self.z * self.k_n * math.sin(self.alpha) * 1e-6}  # [N per um of approach]
        speed = float(system.operation.speed_rpm)
        self.speed_range_rpm = tuple(float(s) for s in speed_range_rpm) if speed_range_rpm else (speed, speed)

    # ------------------------------------------------------------------------------------------- carriers
    def carriers(self, part: str, orders, amplitudes_um) -> Carriers:
        """A part's orders (>= 2) and amplitudes [um] as carriers (a ball's odd orders dropped)."""
        k = np.asarray(orders, dtype=int)
        a = np.asarray(amplitudes_um, dtype=float)
        keep = (k >= 2) & (a > 0)
        if part == "ball":
            keep &= k % 2 == 0
        k, a = k[keep], a[keep]
        if part == "outer":
            nu, n, x = k * self.cage, k.copy(), a * math.cos(self.alpha)
        elif part == "inner":
            nu, n, x = -k * self.inner, k.copy(), a * math.cos(self.alpha)
        elif part == "ball":
            nu, n, x = k * self.spin, np.full(len(k), FREE), 2.0 * a
        else:
            raise ValueError(f"part {part!r} must be one of {', '.join(PARTS)}")
        return Carriers(part, k, nu, n, x, self.follow(nu, n))

    def _response(self, radial: bool, hz) -> np.ndarray:
        """The approach the shaft's motion at a line of frequency ``hz`` makes at a ball per unit approach of
        the carrier driving the line (complex): c H(f) F."""
        frf = self.frf
        k, c = (frf.k_radial, frf.c_radial) if radial else (frf.k_axial, frf.c_axial)
        w = 2.0 * math.pi * np.asarray(hz, dtype=float)
        h = 1.0 / (k - frf.mass * w * w + 1j * c * w)  # [m/N]
        project = math.cos(self.alpha) if radial else math.sin(self.alpha)
        return project * self.force_per_um[radial] * 1e6 * h

    def follow(self, nu_per_rpm, index) -> np.ndarray:
        """(K, 4): each carrier's approach per unit of its wave with the shaft's motion at its own line (see the
        module docstring), |1 - c H(f) F|, the largest over the speed range (frequencies scale with the speed: a
        bound for every speed), per option of its index (:data:`OPTIONS`: none, an axial line, the whirl at
        nu + f_c, at nu - f_c). A race's index is its order: every column holds the one its order selects (1
        where it selects no line). Under a load zone every carrier takes the largest of all."""
        nu = np.asarray(nu_per_rpm, dtype=float)
        n = np.asarray(index)
        out = np.ones((len(nu), 4))
        for s in np.linspace(self.speed_range_rpm[0], self.speed_range_rpm[1], FOLLOW_SPEEDS):
            for col, (radial, shift) in enumerate(((False, 0.0), (True, self.cage), (True, -self.cage)), start=1):
                f = np.abs(nu + shift) * s
                g = np.where(f > 0, np.abs(1.0 - self._response(radial, np.where(f > 0, f, 1.0))), 1.0)
                out[:, col] = np.maximum(out[:, col], g)
        fixed = n != FREE
        if fixed.any():
            col = self._option(n[fixed])
            out[fixed] = np.take_along_axis(out[fixed], col[:, None], axis=1)
        if self.bounded:
            out[:] = out.max(axis=1, keepdims=True)
        return out

    def _option(self, index) -> np.ndarray:
        """The column of :data:`OPTIONS` an index (mod Z) selects."""
        m = np.mod(np.asarray(index), self.z)
        return np.select([m == 0, m == self.z - 1, m == 1], [1, 2, 3], default=0)

    # ------------------------------------------------------------------------------------------- products
    def products(self, a: Carriers, b: Carriers, same: bool = False, axial_sums: bool = True) -> ProductLines:
        """Every line the pairs of ``a``'s and ``b``'s carriers make (sum and difference of their phases); with
        ``same`` the carriers are one part's (each unordered pair once, an order with itself at twice its
        phase: x^2 / (8 delta_0)). ``axial_sums=False`` leaves out the axial lines of the sums (the races' pairs
        a + b = l Z, which the allocation's rule budgets itself)."""
        if not len(a.orders) or not len(b.orders):
            return ProductLines.empty()
        ia, ib = np.meshgrid(np.arange(len(a.orders)), np.arange(len(b.orders)), indexing="ij")
        ia, ib = ia.ravel(), ib.ravel()
        if same:
            keep = ia <= ib
            ia, ib = ia[keep], ib[keep]
        amp = a.normal_um[ia] * b.normal_um[ib] / (4.0 * self.delta0_um)
        free_a, free_b = a.index[ia] == FREE, b.index[ib] == FREE
        free = free_a | free_b
        out = []
        for sign in (1, -1):
            if same and sign == -1:
                pick = ia != ib  # an order with itself: its difference is a static shift
            else:
                pick = np.ones(len(ia), dtype=bool)
            nu = a.nu_per_rpm[ia] + sign * b.nu_per_rpm[ib]
            n = a.index[ia] + sign * b.index[ib]
            e = np.where(same & (ia == ib), amp / 2.0, amp)
            for radial, shift, select in ((False, 0.0, 0), (True, self.cage, 1), (True, -self.cage, -1)):
                if not axial_sums and sign == 1 and not radial:
                    continue
                # each carrier's shaft motion at its own line: a ball's index is the one this line asks of it
                # (two balls': each at its largest)
                fa = np.where(free_a, np.where(free_b, a.follow[ia].max(axis=1),
                                               a.follow[ia, self._option(-(sign * b.index[ib] + select))]),
                              a.follow[ia, 0])
                fb = np.where(free_b, np.where(free_a, b.follow[ib].max(axis=1),
                                               b.follow[ib, self._option(-sign * (a.index[ia] + select))]),
                              b.follow[ib, 0])
                e_line = e * fa * fb
                f = nu + shift
                ok = pick & (free | self.bounded | ((n + select) % self.z == 0)) & (np.abs(f) > 0)
                out.append(ProductLines(np.abs(f[ok]), np.full(int(ok.sum()), radial), e_line[ok],
                                        np.stack([np.full(int(ok.sum()), PARTS.index(a.part)), a.orders[ia][ok],
                                                  np.full(int(ok.sum()), PARTS.index(b.part)), b.orders[ib][ok]],
                                                 axis=1)))
        return ProductLines.join(out)

    # ------------------------------------------------------------------------------------------- response
    def unit_um(self, radial, hz) -> np.ndarray:
        """A line's amplitude [um] per um of normal approach at frequency ``hz`` [Hz]: the whirl radius radially,
        the amplitude axially."""
        radial = np.asarray(radial, dtype=bool)
        hz = np.asarray(hz, dtype=float)
        out = np.empty(np.broadcast(radial, hz).shape)
        r = np.broadcast_to(radial, out.shape)
        f = np.broadcast_to(hz, out.shape)
        for d, flag in (("radial", True), ("axial", False)):
            m = r == flag
            if m.any():
                out[m] = self.force_per_um[flag] * np.exp(self.frf.log_gain_hz(d, f[m])) * 1e6
        return out

    def values_um(self, lines: ProductLines, speed_rpm: float) -> np.ndarray:
        """Each line's amplitude [um] at one speed."""
        return lines.normal_um * self.unit_um(lines.radial, lines.hz_per_rpm * speed_rpm)

    def peak_hz(self, radial: bool) -> float:
        """Where the compliance of a direction peaks [Hz] (the damped resonance of its mode)."""
        k, c = (self.frf.k_radial, self.frf.c_radial) if radial else (self.frf.k_axial, self.frf.c_axial)
        m = self.frf.mass
        w2 = k / m - 0.5 * (c / m) ** 2
        return math.sqrt(max(w2, 0.0)) / (2.0 * math.pi)

    def worst_in_band(self, lines: ProductLines, low_hz: float, high_hz: float, speed_range_rpm,
                      radial: bool) -> tuple[np.ndarray, np.ndarray]:
        """(value [um], speed [rpm]) of each line of one direction at its worst over the speed range inside the
        band [low, high] Hz (0 and nan where it never enters): the compliance has one peak, so the worst is the
        frequency nearest it that the line reaches inside the band."""
        lo_s, hi_s = speed_range_rpm
        h = lines.hz_per_rpm
        f_lo = np.maximum(low_hz, h * lo_s)
        f_hi = np.minimum(high_hz, h * hi_s)
        reach = (lines.radial == radial) & (f_lo <= f_hi * (1 + 1e-12))
        f = np.clip(self.peak_hz(radial), f_lo, f_hi)
        value = np.where(reach, lines.normal_um * self.unit_um(radial, f), 0.0)
        speed = np.where(reach, f / np.where(h > 0, h, 1.0), np.nan)
        return value, speed

    def rms_um(self, lines: ProductLines, speed_rpm: float, radial: bool) -> float:
        """The mean-square share of a direction's lines at one speed as an RMS [um]: a whirl of radius r adds r^2
        to the orbit's mean square, an axial line of amplitude a adds a^2 / 2. A carrier with a free index meets
        one of its three lines at a time; each is counted at its full ball sum here (an upper bound)."""
        v = self.values_um(lines, speed_rpm)
        m = lines.radial == radial
        if not m.any():
            return 0.0
        return float(math.sqrt(float((v[m] ** 2).sum()) / (1.0 if radial else 2.0)))


SAME_LINE_RTOL = 1e-9
"""Two lines are one line (added coherently) when their frequencies per rpm agree to this (relative)."""


def same_lines(hz_per_rpm) -> tuple[np.ndarray, int]:
    """(group of each line, number of groups): lines at one frequency per rpm (to :data:`SAME_LINE_RTOL`) share
    a group, and add coherently (the phases that would set them apart are free)."""
    key = np.round(np.log(np.asarray(hz_per_rpm, dtype=float)) / SAME_LINE_RTOL).astype(np.int64)
    kinds, group = np.unique(key, return_inverse=True)
    return group.ravel(), len(kinds)


def statistical_quantile(yield_target: float) -> float:
    """The yield-quantile of a line's amplitude over its RMS amplitude sqrt(mean square) when its phasor is a sum of
    many random ones (a complex Gaussian: its amplitude is Rayleigh), sqrt(-ln(1 - p))."""
    return math.sqrt(-math.log(1.0 - yield_target))


__all__ = ["Carriers", "FREE", "Mixing", "OPTIONS", "same_lines", "PARTS", "ProductLines", "statistical_quantile"]
