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

from .errors import InvalidInputError
from .linear_surrogate import TARGET_RTOL, LineResolvedSurrogate, outputs_of, speed_nodes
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
    gains = {name: v * 1.0 for name, v in outputs_of(hill, lines).items()}  # [m/m] = [um/um]
    asm = Assembly.build(system)
    reference = static_equilibrium(asm).reference(asm)
    top_um = DOMAIN_FRACTION * reference.deflection * 1e6
    model = LineResolvedSurrogate(system, orders, nodes, lines, gains, top_um, {})
    interp = _interpolation_error(model, system, orders, nodes, lines)
    for attempt in range(3):
        say(f"checking the linear regime against the full model at {model.amplitude_max_um_:.4g} um ...")
        checks = _full_model_checks(system, model, hill, orders, nodes)
        worst = max(c["relative_error"] for c in checks)
        if worst <= TARGET_RTOL:
            break
        if attempt == 2:
            raise InvalidInputError("operation", f"load zone, {worst:.1%} from the linear response at "
                                    f"{model.amplitude_max_um_:.3g} um", "the load-zone surrogate needs the full "
                                    f"model within {TARGET_RTOL:.0%} of Hill's method at its largest amplitude")
        model = LineResolvedSurrogate(system, orders, nodes, lines, gains, model.amplitude_max_um_ / 2.0, {})
    validation = {"amplitude_max_um": model.amplitude_max_um_, "domain_fraction_of_approach":
                  model.amplitude_max_um_ / (reference.deflection * 1e6), "full_model": checks,
                  "interpolation_relative_error": interp, "worst_relative_error": max(worst, interp),
                  "meets_targets": max(worst, interp) <= TARGET_RTOL, "target_relative": TARGET_RTOL}
    return LineResolvedSurrogate(system, orders, nodes, lines, gains, model.amplitude_max_um_, validation)


def _interpolation_error(model: LineResolvedSurrogate, system, orders, nodes, lines: int) -> float:
    """The largest error of the interpolated gains at up to four midpoints of the speed nodes, on every order's
    RMS and lines, relative to the largest RMS gain of any order there (an order that drives nothing, order 1's
    pure shift of the centre, has only round-off to be relative to)."""
    mids = 0.5 * (nodes[:-1] + nodes[1:])
    pick = mids[np.linspace(0, mids.size - 1, min(4, mids.size)).round().astype(int)]
    exact = outputs_of(hill_response(system, orders, pick), lines)
    scale = max(float(exact["radial_rms"].max()), float(exact["axial_rms"].max()), 1e-300)
    worst = 0.0
    for name, v in exact.items():
        for i, k in enumerate(orders):
            worst = max(worst, float(np.max(np.abs(model.gain(k, pick, name) - v[i]))) / scale)
    return worst


def _full_model_checks(system: System, model: LineResolvedSurrogate, hill: HillResponse, orders, nodes) -> list:
    """The full model at the domain's top against Hill's phasors at the same orientation (phase 0 and pi / 2 of
    sin(k psi + phi)): orders Z - 1, Z, Z + 1 at the middle speed node. (The full model's ``contact_lost`` is no
    criterion here: outside the zone balls carry nothing by design.)"""
    from .physics.simulate import Run, simulate
    from .physics.waviness import Waviness

    z = system.bearing.ball_count
    i_s = nodes.size // 2
    picked = [k for k in (z - 1, z, z + 1) if k in orders] or orders[:1]
    a = model.amplitude_max_um_ * 1e-6
    runs = [Run(Waviness((k,), (a,), (phase,)), float(nodes[i_s]) * RPM) for k in picked
            for phase in (0.0, math.pi / 2)]
    sim = simulate(system, runs)
    out = []
    for run, res in zip(runs, sim.results):
        k, phase = run.waviness.orders[0], run.waviness.phases[0]
        i = orders.index(k)
        lines = math.cos(phase) * hill.sine[i, i_s] + math.sin(phase) * hill.cosine[i, i_s]  # (H, 3) per metre
        rms = math.sqrt(0.5 * float((np.abs(lines[:, :2]) ** 2).sum())) * a
        axial = math.sqrt(0.5 * float((np.abs(lines[:, 2]) ** 2).sum())) * a
        first = [math.sqrt(0.5 * float((np.abs(lines[m, :2]) ** 2).sum())) * a for m in range(2)]
        got = [ln.radial for ln in res.ball_pass_lines[:2]]
        err = max([abs(res.radial_rms - rms), abs(res.axial_rms - axial)]
                  + [abs(g - w) for g, w in zip(got, first)]) / max(rms, axial, 1e-300)
        out.append({"order": int(k), "phase_rad": float(phase), "amplitude_um": a * 1e6,
                    "speed_rpm": float(nodes[i_s]), "radial_rms_um": {"full": res.radial_rms * 1e6,
                                                                      "linear": rms * 1e6},
                    "converged": bool(res.converged),
                    "relative_error": float(err) if res.converged else math.inf})
    return out
