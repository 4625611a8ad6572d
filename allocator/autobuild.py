"""A surrogate for a bearing that has none: campaign and training, cached by configuration hash.

The cache lives in ``$WAVETOL_CACHE`` (default ``~/.cache/wavetol``), one directory per configuration hash
and grid: ``surrogates/<hash>-<grid>/`` holding the campaign (resumable) and ``surrogate.json.gz``.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from pathlib import Path

import numpy as np

from surrogate.campaign import Grid, run_campaign
from surrogate.physics.config import system_hash
from surrogate.model import WavinessSurrogate
from surrogate.physics.system import RPM, System
from surrogate.train import train, validation_table


def cache_root() -> Path:
    return Path(os.environ.get("WAVETOL_CACHE", Path.home() / ".cache" / "wavetol"))


def build_grid(order_max: int, speed_range_rpm: tuple[float, float], amplitude_points: int = 9,
               speed_step_rpm: float = 125.0, holdout: int = 200) -> Grid:
    """Orders 1..order_max, amplitudes 0.01-1.0 um geometric, the speed range at least every ``speed_step_rpm``
    (the built-in surrogate's resolution) and at least 4 nodes."""
    lo, hi = speed_range_rpm
    if hi <= lo:  # a single speed: a narrow band around it (the spline needs 4 nodes)
        lo, hi = lo * 0.97, lo * 1.03
    n = max(4, int(math.ceil((hi - lo) / speed_step_rpm)) + 1)
    amps = np.geomspace(0.01, 1.0, amplitude_points)
    return Grid(tuple(range(1, order_max + 1)), tuple(float(f"{a:.12g}") * 1e-6 for a in amps),
                tuple(float(f"{s:.12g}") * RPM for s in np.linspace(lo, hi, n)), holdout=holdout, seed=1)


def surrogate_for_system(system: System, grid: Grid, workers: int | None = None, progress=None,
                         report=None) -> tuple[WavinessSurrogate, Path]:
    """Train (or reuse from the cache) the surrogate of ``system`` on ``grid``.

    ``progress(done, total)`` follows the campaign; ``report(message)`` receives one line when a build starts
    (runs, cache directory, that it is a one-time build), the training step and the validation table.
    """
    key = hashlib.sha256(json.dumps({"system": system_hash(system), "grid": grid.as_dict()},
                                    sort_keys=True).encode()).hexdigest()[:16]
    d = cache_root() / "surrogates" / key
    out = d / "surrogate.json.gz"
    if out.exists():
        return WavinessSurrogate.load(out), out
    say = report or (lambda message: None)
    n_grid = len(grid.orders) * len(grid.amplitudes) * len(grid.speeds)
    say(f"building the surrogate for this configuration: {n_grid} simulation runs (+{grid.holdout} hold-out) "
        f"into {d}; a one-time build, reused from the cache afterwards")
    run_campaign(system, grid, d / "campaign", workers=workers, progress=progress,
                 command="wavetol allocate (automatic surrogate build)")
    say("training the surrogate on the campaign ...")
    model, validation = train(d / "campaign", out, command="wavetol allocate (automatic surrogate build)")
    say(validation_table(validation))
    return model, out
