"""The allocate job: configuration -> surrogate -> problem -> solve -> spec (+ plots)."""

from __future__ import annotations

from pathlib import Path

from surrogate.builtin import builtin_surrogate
from surrogate.physics.config import system_hash
from surrogate.errors import InvalidInputError
from surrogate.model import WavinessSurrogate
from surrogate.physics.system import System

from .autobuild import build_grid, surrogate_for_system
from .problem import AllocationProblem
from .settings import Settings
from .solvers import solve
from .spec import build_spec, write_spec


def resolve_surrogate(system: System, settings: Settings, path: str | Path | None = None, progress=None,
                      workers: int | None = None):
    """The surrogate for ``system``: a given file (refused if trained for another system), the built-in one, or
    one built and cached for this configuration. Returns (model, label)."""
    if path is not None:
        model = WavinessSurrogate.load(path)
        if model.system_hash_ != system_hash(system):
            raise InvalidInputError("--surrogate", str(path), "was trained for another bearing or operating point "
                                    "than the configuration; it is never used for another system")
        return model, str(path)
    builtin = builtin_surrogate()
    z = system.bearing.ball_count
    order_max = max(settings.limits.orders) if settings.limits.orders else (settings.limits.order_max or 4 * z + 2)
    lo, hi = settings.limits.speed_range_rpm
    if builtin.system_hash_ == system_hash(system) and order_max <= builtin.orders_.max() \
            and builtin.speeds_rpm_[0] <= lo and hi <= builtin.speeds_rpm_[-1]:
        return builtin, "built-in"
    grid = build_grid(order_max, (lo, hi))
    model, where = surrogate_for_system(system, grid, workers=workers, progress=progress)
    return model, f"built for this configuration ({where})"


def allocate(system: System, settings: Settings, surrogate: WavinessSurrogate, solver: str = "ipopt",
             label: str = "built-in", cross_check: bool = True) -> tuple[dict, AllocationProblem]:
    """Solve the allocation and return the spec document (raises on infeasible requirements or a failed solve)."""
    problem = AllocationProblem(system, surrogate, settings)
    result, check = solve(problem, solver, cross_check=cross_check and solver == "ipopt")
    spec = build_spec(problem, result, check, settings, surrogate_label=label)
    return spec, problem


def write_outputs(spec: dict, problem: AllocationProblem, directory: str | Path, plots: bool = True) -> list[Path]:
    from . import plots as pl

    d = Path(directory)
    files = write_spec(spec, d)
    if plots:
        nat = {k: problem.equilibrium.natural_frequency(k) for k in ("radial", "axial")}
        files += pl.plot_amplitudes(spec, d)
        files += pl.plot_campbell(spec, problem.bpfo_per_rpm, nat, d)
        files += pl.plot_budget(spec, d)
    return files
