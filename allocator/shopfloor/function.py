"""Acceptance by function: a measured part's own vibration, with its measured phases, against the spec's
requirements over the whole operating range (docs/model.md section 9).

The prediction is the full model linearised about the spec, not the surrogate (which knows amplitudes, not
phases):

1. **Line phasors.** Every order that drives a ball-pass line at first order (k = lZ, lZ +/- 1 on an axially
   symmetric bearing; every order when a radial load breaks the symmetry) is simulated alone, at the spec's
   allowed amplitude for it, at every speed of the verification grid (``allocator.verification``: the range at
   most 25 rpm apart, every crossing and band edge). A periodic run is ball-pass periodic, so its whole response
   is its lines l Z f_c; their complex amplitudes (X, Y, Z) per unit waviness are the order's phasors. A part
   with harmonics c_k = C_k e^{i phi_k} then moves, at first order, with the line sums sum_k P_k c_k (a phase
   phi turns an order's phasors by e^{i phi} on a symmetric bearing; with a radial load the response is
   P c + Q conj(c), from a second run at phi = pi/2, and the part's unknown mounting angle and side are searched).
2. **Second order, with its phases.** The Hertz curvature makes every pair of orders act like waviness of
   orders |a - b| and a + b (docs/model.md section 4.2): w^2 cos(alpha) / (4 delta_0) written as harmonics,
   d_n = g (i sum_a conj(c_a) c_{a+n} - (i/2) sum_{a+b=n} c_a c_b), which drive their lines through the same
   phasors. Against full simulation of whole process-like profiles this brings the prediction to within 0.5 %
   at every speed for parts near their limits (without it: 2 %); what remains (the shaft's own motion in the
   curvature term, the amplitude dependence of each order's response) grows with the amplitudes.
3. **Bounds for what is not known.** The measurement uncertainty U on every harmonic adds U sum_k |P_k| to each
   line; orders above the phasors' range (beyond 2Z above the spec's orders) drive lines above every natural
   frequency, whose response per unit waviness falls with frequency, and are bounded by the highest lines
   computed (or reported unchecked when a natural frequency lies above those lines).
4. **Guard band.** A requirement is met when the prediction times (1 + ``FUNCTION_GUARD``) is within its limit.
   ``FUNCTION_GUARD`` covers the linearisation (measured against full simulation of whole profiles in
   ``benchmarks/bench_acceptance.py`` and the tests).

The phasors cost one batch of single-order runs per spec (about 1,500 on the Table 1 bearing, seconds); they are
cached under ``$WAVETOL_CACHE/function/`` keyed by the spec's content, so checking parts costs array
arithmetic only.
"""

from __future__ import annotations

import hashlib
import math
import os
import tempfile
import warnings
import zipfile
import zlib
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from surrogate.errors import CacheWarning
from surrogate.physics.assembly import Assembly, static_equilibrium
from surrogate.physics.simulate import Options, Run, simulate
from surrogate.physics.system import RPM
from surrogate.physics.waviness import Waviness

from ..allocation.constraints import contact_limit_um
from ..allocation.intermodulation import intermodulation_coefficient
from ..spec import Spec
from ..verification.grid import coupled_lines, line_value, verification_speeds

FUNCTION_GUARD = 0.02
"""Relative guard band on every functional prediction [-]: about twice the largest error of the prediction
against full simulation of whole profiles, as a share of the limit (0.9 %, on a grinding part with 2.5 times
the radial limit; parts near their limits stay within 0.5 %)."""
EXTRA_ORDERS_Z = 2
"""Phasors cover the spec's orders and the line orders up to this many ball counts above them."""
MOUNT_ANGLES = 96
"""Mounting angles searched (each side) when a radial load makes the part's orientation matter."""
MODEL_VERSION = 2
TOP_CONTRIBUTORS = 3


def spec_digest(spec: Spec) -> str:
    """Content hash of a spec (its JSON), the key of its cached phasors."""
    return hashlib.sha256(spec.to_json().encode()).hexdigest()[:20]


def _content(arrays: dict) -> str:
    """SHA-256 of the arrays of a cache file (names, shapes, types and bytes, in name order)."""
    h = hashlib.sha256()
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(f"{name}:{a.dtype.str}:{a.shape}".encode())
        h.update(a.tobytes())
    return h.hexdigest()


def _cache_dir() -> Path:
    from surrogate.cache import cache_root

    return cache_root() / "function"


@dataclass
class FunctionModel:
    """Line phasors of one spec (see the module docstring).

    Attributes
    ----------
    orders : ndarray (K,)
        Orders with phasors.
    speeds_rpm : ndarray (V,)
    p, q : ndarray (K, V, L, 3) complex
        Line phasors per unit waviness [m/m]: response = p c + q conj(c) at lines l = 1..L (q is zero on an
        axially symmetric bearing).
    line_hz : ndarray (V, L)
    top_unit : ndarray (V, 2)
        Bound on the radial and axial line amplitude per unit waviness of any order above ``max_order`` [m/m].
    top_bound_valid : bool
        Whether those lines all lie above the highest natural frequency (else such orders are not checked).
    max_order : int
    symmetric : bool
    """

    orders: np.ndarray
    speeds_rpm: np.ndarray
    p: np.ndarray
    q: np.ndarray
    line_hz: np.ndarray
    top_unit: np.ndarray
    top_bound_valid: bool
    max_order: int
    symmetric: bool
    digest: str = ""

    # ---------------------------------------------------------------------------------------------- build
    @staticmethod
    def cache_path(spec: Spec) -> Path:
        """Where the spec's phasors are cached (``$WAVETOL_CACHE/function/<content hash>-v<N>.npz``)."""
        return _cache_dir() / f"{spec_digest(spec)}-v{MODEL_VERSION}.npz"

    @classmethod
    def runs_needed(cls, spec: Spec) -> int:
        """Single-order runs a build of the spec's phasors simulates."""
        orders, speeds, symmetric, _ = cls.plan(spec)
        return len(orders) * len(speeds) * (1 if symmetric else 2)

    @classmethod
    def for_spec(cls, spec: Spec, progress=None, cache: bool = True) -> "FunctionModel":
        """The spec's phasors, from the cache or simulated (and cached)."""
        digest = spec_digest(spec)
        path = cls.cache_path(spec)
        if cache and path.exists():
            try:
                return cls.load(path, digest)
            except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
                warnings.warn(f"the cached function-acceptance phasors {path} are {exc}; rebuilding them",
                              CacheWarning, stacklevel=2)
        model = cls.build(spec, progress)
        model.digest = digest
        if cache:
            try:
                model.save(path)
            except OSError:
                pass  # a read-only cache costs the next check a rebuild, nothing else
        return model

    @staticmethod
    def plan(spec: Spec) -> tuple[list[int], np.ndarray, bool, int]:
        """(orders with phasors, speeds [rpm], symmetric, highest order) of a spec's model."""
        system = spec.system
        z = system.bearing.ball_count
        symmetric = system.operation.radial_load == 0.0
        outer = spec.part("outer")
        k_max = max(outer.order_numbers) + EXTRA_ORDERS_Z * z
        k_max = (k_max // z) * z + 1  # end on a complete line group lZ - 1, lZ, lZ + 1
        orders = [k for k in range(2, k_max + 1) if not symmetric or k % z in (0, 1, z - 1)]
        return orders, verification_speeds(spec), symmetric, k_max

    @classmethod
    def build(cls, spec: Spec, progress=None) -> "FunctionModel":
        orders, speeds, symmetric, k_max = cls.plan(spec)
        system = spec.system
        z = system.bearing.ball_count
        lines = k_max // z + 4  # the top line group and room for its Hertz harmonics
        outer = spec.part("outer")
        allowed = dict(zip(outer.order_numbers, outer.amplitudes_um))
        fallback = float(outer.amplitudes_um[int(np.argmax(outer.order_numbers))])
        ref = np.array([allowed.get(k, fallback) for k in orders]) * 1e-6
        phases = (0.0,) if symmetric else (0.0, 0.5 * math.pi)
        runs = [Run(Waviness.single(k, a, phase=ph), s * RPM)
                for ph in phases for k, a in zip(orders, ref) for s in speeds]
        sim = simulate(system, runs, Options(line_harmonics=lines), progress=progress)
        ph = np.array([[ln.phasor for ln in r.ball_pass_lines] for r in sim.results], dtype=complex)
        ph = ph.reshape(len(phases), len(orders), len(speeds), lines, 3) / ref[None, :, None, None, None]
        if symmetric:
            p, q = ph[0], np.zeros_like(ph[0])
        else:  # R(0) = (P + Q) C, R(pi/2) = i (P - Q) C, per unit C
            p, q = (ph[0] - 1j * ph[1]) / 2.0, (ph[0] + 1j * ph[1]) / 2.0
        line_hz = np.arange(1, lines + 1)[None, :] * spec.bpfo_per_rpm * speeds[:, None]
        # orders above k_max drive lines l > k_max // z: bounded by the unit response of the top line group
        l_top = k_max // z
        top = [i for i, k in enumerate(orders) if k >= l_top * z - 1]
        mag = np.abs(p[top]) + np.abs(q[top])  # (T, V, L, 3)
        radial = np.sqrt((mag[..., 0] ** 2 + mag[..., 1] ** 2) / 2.0)[:, :, l_top - 1]
        top_unit = np.stack([radial.max(axis=0), mag[..., 2][:, :, l_top - 1].max(axis=0)], axis=1)
        asm = Assembly.build(system)
        f_nat = max(m.frequency for m in static_equilibrium(asm).modes)
        valid = bool((l_top + 1) * spec.bpfo_per_rpm * float(speeds.min()) > 1.5 * f_nat)
        return cls(np.array(orders), speeds, p, q, line_hz, top_unit, valid, k_max, symmetric)

    def save(self, path: Path) -> Path:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, suffix=".npz")
        os.close(fd)
        arrays = self._arrays()
        np.savez_compressed(tmp, **arrays, built_from=np.array(self.digest), content=np.array(_content(arrays)))
        os.replace(tmp, path)  # whole or not at all
        return path

    def _arrays(self) -> dict:
        return {"orders": np.asarray(self.orders), "speeds_rpm": np.asarray(self.speeds_rpm), "p": self.p,
                "q": self.q, "line_hz": self.line_hz, "top_unit": self.top_unit,
                "meta": np.array([self.top_bound_valid, self.max_order, self.symmetric], dtype=np.int64)}

    @classmethod
    def load(cls, path: Path, digest: str = "") -> "FunctionModel":
        """The phasors cached at ``path``; ValueError when the file is not what was written (its content hash)
        or not what ``digest`` (the spec's) was built from: a damaged or edited file is never used."""
        with open(path, "rb") as fh, np.load(fh, allow_pickle=False) as f:  # (the file closed on any failure)
            arrays = {k: f[k] for k in ("orders", "speeds_rpm", "p", "q", "line_hz", "top_unit", "meta")}
            content, built_from = str(f["content"]), str(f["built_from"])
        if content != _content(arrays):
            raise ValueError("damaged or edited (their content hash does not match)")
        if digest and built_from != digest:
            raise ValueError("of another spec")
        valid, k_max, symmetric = (int(x) for x in arrays["meta"])
        return cls(arrays["orders"], arrays["speeds_rpm"], arrays["p"], arrays["q"], arrays["line_hz"],
                   arrays["top_unit"], bool(valid), k_max, bool(symmetric), digest)


# ------------------------------------------------------------------------------------------------ evaluate
def intermodulation_coefficients(c: np.ndarray, coefficient: float) -> np.ndarray:
    """Equivalent harmonics d_n [um], n = 1..len(c) (index n - 1), of the Hertz curvature: w^2 cos(alpha) / (4
    delta_0) written as waviness. With c_k = C_k e^{i phi_k} (order 1 excluded),
    d_n = g (i sum_a conj(c_a) c_{a+n} - (i / 2) sum_{a+b=n} c_a c_b), g = ``coefficient`` [1/um]."""
    full = np.concatenate([[0.0], np.asarray(c, dtype=complex)])
    full[1] = 0.0
    n = len(full)
    corr = np.correlate(full, full, mode="full")[n - 1:]  # index m: sum_a full[a + m] conj(full[a])
    conv = np.convolve(full, full)[:n]
    d = coefficient * (1j * corr - 0.5j * conv)
    d[0] = 0.0
    return d[1:]


class FunctionChecker:
    """Predicts and judges the function of measured parts against one spec."""

    def __init__(self, spec: Spec, model: FunctionModel | None = None, uncertainty_um: float = 0.0,
                 guard: float = FUNCTION_GUARD, progress=None):
        self.spec = spec
        self.model = model or FunctionModel.for_spec(spec, progress=progress)
        self.uncertainty = float(uncertainty_um)
        self.guard = float(guard)
        system = spec.system
        asm = Assembly.build(system)
        self.intermod = intermodulation_coefficient(asm)  # [1/um]
        self.contact_limit_um = contact_limit_um(spec.limits.contact_fraction, asm.preload_deflection * 1e6,
                                                 system.bearing.contact_angle)
        self.z = system.bearing.ball_count
        m = self.model
        self.coupled = coupled_lines(spec, m.speeds_rpm, spec.bpfo_per_rpm)
        self.mag = np.abs(m.p) + np.abs(m.q)  # (K, V, L, 3): phase-free unit response
        self.omega = 2.0 * np.pi * m.line_hz  # (V, L)

    def _line_sums(self, c: np.ndarray) -> np.ndarray:
        """Line sums (A, V, L, 3) [um] over the mounting angles searched (A = 1 on a symmetric bearing)."""
        m = self.model
        ck = c[m.orders - 1]
        if m.symmetric:
            return np.einsum("kvlc,k->vlc", m.p, ck)[None]
        out = []
        angles = 2.0 * np.pi * np.arange(MOUNT_ANGLES) / MOUNT_ANGLES
        for side in (ck, -np.conj(ck)):  # as measured, and the ring mounted the other way round
            rot = side[None, :] * np.exp(1j * np.outer(angles, m.orders))  # (A, K)
            out.append(np.einsum("kvlc,ak->avlc", m.p, rot) + np.einsum("kvlc,ak->avlc", m.q, np.conj(rot)))
        return np.concatenate(out)

    def evaluate(self, coefficients_um: np.ndarray) -> dict:
        """Bounded prediction of every requirement for harmonics c_k [um] (index k - 1, k = 1..).

        Returns a dict per requirement (``radial``, ``axial``, optional velocities, ``coupling`` list, ``contact``):
        value, limit, ratio (value x (1 + guard) / limit), speed [rpm], passed and the top contributing orders.
        """
        m, u = self.model, self.uncertainty
        c = np.asarray(coefficients_um, dtype=complex)
        if len(c) < m.max_order:  # orders the profile does not resolve carry nothing it can see
            c = np.concatenate([c, np.zeros(m.max_order - len(c), dtype=complex)])
        amps = np.abs(c)
        amps[0] = 0.0
        s = self._line_sums(c + intermodulation_coefficients(c, self.intermod))  # (A, V, L, 3)
        bound = np.einsum("kvlc->vlc", self.mag) * u  # (V, L, 3): the uncertainty U on every harmonic [um]
        high_r2, high_a2, unchecked = self._high_orders(amps)
        xyz = np.abs(s) + bound[None]  # (A, V, L, 3)
        out = {}
        lim = self.spec.limits
        radial2 = 0.5 * (xyz[..., 0] ** 2 + xyz[..., 1] ** 2)  # (A, V, L)
        axial2 = 0.5 * xyz[..., 2] ** 2
        w2 = self.omega[None] ** 2
        reqs = [("radial", radial2, high_r2, lim.radial_limit_um, "um", 1.0),
                ("axial", axial2, high_a2, lim.axial_limit_um, "um", 1.0)]
        # above the resonances a line's velocity per unit waviness falls with frequency: the top line bounds it
        w_top2 = (2.0 * np.pi * (m.max_order // self.z) * self.spec.bpfo_per_rpm * m.speeds_rpm) ** 2
        if lim.radial_velocity_limit_mm_s:
            reqs.append(("radial_velocity", radial2 * w2, high_r2 * w_top2, lim.radial_velocity_limit_mm_s,
                         "mm/s", 1e-3))
        if lim.axial_velocity_limit_mm_s:
            reqs.append(("axial_velocity", axial2 * w2, high_a2 * w_top2, lim.axial_velocity_limit_mm_s,
                         "mm/s", 1e-3))
        for name, per_line, high2, limit, unit, scale in reqs:
            value = np.sqrt(per_line.sum(axis=2) + high2[None]) * scale  # (A, V)
            a, v = np.unravel_index(int(np.argmax(value)), value.shape)
            val = float(value[a, v])
            out[name] = self._entry(val, limit, unit, m.speeds_rpm[v],
                                    self._contributors(c, v, "axial" if name.startswith("axial") else "radial"))
        coupling = []
        for v, l, d, source, limit in self.coupled:
            if d == "radial":
                x, y = s[:, v, l - 1, 0], s[:, v, l - 1, 1]
                val = np.abs(x + 1j * y) / 2 + np.abs(x - 1j * y) / 2 + bound[v, l - 1, 0] + bound[v, l - 1, 1]
            else:
                val = np.abs(s[:, v, l - 1, 2]) + bound[v, l - 1, 2]
            entry = self._entry(float(val.max()), limit, "um", m.speeds_rpm[v], self._contributors(c, v, d, l))
            entry.update(band=source, line=l, direction=d)
            coupling.append(entry)
        worst = {}
        for e_ in coupling:  # one entry per (band, line, direction): its worst speed
            key = (e_["band"], e_["line"], e_["direction"])
            if key not in worst or e_["ratio"] > worst[key]["ratio"]:
                worst[key] = e_
        out["coupling"] = sorted(worst.values(), key=lambda x: -x["ratio"])
        depth = float(-np.min(profile_heights(c))) + u
        out["contact"] = self._entry(depth, self.contact_limit_um, "um", None, [], guard=False)
        out["contact"]["meaning"] = ("deepest valley of the measured profile (orders >= 2), against the spec's "
                                     "contact margin")
        out["unchecked_orders"] = unchecked
        return out

    def _high_orders(self, amps: np.ndarray):
        """Squared radial and axial RMS bounds per speed of the orders above the phasors' range, and the orders
        that cannot be bounded (when their lines are not all above the natural frequencies)."""
        m, u, z = self.model, self.uncertainty, self.z
        n_v = len(m.speeds_rpm)
        high = np.arange(m.max_order + 1, len(amps) + 1)
        if not high.size:
            return np.zeros(n_v), np.zeros(n_v), []
        a = amps[high - 1] + u
        rest = high % z
        line = np.rint(high / z).astype(int)
        radial = np.isin(rest, (1, z - 1)) if m.symmetric else rest != 0
        axial = rest == 0 if m.symmetric else np.ones_like(radial)
        if m.symmetric:  # forward and backward whirls of one line add in power; one axial order per line
            r2, a2 = float((a[radial] ** 2).sum()), float((a[axial] ** 2).sum())
        else:  # orders of one line may add coherently
            r2 = float((np.bincount(line[radial], weights=a[radial]) ** 2).sum())
            a2 = float((np.bincount(line[axial], weights=a[axial]) ** 2).sum())
        unchecked = []
        if not m.top_bound_valid:
            floor = 0.1 * float(np.min(self.spec.part("outer").amplitudes_um))
            unchecked = [int(k) for k, x in zip(high, amps[high - 1]) if x > floor and (radial | axial)[k - high[0]]]
        return m.top_unit[:, 0] ** 2 * r2, m.top_unit[:, 1] ** 2 * a2, unchecked

    def _entry(self, value, limit, unit, speed, contributors, guard=True) -> dict:
        g = self.guard if guard else 0.0
        ratio = value * (1.0 + g) / limit
        return {"value_" + ("um" if unit == "um" else "mm_s"): value, "limit_" + ("um" if unit == "um" else "mm_s"):
                float(limit), "ratio": float(ratio), "speed_rpm": None if speed is None else float(speed),
                "passed": bool(ratio <= 1.0), "top_orders": contributors}

    def _contributors(self, c, v: int, direction: str, line: int | None = None) -> list[int]:
        """Orders whose own first-order response contributes most at speed index v."""
        m = self.model
        ck = np.abs(c[m.orders - 1])
        mag = self.mag[:, v]  # (K, L, 3)
        if direction == "axial":
            own = mag[..., 2] if line is None else mag[:, line - 1:line, 2]
        else:
            own = np.hypot(mag[..., 0], mag[..., 1]) if line is None else np.hypot(mag[:, line - 1:line, 0],
                                                                               mag[:, line - 1:line, 1])
        score = ck * np.sqrt((own ** 2).sum(axis=1))
        best = np.argsort(score)[::-1][:TOP_CONTRIBUTORS]
        return [int(m.orders[i]) for i in best if score[i] > 0]


def profile_heights(c: np.ndarray) -> np.ndarray:
    """w(theta) [um] of harmonics c_k (k = 2..) on a grid of 8 points per shortest lobe."""
    n = max(64, 16 * len(c))
    spec = np.zeros(n // 2 + 1, dtype=complex)
    spec[2:len(c) + 1] = c[1:] / 2j * n  # w = sum Im(c_k e^{i k theta}) = sum Re(c_k / i e^{i k theta})
    return np.fft.irfft(spec, n)


# -------------------------------------------------------------------------------------- full-model truth
def simulated_function(spec: Spec, wavinesses, progress=None) -> list[dict]:
    """The spec's vibration requirements evaluated by full simulation of whole profiles (the truth the
    functional prediction approximates): every profile at every speed of the verification grid.

    Parameters
    ----------
    spec : Spec
    wavinesses : sequence of surrogate.Waviness
        Outer-race spectra (orders >= 2, amplitudes [m], phases [rad]).

    Returns
    -------
    list of dict, one per profile: per requirement (``radial``, ``axial``, velocities when limited, one
    ``coupling`` entry per band, line and direction) its worst value, limit, ratio and speed; ``contact_lost``
    (any ball unloaded at any speed), ``converged`` and ``works`` (every requirement met, contact kept, every
    run converged).
    """
    speeds = verification_speeds(spec)
    lim = spec.limits
    wavinesses = list(wavinesses)
    runs = [Run(w, s * RPM) for w in wavinesses for s in speeds]
    sim = simulate(spec.system, runs, progress=progress)
    res = np.array(sim.results, dtype=object).reshape(len(wavinesses), len(speeds))
    coupled = coupled_lines(spec, speeds, spec.bpfo_per_rpm)
    out = []
    for row in res:
        doc = {}
        reqs = [("radial", "radial_rms", lim.radial_limit_um, 1e6), ("axial", "axial_rms", lim.axial_limit_um, 1e6)]
        if lim.radial_velocity_limit_mm_s:
            reqs.append(("radial_velocity", "radial_velocity_rms", lim.radial_velocity_limit_mm_s, 1e3))
        if lim.axial_velocity_limit_mm_s:
            reqs.append(("axial_velocity", "axial_velocity_rms", lim.axial_velocity_limit_mm_s, 1e3))
        for key, attr, limit, scale in reqs:
            vals = np.array([getattr(r, attr) for r in row]) * scale
            j = int(np.argmax(vals))
            doc[key] = {"value": float(vals[j]), "limit": float(limit), "ratio": float(vals[j] / limit),
                        "speed_rpm": float(speeds[j])}
        coupling = {}
        for i, l, d, source, limit in coupled:
            v = line_value(row[i], l, d)
            key = (source, l, d)
            if key not in coupling or v > coupling[key]["value"]:
                coupling[key] = {"band": source, "line": l, "direction": d, "value": float(v),
                                 "limit": float(limit), "ratio": float(v / limit), "speed_rpm": float(speeds[i])}
        doc["coupling"] = sorted(coupling.values(), key=lambda c: -c["ratio"])
        doc["contact_lost"] = bool(any(r.contact_lost for r in row))
        doc["converged"] = bool(all(r.converged for r in row))
        ratios = [doc[k]["ratio"] for k, *_ in reqs] + [c["ratio"] for c in doc["coupling"]]
        doc["works"] = bool(max(ratios) <= 1.0 and not doc["contact_lost"] and doc["converged"])
        out.append(doc)
    return out
