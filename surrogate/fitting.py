"""The steps of fitting a surrogate to a campaign's grid: the grid's values, which line each output follows, the
spline coefficients of the FRF-normalised log response, and the contact domain per order and speed."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .campaign import CampaignData
from .errors import InvalidInputError
from .physics.assembly import reference_load
from .physics.kinematics import inner_sideband
from .physics.system import RPM


@dataclass(frozen=True)
class GridValues:
    """A campaign's grid runs as arrays: y (quantity, order, amplitude, speed) [um] (the last quantity the load
    drop [N], below ``reference_load_n``), and whether each run kept contact and converged."""

    orders: list
    amplitudes_um: np.ndarray
    rpms: np.ndarray
    y: np.ndarray
    valid: np.ndarray
    reference_load_n: float


def grid_values(data: CampaignData, outputs) -> GridValues:
    """The grid runs of ``data`` (refused when some are missing)."""
    g = data.grid
    amps_um = np.array(sorted(a * 1e6 for a in g.amplitudes))
    rpms = np.array(sorted(s / RPM for s in g.speeds))
    orders = sorted(g.orders)
    idx = {k: i for i, k in enumerate(orders)}
    shape = (len(orders), len(amps_um), len(rpms))
    y = np.full((len(outputs) + 1,) + shape, np.nan)
    reference = reference_load(data.system)  # the preload, or the least loaded ball's load at rest
    valid = np.zeros(shape, dtype=bool)
    for row in data.rows.values():
        if row["split"] != "grid":
            continue
        i = idx[row["order"]]
        a = int(np.argmin(np.abs(amps_um - row["amplitude_um"])))
        s = int(np.argmin(np.abs(rpms - row["speed_rpm"])))
        for o, name in enumerate(outputs):
            y[o, i, a, s] = row[f"{name}_um"]
        y[-1, i, a, s] = max(reference - row["min_ball_load_n"], 0.0)
        valid[i, a, s] = (not row["contact_lost"]) and row["converged"]
    missing = int(np.isnan(y[0]).sum())
    if missing:
        raise InvalidInputError("campaign", f"{missing} missing grid runs",
                                "the campaign is incomplete; rerun the campaign command to finish it")
    return GridValues(orders, amps_um, rpms, y, valid, reference)


def line_selection(grid: GridValues, race: str, ball_pattern, ball_count: int, outputs, direction):
    """(harmonic, sideband) per order and quantity: the line each output follows. A line output its own; an RMS
    the strongest of its direction's lines l = 1..3 (the inner race's radial RMS may follow order 1's whirl at
    f_s, n = 0); inner-race radial lines at n BPFI + s f_s, ball radial lines at n f_b + s f_c (s by the phase
    pattern), a ball's line l of order k at n = l k."""
    orders, y = grid.orders, grid.y
    n_q = len(outputs) + 1
    harmonic = np.ones((len(orders), n_q), dtype=int)
    sideband = np.zeros((len(orders), n_q), dtype=int)
    step = np.array(orders) if race == "ball" else np.ones(len(orders), dtype=int)  # line l: n = l k
    for o, name in enumerate(outputs):
        if race == "inner" and direction[name] == "radial":  # radial lines at n BPFI + s f_s
            sideband[:, o] = [inner_sideband(k, ball_count) for k in orders]
        if race == "ball" and direction[name] == "radial":  # at n f_b + s f_c, s by the phase pattern
            sideband[:, o] = -1 if ball_pattern == "backward" else 1
        if name.startswith("l"):
            harmonic[:, o] = int(name[1]) * step
            continue
        d = direction[name]
        energy = [(y[outputs.index(f"l{l}_{d}")] ** 2).sum(axis=(1, 2)) for l in (1, 2, 3)]
        if race == "inner" and d == "radial":
            # the inner race's order 1 whirls at f_s (n = 0), outside every line l >= 1
            energy.insert(0, np.maximum((y[o] ** 2).sum(axis=(1, 2)) - sum(energy), 0.0))
            harmonic[:, o] = np.argmax(np.stack(energy), axis=0)
        else:
            harmonic[:, o] = (np.argmax(np.stack(energy), axis=0) + 1) * step
    return harmonic, sideband


def spline_coefficients(grid: GridValues, frf, harmonic, sideband, floor, degree: int, quantities, direction):
    """((knots in log amplitude, knots in speed / 1000), degrees, coefficients (order, quantity, u, v)) of the
    splines of log(y + floor) - log |H| at each output's line."""
    from scipy.interpolate import make_interp_spline  # here, not at import: a cold main job never fits

    u = np.log(grid.amplitudes_um)
    v = grid.rpms / 1000.0
    ku, kv = min(degree, len(u) - 1), min(degree, len(v) - 1)
    coefs = np.empty((len(grid.orders), len(quantities), len(u), len(v)))
    tu = tv = None
    for i in range(len(grid.orders)):
        for o, name in enumerate(quantities):
            lg = frf.log_gain(direction[name], harmonic[i, o], grid.rpms, sideband=sideband[i, o])
            z = np.log(grid.y[o, i] + floor[o]) - lg[None, :]
            su = make_interp_spline(u, z, k=ku, axis=0)
            sv = make_interp_spline(v, su.c, k=kv, axis=1)
            coefs[i, o] = np.moveaxis(sv.c, 0, 1)
            tu, tv = su.t, sv.t
    return (tu, tv), (ku, kv), coefs


def contact_domain(valid: np.ndarray) -> np.ndarray:
    """Per order and speed node, the largest amplitude node below which every node kept contact (-1: none)."""
    n_o, _, n_v = valid.shape
    amax = np.full((n_o, n_v), -1, dtype=int)
    for i in range(n_o):
        for s in range(n_v):
            ok = valid[i, :, s]
            amax[i, s] = (int(np.argmin(ok)) if not ok.all() else len(ok)) - 1
    return amax
