"""The test rig's bands verified by full simulation (docs/model.md sections 11.1 and 11.2).

Every part's whole spectrum (its table's orders and the high orders allocated for the rig) is simulated on the rig
(:func:`surrogate.physics.rig.rig_system`) with every order at its allowed amplitude: the outer race at phases that
put each line's two orders in step at the transducer (the worst case the allocation budgets: a forward whirl of
phase phi_f and a backward one of phase phi_b read r_f + r_b at a transducer at angle theta when
phi_b = phi_f -/+ 2 theta, the sign by the waviness convention, so both are run when theta is not 0), the inner race
at phase 0 (each of its lines holds one order), the balls in their forward and backward phase patterns (the bounds
of every set), and every part at ``samples`` sets of random phases. The parts are added line by line at the
transducer (each part's worst set per band; lines of two parts at one frequency in step): the whole bearing on the
rig, in the linear regime the allocation budgets. Each band's RMS velocity and acceleration level
(:func:`surrogate.physics.rig.band_velocities_um_s`, :func:`surrogate.physics.rig.band_accelerations_db`) is
compared with its limit: the spec passes the rig when the worst is within ``RIG_TOLERANCE`` of its limit, every
run settled and no ball lost contact.
"""

from __future__ import annotations

import math

import numpy as np

from surrogate.physics.rig import BANDS_HZ, acceleration_db, band_rms, rig_system, transducer_lines
from surrogate.physics.simulate import Options, Run, simulate
from surrogate.physics.system import RPM
from surrogate.physics.waviness import Waviness

RIG_TOLERANCE = 0.05
"""How far a simulated band may exceed its limit and still pass: the linear regime's allowance (the allocation
budgets the rig by the small-amplitude response; the simulation holds the contacts' nonlinearity)."""


def rig_spectrum(spec, part: str = "outer") -> tuple[list[int], list[float]]:
    """(orders, amplitudes [um]) of one part of the spec, whole: its table and its high orders."""
    table = spec.part(part)
    spectrum = dict(zip(table.order_numbers, table.amplitudes_um))
    spectrum.update(spec.high_order_amplitudes_um(part))
    orders = sorted(spectrum)
    return orders, [float(spectrum[k]) for k in orders]


def worst_phases(orders, ball_count: int, angle_deg: float, sign: int) -> np.ndarray:
    """Phases that line up each line's orders at the transducer: 0 for k = l Z - 1 (and every other order),
    -sign x 2 theta for k = l Z + 1."""
    theta = math.radians(angle_deg)
    return np.array([(-sign * 2.0 * theta) % (2 * math.pi) if k % ball_count == 1 and k > 1 else 0.0
                     for k in orders])


def part_sets(spec, part: str, rig, z: int, samples: int, rng) -> list[tuple[str, Waviness]]:
    """The sets of phases one part is simulated at on the rig (see the module docstring)."""
    orders, amps = rig_spectrum(spec, part)
    amps_m = tuple(a * 1e-6 for a in amps)

    def wave(phi, pattern=None):
        return Waviness(tuple(orders), amps_m, tuple(float(x) for x in phi), part, ball_pattern=pattern)

    if part == "ball":
        sets = [(f"{pattern} pattern", wave(np.zeros(len(orders)), pattern)) for pattern in ("forward", "backward")]
        return sets + [(f"random {i + 1}", Waviness(tuple(orders), amps_m, tuple(rng.uniform(0, 2 * math.pi,
                        len(orders))), "ball", seed=int(rng.integers(2 ** 31)))) for i in range(samples)]
    if part == "inner":
        sets = [("phase 0", wave(np.zeros(len(orders))))]
    else:
        sets = [("in step at the transducer", wave(worst_phases(orders, z, rig.transducer_angle_deg, 1)))]
        if rig.transducer_angle_deg % 180.0:
            sets.append(("in step at the transducer (other sign)",
                         wave(worst_phases(orders, z, rig.transducer_angle_deg, -1))))
    return sets + [(f"random {i + 1}", wave(rng.uniform(0.0, 2.0 * math.pi, len(orders)))) for i in range(samples)]


def verify_rig(spec, samples: int = 2, seed: int = 0, progress=None) -> dict:
    """The rig's verdict: per band its limit, the spec's prediction, the worst simulated velocity (every part at
    its worst set, added at the transducer) and its ratio to the limit, the sets that gave it; ``passed`` when
    every band is within ``RIG_TOLERANCE``."""
    rig = spec.settings.test_rig
    system = rig_system(spec.system, rig)
    z = system.bearing.ball_count
    rng = np.random.default_rng(seed)
    sets = {part: part_sets(spec, part, rig, z, samples, rng) for part in spec.parts}
    runs = [Run(w, rig.speed_rpm * RPM) for part in spec.parts for _, w in sets[part]]
    top = max(1, round(max(rig_spectrum(spec, p)[0][-1] for p in spec.parts) / z)) + 2
    sim = simulate(system, runs, Options(line_harmonics=top, line_relative=1e-9), progress=progress)
    results = iter(sim.results)
    lines = {part: [transducer_lines(next(results).lines, rig.transducer_angle_deg) for _ in sets[part]]
             for part in spec.parts}
    record = {b["name"]: b for b in spec.test_rig["bands"]}
    bands, passed = [], True
    for name, lo, hi in BANDS_HZ:
        total: dict[str, dict[float, float]] = {"velocity": {}, "acceleration": {}}
        worst_sets = []
        for part in spec.parts:
            for quantity, power in (("velocity", 1), ("acceleration", 2)):
                i = int(np.argmax([band_rms(ln, lo, hi, power) for ln in lines[part]]))
                for f, a in lines[part][i].items():
                    total[quantity][f] = total[quantity].get(f, 0.0) + a
                if quantity == "velocity":
                    worst_sets.append(f"{part}: {sets[part][i][0]}")
        limit, limit_db = record[name]["limit_um_s"], record[name].get("limit_db")
        worst = band_rms(total["velocity"], lo, hi, 1)
        worst_db = acceleration_db(band_rms(total["acceleration"], lo, hi, 2))  # (no line: no level)
        ok = limit is None or worst <= limit * (1 + RIG_TOLERANCE)
        # a level's allowance: the same share of the acceleration, 20 log10(1.05) = 0.42 dB
        ok_db = limit_db is None or worst_db is None or worst_db <= limit_db + 20.0 * math.log10(1 + RIG_TOLERANCE)
        passed &= ok and ok_db
        bands.append({"name": name, "range_hz": [lo, hi], "limit_um_s": limit,
                      "predicted_um_s": record[name]["predicted_um_s"], "worst_um_s": worst,
                      "ratio_to_limit": (worst / limit) if limit else None, "phases": "; ".join(worst_sets),
                      "limit_db": limit_db, "predicted_db": record[name].get("predicted_db"), "worst_db": worst_db,
                      "db_over_limit": (worst_db - limit_db) if None not in (limit_db, worst_db) else None,
                      "passed": bool(ok and ok_db)})
    converged = all(r.converged for r in sim.results)
    lost = any(r.contact_lost or r.min_ball_load <= 0 for r in sim.results)
    # a run that did not settle, or lost a contact, is no verdict on the bands: the rig fails
    return {"passed": bool(passed and converged and not lost), "runs": len(runs),
            "orders": sum(len(rig_spectrum(spec, p)[0]) for p in spec.parts), "parts": list(spec.parts),
            "tolerance": RIG_TOLERANCE, "converged": bool(converged), "contact_lost": bool(lost), "bands": bands}
