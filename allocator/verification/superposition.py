"""Full-model values of a bearing from its parts' runs: the superposition every verification of a spec and the
truth of acceptance by function rest on (docs/model.md section 7.2).

Each part's spectrum is simulated alone on its own exact steady state (shooting: periodic for the outer race,
relative-periodic for the inner race and the balls); the bearing with every part wavy is their superposition.
Lines of different parts at one frequency add as phasors, all others in mean square: the radial mean square is
the parts' sum plus Re(X_p X_q* + Y_p Y_q*) for every shared line, and likewise axially. A line inside a coupled
band is judged by its combined phasor (semi-major axis of its whirl ellipse radially, its amplitude axially),
whatever part makes it. With one part the superposition is the part's run itself. What it leaves out (the parts'
interaction: lines only a run with every part wavy at once has, such as the races' intermodulation) is what the
verification's all-at-once runs measure.
"""

from __future__ import annotations

import dataclasses

import math

import numpy as np

from surrogate.physics.response import whirl_radii
from surrogate.physics.simulate import Options, Run
from surrogate.physics.system import RPM
from surrogate.physics.waviness import Waviness

from ..allocation.constraints import BAND_RTOL, in_band
from ..spec import Spec
from .grid import verification_speeds
from .runs import simulate_runs

RACE_PARTS = ("outer", "inner")
"""Parts whose phases the adversarial search moves order by order (a ball's phases are per ball: patterns)."""
BALL_PATTERNS = ("in_phase", "forward", "backward")
LINE_RTOL = 1e-6
"""Lines of different parts closer than this (relative) share a frequency and add as phasors."""


def part_waviness(spec: Spec, part: str, phases, ball_seed: int = 0, pattern: str | None = None) -> Waviness:
    table = spec.part(part)
    return Waviness(tuple(table.order_numbers), tuple(a * 1e-6 for a in table.amplitudes_um),
                    tuple(float(x) for x in phases), part, seed=ball_seed,
                    ball_pattern=pattern if part == "ball" else None)


def with_high_orders(spec: Spec, waviness: Waviness) -> Waviness:
    """A part's waviness with the spec's high orders of that part (allocated for a test rig) added at phase 0: each
    drives its own lines, so its phase changes no RMS (a ball set's in its own phase pattern)."""
    high = spec.high_order_amplitudes_um(waviness.race)
    if not high:
        return waviness
    rows = None if waviness.ball_phases is None else tuple(r + (0.0,) * len(high) for r in waviness.ball_phases)
    return dataclasses.replace(waviness, orders=waviness.orders + tuple(high),
                               amplitudes=waviness.amplitudes + tuple(a * 1e-6 for a in high.values()),
                               phases=waviness.phases + (0.0,) * len(high), ball_phases=rows)


def run_lines(result) -> list[tuple[float, np.ndarray]]:
    """(frequency [Hz], phasor (X, Y, Z) [um]) of every line of a run; a line without a phasor (a transient
    fallback) as a circular whirl of its radial amplitude, which bounds its semi-major axis by sqrt(2)."""
    out = []
    for ln in result.lines:
        if ln.phasor:
            out.append((ln.frequency, np.array(ln.phasor, dtype=complex) * 1e6))
        else:
            r = ln.radial * 1e6 * math.sqrt(2.0)
            out.append((ln.frequency, np.array([r, -1j * r, ln.axial * 1e6], dtype=complex)))
    return out


class Combined:
    """The whole bearing's response at one speed, from the parts' runs at that speed (step 1 of the module)."""

    def __init__(self, results):
        results = list(results)
        radial2 = sum((r.radial_rms * 1e6) ** 2 for r in results)
        axial2 = sum((r.axial_rms * 1e6) ** 2 for r in results)
        tagged = sorted((f, p, i) for i, r in enumerate(results) for f, p in run_lines(r))
        groups, current = [], []
        for f, p, i in tagged:
            if current and f > current[0][0] * (1 + LINE_RTOL):
                groups.append(current)
                current = []
            current.append((f, p, i))
        if current:
            groups.append(current)
        self.lines = []
        for g in groups:
            total = sum(p for _, p, _ in g)
            if len({i for _, _, i in g}) > 1:  # a frequency two parts share: the cross terms
                radial2 += 0.5 * (abs(total[0]) ** 2 + abs(total[1]) ** 2) \
                    - sum(0.5 * (abs(p[0]) ** 2 + abs(p[1]) ** 2) for _, p, _ in g)
                axial2 += 0.5 * abs(total[2]) ** 2 - sum(0.5 * abs(p[2]) ** 2 for _, p, _ in g)
            self.lines.append((float(np.mean([f for f, _, _ in g])), total))
        self.radial_um = math.sqrt(max(radial2, 0.0))
        self.axial_um = math.sqrt(max(axial2, 0.0))

    def value(self, what: tuple) -> float:
        """A requirement's value [um]: ("radial",) or ("radial", "transducer"), ("axial",) or ("coupling",
        low_hz, high_hz, direction)."""
        if what[0] == "radial":
            return transducer_rms_um(self.lines, self.radial_um) if what[1:] == ("transducer",) else self.radial_um
        if what[0] == "axial":
            return self.axial_um
        return band_value(self.lines, what[1], what[2], what[3])


PEAK_RTOL = 2e-3
"""How far (relative) a transient's spectral peak may sit from its line: a line on a band edge (the crossing
speeds are on the verification grid) is inside the band for an all-at-once run within this."""


def band_value(lines, low_hz: float, high_hz: float, direction: str, rtol: float = 0.0) -> float:
    """The largest line inside [low, high] Hz (widened by ``rtol``) [um]: semi-major axis of its whirl radially,
    amplitude axially."""
    best = 0.0
    for f, p in lines:
        if in_band(f, low_hz * (1 - rtol), high_hz * (1 + rtol)):
            if direction == "radial":
                a, b = whirl_radii(p)
                best = max(best, float(a + b))
            else:
                best = max(best, float(abs(p[2])))
    return best


def transducer_rms_um(lines, orbit_um: float) -> float:
    """One radial transducer's RMS [um] at its worst mounting angle theta: the largest eigenvalue of
    sum over lines of Re(v v^H) / 2 (v = (X, Y) the line's complex amplitudes: |X cos theta + Y sin theta|^2 / 2
    summed), plus what of the orbit's mean square no listed line carries (each line's transducer mean square is
    at most its orbit's: an upper bound for the rest)."""
    m = np.zeros((2, 2))
    listed = 0.0
    for _, p in lines:
        v = np.asarray(p[:2], dtype=complex)
        m += 0.5 * np.real(np.outer(v, np.conj(v)))
        listed += 0.5 * float(np.sum(np.abs(v) ** 2))
    rest = max(orbit_um ** 2 - listed, 0.0)
    return math.sqrt(float(np.linalg.eigvalsh(m)[-1]) + rest)


def all_at_once_value(result, what: tuple) -> float:
    if what[0] == "radial":
        if what[1:] == ("transducer",):
            return transducer_rms_um(run_lines(result), result.radial_rms * 1e6)
        return result.radial_rms * 1e6
    if what[0] == "axial":
        return result.axial_rms * 1e6
    return band_value(run_lines(result), what[1], what[2], what[3], PEAK_RTOL)


def stated_errors(spec: Spec) -> dict:
    """Per output, the largest stated relative error of the parts' surrogates."""
    stated = dict(spec.surrogate.stated_relative_error)
    for rec in spec.part_surrogates.values():
        for k, v in (rec.get("stated_relative_error") or {}).items():
            if v is not None and math.isfinite(v):
                stated[k] = max(stated.get(k, 0.0), v)
    return stated


def requirements(spec: Spec) -> list[tuple]:
    """(name, what Combined.value reads, limit [um], the surrogate output whose stated error it takes) of every
    requirement of a whole-bearing spec: the radial and axial RMS, every coupled band in each direction."""
    lim = spec.limits
    limits = {"radial": lim.radial_limit_um, "axial": lim.axial_limit_um}
    measure = ("transducer",) if lim.radial_measure == "transducer" else ()
    out = [("radial", ("radial",) + measure, limits["radial"], "radial_rms"), ("axial", ("axial",), limits["axial"],
                                                                              "axial_rms")]
    for b in spec.forbidden_frequencies:
        for d in b.directions:
            out.append((f"coupling {b.source.removeprefix('coupling.')} {d}", ("coupling", b.band_hz[0],
                                                                              b.band_hz[1], d),
                        b.line_limit_um, f"l1_{d}"))
    return out


def simulated_part_function(spec: Spec, part: str, wavinesses, phase_sets: int = 2, seed: int = 0,
                            progress=None, options: Options | None = None, race_phases=()) -> list[dict]:
    """The truth acceptance by function approximates, for measured parts of one part of a spec: each part's
    whole profile simulated by the full model at every speed of the verification grid, superposed (step 1 of
    the module docstring) with its mates at their allowed amplitudes, at the worst over the mates' phases tried:
    ``phase_sets`` random phase sets of the mate races and the given ``race_phases`` (worst-case candidates, such
    as :func:`allocator.verification.phases.mate_adversarial_phases`), each with the balls' three bounding phase
    patterns.

    Parameters
    ----------
    spec : Spec
    part : str
        The part the wavinesses are of.
    wavinesses : sequence of surrogate.Waviness
        Spectra of that part (race ``part``; orders >= 2, amplitudes [m], phases [rad]).
    race_phases : sequence of dict
        Further phase sets of the mate races, part -> phases [rad] (a race not named takes the first random set).

    Returns
    -------
    list of dict, one per part: per requirement (``radial``, ``axial``, one ``coupling ...`` per band and
    direction) its worst value [um], limit, ratio and speed; ``converged`` and ``works`` (every requirement
    met and every run converged). The parts' interaction (lines that only a run with every part wavy at once
    shows, such as the races' intermodulation) is what ``wavetol verify`` measures on the spec; the contact
    requirement is geometric and left to the checker.
    """
    speeds = verification_speeds(spec)
    mates = [p for p in spec.parts if p != part]
    races = [p for p in mates if p in RACE_PARTS]
    rng = np.random.default_rng(seed)
    wavinesses = list(wavinesses)
    sets = [{p: rng.uniform(0.0, 2.0 * np.pi, len(spec.part(p).orders)) for p in mates} for _ in range(phase_sets)]
    sets += [{**sets[0], **{p: np.asarray(v, dtype=float) for p, v in extra.items() if p in races}}
             for extra in race_phases]
    distinct, configs = {}, []  # each mate's wavinesses once; a configuration names one of each
    for n, phases in enumerate(sets):
        for pattern in (BALL_PATTERNS if "ball" in mates else (None,)):
            keys = [(p, n, None) if p in races else (p, 0, pattern) for p in mates]  # (the balls: set 0's phases)
            for key, p in zip(keys, mates):
                distinct.setdefault(key, part_waviness(spec, p, (sets[0] if p not in races else phases)[p], 0,
                                                       key[2]))
            configs.append(keys)
    names = list(distinct)
    mate_runs = [Run(distinct[k], float(s) * RPM) for k in names for s in speeds]
    sim = simulate_runs(spec.system, mate_runs, options, progress, spec.settings.shaft)
    by_key = {k: sim[i * len(speeds):(i + 1) * len(speeds)] for i, k in enumerate(names)}
    mates_converged = all(r.converged for r in sim)
    mates = [[_lines_of(Combined([by_key[k][j] for k in keys])) for j in range(len(speeds))] for keys in configs]
    own = simulate_runs(spec.system, [Run(w, float(s) * RPM) for w in wavinesses for s in speeds], options,
                        progress, spec.settings.shaft)
    checked = requirements(spec)
    out = []
    for n in range(len(wavinesses)):
        row = own[n * len(speeds):(n + 1) * len(speeds)]
        best = {key: (0.0, float(speeds[0])) for key, *_ in checked}
        for j, s in enumerate(speeds):
            ring = _Lines.of_run(row[j])
            for m in mates:
                values = m[j].with_ring(ring, checked)
                for key, v in values.items():
                    if v > best[key][0]:
                        best[key] = (v, float(s))
        doc = {key: {"value": best[key][0], "limit": float(limit), "ratio": best[key][0] / limit,
                     "speed_rpm": best[key][1]} for key, _, limit, _ in checked}
        doc["converged"] = bool(mates_converged and all(r.converged for r in row))
        doc["works"] = bool(doc["converged"] and all(doc[k]["ratio"] <= 1.0 for k, *_ in checked))
        out.append(doc)
    return out


class _Lines:
    """A response as arrays: RMS squares and its lines (frequencies sorted, phasors (X, Y, Z) [um]); the mates'
    with one more part's lines added (what :class:`Combined` does, for many rings against the same mates)."""

    def __init__(self, radial2: float, axial2: float, freqs: np.ndarray, phasors: np.ndarray):
        order = np.argsort(freqs)
        self.radial2, self.axial2 = radial2, axial2
        self.freqs, self.phasors = np.asarray(freqs, dtype=float)[order], np.asarray(phasors)[order]

    @classmethod
    def of_run(cls, result) -> "_Lines":
        lines = run_lines(result)
        return cls((result.radial_rms * 1e6) ** 2, (result.axial_rms * 1e6) ** 2,
                   np.array([f for f, _ in lines]), np.array([p for _, p in lines]).reshape(-1, 3))

    def with_ring(self, ring: "_Lines", checked) -> dict:
        """Each requirement's value [um] of these lines with ``ring``'s added: shared frequencies (within
        ``LINE_RTOL``) as phasors, the rest in mean square."""
        f, p = self.freqs, self.phasors.copy()
        radial2, axial2 = self.radial2 + ring.radial2, self.axial2 + ring.axial2
        extra_f, extra_p = [], []
        for fr, pr in zip(ring.freqs, ring.phasors):
            i = int(np.searchsorted(f, fr))
            near = [k for k in (i - 1, i) if 0 <= k < len(f) and abs(f[k] - fr) <= LINE_RTOL * fr]
            if near:
                k = near[0]
                pm = p[k]
                total = pm + pr
                radial2 += 0.5 * (abs(total[0]) ** 2 + abs(total[1]) ** 2 - abs(pm[0]) ** 2 - abs(pm[1]) ** 2
                                  - abs(pr[0]) ** 2 - abs(pr[1]) ** 2)
                axial2 += 0.5 * (abs(total[2]) ** 2 - abs(pm[2]) ** 2 - abs(pr[2]) ** 2)
                p[k] = total
            else:
                extra_f.append(fr)
                extra_p.append(pr)
        freqs = np.concatenate([f, np.array(extra_f, dtype=float)])
        ph = np.concatenate([p, np.array(extra_p, dtype=complex).reshape(-1, 3)])
        out = {}
        for key, what, _, _ in checked:
            if what[0] == "radial":
                out[key] = math.sqrt(max(radial2, 0.0))
                if what[1:] == ("transducer",):
                    out[key] = transducer_rms_um(zip(freqs, ph), out[key])
            elif what[0] == "axial":
                out[key] = math.sqrt(max(axial2, 0.0))
            else:  # band_value, vectorised: the largest line inside the band
                _, low, high, direction = what
                inside = (freqs >= low * (1 - BAND_RTOL)) & (freqs <= high * (1 + BAND_RTOL))
                q = ph[inside]
                if not len(q):
                    out[key] = 0.0
                elif direction == "radial":
                    out[key] = float((np.abs(q[:, 0] + 1j * q[:, 1]) / 2 + np.abs(q[:, 0] - 1j * q[:, 1]) / 2).max())
                else:
                    out[key] = float(np.abs(q[:, 2]).max())
        return out


def _lines_of(combined: "Combined") -> "_Lines":
    return _Lines(combined.radial_um ** 2, combined.axial_um ** 2, np.array([f for f, _ in combined.lines]),
                  np.array([q for _, q in combined.lines]).reshape(-1, 3))
