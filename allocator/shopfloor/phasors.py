"""Line phasors of a ring in its own frame: what lets acceptance by function use a measured part's phases
(docs/model.md section 9).

Every order that drives a ball-pass line at first order (k = lZ, lZ +/- 1 on an axially symmetric bearing;
every order when a radial load breaks the symmetry) is simulated alone, at the spec's allowed amplitude for it,
at every speed of the verification grid (:func:`allocator.verification.grid.verification_speeds`). A steady run
is (relative-)periodic, so its whole response is its lines; their complex amplitudes (X, Y, Z) per unit waviness
are the order's phasors, and a ring with harmonics c_k moves, at first order, with the line sums
sum_k (P_k c_k + Q_k conj(c_k)):

- **outer race** (stationary): lines at l Z f_c. On an axially symmetric bearing a phase phi turns an order's
  phasors by e^{i phi} (Q = 0, one run per order and speed); with a radial load a second run at phi = pi/2 gives
  P and Q, and the ring's unknown mounting angle matters.
- **inner race** (turning with the shaft, axially symmetric bearings): radially at l Z f_i + s f_s (s the
  order's side, :func:`surrogate.physics.kinematics.inner_sideband`), axially at l Z f_i. Its lines run at
  negative and positive frequencies of the ring frame, so P and Q both come from two runs (phi = 0, pi/2); the
  ring's mounting angle is a shift of time and changes nothing. With a radial load the inner race's runs are
  transients without exact phasors: such a ring is judged by the allocation's rule (worst phases).

The phasors cost one batch of single-order runs per spec and part (seconds to a minute); they are cached under
``$WAVETOL_CACHE/function/`` keyed by the spec's content and the part, so checking parts costs array arithmetic.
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
from surrogate.executors import LocalExecutor
from surrogate.physics.assembly import Assembly, static_equilibrium
from surrogate.physics.kinematics import inner_sideband
from surrogate.physics.simulate import Options, Run, simulate
from surrogate.physics.system import RPM
from surrogate.physics.waviness import Waviness

from ..spec import Spec
from ..verification.grid import verification_speeds

EXTRA_ORDERS_Z = 2
"""Phasors cover the spec's orders and the line orders up to this many ball counts above them."""
MODEL_VERSION = 4
PHASED_PARTS = ("outer", "inner")
"""Parts whose lines the model can know in the part's own frame (a ball's orientation in the bearing is not)."""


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


SHARE_RUNS = 192
"""A phasor build is simulated in shares of this many runs, in this process or spread over the machine's cores:
the shares are the same whatever the number of workers, so the phasors are too (the batched integrator's
results depend on the batch a run is in at the 1e-6 level)."""


def _chunk_lines(system, runs, options, index: int):
    """(index, phasors (runs, lines, 3), frequencies (runs, lines)) of one share of a build's runs."""
    res = simulate(system, runs, options).results
    return (index, np.array([[ln.phasor for ln in r.ball_pass_lines] for r in res], dtype=complex),
            np.array([[ln.frequency for ln in r.ball_pass_lines] for r in res]))


def _line_phasors(system, runs, options, progress=None, workers: int | None = None):
    """The ball-pass line phasors and frequencies of ``runs``, in their order, simulated in shares of
    :data:`SHARE_RUNS` over ``workers`` processes (default: one per core; one: this process)."""
    shares = [(system, runs[a:a + SHARE_RUNS], options, i) for i, a in enumerate(range(0, len(runs), SHARE_RUNS))]
    if not shares:
        raise ValueError("a phasor build of no runs")
    workers = min((os.cpu_count() or 1) if workers is None else int(workers), len(shares))
    out = {}
    ex = LocalExecutor(workers)
    try:
        for i, ph, freq in ex.run(_chunk_lines, shares):
            out[i] = (ph, freq)
            if progress is not None:
                progress(len(ph))
    finally:
        ex.close()
    order = sorted(out)
    return np.concatenate([out[i][0] for i in order]), np.concatenate([out[i][1] for i in order])


def _tilting_phasors(system, shaft, orders, speeds, lines: int, location: int):
    """(P, Q, line frequencies) at bearing ``location`` of a shaft that tilts, from its 5-DOF frequency response
    (:mod:`surrogate.tilt_surrogate`: exact in the linear regime, 2e-3 from the 5-DOF time-domain model): a wave
    c sin-convention (c = A e^{i phi}) moves the line by cos(phi) X_s + sin(phi) X_c = P c + Q conj(c),
    P = (X_s - i X_c) / 2, Q = (X_s + i X_c) / 2."""
    from surrogate.physics.tilt_dynamics import TiltingShaft
    from surrogate.tilt_surrogate import force_harmonics, responses_at_bearings

    model = TiltingShaft(system, shaft)
    resp = responses_at_bearings(model, system, orders, speeds, force_harmonics(model, orders, lines))[location]
    xs, xc = resp.sine[:, :, :lines], resp.cosine[:, :, :lines]
    freq = np.broadcast_to(resp.bpfo_hz[None, :, None] * np.arange(1, lines + 1)[None, None, :], xs.shape[:3])
    return (xs - 1j * xc) / 2.0, (xs + 1j * xc) / 2.0, np.array(freq)


@dataclass
class FunctionModel:
    """Line phasors of one part of one spec (see the module docstring).

    Attributes
    ----------
    orders : ndarray (K,)
        Orders with phasors.
    speeds_rpm : ndarray (V,)
    p, q : ndarray (K, V, L, 3) complex
        Line phasors per unit waviness [m/m]: response = p c + q conj(c) at lines l = 1..L.
    line_hz : ndarray (V, L)
        The axial line l of each speed [Hz] (l Z f_c; the inner race's l Z f_i); order k's radial line lies
        ``sidebands[k]`` shaft frequencies above it.
    top_unit : ndarray (V, 2)
        Bound on the radial and axial line amplitude per unit waviness of any order above ``max_order`` [m/m].
    top_bound_valid : bool
        Whether those lines all lie above the highest natural frequency (else such orders are not checked).
    max_order : int
    symmetric : bool
        No radial load: the bearing looks the same from every angle.
    part : str
        ``outer`` or ``inner``.
    sidebands : ndarray (K,) int
        Per order the shaft frequencies its radial line lies above ``line_hz`` (0 on the outer race).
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
    part: str = "outer"
    sidebands: np.ndarray | None = None
    location: int = -1
    """The bearing (0, 1) whose phasors these are on a shaft that tilts; -1 on the 3-DOF shaft."""

    def __post_init__(self):
        if self.sidebands is None:
            self.sidebands = np.zeros(len(self.orders), dtype=np.int64)

    def radial_hz(self) -> np.ndarray:
        """(K, V, L) the radial line of each order [Hz]."""
        return self.line_hz[None] + self.sidebands[:, None, None] * (self.speeds_rpm / 60.0)[None, :, None]

    # ---------------------------------------------------------------------------------------------- build
    @staticmethod
    def knows(spec: Spec, part: str) -> bool:
        """Whether the model knows the part's lines in its own frame (see the module docstring)."""
        return part == "outer" or (part == "inner" and spec.system.operation.radial_load == 0.0)

    @staticmethod
    def cache_path(spec: Spec, part: str = "outer", location: int = -1) -> Path:
        """Where the spec's phasors of ``part`` are cached (``$WAVETOL_CACHE/function/<hash>-<part>-v<N>.npz``;
        ``-b<n>`` for bearing n of a shaft that tilts)."""
        at = f"-b{location + 1}" if location >= 0 else ""
        return _cache_dir() / f"{spec_digest(spec)}-{part}{at}-v{MODEL_VERSION}.npz"

    @classmethod
    def runs_needed(cls, spec: Spec, part: str = "outer") -> int:
        """Single-order runs a build of the part's phasors simulates."""
        orders, speeds, _, _ = cls.plan(spec, part)
        return len(orders) * len(speeds) * len(cls._phases(spec, part))

    @classmethod
    def for_spec(cls, spec: Spec, part: str = "outer", progress=None, cache: bool = True,
                 location: int = -1) -> "FunctionModel":
        """The part's phasors, from the cache or simulated (and cached); on a shaft that tilts at bearing
        ``location`` (0 or 1; the check judges both)."""
        if (spec.settings.shaft is not None) != (location >= 0):
            raise ValueError("a shaft that tilts has phasors per bearing (location 0 or 1), the 3-DOF shaft none")
        digest = spec_digest(spec)
        path = cls.cache_path(spec, part, location)
        if cache and path.exists():
            try:
                return cls.load(path, digest)
            except ValueError as exc:
                warnings.warn(f"the cached function-acceptance phasors {path} are {exc}; rebuilding them",
                              CacheWarning, stacklevel=2)
        model = cls.build(spec, part, progress, location=location)
        model.digest = digest
        if cache:
            try:
                model.save(path)
            except OSError:
                pass  # a read-only cache costs the next check a rebuild, nothing else
        return model

    @staticmethod
    def _phases(spec: Spec, part: str) -> tuple[float, ...]:
        if part == "outer" and spec.system.operation.radial_load == 0.0:
            return (0.0,)
        return (0.0, 0.5 * math.pi)

    @staticmethod
    def plan(spec: Spec, part: str = "outer") -> tuple[list[int], np.ndarray, bool, int]:
        """(orders with phasors, speeds [rpm], symmetric, highest order) of a part's model."""
        if not FunctionModel.knows(spec, part):
            raise ValueError(f"the {part} race's lines are not known in its own frame on this bearing")
        system = spec.system
        z = system.bearing.ball_count
        symmetric = system.operation.radial_load == 0.0
        k_max = max(spec.part(part).order_numbers) + EXTRA_ORDERS_Z * z
        k_max = (k_max // z) * z + 1  # end on a complete line group lZ - 1, lZ, lZ + 1
        orders = [k for k in range(2, k_max + 1) if not symmetric or k % z in (0, 1, z - 1)]
        return orders, verification_speeds(spec), symmetric, k_max

    @classmethod
    def build(cls, spec: Spec, part: str = "outer", progress=None, workers: int | None = None,
              location: int = -1) -> "FunctionModel":
        """Simulate the part's phasors (over ``workers`` processes, default one per core; the result does not
        depend on their number: :data:`SHARE_RUNS`); on a shaft that tilts, bearing ``location``'s from its 5-DOF
        frequency response (:func:`_tilting_phasors`)."""
        orders, speeds, symmetric, k_max = cls.plan(spec, part)
        system = spec.system
        z = system.bearing.ball_count
        lines = k_max // z + 4  # the top line group and room for its Hertz harmonics
        shaft = spec.settings.shaft
        if shaft is not None:
            p, q, freq = _tilting_phasors(system, shaft, orders, speeds, lines, location)
        else:  # each order alone at its allowed amplitude
            table = spec.part(part)
            allowed = dict(zip(table.order_numbers, table.amplitudes_um))
            fallback = float(table.amplitudes_um[int(np.argmax(table.order_numbers))])
            ref = np.array([allowed.get(k, fallback) for k in orders]) * 1e-6
            phases = cls._phases(spec, part)
            runs = [Run(Waviness.single(k, a, race=part, phase=ph), s * RPM)
                    for ph in phases for k, a in zip(orders, ref) for s in speeds]
            ph, freq = _line_phasors(system, runs, Options(line_harmonics=lines), progress, workers)
            ph = ph.reshape(len(phases), len(orders), len(speeds), lines, 3) / ref[None, :, None, None, None]
            if len(phases) == 1:
                p, q = ph[0], np.zeros_like(ph[0])
            else:  # R(0) = (P + Q) C, R(pi/2) = i (P - Q) C, per unit C
                p, q = (ph[0] - 1j * ph[1]) / 2.0, (ph[0] + 1j * ph[1]) / 2.0
            freq = freq[:len(orders) * len(speeds)].reshape(len(orders), len(speeds), lines)
        sidebands = np.array([inner_sideband(k, z) if part == "inner" else 0 for k in orders], dtype=np.int64)
        line_hz = freq[0] - sidebands[0] * speeds[:, None] / 60.0
        # orders above k_max drive lines l > k_max // z: bounded by the unit response of the top line group
        l_top = k_max // z
        top = [i for i, k in enumerate(orders) if k >= l_top * z - 1]
        mag = np.abs(p[top]) + np.abs(q[top])  # (T, V, L, 3)
        radial = np.sqrt((mag[..., 0] ** 2 + mag[..., 1] ** 2) / 2.0)[:, :, l_top - 1]
        top_unit = np.stack([radial.max(axis=0), mag[..., 2][:, :, l_top - 1].max(axis=0)], axis=1)
        asm = Assembly.build(system)
        f_nat = max(m.frequency for m in static_equilibrium(asm).modes)
        if shaft is not None:  # the conical modes too
            from surrogate.physics.tilt_dynamics import TiltingShaft

            f_nat = max(f_nat, TiltingShaft(system, shaft).top_frequency_hz())
        lowest = line_hz[int(np.argmin(speeds)), 0] * (l_top + 1) - speeds.min() / 60.0
        valid = bool(lowest > 1.5 * f_nat)
        return cls(np.array(orders), speeds, p, q, line_hz, top_unit, valid, k_max, symmetric, part=part,
                   sidebands=sidebands, location=location)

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
                "sidebands": np.asarray(self.sidebands, dtype=np.int64), "part": np.array(self.part),
                "meta": np.array([self.top_bound_valid, self.max_order, self.symmetric, self.location],
                                 dtype=np.int64)}

    @classmethod
    def load(cls, path: Path, digest: str = "") -> "FunctionModel":
        """The phasors cached at ``path``; ValueError when the file is not what was written (its content hash)
        or not what ``digest`` (the spec's) was built from: a damaged or edited file is never used."""
        names = ("orders", "speeds_rpm", "p", "q", "line_hz", "top_unit", "sidebands", "part", "meta")
        try:
            with open(path, "rb") as fh, np.load(fh, allow_pickle=False) as f:  # (closed on any failure)
                arrays = {k: f[k] for k in names}
                content, built_from = str(f["content"]), str(f["built_from"])
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile, zlib.error) as exc:
            first = str(exc).split(". ")[0].rstrip(".")  # (numpy's pickle refusal goes on about allow_pickle)
            raise ValueError(f"unreadable, damaged ({type(exc).__name__}: {first})") from None
        if content != _content(arrays):
            raise ValueError("damaged or edited (their content hash does not match)")
        if digest and built_from != digest:
            raise ValueError("of another spec")
        meta = [int(x) for x in arrays["meta"]]
        if len(meta) != 4:
            raise ValueError("of an earlier layout")
        valid, k_max, symmetric, location = meta
        return cls(arrays["orders"], arrays["speeds_rpm"], arrays["p"], arrays["q"], arrays["line_hz"],
                   arrays["top_unit"], bool(valid), k_max, bool(symmetric), digest, str(arrays["part"]),
                   arrays["sidebands"], location)


__all__ = ["FunctionModel", "spec_digest", "PHASED_PARTS", "MODEL_VERSION", "EXTRA_ORDERS_Z"]
