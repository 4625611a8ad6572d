"""The shaft's linear frequency response at its static equilibrium, which carries the resonances the surrogate
normalises by (the surrogate fits the response over |H| at each output's line, a smooth function of amplitude and
speed)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .physics.assembly import Assembly, static_equilibrium
from .physics.kinematics import frequencies
from .physics.system import RPM, System


@dataclass(frozen=True)
class Frf:
    """Linear frequency response of the shaft at its static equilibrium (radial x and axial z directions)."""

    mass: float  # [kg]
    k_radial: float  # [N/m]
    c_radial: float  # [N s/m]
    k_axial: float
    c_axial: float
    bpfo_per_rpm: float  # [Hz / rpm]
    race: str = "outer"
    bpfi_per_rpm: float = 0.0  # [Hz / rpm]
    ball_spin_per_rpm: float = 0.0  # [Hz / rpm]
    cage_per_rpm: float = 0.0  # [Hz / rpm]

    @classmethod
    def of(cls, system: System, race: str = "outer") -> "Frf":
        eq = static_equilibrium(Assembly.build(system))
        f = frequencies(system.bearing, RPM)
        return cls(system.operation.shaft_mass, float(eq.stiffness[0, 0]), float(eq.damping[0, 0]),
                   float(eq.stiffness[2, 2]), float(eq.damping[2, 2]), f.bpfo, race, f.bpfi, f.ball_spin, f.cage)

    def line_hz_per_rpm(self, harmonic, sideband=0):
        """Frequency per rpm [Hz/rpm] of the line an output follows: n BPFO (outer race), n BPFI + s f_s (inner
        race, s = -1, 0, +1; docs/model.md section 4.6), n f_b + s f_c (balls: n = l k for line l of order k)."""
        if self.race == "inner":
            return self.bpfi_per_rpm * harmonic + sideband / 60.0
        if self.race == "ball":
            return self.ball_spin_per_rpm * harmonic + sideband * self.cage_per_rpm
        return self.bpfo_per_rpm * harmonic

    def log_gain(self, direction: str, harmonic, rpm, np_=np, sideband=0):
        """log |H| [log(m/N)] at the line of :meth:`line_hz_per_rpm`, speed [rpm]; ``np_`` may be the casadi
        module."""
        if direction == "none":
            return 0.0 * rpm
        return self.log_gain_hz(direction, self.line_hz_per_rpm(harmonic, sideband) * rpm, np_)

    def log_gain_hz(self, direction: str, hz, np_=np):
        """log |H| [log(m/N)] of ``direction`` (radial, axial) at the frequency ``hz`` [Hz]."""
        k, c = (self.k_radial, self.c_radial) if direction == "radial" else (self.k_axial, self.c_axial)
        w = 2.0 * math.pi * hz
        re = k - self.mass * w * w
        return -0.5 * np_.log(re * re + (c * w) ** 2)
