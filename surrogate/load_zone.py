"""The surrogate of a bearing with a load zone: outer-race waviness in the linear regime, line by line
(docs/model.md section 3.4).

Under a load zone every order drives every ball-pass line, and how much depends on where the wave's crests stand
against the zone. :func:`build_load_zone_surrogate` computes, per order and speed node, the responses of Hill's
method (:mod:`surrogate.physics.hill`) and holds them as a :class:`~surrogate.linear_surrogate.LineResolvedSurrogate`
(at the wave's worst orientation, per unit amplitude), up to a fraction of the most loaded ball's approach whose top
the full model was checked at (``validation_``: each order the check ran, its RMS and first lines by Hill's method
against the full simulation at that amplitude, at two orientations); the validation also measures the speed
interpolation at the midpoints of the nodes.
"""

from __future__ import annotations

import math

import numpy as np

from .linear_surrogate import (LineResolvedSurrogate, checked_domain, interpolation_error, oriented_sizes, outputs_of,
                               speed_nodes, validation_record)
from .physics.hill import HillResponse, hill_response
from .physics.system import RPM, System

DOMAIN_FRACTION = 0.02
"""The largest amplitude, as a fraction of the most loaded ball's approach at rest: where the full model was
found within ``TARGET_RTOL`` of the linear one (6205-like, 15 um, 500 N: 0.21 um; docs/model.md 3.4)."""


def build_load_zone_surrogate(system: System, orders, speed_range_rpm, lines: int, report=None) \
        -> LineResolvedSurrogate:
    """Hill's method at every order and speed node, then the checks of the module docstring: the full model at
    the top of the domain (orders Z - 1, Z, Z + 1 at the middle speed, two orientations) and the interpolation
    at the speed nodes' midpoints. Raises when the full model departs from the linear one by more than
    ``TARGET_RTOL`` even at a quarter of ``DOMAIN_FRACTION``."""
    from .physics.assembly import Assembly, static_equilibrium

    say = report or (lambda message: None)
    orders = sorted({int(k) for k in orders})
    nodes = speed_nodes(speed_range_rpm)
    say(f"load zone: the linear response of {len(orders)} orders at {nodes.size} speeds by Hill's method ...")
    hill = hill_response(system, orders, nodes)
    gains = outputs_of(hill, lines)  # [m/m] = [um/um]
    asm = Assembly.build(system)
    approach_um = static_equilibrium(asm).reference(asm).deflection * 1e6
    mids = 0.5 * (nodes[:-1] + nodes[1:])
    pick = mids[np.linspace(0, mids.size - 1, min(4, mids.size)).round().astype(int)]  # up to four midpoints
    interp = interpolation_error(LineResolvedSurrogate(system, orders, nodes, lines, gains, 1.0, {}),
                                 outputs_of(hill_response(system, orders, pick), lines), pick)

    def check(top_um):
        say(f"checking the linear regime against the full model at {top_um:.4g} um ...")
        return _full_model_checks(system, hill, orders, nodes, top_um)

    top_um, checks, worst = checked_domain(check, DOMAIN_FRACTION * approach_um, 3, "operation",
                                           "the load-zone surrogate")
    validation = validation_record(top_um, approach_um, checks, worst, interp)
    return LineResolvedSurrogate(system, orders, nodes, lines, gains, top_um, validation)


def _full_model_checks(system: System, hill: HillResponse, orders, nodes, top_um: float) -> list:
    """The full model at ``top_um`` against Hill's phasors at the same orientation (phase 0 and pi / 2 of
    sin(k psi + phi)): orders Z - 1, Z, Z + 1 at the middle speed node. (The full model's ``contact_lost`` is no
    criterion here: outside the zone balls carry nothing by design.)"""
    from .physics.simulate import Run, simulate
    from .physics.waviness import Waviness

    z = system.bearing.ball_count
    i_s = nodes.size // 2
    picked = [k for k in (z - 1, z, z + 1) if k in orders] or orders[:1]
    a = top_um * 1e-6
    runs = [Run(Waviness((k,), (a,), (phase,)), float(nodes[i_s]) * RPM) for k in picked
            for phase in (0.0, math.pi / 2)]
    sim = simulate(system, runs)
    out = []
    for run, res in zip(runs, sim.results):
        k, phase = run.waviness.orders[0], run.waviness.phases[0]
        i = orders.index(k)
        rms, axial, first = oriented_sizes(hill.sine[i, i_s], hill.cosine[i, i_s], phase, a)
        got = [ln.radial for ln in res.ball_pass_lines[:2]]
        err = max([abs(res.radial_rms - rms), abs(res.axial_rms - axial)]
                  + [abs(g - w) for g, w in zip(got, first)]) / max(rms, axial, 1e-300)
        out.append({"order": int(k), "phase_rad": float(phase), "amplitude_um": top_um,
                    "speed_rpm": float(nodes[i_s]), "radial_rms_um": {"full": res.radial_rms * 1e6,
                                                                      "linear": rms * 1e6},
                    "converged": bool(res.converged),
                    "relative_error": float(err) if res.converged else math.inf})
    return out
