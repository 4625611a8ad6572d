"""Simulation campaigns: many runs, written as they finish, resumable, on one machine or a dask cluster.

On-disk format (a directory)
----------------------------
``manifest.json``
    ``{"format": "wavetol-campaign", "version": 1, "config": {...TOML document...}, "config_hash": sha256,
    "grid": {"orders": [...], "amplitudes_um": [...], "speeds_rpm": [...], "race": "outer", "holdout": N,
    "seed": S}, "simulator": {...numerical options...}, "run_count": N}``. Written once; a later run of the
    same campaign must match it exactly (``config_hash`` and ``grid`` and ``simulator``), else it is refused.
``runs.csv``
    One row per finished run, in the order runs finished, header first. Columns: ``RUN_COLUMNS``: the run id
    (its position in the campaign's run list), ``split`` (``grid`` or ``holdout``), the fields of a
    ``wavetol simulate`` run (units in the names), the ball-pass lines ``l1..l3`` (amplitudes at l Z f_c),
    ``lines_json`` (all lines above threshold, JSON) and ``crc32``, the CRC-32 of the row's other fields
    joined by commas, in hex. Rows are appended and flushed to disk as each batch finishes.
``failures.csv``
    Runs that raised, with their parameters and the cause (rewritten by every invocation; failed runs are
    retried on resume).

A torn last row (the process was killed mid-write) is detected and dropped, and that run is recomputed;
any other damaged row (bad checksum, wrong field count, a run id twice, parameters that do not match its
id) stops the campaign with the file and line named.
"""

from __future__ import annotations

import csv
import io
import itertools
import json
import math
import os
import zlib
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Callable, Iterator, Sequence

import numpy as np

from .errors import FileInputError, InvalidInputError
from .executors import DaskExecutor, LocalExecutor
from .locking import hold_directory, write_atomically
from .physics.assembly import require_every_ball_loaded
from .physics.config import system_from_document, system_hash, system_to_document
from .physics.rings import rings_key, simulate_rings
from .physics.simulate import BALL_PASS_HARMONICS, Options, Run, RunResult
from .physics.system import RPM, System
from .physics.waviness import BALL_PATTERNS, Waviness

FORMAT = "wavetol-campaign"
VERSION = 1
MANIFEST = "manifest.json"
RUNS = "runs.csv"
FAILURES = "failures.csv"
LOCK = ".lock"  # (surrogate.locking.LOCK)
"""Held (flock) by the process running a campaign, with its pid inside; released by the kernel when it ends,
however it ends (kill -9 included)."""

RUN_COLUMNS = (
    ["run_id", "split", "order", "amplitude_um", "speed_rpm", "race", "radial_rms_um", "axial_rms_um",
     "radial_velocity_rms_mm_s", "axial_velocity_rms_mm_s", "radial_offset_um", "axial_offset_um"]
    + [f"l{l}_{c}_um" for l in range(1, BALL_PASS_HARMONICS + 1) for c in ("radial", "axial")]
    + ["min_ball_load_n", "contact_lost", "method", "converged", "lines_json", "crc32"]
)
FAILURE_COLUMNS = ["run_id", "order", "amplitude_um", "speed_rpm", "race", "error"]


@dataclass(frozen=True)
class Grid:
    """The runs of a campaign: the product orders x amplitudes x speeds, plus ``holdout`` random runs.

    Attributes
    ----------
    orders : tuple of int
    amplitudes : tuple of float
        [m]
    speeds : tuple of float
        [rad/s]
    race : {"outer", "inner", "ball"}
    holdout : int
        Extra runs at random orders (from ``orders``), log-uniform amplitudes and uniform speeds inside the grid's
        ranges, for validating a surrogate away from the grid nodes.
    seed : int
        Seed of the hold-out draw.
    ball_pattern : {"in_phase", "forward", "backward"}
        Balls only (and then needed): the phase pattern every run's balls carry (see
        :class:`~surrogate.physics.waviness.Waviness`); a ball surrogate models one pattern.
    """

    orders: tuple[int, ...]
    amplitudes: tuple[float, ...]
    speeds: tuple[float, ...]
    race: str = "outer"
    holdout: int = 0
    seed: int = 0
    ball_pattern: str | None = None

    def __post_init__(self):
        for name in ("orders", "amplitudes", "speeds"):
            vals = tuple(getattr(self, name))
            if not vals:
                raise InvalidInputError(f"grid.{name}", [], "must hold at least one value")
            object.__setattr__(self, name, vals)
        if any(a <= 0 for a in self.amplitudes):
            raise InvalidInputError("amplitudes_um", [a * 1e6 for a in self.amplitudes], "every value must be > 0")
        if self.race != "ball" and self.ball_pattern is not None:
            raise InvalidInputError("ball_pattern", self.ball_pattern, "belongs to a ball campaign (race 'ball')")
        if self.race == "ball" and self.ball_pattern not in BALL_PATTERNS:
            raise InvalidInputError("ball_pattern", self.ball_pattern, f"must be one of {', '.join(BALL_PATTERNS)}")
        if isinstance(self.holdout, bool) or not isinstance(self.holdout, int) or self.holdout < 0:
            raise InvalidInputError("holdout", self.holdout, "must be an integer >= 0")
        if isinstance(self.seed, bool) or not isinstance(self.seed, int) or not 0 <= self.seed < 2 ** 63:
            raise InvalidInputError("seed", self.seed, "must be an integer from 0 to 2^63 - 1")
        n = len(self.orders) * len(self.amplitudes) * len(self.speeds) + self.holdout
        if n > MAX_CAMPAIGN_RUNS:
            raise InvalidInputError("grid", f"{n} runs", f"exceeds the budget of {MAX_CAMPAIGN_RUNS} runs per campaign "
                                                         "(days on one machine); split it into several campaigns")

    def runs(self) -> list[tuple[str, Run]]:
        """(split, run) for every run id 0 .. N-1: grid runs first (orders, then amplitudes, then speeds)."""
        out = [("grid", Run(self._waviness(k, a), s))
               for k, a, s in itertools.product(self.orders, self.amplitudes, self.speeds)]
        if self.holdout:
            rng = np.random.default_rng(self.seed)
            lo, hi = math.log(min(self.amplitudes)), math.log(max(self.amplitudes))
            for _ in range(self.holdout):
                k = int(rng.choice(self.orders))
                a = float(math.exp(rng.uniform(lo, hi)))
                s = float(rng.uniform(min(self.speeds), max(self.speeds)))
                out.append(("holdout", Run(self._waviness(k, _round_sig(a)), _round_sig(s))))
        return out

    def _waviness(self, order: int, amplitude: float) -> Waviness:
        return Waviness.single(order, amplitude, self.race, ball_pattern=self.ball_pattern)

    def as_dict(self) -> dict:
        out = {"orders": list(self.orders), "amplitudes_um": [_round_sig(a * 1e6) for a in self.amplitudes],
               "speeds_rpm": [_round_sig(s / RPM) for s in self.speeds], "race": self.race,
               "holdout": self.holdout, "seed": self.seed}
        if self.ball_pattern is not None:  # (race grids keep the layout they always had)
            out["ball_pattern"] = self.ball_pattern
        return out

    @classmethod
    def from_dict(cls, d: dict) -> "Grid":
        return cls(tuple(d["orders"]), tuple(a * 1e-6 for a in d["amplitudes_um"]),
                   tuple(s * RPM for s in d["speeds_rpm"]), d["race"], d["holdout"], d["seed"],
                   d.get("ball_pattern"))


MAX_CAMPAIGN_RUNS = 1_000_000
"""Run budget of one campaign (about 3 hours at 100 runs/s on 2 cores; the built-in surrogate took 21,000)."""


def _round_sig(x: float) -> float:
    return float(f"{x:.12g}")


@dataclass
class CampaignReport:
    """What one invocation did."""

    directory: Path
    total: int
    already_done: int
    computed: int
    failures: list[dict] = field(default_factory=list)
    dropped_torn_row: bool = False

    @property
    def done(self) -> int:
        return self.already_done + self.computed


# --------------------------------------------------------------------------------------------------- rows

def _crc(fields: Sequence[str]) -> str:
    return f"{zlib.crc32(','.join(fields).encode()):08x}"


def _fmt(x) -> str:
    if isinstance(x, bool):
        return "true" if x else "false"
    if isinstance(x, float):
        return repr(x)
    return str(x)


def result_row(run_id: int, split: str, res: RunResult) -> list[str]:
    """The CSV fields of one finished run, checksum last."""
    d = res.as_dict()
    vals = [run_id, split, d["order"], d["amplitude_um"], d["speed_rpm"], d["race"], d["radial_rms_um"],
            d["axial_rms_um"], d["radial_velocity_rms_mm_s"], d["axial_velocity_rms_mm_s"], d["radial_offset_um"],
            d["axial_offset_um"]]
    for ln in d["ball_pass_lines"]:
        vals += [ln["radial_um"], ln["axial_um"]]
    vals += [d["min_ball_load_n"], d["contact_lost"], d["method"], d["converged"],
             json.dumps(d["lines"], separators=(",", ":"))]
    fields = [_fmt(v) for v in vals]
    return fields + [_crc(fields)]


def _csv_line(fields: Sequence[str]) -> str:
    buf = io.StringIO()
    csv.writer(buf, lineterminator="\n").writerow(fields)
    return buf.getvalue()


def read_rows(path: Path, expected: dict[int, tuple[str, Run]] | None = None, repair_torn: bool = False):
    """Parse and check ``runs.csv``.

    Returns
    -------
    rows : dict run_id -> dict of typed values
    torn : bool
        True when the last row was torn (no newline at the end); with ``repair_torn`` the file is cut back to
        its last complete row.

    Raises
    ------
    InvalidInputError
        A damaged row, naming the file and line.
    """
    raw = path.read_bytes()
    torn = bool(raw) and not raw.endswith(b"\n")
    if torn:
        cut = raw.rfind(b"\n") + 1
        if repair_torn:
            with open(path, "r+b") as fh:
                fh.truncate(cut)
        raw = raw[:cut]
    text = raw.decode("utf-8", errors="replace")
    reader = csv.reader(io.StringIO(text))
    rows: dict[int, dict] = {}
    for lineno, fields in enumerate(reader, start=1):
        if lineno == 1:
            if fields != RUN_COLUMNS:
                raise FileInputError(path, f"the header must be the {len(RUN_COLUMNS)} columns "
                                           f"{','.join(RUN_COLUMNS[:3])},...; this is not a wavetol runs table", 1)
            continue
        def bad(what, line=lineno):
            return FileInputError(path, what, line)

        if len(fields) != len(RUN_COLUMNS):
            raise bad(f"holds {len(fields)} fields, a row has {len(RUN_COLUMNS)}: the file is corrupt")
        if _crc(fields[:-1]) != fields[-1]:
            raise bad(f"crc32 {fields[-1]}: checksum mismatch, the row is corrupt")
        row = _parse(dict(zip(RUN_COLUMNS, fields)), bad)
        rid = row["run_id"]
        if rid in rows:
            raise bad(f"run_id {rid} appears twice: the file is corrupt")
        if expected is not None:
            if rid not in expected:
                raise bad(f"run_id {rid} is not a run of this campaign (0..{len(expected) - 1})")
            split, run = expected[rid]
            w = run.waviness
            if (row["order"] != w.orders[0] or not math.isclose(row["amplitude_um"], w.amplitudes[0] * 1e6, rel_tol=1e-9)
                    or not math.isclose(row["speed_rpm"], run.speed / RPM, rel_tol=1e-9) or row["race"] != w.race
                    or row["split"] != split):
                raise bad(f"run_id {rid}: parameters differ from the campaign's run")
        rows[rid] = row
    return rows, torn


def _parse(d: dict, bad) -> dict:
    out = {}
    try:
        for k, v in d.items():
            if k in ("run_id", "order"):
                out[k] = int(v)
            elif k in ("split", "race", "method", "crc32"):
                out[k] = v
            elif k in ("contact_lost", "converged"):
                if v not in ("true", "false"):
                    raise ValueError(v)
                out[k] = v == "true"
            elif k == "lines_json":
                out[k] = json.loads(v)
            else:
                out[k] = float(v)
    except ValueError as exc:
        raise bad(f"run_id {d.get('run_id')!r} has an unreadable field ({exc})") from None
    return out


# --------------------------------------------------------------------------------------------------- work

def simulate_task(system: System, options: Options, items: list[tuple[int, str, Run]]):
    """Simulate a batch of runs; on an error, redo them one by one so that one bad run fails alone.

    Several wavy rings are simulated ring by ring and bounded over their orientations
    (:func:`surrogate.physics.rings.simulate_rings`).

    Returns (rows, failures): CSV field lists, and dicts naming the failed runs and their causes.
    """
    try:
        sim = simulate_rings(system, [r for _, _, r in items], options)
        return [result_row(i, sp, res) for (i, sp, _), res in zip(items, sim.results)], []
    except Exception:  # isolate: the batch call failed as a whole
        if len(items) == 1:
            i, sp, run = items[0]
            try:
                sim = simulate_rings(system, [run], options)
            except Exception as exc:  # noqa: BLE001 - reported with its parameters, the campaign goes on
                return [], [_failure(i, run, exc)]
            return [result_row(i, sp, sim.results[0])], []
        rows, fails = [], []
        for item in items:
            r, f = simulate_task(system, options, [item])
            rows += r
            fails += f
        return rows, fails


def _failure(run_id: int, run: Run, exc: Exception) -> dict:
    w = run.waviness
    return {"run_id": run_id, "order": w.orders[0], "amplitude_um": _round_sig(w.amplitudes[0] * 1e6),
            "speed_rpm": _round_sig(run.speed / RPM), "race": w.race,
            "error": f"{type(exc).__name__}: {exc}".replace("\n", " ")}


def _chunks(items: list, size: int) -> Iterator[list]:
    for i in range(0, len(items), size):
        yield items[i:i + size]


# --------------------------------------------------------------------------------------------------- job

def campaign_options(system: System, grid: Grid, options: Options | None = None) -> Options:
    """Simulator options with the RK4 steps per period fixed from the whole grid (see Options)."""
    from dataclasses import replace

    from .physics.assembly import Assembly, static_equilibrium
    from .physics.dynamics import Batch, steps_per_period

    options = options or Options()
    if options.steps_per_period is not None:
        return options
    asm = Assembly.build(system)
    eq = static_equilibrium(asm)
    probe = Batch.from_runs([(grid._waviness(k, max(grid.amplitudes)), s) for s in grid.speeds
                             for k in sorted({min(grid.orders), max(grid.orders)})], asm.ball_count)
    return replace(options, steps_per_period=steps_per_period(asm, eq, probe, options.points_per_cycle))


def manifest_for(system: System, grid: Grid, options: Options) -> dict:
    return {"format": FORMAT, "version": VERSION, "config": system_to_document(system),
            "config_hash": system_hash(system), "grid": grid.as_dict(),
            "simulator": {**asdict(options), **rings_key(system)},
            "run_count": len(grid.runs())}


def load_manifest(directory: str | Path) -> dict:
    path = Path(directory) / MANIFEST
    try:
        doc = json.loads(path.read_text())
    except FileNotFoundError:
        raise InvalidInputError("campaign", str(directory), f"has no {MANIFEST}: not a wavetol campaign") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise FileInputError(path, f"cannot be read ({type(exc).__name__}: {exc})") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT or doc.get("version") != VERSION:
        raise FileInputError(path, f"must be a {FORMAT} manifest (a JSON object) of version {VERSION}")
    return doc


def _acquire_lock(directory: Path):
    """The campaign's lock on ``directory`` (:func:`surrogate.locking.hold_directory`)."""
    return hold_directory(directory, "campaign")


def _data_rows(path: Path) -> int:
    """Complete data rows in a runs table (lines after the header)."""
    if not path.exists():
        return 0
    raw = path.read_bytes()
    return max(raw.count(b"\n") - 1, 0)


def _disk_error(exc: OSError, path: Path, report: "CampaignReport | None" = None) -> Exception:
    """An OSError while writing a campaign as one named error: bad input (exit 2) for a directory that cannot be
    written, a failure (exit 1) that says how to resume for a full disk."""
    import errno

    from .errors import WavetolError

    if exc.errno in (errno.ENOSPC, errno.EDQUOT):
        done = f" after {report.done} of {report.total} runs" if report else ""
        return WavetolError(f"{path}: no space left on the device{done}; every finished run is kept: free space and "
                            "run the same command again to resume")
    return InvalidInputError("directory", str(path.parent if path.suffix else path),
                             f"cannot be written ({exc.strerror}): choose a writable --out")


def run_campaign(system: System, grid: Grid, directory: str | Path, workers: int | None = None,
                 executor: str = "local", scheduler: str | None = None, options: Options | None = None,
                 batch_size: int = 256, progress: Callable[[int, int], None] | None = None,
                 dask_processes: bool = True, command: str | None = None) -> CampaignReport:
    """Run (or resume) a campaign into ``directory``.

    Parameters
    ----------
    workers : int, optional
        Processes (local) or LocalCluster workers (dask); default all cores.
    executor : {"local", "dask"}
    scheduler : str, optional
        Address of a running dask scheduler (dask only).
    batch_size : int
        Most runs per task (default 256, the simulator's chunk); each task is one vectorised simulator call, and
        every worker gets at least two tasks.
    progress : callable(done, total), optional
        Called with the runs done after each finished task (first with the runs found on disk).
    command : str, optional
        The command line that made the campaign, recorded in the manifest (not compared on resume).

    Raises
    ------
    InvalidInputError
        Bad arguments, a directory that holds another campaign, or a damaged results file.
    """
    require_every_ball_loaded(system, "a campaign")
    options = campaign_options(system, grid, options)
    if executor not in ("local", "dask"):
        raise InvalidInputError("executor", executor, "must be 'local' or 'dask'")
    if scheduler and executor != "dask":
        raise InvalidInputError("scheduler", scheduler, "goes with executor = 'dask'")
    workers = os.cpu_count() or 1 if workers is None else workers
    if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
        raise InvalidInputError("workers", workers, "must be an integer >= 1")
    if not str(directory).strip():
        raise InvalidInputError("directory", str(directory), "must name a directory (an empty name would be the "
                                                             "current one)")
    directory = Path(directory)
    manifest = manifest_for(system, grid, options)
    runs = grid.runs()
    expected = {i: sr for i, sr in enumerate(runs)}
    try:
        directory.mkdir(parents=True, exist_ok=True)
        lock = _acquire_lock(directory)
    except OSError as exc:
        raise InvalidInputError("directory", str(directory), f"cannot be created or written ({exc.strerror})") from None
    try:
        return _run_locked(system, grid, directory, manifest, runs, expected, workers, executor, scheduler,
                           options, batch_size, progress, dask_processes, command)
    finally:
        if lock is not None:
            lock.close()


def _run_locked(system, grid, directory, manifest, runs, expected, workers, executor, scheduler, options,
                batch_size, progress, dask_processes, command) -> CampaignReport:
    mpath, rpath = directory / MANIFEST, directory / RUNS
    if command:
        manifest["command"] = command
    try:
        if mpath.exists() and not _manifest_damaged(mpath):
            old = load_manifest(directory)
            for key, what in (("config_hash", "configuration"), ("grid", "run grid"),
                              ("simulator", "simulator settings")):
                if old.get(key) != manifest[key]:
                    raise InvalidInputError("directory", str(directory),
                                            f"holds a campaign with another {what}; resume it with the same command "
                                            "or choose a new --out directory")
        elif mpath.exists() and (on_disk := _data_rows(rpath)):  # damaged, with runs that it alone vouched for
            raise FileInputError(mpath, f"is empty or damaged and {on_disk} runs are on disk whose "
                                        "configuration it held; restore it from a copy, or keep the runs aside and "
                                        f"start again: mv {directory} {directory}.damaged && "
                                        f"{command or 'wavetol campaign ...'}")
        else:
            if rpath.exists() and not mpath.exists() and not _torn_header(rpath):
                raise InvalidInputError("directory", str(directory), f"has a {RUNS} without a {MANIFEST}; choose a "
                                                                     "new directory")
            write_atomically(mpath, json.dumps(manifest, indent=2) + "\n")  # new, or damaged with nothing lost
        if rpath.exists() and _torn_header(rpath):
            rpath.unlink()  # an empty or torn header and no run: nothing to lose, written again below
        torn = False
        if rpath.exists():
            rows, torn = read_rows(rpath, expected, repair_torn=True)
        else:
            rows = {}
            write_atomically(rpath, _csv_line(RUN_COLUMNS))
    except OSError as exc:
        raise _disk_error(exc, mpath) from None
    todo = [(i, sp, r) for i, (sp, r) in enumerate(runs) if i not in rows]
    report = CampaignReport(directory, len(runs), len(rows), 0, dropped_torn_row=torn)
    if progress:
        progress(report.done, report.total)
    if todo:
        ex = LocalExecutor(workers) if executor == "local" else DaskExecutor(workers, scheduler, dask_processes)
        # large tasks: a batch's cost is mostly per RK4 step, not per run (32 runs 37 ms/run, 256 runs 7.6 ms/run
        # here), so each worker takes at least two tasks (progress, balance) of up to batch_size runs
        size = max(1, min(batch_size, math.ceil(len(todo) / (2 * workers))))
        try:
            with open(rpath, "a") as fh:
                for new_rows, fails in ex.run(simulate_task, [(system, options, c) for c in _chunks(todo, size)]):
                    fh.write("".join(_csv_line(r) for r in new_rows))
                    fh.flush()
                    os.fsync(fh.fileno())
                    report.computed += len(new_rows)
                    report.failures += fails
                    if progress:
                        progress(report.done, report.total)
        except OSError as exc:  # a full disk mid-campaign: the rows written stay, a torn one is cut on resume
            raise _disk_error(exc, rpath, report) from None
        finally:
            ex.close()
    try:
        _write_failures(directory / FAILURES, report.failures)
    except OSError as exc:
        raise _disk_error(exc, directory / FAILURES, report) from None
    return report


def _torn_header(path: Path) -> bool:
    """True when a runs table is empty or holds only part of its header (a crash while it was created)."""
    raw = path.read_bytes()
    return b"\n" not in raw and _csv_line(RUN_COLUMNS).encode().startswith(raw)


def _manifest_damaged(path: Path) -> bool:
    """True when the manifest is empty or not JSON at all (a torn write by an older version, a full disk); a JSON
    document that is not our manifest is foreign, not damaged, and is refused by :func:`load_manifest`."""
    try:
        json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError):
        return True
    return False


def _write_failures(path: Path, failures: list[dict]) -> None:
    if not failures:
        if path.exists():
            path.unlink()
        return
    with open(path, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=FAILURE_COLUMNS, lineterminator="\n")
        w.writeheader()
        for f in sorted(failures, key=lambda f: f["run_id"]):
            w.writerow(f)


@dataclass(frozen=True)
class CampaignData:
    """A finished (or partial) campaign read back: its system, grid and rows by run id."""

    system: System
    grid: Grid
    rows: dict
    manifest: dict

    @property
    def complete(self) -> bool:
        return len(self.rows) == self.manifest["run_count"]


def load_campaign(directory: str | Path) -> CampaignData:
    """Read a campaign directory, checking every row (see :func:`read_rows`)."""
    directory = Path(directory)
    manifest = load_manifest(directory)
    system = system_from_document(manifest["config"])
    if system_hash(system) != manifest["config_hash"]:
        raise InvalidInputError(str(directory / MANIFEST), "config_hash", "does not match its configuration")
    grid = Grid.from_dict(manifest["grid"])
    rpath = directory / RUNS
    if not rpath.exists():
        raise InvalidInputError("campaign", str(directory), f"has no {RUNS}")
    rows, torn = read_rows(rpath, dict(enumerate(grid.runs())))
    if torn:
        raise InvalidInputError(str(rpath), "last row", "is torn (the campaign was interrupted); "
                                "rerun the campaign command to finish it")
    return CampaignData(system, grid, rows, manifest)
