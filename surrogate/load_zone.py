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
from .physics.hill import HillResponse, TurningHillResponse, hill_response, turning_hill_response
from .physics.hill_products import products_table, race_products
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


def build_inner_load_zone_surrogate(system: System, orders, speed_range_rpm, lines: int, report=None) \
        -> LineResolvedSurrogate:
    """The inner race's line-resolved surrogate under a load zone: Hill's shifted harmonics
    (:func:`~surrogate.physics.hill.turning_hill_response`) at every order and speed node, each order's ``lines``
    strongest lines |p Z f_c - k f_s| kept by name (the rest folded into the top one, :func:`turning_outputs_of`),
    checked as the outer race's is: the full model at the top of the domain (orders Z - 1, Z, Z + 1 at the middle
    speed; the RMS and the two strongest lines) and the speed interpolation at the nodes' midpoints."""
    from .physics.assembly import Assembly, static_equilibrium

    say = report or (lambda message: None)
    orders = sorted({int(k) for k in orders})
    nodes = speed_nodes(speed_range_rpm)
    say(f"load zone, inner race: the linear response of {len(orders)} orders at {nodes.size} speeds by Hill's "
        "method ...")
    hill = turning_hill_response(system, orders, nodes)
    gains, hz_per_rpm, rms_line, chosen = turning_outputs_of(hill, lines)
    asm = Assembly.build(system)
    approach_um = static_equilibrium(asm).reference(asm).deflection * 1e6
    mids = 0.5 * (nodes[:-1] + nodes[1:])
    pick = mids[np.linspace(0, mids.size - 1, min(4, mids.size)).round().astype(int)]
    probe = LineResolvedSurrogate(system, orders, nodes, lines, gains, 1.0, {}, race="inner",
                                  line_hz_per_rpm=hz_per_rpm, rms_line=rms_line)
    interp = interpolation_error(probe, turning_outputs_of(turning_hill_response(system, orders, pick), lines,
                                                           chosen)[0], pick)

    def check(top_um):
        say(f"checking the inner race's linear regime against the full model at {top_um:.4g} um ...")
        return _inner_full_model_checks(system, hill, chosen, orders, nodes, top_um)

    top_um, checks, worst = checked_domain(check, DOMAIN_FRACTION * approach_um, 3, "operation",
                                           "the inner race's load-zone surrogate")
    validation = validation_record(top_um, approach_um, checks, worst, interp)
    say("load zone, inner race: its own products by Hill's method to second order ...")
    products = products_table(race_products(system, "inner", orders, nodes), orders, hz_per_rpm, lines)
    return LineResolvedSurrogate(system, orders, nodes, lines, gains, top_um, validation, race="inner",
                                 line_hz_per_rpm=hz_per_rpm, rms_line=rms_line, products=products)


def turning_outputs_of(hill: TurningHillResponse, lines: int, chosen=None):
    """(gains output -> (K, S) [m/m], line frequencies per rpm (K, L), the RMS's line (K,), the chosen harmonics
    (K, L)) of the inner race's surrogate: per order the ``lines`` harmonics p of the largest mean square over the
    speeds (or ``chosen``), by frequency, as lines 1..L (whirl radii, radial and axial sizes); the other lines'
    sizes folded into the top line's forward radius and axial size at their velocity weight max(1, nu / nu_top),
    which bounds what they add to a displacement and to a velocity RMS (Minkowski), as the outer race's rest."""
    fwd, bwd = hill.whirls()
    axial, radial = hill.axial(), hill.radial_lines()
    hz = hill.frequencies_hz()
    mid = hill.speeds_rpm.size // 2
    hz_per_rpm_all = hz[:, mid] / hill.speeds_rpm[mid]  # (K, P): every line scales with speed
    if chosen is None:
        energy = (radial ** 2 + 0.5 * axial ** 2).sum(axis=1)  # (K, P)
        strongest = np.argsort(-energy, axis=1, kind="stable")[:, :lines]
        order = np.argsort(np.take_along_axis(hz_per_rpm_all, strongest, axis=1), axis=1, kind="stable")
        chosen = np.take_along_axis(strongest, order, axis=1)
    chosen = np.asarray(chosen, dtype=int)
    hz_per_rpm = np.take_along_axis(hz_per_rpm_all, chosen, axis=1)
    out = {}
    out["radial_rms"], out["axial_rms"] = hill.rms()
    taken = np.zeros(hz_per_rpm_all.shape, dtype=bool)
    np.put_along_axis(taken, chosen, True, axis=1)
    weight = np.maximum(1.0, hz_per_rpm_all / hz_per_rpm[:, -1:])[:, None, :] * ~taken[:, None, :]  # (K, 1, P)
    rest_radial = np.sqrt(((fwd ** 2 + bwd ** 2) * weight ** 2).sum(axis=-1))
    rest_axial = np.sqrt(((axial * weight) ** 2).sum(axis=-1))

    def pick(a):
        return np.take_along_axis(a, chosen[:, None, :], axis=2)

    f, b, ax, rad = pick(fwd), pick(bwd), pick(axial), pick(radial)
    for line in range(1, lines + 1):
        i = line - 1
        top = line == lines
        out[f"l{line}_forward"] = f[..., i] + (rest_radial if top else 0.0)
        out[f"l{line}_backward"] = b[..., i]
        out[f"l{line}_radial"] = rad[..., i]
        out[f"l{line}_axial"] = ax[..., i] + (rest_axial if top else 0.0)
    rms_line = np.argmax((rad ** 2 + 0.5 * ax ** 2).sum(axis=1), axis=1)
    return out, hz_per_rpm, rms_line, chosen


def _inner_full_model_checks(system: System, hill: TurningHillResponse, chosen, orders, nodes, top_um: float) -> list:
    """The full model at ``top_um`` against Hill's shifted phasors (the inner race's lines do not depend on its
    orientation: phase 0): orders Z - 1, Z, Z + 1 at the middle speed node; the RMS and the two strongest kept
    lines, each matched to the full model's line within 0.2 % of its frequency."""
    from .physics.simulate import Run, simulate
    from .physics.waviness import Waviness

    z = system.bearing.ball_count
    i_s = nodes.size // 2
    picked = [k for k in (z - 1, z, z + 1) if k in orders] or orders[:1]
    a = top_um * 1e-6
    runs = [Run(Waviness((k,), (a,), (0.0,), race="inner"), float(nodes[i_s]) * RPM) for k in picked]
    sim = simulate(system, runs)
    rms_all, axial_all = hill.rms()
    radial_all = hill.radial_lines()
    freqs = hill.frequencies_hz()
    out = []
    for run, res in zip(runs, sim.results):
        k = run.waviness.orders[0]
        i = orders.index(k)
        rms, axial = rms_all[i, i_s] * a, axial_all[i, i_s] * a
        sizes = radial_all[i, i_s, chosen[i]] * a
        errors = [abs(res.radial_rms - rms), abs(res.axial_rms - axial)]
        for j in np.argsort(-sizes)[:2]:
            f = float(freqs[i, i_s, chosen[i][j]])
            near = [ln.radial for ln in res.lines if abs(ln.frequency - f) <= 2e-3 * max(f, 1.0)]
            errors.append(abs((max(near) if near else 0.0) - float(sizes[j])))
        err = max(errors) / max(rms, axial, 1e-300)
        out.append({"order": int(k), "phase_rad": 0.0, "amplitude_um": top_um, "speed_rpm": float(nodes[i_s]),
                    "radial_rms_um": {"full": float(res.radial_rms * 1e6), "linear": float(rms * 1e6)},
                    "relative_error": float(err)})
    return out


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
