"""The constraints of an allocation problem: what each one is, where a line lies in a band, which speeds are checked.

Every constraint is written normalised, g_c(A) <= 1 (see :mod:`allocator.allocation.problem`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from .combination import Kind

DIRECTIONS = ("radial", "axial")
BAND_RTOL = 1e-9
"""Relative tolerance of band membership: a line computed at a band-edge speed lies on the edge to rounding."""


def in_band(frequency_hz: float, low_hz: float, high_hz: float) -> bool:
    """True when a line frequency lies inside a coupled band, its edges included (to ``BAND_RTOL``)."""
    return low_hz * (1 - BAND_RTOL) <= frequency_hz <= high_hz * (1 + BAND_RTOL)


def contact_limit_um(contact_fraction: float, reference, bearing) -> float:
    """The contact requirement as the largest sum of amplitudes [um]: a waviness reaching it takes
    ``contact_fraction`` of the reference approach (``surrogate.physics.assembly.Reference``: the preload's
    delta_0, or the least loaded ball's at rest) at the bearing's free contact angle."""
    return contact_fraction * reference.deflection * 1e6 / math.cos(bearing.free_contact_angle)


def speed_grid(lo: float, hi: float, points: int) -> np.ndarray:
    """The even speed grid of a range [rpm]: both ends and every multiple of a 1-2-5 step at or below
    (hi - lo) / (points - 1) in between. Grids of nested ranges with the same step are nested, so a wider range
    checks every speed a narrower one did (and its cost never falls)."""
    if hi <= lo:
        return np.array([lo])
    if points <= 1:
        return np.array([lo, hi])
    return stepped_grid(lo, hi, grid_step(lo, hi, points))


def grid_step(lo: float, hi: float, points: int) -> float:
    """The 1-2-5 step [rpm] at or below (hi - lo) / (points - 1)."""
    raw = (hi - lo) / (points - 1)
    decade = 10.0 ** math.floor(math.log10(raw))
    return max(m * decade for m in (1.0, 2.0, 5.0) if m * decade <= raw * (1 + 1e-12))


def stepped_grid(lo: float, hi: float, step: float) -> np.ndarray:
    """lo, every multiple of ``step`` strictly inside (lo, hi), and hi [rpm]."""
    inner = step * np.arange(math.floor(lo / step) + 1, math.ceil(hi / step))
    inner = inner[(inner > lo * (1 + BAND_RTOL)) & (inner < hi * (1 - BAND_RTOL))]
    return np.concatenate([[lo], inner, [hi]])


def distinct_speeds(speeds: list[float]) -> np.ndarray:
    """Sorted speeds [rpm] without near-duplicates (closer than BAND_RTOL relative): the first of each kept."""
    out: list[float] = []
    for s in speeds:
        if not out or s > out[-1] * (1 + BAND_RTOL):
            out.append(s)
    return np.array(out)


@dataclass(frozen=True)
class Constraint:
    """One normalised constraint g(A) <= 1."""

    name: str
    kind: Kind
    limit: float  # in the unit below
    unit: str
    speed_rpm: float | None = None
    detail: dict = field(default_factory=dict)


def unchecked_crossings(bands, speed_range_rpm, bpfo_per_rpm: float, lines: int, top_line: int):
    """(band, l, speed [rpm]) of every coupled band an outer-race ball-pass line l Z f_c with
    ``lines`` < l <= ``top_line`` crosses in the speed range (the surrogates resolve lines 1-3 only, so these are
    not budgeted)."""
    lo, hi = speed_range_rpm
    out = []
    for b in bands:
        for l in range(lines + 1, top_line + 1):
            if l * bpfo_per_rpm * lo <= b["high_hz"] and l * bpfo_per_rpm * hi >= b["low_hz"]:
                speed = min(max(b["frequency_hz"] / (l * bpfo_per_rpm), lo), hi)
                out.append((b["source"], l, speed))
    return out


def warn_unchecked_crossings(bands, speed_range_rpm, bpfo_per_rpm: float, lines: int, top_line: int) -> None:
    """An :class:`allocator.errors.UncheckedCouplingWarning` for each of :func:`unchecked_crossings` (up to the
    line of the highest order allocated and one beyond)."""
    import warnings

    from ..errors import UncheckedCouplingWarning

    for band, l, speed in unchecked_crossings(bands, speed_range_rpm, bpfo_per_rpm, lines, top_line):
        warnings.warn(f"the ball-pass line l = {l} crosses the {band} band near {speed:.0f} rpm: lines above "
                      f"coupling.lines = {lines} are not budgeted (the surrogates resolve lines 1-3); `wavetol "
                      "verify` checks them by full simulation", UncheckedCouplingWarning, stacklevel=4)


SPLIT_MODES_RTOL = 1e-6
"""Two natural modes of one kind further apart than this (relative) are two coupled bands (a load zone's stiff
and soft radial directions); closer, one band at their RMS frequency (an axisymmetric bearing's pair)."""


def distinct_modes(f: np.ndarray) -> np.ndarray:
    """The modes of one kind as coupled bands see them, f (speeds, modes) sorted per row [Hz]: as they are when
    they stand apart somewhere (``SPLIT_MODES_RTOL``), else one column, their RMS frequency."""
    if f.shape[1] > 1 and np.any(f[:, -1] > f[:, 0] * (1 + SPLIT_MODES_RTOL)):
        return f
    return np.sqrt(np.mean(f ** 2, axis=1, keepdims=True))


def coupled_bands(system, settings, equilibrium, bpfo_per_rpm: float) -> list[dict]:
    """The coupled bands of an allocation: the rotor's modes (``[rotor]``, :func:`allocator.rotor.rotor_bands`)
    or the 3-DOF shaft's own natural frequencies (within ``coupling.natural_margin``), and every
    ``[[coupling.avoid]]`` band; each with ``low_hz`` and ``high_hz``."""
    c = settings.coupling
    out = []
    if settings.rotor is not None:
        from ..rotor import rotor_bands

        out.extend(rotor_bands(system, settings, bpfo_per_rpm))
    elif c.natural_margin > 0:
        for d in DIRECTIONS:
            found = sorted(m.frequency for m in equilibrium.modes if m.kind == d)
            freqs = distinct_modes(np.array([found]))[0] if found else [equilibrium.natural_frequency(d)]
            # (a radial load zone stiffens the load direction: two radial modes, a band each)
            out.extend({"source": f"natural {d} mode" + (f" at {f:.0f} Hz" if len(freqs) > 1 else ""),
                        "frequency_hz": float(f), "margin": c.natural_margin, "directions": (d,)} for f in freqs)
    if settings.shaft is not None and c.natural_margin > 0:
        out.extend(tilt_bands(system, settings, bpfo_per_rpm))
    for i, b in enumerate(c.avoid):
        out.append({"source": f"coupling.avoid[{i}]", "frequency_hz": b.frequency_hz, "margin": b.margin,
                    "directions": DIRECTIONS})
    for b in out:
        b.setdefault("low_hz", b["frequency_hz"] * (1 - b["margin"]))
        b.setdefault("high_hz", b["frequency_hz"] * (1 + b["margin"]))
    if settings.rotor is None and c.natural_margin > 0:
        out.extend(speed_bands(system, settings, bpfo_per_rpm, out))
    return out


SPEED_NODES = 9
"""Speeds over the range at which the balls are balanced at speed for the bands of :func:`speed_bands` (10 ms
each on Table 1), followed between them on ``TILT_SPEED_POINTS`` (:func:`surrogate.physics.speed.modes_along`)."""


def speed_bands(system, settings, bpfo_per_rpm: float, bands: list[dict]) -> list[dict]:
    """The 3-DOF shaft's modes as ball inertia bends them with speed (docs/model.md 3.2): for every mode and
    ball-pass line l = 1 .. ``coupling.lines`` that comes within ``coupling.natural_margin`` of the mode's
    frequency *at that speed* somewhere in the range (the lines at that speed's cage, the balls' loaded angles),
    a band over the mode's frequencies there, named with the speed where the line meets it. Beside the massless
    modes' bands (what the dynamics and the surrogates resonate at); a band inside one of those for the same
    direction is left out. Two speeds screen the range:
    when no line comes near the frequencies the modes span between them, nothing more is computed."""
    from surrogate.physics.assembly import Assembly
    from surrogate.physics.speed import modes_along, modes_over_speed

    from ..rotor import mode_bands

    lo, hi = settings.limits.speed_range_rpm
    margin, lines = settings.coupling.natural_margin, settings.coupling.lines
    asm = Assembly.build(system)
    density = system.material.density
    ends = modes_over_speed(asm, sorted({lo, hi}), density)
    ends.pop("cage")
    near = False
    for kind, f in ends.items():
        f_lo, f_hi = float(f.min()) * (1 - margin), float(f.max()) * (1 + margin)
        near |= any(l * bpfo_per_rpm * hi >= f_lo and l * bpfo_per_rpm * lo <= f_hi for l in range(1, lines + 1))
    if not near:
        return []
    speeds = np.linspace(lo, hi, TILT_SPEED_POINTS) if hi > lo else np.array([lo])
    at = modes_along(asm, speeds, SPEED_NODES, density)
    # the lines at each speed's own cage (the balls' loaded angles at speed): which line meets a mode, and where
    line_per_rpm = system.bearing.ball_count * at.pop("cage")[:, 0] / speeds
    out = []
    for kind, f in at.items():
        f = distinct_modes(f)  # (an axisymmetric pair: one mode, as at rest)
        for i in range(f.shape[1]):
            curve = f[:, i]
            name = f"natural {kind} mode" + (f" {i + 1}" if f.shape[1] > 1 else "") + " at speed (balls with mass)"
            for b in mode_bands(curve, speeds, line_per_rpm, lines, margin, name, kind):
                inside = any(kind in o["directions"] and o["low_hz"] <= b["low_hz"] and b["high_hz"] <= o["high_hz"]
                             for o in bands)
                if not inside:
                    out.append(b)
    return out


TILT_SPEED_POINTS = 41
"""Speeds over the range at which the tilting shaft's conical modes are followed (their whirl splits them)."""


def tilt_bands(system, settings, bpfo_per_rpm: float) -> list[dict]:
    """The conical modes of a shaft that tilts (``[shaft]``, :mod:`surrogate.physics.tilt`) as coupled bands: for
    each (forward and backward whirl) and ball-pass line l = 1 .. ``coupling.lines`` that comes within
    ``coupling.natural_margin`` of it somewhere in the speed range, a band over the mode's frequency there (1 -/+
    margin), named with the speed where the line meets it. The cylindrical and axial modes are the 3-DOF shaft's
    own (a symmetric pair keeps them apart)."""
    from surrogate.physics.assembly import Assembly
    from surrogate.physics.tilt import tilt_modes, tilt_stiffness

    from ..rotor import mode_bands

    lo, hi = settings.limits.speed_range_rpm
    margin = settings.coupling.natural_margin
    asm = Assembly.build(system)
    k = tilt_stiffness(asm, settings.shaft)
    speeds = np.linspace(lo, hi, TILT_SPEED_POINTS) if hi > lo else np.array([lo])
    per_speed = [[m for m in tilt_modes(asm, settings.shaft, s, k) if m.kind == "conical"] for s in speeds]
    out = []
    for whirl in ("forward", "backward"):
        f = np.array([next(m.frequency_hz for m in modes if m.whirl == whirl) for modes in per_speed])
        out += mode_bands(f, speeds, bpfo_per_rpm, settings.coupling.lines, margin, f"conical mode ({whirl} whirl)",
                          "radial")
    return out
