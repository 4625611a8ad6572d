"""Why requirements cannot be met: the infeasibility diagnosis of a problem at its process floors, in words that
name the requirement, its configuration key and the numbers."""

from __future__ import annotations

import numpy as np

from ..errors import InfeasibleError
from ..settings import Settings, part_possessive
from .combination import Kind
from .constraints import Constraint


def check_feasible_at_floors(problem, response=None, settings: Settings | None = None, lower=None, upper=None,
                             kappa2=None) -> None:
    """Raise :class:`InfeasibleError` when even parts at the floors ``lower`` (default the problem's; ``upper``
    likewise) break a requirement, with the statistical factors ``kappa2`` (default 1)."""
    lower = problem.lower if lower is None else lower
    upper = problem.upper if upper is None else upper
    bad_bounds = np.flatnonzero(lower > upper)
    if bad_bounds.size:
        j = int(bad_bounds[0])
        k = problem.orders[j]
        if problem.line_resolved:
            what = "load zone's" if problem.load_zone else "tilting shaft's"
            why = f"the top of the {what} linear regime (its surrogate's domain, checked against the full model)"
        elif j in problem.high_columns:
            why = "the high orders' linear-regime bound (a fraction of the contact approach)"
        else:
            why = "the largest amplitude at which no ball loses contact somewhere in the speed range"
        raise InfeasibleError(f"process.floor (order {k})", lower[j], f"exceeds {upper[j]:.3g} um, {why}")
    g = problem.constraint_values(response)(lower, kappa2)
    ubg = problem.upper_bounds(settings)
    worst = int(np.argmax(g / ubg))
    if g[worst] > ubg[worst] * (1.0 + 1e-9):
        c = problem.constraints[worst]
        value = problem.physical(c, g[worst])
        limit = problem.physical(c, ubg[worst])
        lim_s = (settings or problem.settings).limits
        if c.kind == Kind.COUPLING:  # a line in a band: the speed range put it there
            band = next(b for b in problem.bands if b["source"] == c.detail["band"])
            lo, hi = lim_s.speed_range_rpm
            where = ("holds the whole speed range" if problem.band_covers_range(band, c.detail["hz_per_rpm"]) else
                     f"is crossed at {c.speed_rpm:.0f} rpm")
            raise InfeasibleError(
                "limits.speed_range_rpm", f"{lo:g}:{hi:g}",
                f"cannot be met: the {c.detail['direction']} {line_words(c)} meets the "
                f"{_band_words(band)} at {band['frequency_hz']:.1f} Hz "
                f"(band {band['low_hz']:.1f}-{band['high_hz']:.1f} Hz, which {where}) and reaches "
                f"{value:.4g} {c.unit} there against the coupling limit {limit:.4g} {c.unit} even with every "
                "order at its process floor; narrow the speed range, move the band, or raise "
                "coupling.line_limit_um")
        key = c.kind.config_key if c.kind != Kind.RIG_BAND else c.detail["key"]
        shown = {Kind.CONTACT: lim_s.contact_fraction, Kind.ROUNDNESS: lim_s.roundness_limit_um}.get(c.kind, limit)
        if c.kind == Kind.RIG_BAND and c.detail["quantity"] == "acceleration":
            from surrogate.physics.rig import acceleration_db

            shown = acceleration_db(limit)
            value_db = acceleration_db(value)
            raise InfeasibleError(key, float(f"{shown:.6g}"), f"cannot be met: {c.name} reaches {value_db:.4g} dB re "
                                  f"1 um/s^2 (limit {shown:.4g} dB) even with every order at its process floor")
        part = (c.detail or {}).get("part") if c.kind == Kind.ROUNDNESS else None
        if part and dict(lim_s.part_roundness_um).get(part) is not None:
            key, shown = f"limits.part_roundness_um.{part}", lim_s.roundness_um(part)
        raise InfeasibleError(key, float(f"{shown:.6g}"),
                              f"cannot be met: {c.name} reaches {value:.4g} {c.unit} (limit {limit:.4g} "
                              f"{c.unit}) even with every order at its process floor")

def line_words(c: Constraint) -> str:
    """A coupling constraint's line in words: ``l = 2 ball-pass line`` (the outer race's), the inner race's
    or the balls' line, or the races' intermodulation line."""
    label = c.detail.get("label", "")
    if label.startswith("l"):
        return f"l = {c.detail['line']} ball-pass line"
    part, _, formula = label.partition(":")
    if part == "races":
        return f"races' intermodulation line {formula}"
    return f"{part_possessive(part)} line {formula}"


def _band_words(band: dict) -> str:
    """A coupled band in words: the bearing's own natural frequency, or the component frequency of the config."""
    if band["source"].startswith("natural "):
        return f"shaft's {band['source'].split()[1]} natural frequency"
    return f"avoided frequency {band['source']}"
