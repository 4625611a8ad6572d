"""The allocate job: system and settings -> surrogates -> problem -> solve -> spec, as an :class:`Allocation`.

``allocate()`` with no arguments solves the built-in Table 1 case with the built-in surrogate.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

from surrogate.errors import InvalidInputError
from surrogate.physics.system import System

from .allocation.building import build_spec
from .allocation.problem import AllocationProblem
from .allocation.routes import route_spec, validate_factor
from .allocation.solvers import SOLVERS, SolveResult, cross_check_disagreement, solve
from .allocation.surrogates import problem_of, resolve_part_surrogates, resolve_surrogate
from .errors import CrossCheckWarning
from .reports import plots as figures
from .reports.text import write_spec
from .settings import Settings
from .spec import Spec


@dataclass
class Allocation:
    """A solved allocation: the spec, the problem it solved and the solver's result.

    Attributes
    ----------
    spec : Spec
    problem : AllocationProblem
    result : SolveResult
    """

    spec: Spec
    problem: AllocationProblem
    result: SolveResult

    def plot_amplitudes(self, ax=None, part: str = "outer"):
        """Allowed amplitude per order of one part (see :func:`allocator.reports.plots.plot_amplitudes`); returns the
        Axes."""
        return figures.plot_amplitudes(self.spec, ax=ax, part=part)

    def plot_campbell(self, ax=None):
        """Campbell diagram of the ball-pass lines and coupled bands; returns the Axes."""
        return figures.plot_campbell(self.spec, ax=ax)

    def plot_budget(self, ax=None):
        """Share of every requirement used, and predicted vibration against speed; returns the Axes pair."""
        return figures.plot_budget(self.spec, ax=ax)

    def plot_rig(self, ax=None):
        """The test rig's bands against their limits and its Campbell diagram (a spec with rig band limits);
        returns the Axes pair."""
        return figures.plot_rig(self.spec, ax=ax)

    def write(self, directory: str | Path, plots: bool = True, formats=None) -> list[Path]:
        """Write ``spec.json``, ``spec.csv`` and (with ``plots``) the figures (three, and one more per further part
        of a whole-bearing spec) in ``formats`` (default PNG; ``("png", "svg")`` adds vector files, see
        :func:`allocator.reports.plots.write_figures`)."""
        files = write_spec(self.spec, directory)
        if plots:
            files += figures.write_figures(self.spec, directory, formats or figures.JOB_FORMATS)
        return files


def _checked_inputs(system, settings, solver: str, process, capability_factor) -> tuple[System, Settings]:
    """The system and settings of an allocation (the built-in ones for None), every argument checked: one input
    error naming the argument otherwise."""
    if solver not in SOLVERS:
        raise InvalidInputError("solver", solver, f"must be one of {', '.join(SOLVERS)}")
    system = System() if system is None else system
    settings = Settings() if settings is None else settings
    if isinstance(system, (str, Path)):
        raise InvalidInputError("system", str(system), "must be a surrogate.System: read a configuration file "
                                "with surrogate.load_config(path)")
    if isinstance(settings, (str, Path)):
        raise InvalidInputError("settings", str(settings), "must be an allocator.Settings: read a configuration "
                                "file with allocator.load_settings(path)")
    if not isinstance(system, System):
        raise InvalidInputError("system", type(system).__name__, "must be a surrogate.System")
    if not isinstance(settings, Settings):
        raise InvalidInputError("settings", type(settings).__name__, "must be an allocator.Settings")
    if settings.cost.model == "yield" and process is None:
        raise InvalidInputError("cost.model", "yield", "needs a process route whose yield it maximises: give "
                                "process = 'auto' or a route name")
    validate_factor(capability_factor)  # with or without a route: a bad value is bad input either way
    if process is not None and solver != "ipopt":
        raise InvalidInputError("solver", solver, "must be 'ipopt' with a process route (Clarabel cross-checks "
                                "the route's yield)")
    return system, settings


def allocate(system: System | None = None, settings: Settings | None = None, *, surrogate=None,
             solver: str = "ipopt", cross_check: bool = True, progress=None,
             workers: int | None = None, report=None, process: str | None = None, catalog=None,
             capability_factor: float = 1.33, idle=None, part_surrogates=None,
             max_build_runs: int | None = None) -> Allocation:
    """Allocate order-resolved waviness tolerances.

    Parameters
    ----------
    system : System, optional
        The bearing system (default: the seed paper's Table 1).
    settings : Settings, optional
        Limits, coupling, cost and process settings (default: the built-in case).
    surrogate : None, path or WavinessSurrogate
        See :func:`resolve_surrogate`.
    solver : {"ipopt", "clarabel"}
        IPOPT on the nonlinear surrogate (cross-checked by Clarabel, see :func:`allocator.allocation.solvers.solve`) or
        Clarabel alone on the convex variant.
    cross_check : bool
        Cross-check IPOPT with Clarabel (a failed cross-check, or one beyond its tolerance, warns with
        :class:`CrossCheckWarning`).
    progress, workers, report : optional
        For a surrogate build (see :func:`resolve_surrogate`).
    process : None, "auto" or a route name
        Process-aware allocation (:mod:`allocator.allocation.routes`): every route of ``catalog`` (``auto``) or the one
        named, its capability x ``capability_factor`` as floors, the spec yield maximised, the route with the
        lowest cost per good part chosen; the spec records it in ``spec.process``. None: the cost model alone.
    catalog : path, optional
        Process catalog TOML (default: the built-in, illustrative one).
    capability_factor : float
        Margin of a spec over what its route makes (1 to 10; default 1.33).
    idle : callable, optional
        Called once, while the cross-check runs beside a finished IPOPT (see :func:`allocator.allocation.solvers.solve`),
        with the spec as IPOPT made it (its ``solver.cross_check`` still None; the returned spec has it):
        the command line draws the figures there, which do not depend on the cross-check. Never called when
        nothing runs beside (then draw from the returned spec).
    part_surrogates : dict, optional
        With ``settings.limits.parts`` beyond the outer race: the inner race's and the balls' surrogates, keyed
        ``inner``, ``ball:in_phase``, ``ball:forward``, ``ball:backward`` (a model or its file; default the
        built-in Table 1 ones), see :func:`resolve_part_surrogates` and :class:`allocator.allocation.problem.AllocationProblem`.
    max_build_runs : int, optional
        A surrogate build of more runs is refused before it starts (the command line's limit without ``--yes``,
        :data:`allocator.allocation.autobuild.BUILD_CONFIRM_RUNS`); default: no limit.

    Raises
    ------
    InvalidInputError
        Bad input, or requirements no spectrum can meet (:class:`~allocator.errors.InfeasibleError`).
    SolverError
        A failed solve: no spec is ever returned from one.
    """
    system, settings = _checked_inputs(system, settings, solver, process, capability_factor)
    others = resolve_part_surrogates(system, settings, part_surrogates, progress=progress, workers=workers,
                                     report=report, max_build_runs=max_build_runs)  # (none for the outer race alone)
    model, source = resolve_surrogate(system, settings, surrogate, progress=progress, workers=workers,
                                      report=report, max_build_runs=max_build_runs)
    problem = problem_of(system, model, settings, others)
    if process is not None:
        spec, result = route_spec(problem, settings, source, process, catalog, capability_factor, cross_check)
        return Allocation(spec, problem, result)
    uniform = {}  # the uniform equivalent depends on the problem alone: the provisional spec's is the final one's

    def provisional(r):
        spec = build_spec(problem, r, None, settings, source)
        uniform["um"] = spec.uniform_equivalent_um
        idle(spec)

    result, check = solve(problem, solver, cross_check=cross_check and solver == "ipopt",
                          idle=None if idle is None else provisional)
    disagreement = cross_check_disagreement(check)
    if disagreement is not None:
        warnings.warn(disagreement, CrossCheckWarning, stacklevel=2)
    return Allocation(build_spec(problem, result, check, settings, source, uniform_um=uniform.get("um")), problem,
                      result)
