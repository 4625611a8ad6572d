"""Waviness: a spectrum of sinusoidal lobes on one race, or on the balls (docs/model.md sections 2 and 4.5).

The height at angle theta of the race is w(theta) = sum_k C_k sin(k theta + phi_k), positive = material
towards the ball. On the stationary outer race a ball at psi sees w(psi); on the inner race, which turns
with the shaft, it sees w(psi - omega_s t).

Ball waviness (``race = "ball"``) is the same kind of spectrum on the great circle a ball rolls on, with a phase
per ball and order: w_j(theta) = sum_k C_k sin(k theta + phi_k + phi_jk). The ball spins at omega_b (relative to
the cage) and touches the two races at diametrically opposite points, so its diameter along the contact line
changes by w_j(omega_b t) + w_j(omega_b t + pi): twice the even orders, nothing of the odd ones.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import _validate as v
from ..errors import InvalidInputError

RACES = ("outer", "inner", "ball")


MAX_ORDER = 500
"""Highest waviness order modelled (the Hertz contact treats a lobe as long against the contact ellipse)."""
MAX_AMPLITUDE_UM = 100.0
"""Largest amplitude of one order [um]: far past loss of contact on any preloaded bearing."""


@dataclass(frozen=True)
class Waviness:
    """Waviness spectrum of one race.

    Attributes
    ----------
    orders : tuple of int
        Waviness orders k >= 1 (undulations per revolution).
    amplitudes : tuple of float
        Amplitudes C_k [m] (half the peak-to-valley height of each harmonic).
    phases : tuple of float
        Phases phi_k [rad]; default all zero.
    race : {"outer", "inner", "ball"}
    ball_phases : tuple of tuples of float, optional
        Ball waviness only: the phase phi_jk of order k on ball j [rad], one row per ball (Z rows of len(orders));
        default independent uniform random phases drawn with ``seed`` (every ball carries the same spectrum).
    seed : int
        Seed of the default ball phases.
    """

    orders: tuple[int, ...]
    amplitudes: tuple[float, ...]
    phases: tuple[float, ...] | None = None
    race: str = "outer"
    ball_phases: tuple[tuple[float, ...], ...] | None = None
    seed: int = 0

    def __post_init__(self):
        orders = tuple(np.atleast_1d(self.orders).tolist())
        amps = tuple(np.atleast_1d(self.amplitudes).tolist())
        phases = tuple(np.atleast_1d(self.phases).tolist()) if self.phases is not None else (0.0,) * len(orders)
        if not orders:
            raise InvalidInputError("waviness.orders", list(orders), "must list at least one order")
        if not (len(orders) == len(amps) == len(phases)):
            raise InvalidInputError("waviness.amplitudes", list(amps),
                                    f"needs one amplitude and phase per order ({len(orders)} orders)")
        orders = tuple(v.integer("order", k) for k in orders)
        for k in orders:
            v.in_range("order", k, 1, MAX_ORDER)
        amps = tuple(v.real("amplitude_m", a) for a in amps)
        for a in amps:
            v.in_range("amplitude_um", a * 1e6, 0.0, MAX_AMPLITUDE_UM, why="raceway waviness is micrometres")
        phases = tuple(v.real("phase_rad", p) for p in phases)
        if self.race not in RACES:
            raise InvalidInputError("race", self.race, "must be 'outer', 'inner' or 'ball'")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or not 0 <= self.seed < 2 ** 63:
            raise InvalidInputError("seed", self.seed, "must be an integer from 0 to 2^63 - 1")
        if self.ball_phases is not None:
            if self.race != "ball":
                raise InvalidInputError("ball_phases", "given", "belong to race = 'ball'")
            rows = tuple(tuple(v.real("ball_phases", x) for x in np.atleast_1d(row)) for row in self.ball_phases)
            if not rows or any(len(row) != len(orders) for row in rows):
                raise InvalidInputError("ball_phases", f"{len(rows)} rows",
                                        f"needs one row per ball of {len(orders)} phases (one per order)")
            object.__setattr__(self, "ball_phases", rows)
        object.__setattr__(self, "orders", orders)
        object.__setattr__(self, "amplitudes", amps)
        object.__setattr__(self, "phases", phases)

    @classmethod
    def single(cls, order: int, amplitude: float, race: str = "outer", phase: float = 0.0) -> "Waviness":
        """One order k with amplitude C_k [m]."""
        return cls((order,), (amplitude,), (phase,), race)

    def phases_per_ball(self, ball_count: int) -> np.ndarray:
        """phi_k + phi_jk [rad], shape (Z, K): the given ball phases, or uniform random ones from ``seed``."""
        if self.ball_phases is not None:
            if len(self.ball_phases) != ball_count:
                raise InvalidInputError("ball_phases", f"{len(self.ball_phases)} rows",
                                        f"needs one row per ball ({ball_count} balls)")
            own = np.array(self.ball_phases, dtype=float)
        else:
            own = np.random.default_rng(self.seed).uniform(0.0, 2.0 * math.pi, (ball_count, len(self.orders)))
        return own + np.asarray(self.phases)[None, :]

    @property
    def total_amplitude(self) -> float:
        """Sum of the amplitudes, the largest height the spectrum can reach [m]."""
        return float(sum(self.amplitudes))

    def height(self, theta) -> np.ndarray:
        """w(theta) [m] at race angles theta [rad]."""
        theta = np.asarray(theta, dtype=float)[..., None]
        k = np.asarray(self.orders, dtype=float)
        return (np.asarray(self.amplitudes) * np.sin(k * theta + np.asarray(self.phases))).sum(axis=-1)

    def peak_to_valley(self, samples: int = 4096) -> float:
        """Peak-to-valley roundness of the profile [m] (sampled, at least 16 points per lobe)."""
        n = max(samples, 16 * max(self.orders))
        w = self.height(np.linspace(0.0, 2.0 * math.pi, n, endpoint=False))
        return float(w.max() - w.min())
