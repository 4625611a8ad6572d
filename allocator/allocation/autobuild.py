"""A surrogate for a bearing that has none: campaign and training, cached by configuration hash.

The cache lives in ``$WAVETOL_CACHE`` (default ``~/.cache/wavetol``), one directory per configuration hash
and grid: ``surrogates/<hash>-<grid>/`` holding the campaign (resumable), ``surrogate.json.gz`` and its seal
``surrogate.json.gz.sha256`` (the SHA-256 of the file and the key it was built for). A cached surrogate is used
only when its seal matches and it models the configuration asked for: a damaged or edited one is rebuilt (the
campaign is resumed and validated, then trained again), with one line saying so; the shop-floor tools, which
never build, refuse it naming the file and the command that rebuilds it. A surrogate cached before seals existed
is sealed as found when it loads and models the configuration.
"""

from __future__ import annotations

import hashlib
import json
import math
import tempfile
import warnings
from pathlib import Path

import numpy as np

from surrogate.cache import cache_root
from surrogate.campaign import Grid, run_campaign
from surrogate.errors import CacheWarning, FileInputError, InvalidInputError
from surrogate.locking import write_atomically
from surrogate.model import WavinessSurrogate
from surrogate.physics.config import system_hash
from surrogate.physics.rings import ring_systems, rings_key
from surrogate.physics.system import RPM, System
from surrogate.train import train, validation_table

GRID_LEVELS = ((4, 500.0), (6, 250.0), (9, 125.0))
"""(amplitude points, speed step [rpm]) of the automatic build, coarsest first. The first level whose hold-out
validation meets every target is used; the last is the built-in surrogate's resolution. The allocation lives at
small amplitudes where the FRF-normalised response is nearly flat in amplitude and smooth in speed (the FRF
carries the resonances), so the coarsest level usually suffices (``benchmarks/bench_new_bearing.py`` compares its spec with the
full-resolution grid's)."""


def build_grid(order_max: int, speed_range_rpm: tuple[float, float], amplitude_points: int = GRID_LEVELS[0][0],
               speed_step_rpm: float = GRID_LEVELS[0][1], holdout: int = 200, race: str = "outer",
               ball_pattern: str | None = None) -> Grid:
    """Orders 1..order_max, amplitudes 0.01-1.0 um geometric, the speed range at least every ``speed_step_rpm``
    and at least 5 nodes (cubic splines need 4); waviness on ``race`` (the balls with their ``ball_pattern``)."""
    lo, hi = speed_range_rpm
    if hi <= lo:  # a single speed: a narrow band around it (the spline needs 4 nodes)
        lo, hi = lo * 0.97, lo * 1.03
    n = max(5, int(math.ceil((hi - lo) / speed_step_rpm)) + 1)
    amps = np.geomspace(0.01, 1.0, amplitude_points)
    return Grid(tuple(range(1, order_max + 1)), tuple(float(f"{a:.12g}") * 1e-6 for a in amps),
                tuple(float(f"{s:.12g}") * RPM for s in np.linspace(lo, hi, n)), holdout=holdout, seed=1,
                race=race, ball_pattern=ball_pattern)


def build_grids(order_max: int, speed_range_rpm: tuple[float, float], source: str = "outer") -> list[Grid]:
    """The grids of :data:`GRID_LEVELS` for these orders and speeds, coarsest first; ``source``: ``outer``,
    ``inner`` or ``ball:<pattern>`` (the surrogates a whole-bearing allocation needs)."""
    race, _, pattern = source.partition(":")
    return [build_grid(order_max, speed_range_rpm, a, step, race=race, ball_pattern=pattern or None)
            for a, step in GRID_LEVELS]


def meets_targets(validation: dict | None) -> bool:
    """True when a surrogate's stored hold-out validation meets every target on every output."""
    return bool(validation) and all(o.get("meets_targets") for o in validation.get("outputs", {}).values())


BUILD_CONFIRM_RUNS = 5000
"""A command line build above this many runs (grid and hold-out) starts only with ``--yes``: a job the user did
not see coming is not started unasked (about 15 ms a run per core on Table 1: 5,000 runs is a few minutes on
two cores; a whole bearing's part surrogates and a sweep over systems can add up to tens of thousands)."""


def surrogate_for_system(system: System, grids, workers: int | None = None, progress=None,
                         report=None, build: bool = True,
                         max_runs: int | None = None) -> tuple[WavinessSurrogate, Path]:
    """Train (or reuse from the cache) the surrogate of ``system``: on the first of ``grids`` (a Grid or a list,
    coarsest first) whose hold-out validation meets the targets (the last one whatever its validation, which its
    table then shows).

    ``progress(done, total)`` follows each campaign; ``report(message)`` receives one line when a build starts
    (runs, cache directory, that it is a one-time build), the training step, the validation table and, when a
    grid misses the targets, the refinement. ``build=False``: only what the cache holds (the shop-floor tools
    and the reports never start a build); a surrogate not in the cache is refused in one line.
    """
    grids = [grids] if isinstance(grids, Grid) else list(grids)
    say = report or (lambda message: None)
    if not build:
        return _cached(system, grids)
    for grid, finer in zip(grids, grids[1:]):
        model, out = _build_one(system, grid, workers, progress, say, max_runs)
        if meets_targets(model.validation_):
            return model, out
        say(f"the surrogate on {_grid_runs(grid)} runs misses its hold-out targets; refining the grid to "
            f"{_grid_runs(finer)} runs")
    return _build_one(system, grids[-1], workers, progress, say, max_runs)


def _grid_runs(grid: Grid) -> int:
    return len(grid.orders) * len(grid.amplitudes) * len(grid.speeds) + grid.holdout


def _cache_file(system: System, grid: Grid) -> Path:
    key = hashlib.sha256(json.dumps({"system": system_hash(system), "grid": grid.as_dict(), **rings_key(system)},
                                    sort_keys=True).encode()).hexdigest()[:16]
    return cache_root() / "surrogates" / key / "surrogate.json.gz"


def _seal_of(path: Path) -> Path:
    return path.with_name(path.name + ".sha256")


def _seal_text(path: Path) -> str:
    """The seal of a cached surrogate file: its SHA-256 and the cache key (its directory) it was built for."""
    return f"{hashlib.sha256(path.read_bytes()).hexdigest()} {path.parent.name}\n"


def _seal(path: Path) -> None:
    """Write the seal of ``path`` beside it, whole or not at all (a read-only cache: left unsealed)."""
    try:
        write_atomically(_seal_of(path), _seal_text(path))
    except OSError:
        pass


def _verified(system: System, path: Path) -> WavinessSurrogate:
    """The cached surrogate at ``path`` when its seal matches and it models ``system``; ValueError naming what is
    wrong otherwise. A file without a seal is not trusted either: its content cannot be told from an edited one
    (a cache written before seals is rebuilt once)."""
    seal = _seal_of(path)
    if not seal.exists():
        raise ValueError("it has no seal (written before seals, or its seal removed), so its content cannot be "
                         "verified")
    try:
        sealed = seal.read_text()
    except (OSError, UnicodeDecodeError):
        sealed = ""
    if sealed != _seal_text(path):
        raise ValueError("its content does not match its seal (damaged or edited)")
    try:
        model = WavinessSurrogate.load(path)
    except (FileInputError, InvalidInputError) as exc:
        raise ValueError(f"it is unreadable ({exc})") from None
    if model.system_hash_ != system_hash(system):
        raise ValueError("it models another configuration")
    return model


def verified_surrogate(system: System, path: Path) -> WavinessSurrogate:
    """The built surrogate a spec names at ``path`` (a cache, perhaps not today's ``WAVETOL_CACHE``), only under
    its seal and for ``system``; else refused in one line (the shop floor never rebuilds)."""
    try:
        return _verified(system, Path(path))
    except ValueError as exc:
        raise InvalidInputError("cached surrogate", str(path), f"{exc}: it is not used; run `wavetol allocate` with "
                                "the spec's configuration to rebuild it (this job never builds one)") from None


def _cached(system: System, grids) -> tuple[WavinessSurrogate, Path]:
    """The surrogate a build of ``grids`` left in the cache: the first that meets the targets, else the last."""
    found = []
    for p in (_cache_file(system, g) for g in grids):
        if p.exists():
            found.append((verified_surrogate(system, p), p))  # (refused, naming what is wrong)
    for model, path in found:
        if meets_targets(model.validation_):
            return model, path
    if found:
        return found[-1]
    raise InvalidInputError("surrogate", f"{grids[0].race} surrogate of configuration {system_hash(system)[:12]}",
                            f"is not in the cache ({cache_root() / 'surrogates'}): this job never builds one; run "
                            "`wavetol allocate` with the spec's configuration first (a one-time build), or give "
                            "the spec's surrogate file")


def _usable(system: System, out: Path, stacklevel: int) -> WavinessSurrogate | None:
    """The cached surrogate at ``out`` when it is there under its seal and models ``system``; else None, a damaged
    or foreign one removed with one warning naming why (the caller rebuilds it)."""
    if not out.exists():
        return None
    try:
        return _verified(system, out)
    except ValueError as exc:
        warnings.warn(f"the cached surrogate {out} cannot be used: {exc}; rebuilding it", CacheWarning,
                      stacklevel=stacklevel)
        out.unlink(missing_ok=True)
        _seal_of(out).unlink(missing_ok=True)
        return None


def _writable(d: Path) -> None:
    """Refuse, naming ``WAVETOL_CACHE``, a cache directory a build cannot write into."""
    try:
        d.mkdir(parents=True, exist_ok=True)
        tempfile.TemporaryFile(dir=d).close()
    except OSError as exc:
        raise InvalidInputError("WAVETOL_CACHE", str(cache_root()), f"cannot be written ({exc.strerror}), so the "
                                "surrogate this configuration needs cannot be built there: set WAVETOL_CACHE to a "
                                "writable directory") from None


def _build_one(system: System, grid: Grid, workers, progress, say,
               max_runs: int | None = None) -> tuple[WavinessSurrogate, Path]:
    out = _cache_file(system, grid)
    d = out.parent
    cached = _usable(system, out, stacklevel=4)
    if cached is not None:
        return cached, out
    if max_runs is not None and _grid_runs(grid) > max_runs:
        raise InvalidInputError("build", f"{grid.race} surrogate, {_grid_runs(grid)} simulation runs",
                                f"a build of more than {max_runs} runs (minutes to hours) starts only when asked "
                                "for: give --yes (it resumes if interrupted), or use a configuration the cache or "
                                "the built-in surrogates cover")
    _writable(d)  # the cache must take the build before any run is spent on it
    n_grid = len(grid.orders) * len(grid.amplitudes) * len(grid.speeds)
    say(f"building the surrogate for this configuration: {n_grid} simulation runs (+{grid.holdout} hold-out) "
        f"into {d}; a one-time build, reused from the cache afterwards")
    run_campaign(system, grid, d / "campaign", workers=workers, progress=progress,
                 command="wavetol allocate (automatic surrogate build)")
    say("training the surrogate on the campaign ...")
    try:
        model, validation = train(d / "campaign", out, command="wavetol allocate (automatic surrogate build)")
    except InvalidInputError as exc:
        if exc.field != "campaign":
            raise
        # the build's own campaign, not one the user named: the configuration is what to change
        raise InvalidInputError("configuration", f"{grid.race} surrogate of {system_hash(system)[:12]}",
                                f"cannot be validated: its campaign's {exc.value}: {exc.allowed} (the preload, loads "
                                "or speeds leave the simulated amplitudes where a ball loses contact; see the model's "
                                "ranges in docs/model.md section 1)") from None
    _seal(out)
    say(validation_table(validation))
    return model, out


def has_load_zone(system: System) -> bool:
    """True when some ball of ``system`` carries nothing at rest (its surrogate is the load zone's linear one)."""
    from surrogate.physics.assembly import Assembly, static_equilibrium

    return static_equilibrium(Assembly.build(system)).load_zone


def line_resolved_surrogate_for_system(system: System, orders, speed_range_rpm, shaft=None, report=None,
                                       build: bool = True, race: str = "outer"):
    """The line-resolved surrogate of ``system`` (:mod:`surrogate.linear_surrogate`): a load zone's by Hill's
    method (:mod:`surrogate.load_zone`; ``shaft`` None; the outer race's, or the inner race's turning through the
    zone with ``race = "inner"``) or a tilting shaft's by its 5-DOF frequency response
    (:mod:`surrogate.tilt_surrogate`), from the cache under its seal or built (seconds) and cached;
    ``build=False``: the cache only (refused in one line when it is not there)."""
    from surrogate.linear_surrogate import VERSION as LR_VERSION, speed_nodes

    z = system.bearing.ball_count
    orders = sorted({int(k) for k in orders})
    lines = max(3, round(max(orders) / z) + 2)
    what = ("load-zone" if shaft is None else "tilting-shaft") + ("" if race == "outer" else f" {race}-race")
    key = {"system": system_hash(system), **rings_key(system), "line_resolved": {
        "kind": what, "orders": orders, "speeds_rpm": speed_nodes(speed_range_rpm).tolist(), "lines": lines,
        "version": LR_VERSION, "shaft": None if shaft is None else shaft.as_document(),
        **({"halves": 1} if race == "outer" else {"race": race, "products": 1})}}
    digest = hashlib.sha256(json.dumps(key, sort_keys=True).encode()).hexdigest()[:16]
    out = cache_root() / "surrogates" / digest / "surrogate.json.gz"
    if not build:
        if out.exists():
            return verified_surrogate(system, out), out  # (refused, naming what is wrong)
        raise InvalidInputError("surrogate", f"{what} surrogate of configuration {system_hash(system)[:12]}",
                                f"is not in the cache ({cache_root() / 'surrogates'}): this job never builds one; "
                                "run `wavetol allocate` with the spec's configuration first")
    cached = _usable(system, out, stacklevel=3)
    if cached is not None:
        return cached, out
    _writable(out.parent)
    say = report or (lambda message: None)
    if shaft is None:
        from surrogate.load_zone import build_inner_load_zone_surrogate, build_load_zone_surrogate

        from surrogate.linear_surrogate import ring_sum

        builder = build_inner_load_zone_surrogate if race == "inner" else build_load_zone_surrogate
        model = ring_sum(system, [builder(ring, orders, speed_range_rpm, lines, report=say)
                                  for ring in ring_systems(system)])
    else:
        from surrogate.tilt_surrogate import build_tilt_surrogate

        model = build_tilt_surrogate(system, shaft, orders, speed_range_rpm, lines, report=say)
    model.save(out)
    _seal(out)
    v = model.validation_
    say(f"{what} surrogate: linear up to {v['amplitude_max_um']:.3g} um (full model within "
        f"{max(c['relative_error'] for c in v['full_model']):.2%}, speed interpolation within "
        f"{v['interpolation_relative_error']:.2%}; target {v['target_relative']:.0%})")
    return model, out
