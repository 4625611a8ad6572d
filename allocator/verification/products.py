"""The lines two parts make together, and the parts' interaction near a limit, by full simulation of the whole
bearing: the truth acceptance by function's product lines (:mod:`allocator.shopfloor.product_lines`) and its
RMS are measured against (``benchmarks/bench_acceptance_population.py``, ``tests/allocator/
test_function_products.py``).

A product line needs the balls' orientation that makes it: a ball's carrier has a free index (docs/model.md 7.4),
and each ball's phase of that order turned by m 2 pi j / Z gives it index m; :func:`orientation` finds the m the
line asks. Two races' product needs none.
"""

from __future__ import annotations

import numpy as np

from surrogate.physics.simulate import Run, simulate
from surrogate.physics.system import RPM
from surrogate.physics.waviness import Waviness


def carrier(mix, part: str, k: int):
    """(frequency per rpm, ball index or None for a ball's free one) of a part's order."""
    if part == "outer":
        return k * mix.cage, k
    if part == "inner":
        return -k * mix.inner, k
    return k * mix.spin, None


def orientation(mix, label: str, hz_per_rpm: float) -> dict | None:
    """{(part, order): m} for the balls' orders of the product line ``label`` (``part k x part j``) at
    ``hz_per_rpm``: each ball's phase of that order turned by m 2 pi j / Z makes the line (empty for two races);
    None when no sum or difference of the two meets the frequency."""
    (pa, ka), (pb, kb) = ((x.split()[0], int(x.split()[1])) for x in label.split(" x "))
    (nu_a, n_a), (nu_b, n_b) = carrier(mix, pa, ka), carrier(mix, pb, kb)
    for sign in (1, -1):
        for select, shift in ((0, 0.0), (1, mix.cage), (-1, -mix.cage)):
            if abs(abs(nu_a + sign * nu_b + shift) - hz_per_rpm) > 1e-9 * hz_per_rpm:
                continue
            if n_a is not None and n_b is not None:
                return {} if (n_a + sign * n_b + select) % mix.z == 0 else None
            if n_b is None and n_a is not None:
                return {(pb, kb): int((-sign * (n_a + select)) % mix.z)}
            if n_a is None and n_b is not None:
                return {(pa, ka): int((-(sign * n_b + select)) % mix.z)}
            return {(pa, ka): 0, (pb, kb): int((-sign * select) % mix.z)}
    return None


def with_ball_phases(w: Waviness, z: int, turned: dict, rng) -> Waviness:
    """A ball waviness whose orders in ``turned`` (order -> m) are phased m 2 pi j / Z on ball j, the rest
    random."""
    rows = tuple(tuple(turned[k] * 2 * np.pi * j / z if k in turned else float(rng.uniform(0, 2 * np.pi))
                       for k in w.orders) for j in range(z))
    return Waviness(w.orders, w.amplitudes, None, "ball", ball_phases=rows)


def mates_of(spec, part: str, rng, turned: dict, z: int, outer_phases=None, pattern=None):
    """The mates at their allowed amplitudes: the outer race at ``outer_phases`` (random when None), the inner
    race at random phases, the balls turned as ``turned`` asks (or in ``pattern``)."""
    out = []
    for p in spec.parts:
        if p == part:
            continue
        t = spec.part(p)
        if p == "ball":
            w = Waviness(tuple(t.order_numbers), tuple(a * 1e-6 for a in t.amplitudes_um), None, "ball",
                         ball_pattern=pattern) if pattern else \
                with_ball_phases(Waviness(tuple(t.order_numbers), tuple(a * 1e-6 for a in t.amplitudes_um),
                                          None, "ball", ball_pattern="in_phase"),
                                 z, {k: m for (q, k), m in turned.items() if q == "ball"}, rng)
        else:
            phases = outer_phases if (p == "outer" and outer_phases is not None) else \
                rng.uniform(0, 2 * np.pi, len(t.orders))
            w = Waviness(tuple(t.order_numbers), tuple(a * 1e-6 for a in t.amplitudes_um),
                         tuple(float(x) for x in phases), p)
        out.append(w)
    return tuple(out)


def simulated_product_line(spec, part: str, w: Waviness, entry, mix, seed: int) -> dict | None:
    """The whole bearing simulated at the product line's worst speed with the orientation that makes it."""
    speed = entry["speed_rpm"]
    turned = orientation(mix, entry["label"].split(" + ")[0], entry["frequency_hz"] / speed)
    if turned is None:
        return None
    rng = np.random.default_rng(seed)
    z = mix.z
    mine = {k: m for (q, k), m in turned.items() if q == part}
    if part == "ball":
        w = with_ball_phases(w, z, mine, rng)
    r = simulate(spec.system, [Run(w, speed * RPM, also=mates_of(spec, part, rng, turned, z))]).results[0]
    f = entry["frequency_hz"]
    got = [ln for ln in r.lines if abs(ln.frequency - f) <= 0.1]
    radial = entry["direction"] == "radial"
    value = max(((ln.radial_major if radial else ln.axial) * 1e6 for ln in got), default=0.0)
    lim = spec.limits
    return {"label": entry["label"], "band": entry["band"], "direction": entry["direction"], "speed_rpm": speed,
            "frequency_hz": f, "turned": {f"{q} {k}": m for (q, k), m in turned.items()}, "value_um": value,
            "predicted_um": entry["value_um"], "limit_um": entry["limit_um"], "ratio": value / entry["limit_um"],
            "converged": bool(r.converged), "radial_ratio": r.radial_rms * 1e6 / lim.radial_limit_um,
            "axial_ratio": r.axial_rms * 1e6 / lim.axial_limit_um}


def simulated_all_at_once_rms(spec, part: str, w: Waviness, speed: float, outer_sets, seed: int) -> dict:
    """The whole bearing at ``speed`` with every part wavy at once: the outer race at each of ``outer_sets``,
    the balls (mates or the part measured) in each of their three bounding patterns; the worst RMS ratios."""
    rng = np.random.default_rng(seed)
    runs = []
    for o in outer_sets:
        for pattern in ("in_phase", "forward", "backward"):
            if part == "ball":
                mine = Waviness(w.orders, w.amplitudes, None, "ball", ball_pattern=pattern)
                runs.append(Run(mine, speed * RPM, also=mates_of(spec, part, rng, {}, 0, o)))
            else:
                runs.append(Run(w, speed * RPM, also=mates_of(spec, part, rng, {}, 0, o, pattern)))
    sims = simulate(spec.system, runs).results
    lim = spec.limits
    return {"speed_rpm": speed, "radial": max(r.radial_rms * 1e6 for r in sims) / lim.radial_limit_um,
            "axial": max(r.axial_rms * 1e6 for r in sims) / lim.axial_limit_um,
            "converged": bool(all(r.converged for r in sims))}



__all__ = ["orientation", "simulated_all_at_once_rms", "simulated_product_line", "with_ball_phases"]
