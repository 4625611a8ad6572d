"""Waviness on several rings: each ring at its own orientation, bounded ring by ring.

``operation.wavy_bearings = [1, 2]`` says that both bearings of a pair carry parts made to the spec. A simulation
run puts the same wave on both at the same angle (one physical state); a spec must hold for every way the two
rings sit on their seats, and their orientations are independent. They matter: on the rigid shaft of a symmetric
pair, the axial lines of an order l Z cancel when the two rings are in phase (bearing 1 pushes the shaft along +z
as bearing 2 pushes it along -z) and add when they are half a wave apart (Table 1, order 8 at 10 nm and
5000 rpm: 1.13 nm of axial RMS from either ring alone, round-off from both in phase).

In the linear regime the response to both rings is the sum of each ring's response, ring r's line m turned by
a phase its orientation sets. So every line is at most the sum of the rings' line sizes, and every RMS at most the
sum of the rings' RMS (the triangle inequality in the space of the lines); the line bound is reached where the
orientations line the phasors up. The surrogates of several wavy rings are built on these sums
(:func:`ring_systems` gives the one-ring systems, :func:`worst_orientation` adds their results), so the allocation
holds for every orientation; a campaign's runs with several rings are simulated ring by ring
(:func:`simulate_rings`). The rings' own products with each other (second order) are not in the sum.
"""

from __future__ import annotations

import dataclasses
from typing import Sequence

from .simulate import Line, Options, RunResult, Simulation, simulate
from .system import System

RULE = "each wavy ring alone, added over their orientations"
"""How runs with several wavy rings are simulated for a surrogate or a verification; recorded in campaign
manifests and cache keys (:func:`rings_key`) so that no result of the in-phase rings of earlier versions is
taken for it."""

LINE_DIGITS = 6
"""Significant digits of a line's frequency that identify it across the rings' runs (the rings share the
kinematics, so their lines sit at the same frequencies to round-off)."""


def ring_systems(system: System) -> tuple[System, ...]:
    """One system per wavy ring (``operation.wavy_bearings = [r]``); the system itself when one ring is wavy."""
    rings = system.operation.wavy_bearings
    if len(rings) == 1:
        return (system,)
    return tuple(dataclasses.replace(system, operation=dataclasses.replace(system.operation, wavy_bearings=(r,)))
                 for r in rings)


def rings_key(system: System) -> dict:
    """``{"rings": RULE}`` for a system with several wavy rings (for manifests and cache keys), else ``{}`` (the
    keys of one-ring systems unchanged)."""
    return {"rings": RULE} if len(system.operation.wavy_bearings) > 1 else {}


def worst_orientation(results: Sequence[RunResult]) -> RunResult:
    """The bound on one run over the rings' orientations: every RMS, offset and line size the sum of the rings'
    (lines matched by frequency), the smallest ball load, contact lost if any ring loses it, converged if all do.
    A line's phasor is the largest ring's, its radial (X, Y) and axial (Z) parts scaled to the summed sizes: the
    rings lined up on that line, an orientation each line alone can take (what the verification's superposition
    and phase search read)."""
    first = results[0]
    if len(results) == 1:
        return first

    def total(name):
        return sum(abs(getattr(r, name)) for r in results)

    def merged(group) -> Line:
        radial, axial = sum(ln.radial for ln in group), sum(ln.axial for ln in group)
        top = max(group, key=lambda ln: ln.radial + ln.axial)
        phasor = ()
        if top.phasor:
            x, y, z = (complex(c) for c in top.phasor)
            k_r = radial / top.radial if top.radial > 0 else 0.0
            k_a = axial / top.axial if top.axial > 0 else 0.0
            phasor = (x * k_r, y * k_r, z * k_a)
        return Line(top.frequency, radial, axial, sum(ln.radial_major for ln in group), phasor)

    def lines(groups):
        out: dict[float, list] = {}
        for group in groups:
            for ln in group:
                out.setdefault(float(f"{ln.frequency:.{LINE_DIGITS}g}"), []).append(ln)
        return tuple(merged(g) for g in out.values())

    by_l = tuple(merged(g) for g in zip(*(r.ball_pass_lines for r in results)))
    return RunResult(first.run, total("radial_rms"), total("axial_rms"), total("radial_velocity_rms"),
                     total("axial_velocity_rms"), total("radial_offset"), total("axial_offset"),
                     lines(r.lines for r in results), by_l, min(r.min_ball_load for r in results),
                     any(r.contact_lost for r in results), first.method, all(r.converged for r in results))


def simulate_rings(system: System, runs, options: Options | None = None, progress=None) -> Simulation:
    """:func:`~surrogate.physics.simulate.simulate`, with several wavy rings bounded over their orientations:
    each ring's runs simulated alone and added by :func:`worst_orientation`."""
    systems = ring_systems(system)
    if len(systems) == 1:
        return simulate(system, runs, options, progress)
    sims = [simulate(s, runs, options, progress) for s in systems]
    merged = tuple(worst_orientation(rs) for rs in zip(*(s.results for s in sims)))
    return dataclasses.replace(sims[0], system=system, results=merged)


__all__ = ["RULE", "ring_systems", "rings_key", "simulate_rings", "worst_orientation"]
