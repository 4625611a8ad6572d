"""The bearing vibration test rig of ISO 15242 as a bearing system (``[test_rig]``, ``wavetol simulate --rig``;
docs/model.md section 11).

The rig turns the inner ring on a rigid spindle at the test speed while a loading device holds the outer ring
under an axial load; one transducer reads the outer ring's radial velocity, reported as RMS velocity in three
bands. The model is the configuration's bearing as a single one, seated by that axial load, with the outer ring
the moving body: the contact forces depend only on the rings' relative displacement, so the outer ring moving on a
fixed inner ring obeys the equations of a shaft of the outer ring's mass moving in a fixed outer ring, with the
displacement's sign turned (its size, lines and velocities the same). The inner ring turns, the outer ring's
waviness stays where it is: as in every wavetol run.

The band edges (low 50-300 Hz, medium 300-1800 Hz, high 1800-10,000 Hz, velocities in um/s) are those of the
issue that asked for the rig; the standard's own text was not available here to confirm them, nor its test loads,
so ``axial_load_n`` and ``outer_ring_mass_kg`` are required.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from .. import _validate as v
from ..errors import InvalidInputError
from .assembly import Assembly, static_equilibrium
from .kinematics import Frequencies, frequencies, lines_hz
from .system import DEG, RPM, Operation, System

BANDS_HZ = (("low", 50.0, 300.0), ("medium", 300.0, 1800.0), ("high", 1800.0, 10000.0))
"""The rig's velocity bands: (name, low edge, high edge) [Hz]; a line on an edge belongs to the band above."""
KEYS = ("standard", "speed_rpm", "axial_load_n", "outer_ring_mass_kg", "transducer_angle_deg", "damping_ratio",
        "low_um_s", "medium_um_s", "high_um_s", "low_db", "medium_db", "high_db")
ACCELERATION_REFERENCE_UM_S2 = 1.0
"""The reference of an acceleration level in dB: 1 um/s^2 (10^-6 m/s^2), ISO 1683's preferred reference value
for vibratory acceleration; L_a = 20 log10(a_rms / a_0)."""
QUANTITIES = ("velocity", "acceleration")
"""What a band limit limits: RMS velocity [um/s] (``<band>_um_s``) or the RMS acceleration's level [dB re 1 um/s^2]
(``<band>_db``)."""


def acceleration_db(a_um_s2: float) -> float | None:
    """Level [dB re 1 um/s^2] of an RMS acceleration [um/s^2]; None for none (a band without a line has no
    level)."""
    return 20.0 * math.log10(a_um_s2 / ACCELERATION_REFERENCE_UM_S2) if a_um_s2 > 0 else None


def db_to_um_s2(level_db: float) -> float:
    """The RMS acceleration [um/s^2] of a level [dB re 1 um/s^2]."""
    return ACCELERATION_REFERENCE_UM_S2 * 10.0 ** (level_db / 20.0)


@dataclass(frozen=True)
class TestRig:
    """A test rig (``[test_rig]``). Limits of the three bands are optional (None: not a requirement)."""

    axial_load_n: float
    outer_ring_mass_kg: float
    standard: str = "ISO 15242"
    speed_rpm: float = 1800.0
    transducer_angle_deg: float = 0.0
    damping_ratio: float = 0.05
    low_um_s: float | None = None
    medium_um_s: float | None = None
    high_um_s: float | None = None
    low_db: float | None = None
    medium_db: float | None = None
    high_db: float | None = None

    __test__ = False  # (not a pytest test class, whatever its name)

    def __post_init__(self):
        if not isinstance(self.standard, str) or not self.standard.strip():
            raise InvalidInputError("test_rig.standard", self.standard, "must be a name, e.g. \"ISO 15242-2\"")
        for name, lo, hi, lo_open in (("speed_rpm", 10.0, 1e5, False), ("axial_load_n", 0.0, 1e6, True),
                                      ("outer_ring_mass_kg", 0.0, 1e3, True), ("transducer_angle_deg", -360.0, 360.0,
                                                                               False),
                                      ("damping_ratio", 0.0, 0.5, True)):
            value = v.real(f"test_rig.{name}", getattr(self, name))
            v.in_range(f"test_rig.{name}", value, lo, hi, lo_open=lo_open)
            object.__setattr__(self, name, value)
        for name in ("low_um_s", "medium_um_s", "high_um_s"):
            value = getattr(self, name)
            if value is not None:
                value = v.real(f"test_rig.{name}", value)
                v.in_range(f"test_rig.{name}", value, 0.0, 1e6, lo_open=True)
                object.__setattr__(self, name, value)
        for name in ("low_db", "medium_db", "high_db"):
            value = getattr(self, name)
            if value is not None:
                value = v.real(f"test_rig.{name}", value)
                v.in_range(f"test_rig.{name}", value, -50.0, 250.0, why="dB re 1 um/s^2")
                object.__setattr__(self, name, value)

    def limits_um_s(self) -> dict:
        return {name: getattr(self, f"{name}_um_s") for name, _, _ in BANDS_HZ}

    def limits_db(self) -> dict:
        return {name: getattr(self, f"{name}_db") for name, _, _ in BANDS_HZ}

    def requirements(self) -> list[tuple[str, str, float, str]]:
        """(band, quantity, limit in the rows' unit: um/s or um/s^2, the configuration key) of every band limit
        set, velocity first."""
        out = [(n, "velocity", x, f"test_rig.{n}_um_s") for n, x in self.limits_um_s().items() if x is not None]
        out += [(n, "acceleration", db_to_um_s2(x), f"test_rig.{n}_db") for n, x in self.limits_db().items()
                if x is not None]
        return out


def rig_from_document(body) -> TestRig:
    """The ``[test_rig]`` table, key by key."""
    v.table("test_rig", body, KEYS, ("axial_load_n", "outer_ring_mass_kg"),
            "is required: the standard's test load and the outer ring's mass are the rig's (not read from the "
            "standard here)")
    return TestRig(**body)


def rig_system(system: System, rig: TestRig) -> System:
    """The configuration's bearing on the rig: a single bearing seated by the rig's axial load, the outer ring's
    mass the moving one, at the rig's speed (see the module docstring)."""
    bearing = dataclasses.replace(system.bearing, arrangement="single")
    op = Operation(speed=rig.speed_rpm * RPM, preload_per_ball=0.0, shaft_mass=rig.outer_ring_mass_kg,
                   radial_load=0.0, axial_load=rig.axial_load_n, damping_ratio=rig.damping_ratio, wavy_bearings=(1,))
    return System(bearing=bearing, material=system.material, operation=op)


def band_of(frequency_hz: float) -> str | None:
    """The band of :data:`BANDS_HZ` a line at ``frequency_hz`` falls in (an edge belongs to the band above), or
    None outside every band."""
    return next((name for name, lo, hi in BANDS_HZ if lo <= frequency_hz < hi), None)


RIG_PARTS = ("outer", "inner", "ball")
"""The parts whose lines the rig's transducer reads (docs/model.md section 11.2)."""


@dataclass(frozen=True)
class RigResponse:
    """The rig's linear response to waviness of every part (docs/model.md sections 11 and 11.2).

    Every ball is loaded alike on the axisymmetric rig, so a wave of order k on a race (height A) changes ball j's
    approach by A cos(k theta_j + phi), theta_j its angle on that race, and the bearing's force on the outer ring is
    its radial stiffness K times A, rotating at a frequency the race's kinematics set; only k = l Z +/- 1 drive a
    radial line to first order:

    - outer race (fixed): theta_j = psi_j, the line l Z f_c;
    - inner race (turning at f_s): theta_j = psi_j - w_s t, the line |l Z f_i +/- f_s| (k = l Z +/- 1,
      f_i = f_s - f_c);
    - balls, even orders k (a ball touches both races at opposite points: 2 A along the contact normal, the
      approach a race's radial wave of 2 A / cos(alpha) makes): the set's phase pattern around the bearing puts the
      line at k f_b + f_c (forward) or |k f_b - f_c| (backward), 2 K A / cos(alpha) at most, and the
      two patterns' shares obey |F|^2 + |B|^2 <= 1 (Parseval over the balls), so a band holding both lines sees at
      most the larger one.

    The outer ring whirls on a circle of radius F / |K - m w^2 + i c w|, which one transducer reads at any angle.

    Attributes
    ----------
    ball_count : int
    bpfo_hz : float
        The first ball-pass line Z f_c at the rig's speed [Hz]; ``bpfi_hz`` Z f_i, ``shaft_hz`` f_s,
        ``ball_spin_hz`` f_b, ``cage_hz`` f_c.
    stiffness_n_m, damping_n_s_m, mass_kg : float
        The bearing's radial tangent stiffness and damping at the rig's static state, the outer ring's mass.
    """

    ball_count: int
    bpfo_hz: float
    stiffness_n_m: float
    damping_n_s_m: float
    mass_kg: float
    approach_m: float = math.nan
    """A ball's contact approach at the rig's static state (its reference, docs/model.md section 3.1) [m]."""
    bpfi_hz: float = math.nan
    shaft_hz: float = math.nan
    ball_spin_hz: float = math.nan
    cage_hz: float = math.nan
    contact_angle_rad: float = 0.0
    """The balls' loaded contact angle on the rig [rad]: a race's radial wave changes the approach by its height
    times cos(alpha), a ball's diameter along the contact normal by all of it."""

    @classmethod
    def of(cls, system: System, rig: TestRig) -> "RigResponse":
        """The response of ``system``'s bearing on ``rig`` (:func:`rig_system`)."""
        rs = rig_system(system, rig)
        asm = Assembly.build(rs)
        eq = static_equilibrium(asm)
        f = frequencies(rs.bearing, rs.operation.speed)
        return cls(rs.bearing.ball_count, float(f.bpfo), float(eq.stiffness[0, 0]), float(eq.damping[0, 0]),
                   rig.outer_ring_mass_kg, float(eq.reference(asm).deflection), float(f.bpfi), float(f.shaft),
                   float(f.ball_spin), float(f.cage), float(np.mean(eq.contact_angles[eq.ball_loads > 0])))

    def line(self, order: int) -> int:
        """The ball-pass line l = max(1, round(k / Z)) an outer-race order drives."""
        return max(1, round(order / self.ball_count))

    def line_hz(self, order: int) -> float:
        return self.line(order) * self.bpfo_hz

    def drives(self, order: int) -> bool:
        """True for the race orders that drive a radial line to first order: k = l Z +/- 1."""
        return order % self.ball_count in (1, self.ball_count - 1) and order > 1

    def gain_at(self, hz: float) -> float:
        """The outer ring's amplitude per unit of the bearing's force over K at ``hz``: K / |K - m w^2 + i c w|."""
        w = 2.0 * math.pi * hz
        k = self.stiffness_n_m
        return k / abs(k - self.mass_kg * w * w + 1j * self.damping_n_s_m * w)

    def transducer_gain(self, order: int) -> float:
        """An outer-race order's amplitude at the transducer per unit waviness amplitude [m/m] (0 for an order that
        drives no radial line)."""
        return self.gain_at(self.line_hz(order)) if self.drives(order) else 0.0

    def part_lines(self, part: str, order: int) -> tuple[tuple[float, float], ...]:
        """((line [Hz], amplitude at the transducer per unit waviness [m/m]), ...) of one order of ``part`` (see
        the class docstring); () for an order that drives no radial line."""
        if part not in RIG_PARTS:
            raise InvalidInputError("part", part, f"must be one of {', '.join(RIG_PARTS)}")
        f = Frequencies(self.shaft_hz, self.cage_hz, self.bpfo_hz, self.bpfi_hz, self.ball_spin_hz)
        scale = 2.0 / math.cos(self.contact_angle_rad) if part == "ball" else 1.0
        return tuple((hz, scale * self.gain_at(hz)) for hz in lines_hz(part, order, self.ball_count, f))

    def velocity_gain_um_s(self, order: int) -> float:
        """RMS velocity at the transducer per um of outer-race waviness [um/s per um]: w x gain / sqrt(2) x 1e6."""
        return 2.0 * math.pi * self.line_hz(order) * self.transducer_gain(order) / math.sqrt(2.0)

    def top_line(self) -> int:
        """The highest line below the high band's upper edge."""
        return int(math.ceil(BANDS_HZ[-1][2] / self.bpfo_hz)) - 1

    def high_orders(self, part: str, order_max: int, top_hz: float) -> list[int]:
        """The orders of ``part`` above ``order_max`` up to those whose lines reach ``top_hz``: for the races
        k = l Z - 1, l Z, l Z + 1 (l Z axial, on no radial line), for the balls the even orders."""
        z = self.ball_count
        if part == "ball":
            top = int(math.floor((top_hz + self.cage_hz) / self.ball_spin_hz))
            return [k for k in range(order_max + 1, top + 1) if k % 2 == 0]
        step = self.bpfo_hz if part == "outer" else self.bpfi_hz
        offset = 0.0 if part == "outer" else self.shaft_hz
        top_l = int(math.ceil((top_hz + offset) / step)) - 1
        return [k for l in range(1, top_l + 1) for k in (l * z - 1, l * z, l * z + 1) if k > order_max]

    def band_rows(self, columns, quantity: str = "velocity") -> dict:
        """band name -> (matrix lines x columns [um/s per um, or um/s^2 per um for ``acceleration``], the lines'
        frequencies [Hz]); ``columns`` are (part, order) pairs or plain orders of the outer race. Each row one line
        of the band, the orders on it counted coherently (the worst case over their phases at the transducer: a
        forward and a backward whirl on one line read as r_f + r_b when their phases line up at the transducer's
        angle); a ball order's two lines in one band: the larger (its patterns share the set)."""
        cols = [(("outer", int(c)) if not isinstance(c, tuple) else (c[0], int(c[1]))) for c in columns]
        per = [self.part_lines(p, k) for p, k in cols]
        out = {}
        for name, lo, hi in BANDS_HZ:
            entries = []
            for j, lines in enumerate(per):
                inside = [(hz, g) for hz, g in lines if lo <= hz < hi]
                if len(inside) > 1:  # (a ball order's two patterns: the larger)
                    inside = [max(inside, key=lambda x: x[1])]
                entries += [(j, hz, g) for hz, g in inside]
            keys = sorted({float(f"{hz:.9g}") for _, hz, _ in entries})
            m = np.zeros((len(keys), len(cols)))
            for j, hz, g in entries:
                w = 2.0 * math.pi * hz if quantity == "acceleration" else 1.0
                m[keys.index(float(f"{hz:.9g}")), j] += 2.0 * math.pi * hz * g / math.sqrt(2.0) * w
            out[name] = (m, keys)
        return out


def transducer_amplitude(phasor, angle_deg: float) -> float:
    """Amplitude [m] of the outer ring's displacement along the transducer's direction at ``angle_deg`` from x,
    of one line with complex amplitudes (X, Y, ...): |X cos theta + Y sin theta|."""
    t = angle_deg * DEG
    return abs(complex(phasor[0]) * math.cos(t) + complex(phasor[1]) * math.sin(t))


def band_accelerations_db(lines, angle_deg: float) -> dict:
    """Level [dB re 1 um/s^2] of the RMS acceleration at the transducer in each band, from a run's lines:
    sqrt(sum over the band's lines of ((2 pi f)^2 a)^2 / 2); None for a band without a line."""
    return {name: acceleration_db(v) for name, v in _band_rms(lines, angle_deg, 2).items()}


def band_velocities_um_s(lines, angle_deg: float) -> dict:
    """RMS velocity [um/s] at the transducer in each band of :data:`BANDS_HZ`, from a run's lines (each with its
    phasor): sqrt(sum over the band's lines of (2 pi f a)^2 / 2), a the line's amplitude at the transducer."""
    return _band_rms(lines, angle_deg, 1)


def transducer_lines(lines, angle_deg: float) -> dict[float, float]:
    """{line [Hz], 9 digits: its amplitude at the transducer [m]} of a run's lines (each with its phasor)."""
    out: dict[float, float] = {}
    for line in lines:
        if not line.phasor:
            raise InvalidInputError("lines", f"{line.frequency:.1f} Hz", "carry no phasor: the rig's bands need a "
                                    "periodic run (an axisymmetric rig)")
        key = float(f"{line.frequency:.9g}")
        out[key] = out.get(key, 0.0) + transducer_amplitude(line.phasor, angle_deg)
    return out


def band_rms(amplitudes: dict[float, float], lo: float, hi: float, power: int) -> float:
    """RMS of the transducer's signal differentiated ``power`` times over the lines in [lo, hi) of ``amplitudes``
    ({Hz: m}, :func:`transducer_lines`) [um/s^power]: sqrt(sum ((2 pi f)^power a)^2 / 2)."""
    return math.sqrt(sum(((2.0 * math.pi * f) ** power * a) ** 2 / 2.0 for f, a in amplitudes.items()
                         if lo <= f < hi)) * 1e6


def _band_rms(lines, angle_deg: float, power: int) -> dict:
    """Per band the RMS of the transducer's signal differentiated ``power`` times [um/s^power]."""
    at = transducer_lines(lines, angle_deg)
    return {name: band_rms(at, lo, hi, power) for name, lo, hi in BANDS_HZ}


__all__ = ["ACCELERATION_REFERENCE_UM_S2", "BANDS_HZ", "RIG_PARTS", "RigResponse", "TestRig", "acceleration_db",
           "band_accelerations_db", "band_of", "band_rms", "db_to_um_s2", "band_velocities_um_s", "rig_from_document",
           "rig_system", "transducer_amplitude", "transducer_lines"]
