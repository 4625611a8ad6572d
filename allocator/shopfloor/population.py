"""Synthetic parts whose spectra look like a process catalog's: for what-if studies of acceptance and yield.

A part of process P has, per order k, an amplitude drawn from a Rayleigh distribution whose 99.73 % quantile is
P's capability at k (sigma = capability / sqrt(-2 ln(0.0027)) = capability / 3.44), scaled by a per-part
severity (log-normal, spread ``severity_sigma``: machines, wheels and set-ups differ); with probability
``chatter`` one order near a ball-pass order (lZ - 1, lZ, lZ + 1, l = 1, 2) is raised to a chatter amplitude
(uniform from 0.5 to 2 times the process's capability at orders 1-15); phases are uniform. Centreless grinding's
odd lobes come from the catalog's ``odd_lobes`` entry as part of its capability.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from surrogate.errors import InvalidInputError
from surrogate.physics.waviness import Waviness

from .processes import load_catalog
from .profiles import Profile

RAYLEIGH_Q9973 = math.sqrt(-2.0 * math.log(1.0 - 0.9973))
"""The 99.73 % quantile of a unit Rayleigh distribution (3.44)."""


@dataclass(frozen=True)
class SyntheticPart:
    """One synthetic part: its process and its spectrum (orders 2..; amplitudes [um], phases [rad])."""

    name: str
    process: str
    orders: tuple[int, ...]
    amplitudes_um: tuple[float, ...]
    phases_rad: tuple[float, ...]

    @property
    def waviness(self) -> Waviness:
        return Waviness(self.orders, tuple(a * 1e-6 for a in self.amplitudes_um), self.phases_rad)

    def profile(self, points: int = 1024) -> Profile:
        """The part as a measured profile of ``points`` equal steps (what ``wavetol check`` reads)."""
        angles = np.arange(points) * 360.0 / points
        return Profile(self.name, angles, self.waviness.height(np.radians(angles)) * 1e6)


def synthetic_parts(n: int, ball_count: int, processes=("grinding", "centreless_grinding", "honing",
                                                          "superfinishing"), max_order: int = 60,
                    severity_sigma: float = 0.5, chatter: float = 0.3, catalog=None,
                    seed: int = 0) -> list[SyntheticPart]:
    """``n`` parts, processes taken in turn (see the module docstring)."""
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise InvalidInputError("n", n, "must be an integer >= 1")
    procs, _ = load_catalog(catalog)
    unknown = [p for p in processes if p not in procs]
    if unknown:
        raise InvalidInputError("processes", unknown, f"must be in the catalog ({', '.join(procs)})")
    rng = np.random.default_rng(seed)
    orders = np.arange(2, max_order + 1)
    z = ball_count
    near = [k for l in (1, 2) for k in (l * z - 1, l * z, l * z + 1) if k <= max_order]
    out = []
    for i in range(n):
        name = processes[i % len(processes)]
        cap = procs[name].capability(orders)
        amps = rng.rayleigh(1.0, orders.size) * cap / RAYLEIGH_Q9973 * rng.lognormal(0.0, severity_sigma)
        if rng.uniform() < chatter:
            k = near[int(rng.integers(len(near)))]
            amps[k - 2] = rng.uniform(0.5, 2.0) * float(procs[name].capability([2])[0])
        phases = rng.uniform(0.0, 2.0 * np.pi, orders.size)
        out.append(SyntheticPart(f"part{i:04d}-{name}", name, tuple(int(k) for k in orders),
                                 tuple(float(a) for a in amps), tuple(float(p) for p in phases)))
    return out
