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

from .. import _validate as v
from ..errors import InvalidInputError
from .system import DEG, RPM, Operation, System

BANDS_HZ = (("low", 50.0, 300.0), ("medium", 300.0, 1800.0), ("high", 1800.0, 10000.0))
"""The rig's velocity bands: (name, low edge, high edge) [Hz]; a line on an edge belongs to the band above."""
KEYS = ("standard", "speed_rpm", "axial_load_n", "outer_ring_mass_kg", "transducer_angle_deg", "damping_ratio",
        "low_um_s", "medium_um_s", "high_um_s")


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

    def limits_um_s(self) -> dict:
        return {name: getattr(self, f"{name}_um_s") for name, _, _ in BANDS_HZ}


def rig_from_document(body) -> TestRig:
    """The ``[test_rig]`` table, key by key."""
    if not isinstance(body, dict):
        raise InvalidInputError("test_rig", body, "must be a table ([test_rig])")
    for key in body:
        if key not in KEYS:
            raise InvalidInputError(f"test_rig.{key}", body[key], f"unknown key; allowed: {', '.join(KEYS)}")
    for key in ("axial_load_n", "outer_ring_mass_kg"):
        if key not in body:
            raise InvalidInputError(f"test_rig.{key}", InvalidInputError.NO_VALUE,
                                    "is required: the standard's test load and the outer ring's mass are the rig's "
                                    "(not read from the standard here)")
    return TestRig(**body)


def rig_system(system: System, rig: TestRig) -> System:
    """The configuration's bearing on the rig: a single bearing seated by the rig's axial load, the outer ring's
    mass the moving one, at the rig's speed (see the module docstring)."""
    bearing = dataclasses.replace(system.bearing, arrangement="single")
    op = Operation(speed=rig.speed_rpm * RPM, preload_per_ball=0.0, shaft_mass=rig.outer_ring_mass_kg,
                   radial_load=0.0, axial_load=rig.axial_load_n, damping_ratio=rig.damping_ratio, wavy_bearings=(1,))
    return System(bearing=bearing, material=system.material, operation=op)


def transducer_amplitude(phasor, angle_deg: float) -> float:
    """Amplitude [m] of the outer ring's displacement along the transducer's direction at ``angle_deg`` from x,
    of one line with complex amplitudes (X, Y, ...): |X cos theta + Y sin theta|."""
    t = angle_deg * DEG
    return abs(complex(phasor[0]) * math.cos(t) + complex(phasor[1]) * math.sin(t))


def band_velocities_um_s(lines, angle_deg: float) -> dict:
    """RMS velocity [um/s] at the transducer in each band of :data:`BANDS_HZ`, from a run's lines (each with its
    phasor): sqrt(sum over the band's lines of (2 pi f a)^2 / 2), a the line's amplitude at the transducer."""
    out = {}
    for name, lo, hi in BANDS_HZ:
        total = 0.0
        for line in lines:
            if lo <= line.frequency < hi:
                if not line.phasor:
                    raise InvalidInputError("lines", f"{line.frequency:.1f} Hz", "carry no phasor: the rig's bands "
                                            "need a periodic run (outer race, an axisymmetric rig)")
                a = transducer_amplitude(line.phasor, angle_deg)
                total += (2.0 * math.pi * line.frequency * a) ** 2 / 2.0
        out[name] = math.sqrt(total) * 1e6
    return out


__all__ = ["BANDS_HZ", "TestRig", "band_velocities_um_s", "rig_from_document", "rig_system", "transducer_amplitude"]
