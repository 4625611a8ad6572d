"""The machine's rotor: its natural frequencies from a rotordynamics model (ROSS), as bands to avoid
(``[rotor]``, ``wavetol rotor``; docs/model.md section 10).

The rotor is ROSS's finite-element beam (Timoshenko shaft elements with rotary inertia and gyroscopic terms, rigid
discs) on the configuration's bearings, each a linear spring and dashpot whose coefficients wavetol supplies from its
own model: the tangent stiffness of the static equilibrium, shared by the bearings of the arrangement, and the
modal damping of section 3 (balls without mass: the same at every speed). Its modes at each speed of the range are
the eigenvalues of ROSS's state matrix (``Rotor.A``), each classified by its shape: ``axial``, ``torsional``, or a
lateral mode, ``cylindrical`` (the bearings in phase), ``conical`` (in opposition) or ``bending`` (the shaft
between them deflects as much as they do), and its whirl (forward with the shaft's turning, backward against it)
from the orbit of the node that moves most.

Without a ``[rotor]`` section the configuration's own shaft is modelled as a short, stiff steel cylinder of its mass
(length twice the diameter, a bearing at each end): its first radial mode is the 3-DOF shaft's to the shaft's
small flexibility. A ``[rotor]`` section describes the machine's own rotor:

    [rotor]
    bearing_stations = [0, 6]          # the node of each bearing (a pair: two; a single bearing: one)
    density_kg_m3 = 7850.0             # the shaft's steel (E and nu from [material])
    [[rotor.shaft]]                    # elements in order from node 0
    length_mm = 75.0
    outer_diameter_mm = 70.0
    inner_diameter_mm = 0.0
    [[rotor.disc]]
    station = 3
    mass_kg = 20.0
    polar_inertia_kg_m2 = 0.16
    transverse_inertia_kg_m2 = 0.09

Or a rotor ROSS saved (``Rotor.save``): ``[rotor] ross_file = "rotor.toml"``; its shaft and discs are used as
they are and its bearings are replaced by wavetol's at the same nodes.

ROSS is an optional extra (``pip install ".[rotor]"``); without it every rotor feature is a one-line refusal that
names it.
"""

from __future__ import annotations

import math
import warnings
from dataclasses import dataclass, field, fields

import numpy as np

from surrogate import _validate as v
from surrogate.errors import InvalidInputError
from surrogate.physics.assembly import Assembly, static_equilibrium
from surrogate.physics.system import RPM, System

EXTRA = 'pip install ".[rotor]"'
"""How a user gets the rotor features."""
MODES = 8
"""Modes kept per speed (the lowest by damped frequency, above ``MIN_FREQUENCY_HZ``)."""
MIN_FREQUENCY_HZ = 1.0
"""Below this a mode is a rigid-body motion no bearing holds (torsion; a single bearing's tilt at rest, which at
speed becomes a slow gyroscopic precession, kept as a ``lateral`` mode of a few Hz)."""
BENDING_SHARE = 0.5
"""A lateral mode is ``bending`` when the shaft between the bearings leaves their line by this share of its
largest displacement."""
MAX_ELEMENTS = 200


def ross():
    """The ``ross`` module, or a one-line refusal naming the extra. ROSS's import warns, and its thermodynamics
    dependency prints from C (CoolProp: REFPROP, for seal models, is absent), which is nothing wavetol uses: both
    are kept off the output while it imports (a ``--json`` document must stay the only thing on stdout)."""
    import sys

    if sys.modules.get("ross") is not None:  # (imported already: no second redirection)
        return sys.modules["ross"]
    try:
        with warnings.catch_warnings(), _quiet_descriptors():
            warnings.simplefilter("ignore")
            import ross as rs
    except ImportError:
        raise InvalidInputError("rotor", "ross-rotordynamics not installed",
                                f"the rotor features need the optional extra: {EXTRA}") from None
    return rs


class _quiet_descriptors:
    """Within it, file descriptors 1 and 2 (what C code writes to) point to the null device."""

    def __enter__(self):
        import os
        import sys

        for stream in (sys.stdout, sys.stderr):
            stream.flush()
        self._saved = [os.dup(1), os.dup(2)]
        null = os.open(os.devnull, os.O_WRONLY)
        os.dup2(null, 1)
        os.dup2(null, 2)
        os.close(null)
        return self

    def __exit__(self, *exc):
        import os

        for fd, saved in zip((1, 2), self._saved):
            os.dup2(saved, fd)
            os.close(saved)
        return False


@dataclass(frozen=True)
class ShaftSection:
    """One shaft element [mm]."""

    length_mm: float
    outer_diameter_mm: float
    inner_diameter_mm: float = 0.0


@dataclass(frozen=True)
class Disc:
    """A rigid disc at a node: mass [kg], polar and transverse moments of inertia [kg m^2]."""

    station: int
    mass_kg: float
    polar_inertia_kg_m2: float = 0.0
    transverse_inertia_kg_m2: float = 0.0


@dataclass(frozen=True)
class RotorModel:
    """A rotor: shaft elements from node 0, discs at nodes, the bearings' nodes (see the module docstring)."""

    shaft: tuple[ShaftSection, ...]
    bearing_stations: tuple[int, ...]
    discs: tuple[Disc, ...] = ()
    density_kg_m3: float = 7850.0
    source: str = "[rotor]"
    ross_file: str | None = None
    """A rotor saved by ROSS (``Rotor.save``): its shaft and discs as they are, its bearings replaced by
    wavetol's at the same nodes (``shaft`` empty, ``bearing_stations`` those nodes)."""

    @property
    def nodes(self) -> int:
        return len(self.shaft) + 1

    def as_document(self) -> dict:
        if self.ross_file is not None:
            return {"ross_file": self.ross_file}
        return {"bearing_stations": list(self.bearing_stations), "density_kg_m3": self.density_kg_m3,
                "shaft": [vars(s).copy() for s in self.shaft], "disc": [vars(d).copy() for d in self.discs]}


def _table(value, field_name: str, cls, required: tuple[str, ...]):
    """``value`` as a table of ``cls``'s keys, each known, the ``required`` ones there."""
    names = [f.name for f in fields(cls)]
    if not isinstance(value, dict):
        raise InvalidInputError(field_name, value, f"must be a table of {', '.join(names)}")
    allowed = set(names)
    for key in value:
        if key not in allowed:
            raise InvalidInputError(f"{field_name}.{key}", value[key], f"unknown key; allowed: {', '.join(sorted(allowed))}")
    for key in required:
        if key not in value:
            raise InvalidInputError(field_name, value, f"needs {key}")
    return value


def rotor_from_document(body: dict, bearing_count: int | None = None) -> RotorModel:
    """The ``[rotor]`` table, checked key by key (one-line errors naming ``rotor.<key>``); the number of
    bearing stations against ``bearing_count`` when given (else by :func:`check_stations` once the system is
    known)."""
    if not isinstance(body, dict):
        raise InvalidInputError("rotor", body, "must be a table ([rotor])")
    if "ross_file" in body:
        return _ross_file_rotor(body, bearing_count)
    allowed = {"shaft", "disc", "bearing_stations", "density_kg_m3", "ross_file"}
    for key in body:
        if key not in allowed:
            raise InvalidInputError(f"rotor.{key}", body[key], f"unknown key; allowed: {', '.join(sorted(allowed))}")
    raw = body.get("shaft")
    if not isinstance(raw, list) or not raw:
        raise InvalidInputError("rotor.shaft", raw, "must be a non-empty list of [[rotor.shaft]] elements "
                                "(length_mm, outer_diameter_mm, inner_diameter_mm)")
    if len(raw) > MAX_ELEMENTS:
        raise InvalidInputError("rotor.shaft", f"{len(raw)} elements", f"at most {MAX_ELEMENTS}")
    shaft = []
    for i, el in enumerate(raw):
        name = f"rotor.shaft[{i}]"
        el = _table(el, name, ShaftSection, ("length_mm", "outer_diameter_mm"))
        length = v.real(f"{name}.length_mm", el["length_mm"])
        outer = v.real(f"{name}.outer_diameter_mm", el["outer_diameter_mm"])
        inner = v.real(f"{name}.inner_diameter_mm", el.get("inner_diameter_mm", 0.0))
        v.in_range(f"{name}.length_mm", length, 0.1, 1e5)
        v.in_range(f"{name}.outer_diameter_mm", outer, 0.1, 1e4)
        v.in_range(f"{name}.inner_diameter_mm", inner, 0.0, outer, hi_open=True, why="below the outer diameter")
        shaft.append(ShaftSection(length, outer, inner))
    nodes = len(shaft) + 1
    stations = body.get("bearing_stations")
    if not isinstance(stations, list) or not 1 <= len(stations) <= 2:
        raise InvalidInputError("rotor.bearing_stations", stations, "must list the node of each bearing (one or two)")
    stations = tuple(v.integer("rotor.bearing_stations", s) for s in stations)
    if bearing_count is not None:
        check_stations(stations, bearing_count)
    for s in stations:
        v.in_range("rotor.bearing_stations", s, 0, nodes - 1, why=f"a node of the shaft, 0 to {nodes - 1}")
    if len(set(stations)) != len(stations):
        raise InvalidInputError("rotor.bearing_stations", list(stations), "must be distinct nodes")
    discs = []
    for i, d in enumerate(body.get("disc", []) if isinstance(body.get("disc", []), list) else [body["disc"]]):
        name = f"rotor.disc[{i}]"
        d = _table(d, name, Disc, ("station", "mass_kg"))
        station = v.integer(f"{name}.station", d["station"])
        v.in_range(f"{name}.station", station, 0, nodes - 1, why=f"a node of the shaft, 0 to {nodes - 1}")
        values = [v.real(f"{name}.{k}", d.get(k, 0.0)) for k in ("mass_kg", "polar_inertia_kg_m2",
                                                                 "transverse_inertia_kg_m2")]
        v.in_range(f"{name}.mass_kg", values[0], 0.0, 1e5, lo_open=True)
        for k, x in zip(("polar_inertia_kg_m2", "transverse_inertia_kg_m2"), values[1:]):
            v.in_range(f"{name}.{k}", x, 0.0, 1e5)
        discs.append(Disc(station, *values))
    density = v.real("rotor.density_kg_m3", body.get("density_kg_m3", 7850.0))
    v.in_range("rotor.density_kg_m3", density, 500.0, 25000.0)
    return RotorModel(tuple(shaft), stations, tuple(discs), density)


def _ross_file_rotor(body: dict, bearing_count: int | None) -> RotorModel:
    """``[rotor] ross_file = "rotor.toml"``: a rotor ROSS saved; the path is kept absolute (a spec is verified
    from anywhere). Its bearings' nodes are read when the rotor is built."""
    from pathlib import Path

    extra = set(body) - {"ross_file"}
    if extra:
        key = sorted(extra)[0]
        raise InvalidInputError(f"rotor.{key}", body[key], "is not allowed beside rotor.ross_file (the file holds "
                                "the shaft, discs and bearing nodes)")
    path = body["ross_file"]
    if not isinstance(path, str) or not Path(path).is_file():
        raise InvalidInputError("rotor.ross_file", path, "must name a rotor file saved by ROSS (Rotor.save)")
    return RotorModel((), (), (), 7850.0, f"ROSS rotor file {Path(path).name}", str(Path(path).resolve()))


def check_stations(stations, bearing_count: int) -> None:
    """A rotor has one bearing station per bearing of the arrangement."""
    if len(stations) != bearing_count:
        raise InvalidInputError("rotor.bearing_stations", list(stations),
                                f"must list the node of each of the {bearing_count} bearing(s) of the arrangement "
                                f"(bearing.arrangement)")


def own_shaft(system: System) -> RotorModel:
    """The configuration's own shaft as a short, stiff steel cylinder of its mass: length 2 D, four elements, a
    bearing at each end (a single bearing: at node 0)."""
    rho = 7850.0
    d = (2.0 * system.operation.shaft_mass / (math.pi * rho)) ** (1.0 / 3.0)
    shaft = tuple(ShaftSection(2.0 * d / 4 * 1e3, d * 1e3) for _ in range(4))
    stations = (0, 4) if system.bearing.bearing_count == 2 else (0,)
    return RotorModel(shaft, stations, (), rho, "the configuration's shaft as a short stiff cylinder of its mass")


@dataclass(frozen=True)
class BearingCoefficients:
    """One bearing's linear coefficients as wavetol's model gives them: stiffness [N/m] and damping [N s/m] in
    x, y, z (the static equilibrium's, shared alike by the bearings of a pair)."""

    k: tuple[float, float, float]
    c: tuple[float, float, float]


def bearing_coefficients(system: System) -> BearingCoefficients:
    asm = Assembly.build(system)
    eq = static_equilibrium(asm)
    n = system.bearing.bearing_count
    return BearingCoefficients(tuple(float(eq.stiffness[i, i]) / n for i in range(3)),
                               tuple(float(eq.damping[i, i]) / n for i in range(3)))


def ross_rotor(system: System, model: RotorModel, coefficients: BearingCoefficients | None = None):
    """The ROSS ``Rotor`` of ``model`` on the configuration's bearings (their ``coefficients``, default from
    :func:`bearing_coefficients`)."""
    rs = ross()
    co = coefficients or bearing_coefficients(system)

    def bearings(stations):
        check_stations(stations, system.bearing.bearing_count)
        return [rs.BearingElement(n=s, kxx=co.k[0], kyy=co.k[1], kzz=co.k[2], cxx=co.c[0], cyy=co.c[1],
                                  czz=co.c[2]) for s in stations]

    if model.ross_file is not None:
        try:
            saved = rs.Rotor.load(model.ross_file)
        except Exception as exc:  # (whatever ROSS's reader raises on a file it cannot read)
            raise InvalidInputError("rotor.ross_file", model.ross_file, f"is not a rotor ROSS can load ({exc})") from None
        stations = tuple(int(b.n) for b in saved.bearing_elements)
        return rs.Rotor(saved.shaft_elements, disk_elements=saved.disk_elements, bearing_elements=bearings(stations))
    mat = system.material
    steel = rs.Material(name="wavetol_rotor", rho=model.density_kg_m3, E=mat.young_modulus, Poisson=mat.poisson_ratio)
    shaft = [rs.ShaftElement(s.length_mm * 1e-3, idl=s.inner_diameter_mm * 1e-3, odl=s.outer_diameter_mm * 1e-3,
                             material=steel, shear_effects=True, rotary_inertia=True, gyroscopic=True)
             for s in model.shaft]
    discs = [rs.DiskElement(n=d.station, m=d.mass_kg, Id=d.transverse_inertia_kg_m2, Ip=d.polar_inertia_kg_m2)
             for d in model.discs]
    return rs.Rotor(shaft, disk_elements=discs, bearing_elements=bearings(model.bearing_stations))


@dataclass(frozen=True)
class RotorMode:
    """One mode over the speeds: its natural frequency |lambda| / 2 pi at each [Hz] (undamped, as the 3-DOF shaft's
    own bands), whirl and kind (at the first speed)."""

    frequency_hz: tuple[float, ...]
    whirl: str
    kind: str

    @property
    def direction(self) -> str:
        """The bearing direction that couples to it: ``axial`` for an axial mode, else ``radial``."""
        return "axial" if self.kind == "axial" else "radial"

    def at(self, speed_rpm: float, speeds_rpm) -> float:
        return float(np.interp(speed_rpm, speeds_rpm, self.frequency_hz))


@dataclass(frozen=True)
class RotorModes:
    """The rotor's modes over the speeds (``wavetol rotor``; JSON: :meth:`to_document`)."""

    speeds_rpm: tuple[float, ...]
    modes: tuple[RotorMode, ...]
    source: str
    mass_kg: float
    bearing: BearingCoefficients = field(repr=False)

    def to_document(self) -> dict:
        return {"speeds_rpm": list(self.speeds_rpm), "source": self.source, "mass_kg": self.mass_kg,
                "bearing_stiffness_n_m": dict(zip("xyz", self.bearing.k)),
                "bearing_damping_n_s_m": dict(zip("xyz", self.bearing.c)),
                "modes": [{"frequency_hz": list(m.frequency_hz), "whirl": m.whirl, "kind": m.kind} for m in self.modes]}

    def table(self) -> str:
        short = {"cylindrical": "cylindr.", "torsional": "torsion"}
        label = [f"{i + 1} {short.get(m.kind, m.kind)}" + {"forward": " fw", "backward": " bw"}.get(m.whirl, "")
                 for i, m in enumerate(self.modes)]
        head = f"{'speed_rpm':>10} " + " ".join(f"{x:>14}" for x in label)
        rows = [f"{s:>10.0f} " + " ".join(f"{m.frequency_hz[j]:>14.2f}" for m in self.modes)
                for j, s in enumerate(self.speeds_rpm)]
        return "\n".join([f"rotor: {self.source}; {self.mass_kg:.3g} kg; modes [Hz] by speed", head, *rows])


def _classify(vec: np.ndarray, stations: tuple[int, ...], dof: int) -> tuple[str, str]:
    """(kind, whirl) of one eigenvector (displacement part, ``dof`` per node: x, y, z, rotations)."""
    nodes = vec.reshape(-1, dof)
    lat = np.sqrt(np.abs(nodes[:, 0]) ** 2 + np.abs(nodes[:, 1]) ** 2)
    axial, torsion = np.abs(nodes[:, 2]).max(), np.abs(nodes[:, 5]).max() if dof > 5 else 0.0
    scale = max(lat.max(), 1e-300)
    if axial > scale:
        return "axial", "none"
    if torsion > 0 and lat.max() < 1e-6 * torsion:
        return "torsional", "none"
    i = int(np.argmax(lat))
    x, y = nodes[i, 0], nodes[i, 1]
    whirl = "forward" if np.imag(np.conj(x) * y) < 0 else "backward"
    if len(stations) < 2:
        return "lateral", whirl
    a, b = sorted(stations)
    ref = np.conj(x) / abs(x) if abs(x) > 0 else 1.0
    u = np.real(nodes[:, 0] * ref)  # the x displacements, in the phase of the largest
    line = np.interp(np.arange(len(u)), [a, b], [u[a], u[b]])
    if np.abs(u - line)[a:b + 1].max() > BENDING_SHARE * np.abs(u).max():
        return "bending", whirl
    return ("cylindrical" if u[a] * u[b] > 0 else "conical"), whirl


def rotor_modes(system: System, model: RotorModel | None = None, speeds_rpm=None, modes: int = MODES) -> RotorModes:
    """The rotor's lowest ``modes`` modes at each speed (default: the configuration's speed), see the module
    docstring. Modes are followed over the speeds by their order in frequency."""
    model = model or own_shaft(system)
    coefficients = bearing_coefficients(system)
    rotor = ross_rotor(system, model, coefficients)
    from scipy.linalg import eig

    speeds = [system.operation.speed / RPM] if speeds_rpm is None else [float(s) for s in speeds_rpm]
    freqs, kinds = [], None
    dof = int(rotor.number_dof)
    for s in speeds:
        w, vecs = eig(rotor.A(speed=s * RPM))
        # the undamped natural frequency |lambda| (what the 3-DOF shaft's bands are), one of each conjugate pair
        keep = (np.imag(w) > 0) & (np.abs(w) / (2 * math.pi) > MIN_FREQUENCY_HZ)
        w, vecs = w[keep], vecs[:, keep]
        order = np.argsort(np.abs(w))[:modes]
        freqs.append(np.abs(w[order]) / (2 * math.pi))
        if kinds is None:
            stations = tuple(int(b.n) for b in rotor.bearing_elements)
            kinds = [_classify(vecs[:rotor.ndof, j], stations, dof) for j in order]
    n = min(len(f) for f in freqs)
    table = np.array([f[:n] for f in freqs])
    out = tuple(RotorMode(tuple(float(x) for x in table[:, i]), kinds[i][1], kinds[i][0]) for i in range(n))
    return RotorModes(tuple(speeds), out, model.source, float(rotor.m), coefficients)


def crossings(modes: RotorModes, bpfo_per_rpm: float, lines: int) -> list[dict]:
    """Every crossing of a ball-pass line l Z f_c (l = 1..lines) with a mode over the speeds: the speed (linear
    between grid speeds) and the mode's frequency there."""
    s = np.array(modes.speeds_rpm)
    out = []
    for i, m in enumerate(modes.modes):
        if m.kind == "torsional":
            continue
        f = np.array(m.frequency_hz)
        for l in range(1, lines + 1):
            gap = l * bpfo_per_rpm * s - f
            for j in range(len(s) - 1):
                if gap[j] == 0.0 or gap[j] * gap[j + 1] < 0.0:
                    t = 0.0 if gap[j] == 0.0 else gap[j] / (gap[j] - gap[j + 1])
                    speed = float(s[j] + t * (s[j + 1] - s[j]))
                    out.append({"mode": i + 1, "kind": m.kind, "whirl": m.whirl, "line": l, "speed_rpm": speed,
                                "frequency_hz": float(f[j] + t * (f[j + 1] - f[j])), "direction": m.direction})
            if len(s) == 1 and abs(gap[0]) <= 1e-9 * f[0]:
                out.append({"mode": i + 1, "kind": m.kind, "whirl": m.whirl, "line": l, "speed_rpm": float(s[0]),
                            "frequency_hz": float(f[0]), "direction": m.direction})
    return out


BAND_SPEED_POINTS = 201
"""Speeds of the range at which the rotor's modes are computed for its bands (ROSS's state matrix at each:
about 5 ms)."""


def mode_bands(f_hz, speeds_rpm, bpfo_per_rpm, lines: int, margin: float, name: str, direction: str,
               **extra) -> list[dict]:
    """The coupled bands of one mode followed over speed (frequencies ``f_hz`` at ``speeds_rpm``): for every
    ball-pass line l = 1 .. ``lines`` that comes within ``margin`` of it somewhere, a band from the lowest to the
    highest of f (1 -/+ margin) over those speeds, named with the speed where the line meets it (its crossing,
    or the closest approach). ``bpfo_per_rpm`` [Hz/rpm]: one number, or one per speed (a cage at speed)."""
    f, speeds = np.asarray(f_hz, dtype=float), np.asarray(speeds_rpm, dtype=float)
    out = []
    for l in range(1, lines + 1):
        line = l * bpfo_per_rpm * speeds
        near = np.abs(line - f) <= margin * f
        if not near.any():
            continue
        j = int(np.argmin(np.abs(line - f)))
        out.append({"source": f"{name} met by l = {l} at {speeds[j]:.0f} rpm", "frequency_hz": float(f[j]),
                    "margin": margin, "low_hz": float((f[near] * (1 - margin)).min()),
                    "high_hz": float((f[near] * (1 + margin)).max()), "directions": (direction,),
                    "crossing_speed_rpm": float(speeds[j]), **extra})
    return out


def rotor_bands(system: System, settings, bpfo_per_rpm: float) -> list[dict]:
    """The coupled bands of the rotor's modes (``settings.rotor``): for every mode and ball-pass line l = 1 ..
    ``coupling.lines`` whose frequency comes within ``coupling.natural_margin`` of the mode somewhere in the speed
    range, a band from the lowest to the highest of f(s) (1 -/+ margin) over those speeds s, named with the mode
    and the speed where the line meets it (its Campbell crossing, or the closest approach)."""
    lo, hi = settings.limits.speed_range_rpm
    margin = settings.coupling.natural_margin
    speeds = np.linspace(lo, hi, BAND_SPEED_POINTS) if hi > lo else np.array([lo])
    modes = rotor_modes(system, settings.rotor, speeds)
    out = []
    for i, m in enumerate(modes.modes):
        if m.kind == "torsional":
            continue
        out += mode_bands(m.frequency_hz, speeds, bpfo_per_rpm, settings.coupling.lines, margin,
                          f"rotor mode {i + 1} ({m.kind}, {m.whirl} whirl)", m.direction, rotor=modes.source)
    return out


__all__ = ["mode_bands", "rotor_bands", "Disc", "EXTRA", "RotorMode", "RotorModel", "RotorModes", "ShaftSection", "crossings", "own_shaft",
           "rotor_from_document", "rotor_modes", "ross", "ross_rotor"]
