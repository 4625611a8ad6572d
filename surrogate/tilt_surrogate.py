"""The surrogate of a shaft that tilts: outer-race waviness on its bearings through the 5-DOF shaft, in the linear
regime, line by line (docs/model.md section 3.3).

Every ball of a preloaded pair carries load at rest, so the shaft's tangent stiffness K (5 x 5) does not change
as the balls pass, and the small response to a wave is the frequency response of the 5-DOF shaft to the wave's
force and moment: line m of order k moves the shaft by

    q_m = (K - w_m^2 M + i w_m (C + Omega G))^-1 F_m(k),    w_m = m 2 pi BPFO,

F_m(k) the m-th harmonic over one ball pass of the bearings' force and moment (x, y, z, theta_x, theta_y) a wave
of unit height raises at rest on the wavy rings (``operation.wavy_bearings``), the same at every speed (the balls'
positions are what it depends on). The vibration is taken at each bearing, the shaft's axis there
(x + theta_y z_b, y - theta_x z_b, z), and every output is the larger of the two bearings' (an upper bound on the
requirement at either: a coherent sum of the larger terms bounds both sums). The outputs, their worst orientation
and the line-resolved rule are those of :mod:`surrogate.linear_surrogate` (on an axisymmetric pair a wave's
orientation does not change its lines' sizes). With both rings wavy each is taken alone and the outputs added
(:mod:`surrogate.physics.rings`: their orientations on the seats are independent, the sum bounds every one), each
ring's at the bearing where it is larger; the verification adds the rings' runs the same way.

Checked when built, against the 5-DOF time-domain model (:mod:`surrogate.physics.tilt_dynamics`) at the top of
the domain, and at the midpoints of the speed nodes, which are refined until the interpolation across the
conical modes' resonances meets the target.
"""

from __future__ import annotations

import math

import numpy as np

from .linear_surrogate import (SPEED_STEP_RPM, TARGET_RTOL, LineResolvedSurrogate, checked_domain, interpolation_error,
                               oriented_sizes, outputs_of, speed_nodes, validation_record)
from .physics.hill import HARMONICS, HillResponse
from .physics.kinematics import frequencies
from .physics.rings import ring_systems
from .physics.system import RPM, System
from .physics.tilt import Shaft
from .physics.tilt_dynamics import TiltingShaft, simulate_tilting
from .physics.waviness import Waviness

DOMAIN_FRACTION = 0.05
"""The largest amplitude tried first, as a fraction of the reference ball approach (halved until the 5-DOF
time-domain model agrees within ``TARGET_RTOL``)."""

SAMPLES = 256
"""Samples of one ball pass for the force harmonics."""

DERIVATIVE_STEP_M = 1e-10

ROUND_OFF_SHARE = 1e-6
"""A checked run whose largest RMS is below this share of the largest of all is round-off: its errors are taken
relative to the largest instead of its own."""


def force_harmonics(model: TiltingShaft, orders, harmonics: int = HARMONICS) -> tuple[np.ndarray, np.ndarray]:
    """(sine, cosine): F_m of the waves sin(k psi) and cos(k psi) on the wavy rings, (K, H, 5) per metre, from a
    central difference in the wave height at rest over one ball pass."""
    asm = model.asm
    z = asm.ball_count
    psi_c = np.arange(SAMPLES) * (2 * np.pi / z) / SAMPLES
    psi = psi_c[:, None] + 2 * np.pi * np.arange(z)[None, :] / z
    c, s = np.cos(psi), np.sin(psi)
    q = np.tile(model.q_eq, (SAMPLES, 1))
    out = []
    for shape in (np.sin, np.cos):
        per = []
        for k in orders:
            w = DERIVATIVE_STEP_M * shape(int(k) * psi)[:, None, :] * asm.wavy_mask[None, :, None]
            df = (model.forces(q, c, s, w) - model.forces(q, c, s, -w)) / (2 * DERIVATIVE_STEP_M)
            per.append((np.fft.fft(df, axis=0) * (2.0 / SAMPLES))[1:harmonics + 1])  # line m: e^{i m W t}
        out.append(np.array(per))
    return out[0], out[1]


def responses_at_bearings(model: TiltingShaft, system: System, orders, speeds_rpm, forcing) -> list[HillResponse]:
    """The line phasors at bearing 1 and bearing 2 (a HillResponse each) of the waves whose force harmonics are
    ``forcing`` = (sine, cosine), at ``speeds_rpm``."""
    speeds = np.asarray(speeds_rpm, dtype=float)
    sine_f, cosine_f = forcing
    h = sine_f.shape[1]
    bpfo = frequencies(system.bearing, RPM).bpfo * speeds
    w = 2 * np.pi * bpfo[:, None] * np.arange(1, h + 1)[None, :]  # (S, H)
    omega = speeds * RPM
    g = np.zeros((speeds.size, 5, 5))
    g[:, 3, 4], g[:, 4, 3] = model.shaft.polar_inertia * omega, -model.shaft.polar_inertia * omega
    dyn = (model.stiffness[None, None] - (w ** 2)[..., None, None] * np.diag(model.mass)[None, None]
           + 1j * w[..., None, None] * (np.diag(model.damping)[None, None] + g[:, None]))
    rhs = np.concatenate([sine_f, cosine_f], axis=0)  # (2K, H, 5)
    q = np.linalg.solve(dyn[None], rhs[:, None, :, :, None])[..., 0]  # (2K, S, H, 5)
    out = []
    for zb in model.zb:
        at = np.stack([q[..., 0] + q[..., 4] * zb, q[..., 1] - q[..., 3] * zb, q[..., 2]], axis=-1)
        n = len(orders)
        out.append(HillResponse(np.asarray(orders), speeds, bpfo, at[:n], at[n:]))
    return out


def own_line_gains(system: System, shaft: Shaft, orders, speeds_rpm) -> dict[str, np.ndarray]:
    """Each order's RMS on its own line l = max(1, round(k / Z)) alone [m/m] at the bearing where it is larger,
    added over the wavy rings: ``radial`` (the orbit's, sqrt((|X|^2 + |Y|^2) / 2)) and ``axial`` (|Z| / sqrt(2)),
    each (orders, speeds); the linear 5-DOF response of orders far above the table's (a test rig's high orders,
    each alone on its line and whirl)."""
    orders = [int(k) for k in orders]
    z = system.bearing.ball_count
    line = np.array([max(1, round(k / z)) for k in orders])
    out = {"radial": 0.0, "axial": 0.0}
    for ring in ring_systems(system):
        model = TiltingShaft(ring, shaft)
        forcing = force_harmonics(model, orders, int(line.max()))
        each = responses_at_bearings(model, ring, orders, speeds_rpm, forcing)
        pick = (np.arange(len(orders)), slice(None), line - 1)
        # each line at the wave's worst orientation (HillResponse's own); an RMS of one sine is its amplitude / sqrt 2
        out["radial"] = out["radial"] + np.maximum(*(r.radial_lines()[pick] for r in each))
        out["axial"] = out["axial"] + np.maximum(*(r.axial()[pick] for r in each)) / math.sqrt(2.0)
    return out


def _gains(models, system, orders, speeds, forcings, lines) -> dict:
    """Every output at its worst orientation: each wavy ring's the larger of the two bearings', added over the
    rings (:mod:`surrogate.physics.rings`) [um/um]."""
    total: dict = {}
    for model, forcing in zip(models, forcings):
        each = [outputs_of(r, lines) for r in responses_at_bearings(model, system, orders, speeds, forcing)]
        for name in each[0]:
            total[name] = total.get(name, 0.0) + np.maximum(each[0][name], each[1][name])
    return total


def build_tilt_surrogate(system: System, shaft: Shaft, orders, speed_range_rpm, lines: int, report=None) \
        -> LineResolvedSurrogate:
    """The 5-DOF frequency response at speed nodes (refined until the interpolation meets ``TARGET_RTOL`` / 5 at
    the midpoints, or 0.5 rpm apart), then the domain: the largest amplitude (from ``DOMAIN_FRACTION`` of the
    reference approach, halved up to four times) at which the 5-DOF time-domain model's RMS and first lines at
    both bearings (orders Z - 1, Z, Z + 1, the middle speed) agree with it within ``TARGET_RTOL``."""
    say = report or (lambda message: None)
    models = [TiltingShaft(ring, shaft) for ring in ring_systems(system)]
    model = models[0]
    orders = sorted({int(k) for k in orders})
    say(f"tilting shaft: the 5-DOF frequency response of {len(orders)} orders ...")
    forcings = [force_harmonics(m, orders) for m in models]
    step = SPEED_STEP_RPM
    while True:
        nodes = speed_nodes(speed_range_rpm, step)
        gains = _gains(models, system, orders, nodes, forcings, lines)
        mids = 0.5 * (nodes[:-1] + nodes[1:])
        interp = interpolation_error(
            LineResolvedSurrogate(system, orders, nodes, lines, gains, 1.0, {}, "tilting_shaft", shaft),
            _gains(models, system, orders, mids, forcings, lines), mids)
        if interp <= TARGET_RTOL / 5 or nodes[1] - nodes[0] <= 0.5:
            break
        step /= 2.0
    approach_um = model.reference_deflection * 1e6

    def check(top_um):
        say(f"checking the linear regime against the 5-DOF model at {top_um:.4g} um ...")
        return [c for m, f in zip(models, forcings) for c in _checks(m.system, shaft, m, f, orders, nodes, top_um)]

    top_um, checks, worst = checked_domain(check, DOMAIN_FRACTION * approach_um, 5, "shaft",
                                           "the tilting shaft's surrogate")
    validation = validation_record(top_um, approach_um, checks, worst, interp,
                                   measured_at="the bearings (the larger of the two)")
    return LineResolvedSurrogate(system, orders, nodes, lines, gains, top_um, validation, "tilting_shaft", shaft)


def _checks(system, shaft, model: TiltingShaft, forcing, orders, nodes, top_um: float) -> list:
    """The 5-DOF time-domain model at ``top_um`` against the frequency response at the same orientation: orders
    Z - 1, Z, Z + 1 at the middle speed node, phases 0 and pi / 2, the radial and axial RMS and the first two
    radial lines at both bearings (relative to the order's largest RMS)."""
    from .physics.simulate import Run

    z = system.bearing.ball_count
    s = float(nodes[nodes.size // 2])
    picked = [k for k in (z - 1, z, z + 1) if k in orders] or orders[:1]
    a = top_um * 1e-6
    runs = [Run(Waviness((k,), (a,), (p,)), s * RPM) for k in picked for p in (0.0, math.pi / 2)]
    full = simulate_tilting(system, shaft, runs, lines=2)
    rows = [orders.index(k) for k in picked]
    linear = responses_at_bearings(model, system, picked, [s], (forcing[0][rows], forcing[1][rows]))
    out, scales = [], []
    for i, (run, res) in enumerate(zip(runs, full)):
        j, phase = i // 2, run.waviness.phases[0]
        errs, rms_lin = [], []
        for b in range(2):
            rms, axial, first = oriented_sizes(linear[b].sine[j, 0], linear[b].cosine[j, 0], phase, a)
            rms_lin += [rms, axial]
            got = [res.line_radial(b, m + 1) for m in range(2)]
            errs += [abs(res.radial_rms_m[b] - rms), abs(res.axial_rms_m[b] - axial)]
            errs += [abs(g - w) for g, w in zip(got, first)]
        scales.append(max(rms_lin))
        out.append({"order": int(run.waviness.orders[0]), "phase_rad": float(phase), "amplitude_um": top_um,
                    "speed_rpm": s, "radial_rms_um": {"full": [float(x) * 1e6 for x in res.radial_rms_m[:2]],
                                                       "linear": [x * 1e6 for x in rms_lin[::2]]},
                    "converged": bool(res.converged),
                    "relative_error": float(max(errs)) if res.converged else math.inf})
    # each run's errors relative to its largest RMS; a run whose response is round-off (an order the ring's
    # position cancels) relative to the largest of all, not to its own round-off
    floor = ROUND_OFF_SHARE * max(max(scales), 1e-300)
    for rec, scale in zip(out, scales):
        rec["relative_error"] /= max(scale, floor)
    return out
