"""Verification of a spec by full simulation (not the surrogate).

Profiles that put every order at its allowed amplitude with random phases are simulated at every speed of
the spec; the waviness-induced RMS and the coupling lines are compared with the limits. The spec passes when
no sample exceeds a limit by more than the surrogate's stated error (its 95th-percentile relative error).
This also checks the combination rule the allocation assumed (coherent within a line, RSS across lines):
random phases must not beat the worst case it budgets for.
"""

from __future__ import annotations

import numpy as np

from surrogate.errors import InvalidInputError
from surrogate.physics.simulate import Run, simulate
from surrogate.physics.system import RPM
from surrogate.physics.waviness import Waviness

from .spec import Spec


def verify(spec: Spec, samples: int = 50, seed: int = 0, progress=None) -> dict:
    """Simulate ``samples`` random-phase profiles of the allowed spectrum at every speed of the spec.

    Parameters
    ----------
    spec : Spec
    samples : int
        Random-phase profiles (>= 1).
    seed : int
        Seed of the phases (>= 0).
    progress : callable(n), optional
        Called with the number of runs finished.

    Returns
    -------
    dict : ``passed``, the worst value per requirement [um] with its speed [rpm], ratios to the limits, the
    coupling lines and contact statistics.
    """
    if isinstance(samples, bool) or not isinstance(samples, int) or samples < 1:
        raise InvalidInputError("samples", samples, "must be an integer >= 1")
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise InvalidInputError("seed", seed, "must be an integer >= 0")
    if not isinstance(spec, Spec):
        raise InvalidInputError("spec", type(spec).__name__, "must be an allocator.Spec (Spec.load(path))")
    system = spec.system
    orders = spec.order_numbers
    amps = [a * 1e-6 for a in spec.amplitudes_um]
    speeds = list(spec.speeds_rpm)
    limits = {"radial_limit_um": spec.limits.radial_limit_um, "axial_limit_um": spec.limits.axial_limit_um}
    stated = spec.surrogate.stated_relative_error
    rng = np.random.default_rng(seed)
    phases = rng.uniform(0.0, 2.0 * np.pi, size=(samples, len(orders)))
    runs = [Run(Waviness(tuple(orders), tuple(amps), tuple(ph)), s * RPM) for ph in phases for s in speeds]
    sim = simulate(system, runs, progress=progress)
    res = np.array(sim.results, dtype=object).reshape(samples, len(speeds))
    worst = {}
    ratios = {"radial": [], "axial": []}
    checks = [("radial", "radial_rms", limits["radial_limit_um"]), ("axial", "axial_rms", limits["axial_limit_um"])]
    passed = True
    for key, attr, lim in checks:
        vals = np.array([[getattr(r, attr) * 1e6 for r in row] for row in res])
        per_sample = vals.max(axis=1)
        ratios[key] = (per_sample / lim).tolist()
        i, j = np.unravel_index(np.argmax(vals), vals.shape)
        tol = stated.get(attr, 0.0)
        ok = bool(vals.max() <= lim * (1 + tol))
        passed &= ok
        worst[key] = {"value_um": float(vals.max()), "limit_um": lim, "speed_rpm": float(speeds[j]),
                      "sample": int(i), "allowed_with_stated_error_um": lim * (1 + tol), "passed": ok}
    coupling = []
    for c in spec.coupling_lines:
        j = int(np.argmin(np.abs(np.array(speeds) - c.speed_rpm)))
        l, d = c.line, c.direction
        vals = np.array([getattr(row[j].ball_pass_lines[l - 1], d) * 1e6 for row in res])
        tol = stated.get(f"l{l}_{d}", 0.0)
        ok = bool(vals.max() <= c.limit_um * (1 + tol))
        passed &= ok
        coupling.append({"constraint": c.constraint, "value_um": float(vals.max()), "limit_um": c.limit_um,
                         "predicted_um": c.line_um, "passed": ok})
    if coupling:
        w = max(coupling, key=lambda x: x["value_um"] / x["limit_um"])
        worst["coupling"] = w
    loads = np.array([[r.min_ball_load for r in row] for row in res])
    dist = {k: {"min": float(np.min(v)), "median": float(np.median(v)), "p95": float(np.percentile(v, 95)),
                "max": float(np.max(v))} for k, v in ratios.items()}
    predicted_peak = {k: spec.peak_predicted(k) for k in ("radial", "axial")}
    return {"passed": bool(passed), "samples": samples, "runs": len(runs), "seed": seed, "worst": worst,
            "ratio_to_limit": dist, "coupling": coupling,
            "predicted_peak_um": predicted_peak,
            "contact_lost_runs": int((loads <= 0).sum()), "min_ball_load_n": float(loads.min()),
            "not_converged_runs": int(sum(not r.converged for r in sim.results))}
