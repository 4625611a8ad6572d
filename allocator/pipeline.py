"""The allocate job: system and settings -> surrogate -> problem -> solve -> :class:`Allocation`.

``allocate()`` with no arguments solves the built-in Table 1 case with the built-in surrogate.
"""

from __future__ import annotations

import warnings
from dataclasses import dataclass
from pathlib import Path

from surrogate.builtin import builtin_surrogate
from surrogate.errors import InvalidInputError
from surrogate.model import WavinessSurrogate
from surrogate.physics.config import system_hash
from surrogate.physics.system import System

from .autobuild import build_grids, surrogate_for_system
from .problem import AllocationProblem
from .settings import Settings, part_possessive
from .solvers import SOLVERS, CrossCheckWarning, SolveResult, cross_check_disagreement, solve
from .spec import Spec, SurrogateSource, build_spec


def resolve_surrogate(system: System, settings: Settings, surrogate=None, progress=None,
                      workers: int | None = None, report=None) -> tuple[WavinessSurrogate, SurrogateSource]:
    """The surrogate for ``system`` and where it came from.

    Parameters
    ----------
    surrogate : None, path or WavinessSurrogate
        A trained model or its file (refused when trained for another system); None: the built-in one when it
        covers the system, orders and speeds, else one built and cached for this configuration.
    progress : callable(done, total), optional
        Progress of a surrogate build.
    workers : int, optional
        Worker processes of a surrogate build (default: all cores).
    report : callable(message), optional
        Told when a surrogate build starts, trains and how it validated.
    """
    if surrogate is not None:
        if isinstance(surrogate, WavinessSurrogate):
            model, path = surrogate, None
            kind = "built-in" if surrogate is builtin_surrogate() else "given"
        else:
            model, kind, path = WavinessSurrogate.load(surrogate), "file", str(surrogate)
        if model.race_ != "outer":
            raise InvalidInputError("surrogate", str(path or "model"), f"models {model.part} waviness; the "
                                    "surrogate of an allocation is the outer race's (the other parts' go to "
                                    "part_surrogates, with limits.parts)")
        if model.system_hash_ != system_hash(system):
            raise InvalidInputError("surrogate", str(path or "model"), "was trained for another bearing or "
                                    "operating point than the system; it is never used for another system")
        return model, _source(model, kind, path)
    builtin = builtin_surrogate()
    z = system.bearing.ball_count
    if builtin.system_hash_ == system_hash(system) and _covers(builtin, settings.limits, z):
        return builtin, _source(builtin, "built-in", None)
    grids = build_grids(max(settings.limits.order_list(z)), settings.limits.speed_range_rpm)
    model, where = surrogate_for_system(system, grids, workers=workers, progress=progress, report=report)
    return model, _source(model, "built", str(where))


def resolve_part_surrogates(system: System, settings: Settings, part_surrogates=None, progress=None,
                            workers: int | None = None, report=None) -> dict[str, WavinessSurrogate]:
    """The surrogates a whole-bearing allocation needs besides the outer race's (``limits.parts``;
    :func:`allocator.responses.sources`): ``part_surrogates`` maps a source (``inner``, ``ball:forward``, ...)
    to a model or its file; a source not given is the built-in Table 1 one when it covers the system, orders and
    speeds, else one built and cached for this configuration like the outer race's (``progress``, ``workers``,
    ``report``: as :func:`resolve_surrogate`'s). A given one is refused when trained for another system or when it
    does not cover the limits' orders and speeds (before any surrogate is built: no campaign is run for an
    allocation that cannot go on)."""
    from .problem import check_covers
    from .responses import builtin_part_surrogates, sources

    given = dict(part_surrogates or {})
    wanted = [src for p in settings.limits.parts if p != "outer" for src in sources(p)]
    unknown = sorted(set(given) - set(wanted))
    if unknown:
        raise InvalidInputError("part_surrogates", unknown[0], f"must be one of the sources the parts need: "
                                f"{', '.join(wanted) or 'none (limits.parts is outer alone)'}")
    out, build = {}, []
    h = system_hash(system)
    z = system.bearing.ball_count
    for src in wanted:
        model = given.get(src)
        if model is None:
            builtin = builtin_part_surrogates([src.split(":")[0]])[src] if builtin_surrogate().system_hash_ == h \
                else None
            if builtin is None or not _covers(builtin, settings.limits, z):
                build.append(src)  # built below, once every given one has been checked
                continue
            model = builtin
        elif not isinstance(model, WavinessSurrogate):
            model = WavinessSurrogate.load(model)
        if model.system_hash_ != h:
            raise InvalidInputError(f"part_surrogates[{src!r}]", model.system_hash_[:12], "was trained for another "
                                    "bearing or operating point than the system")
        check_covers(model, settings.limits, z, f"{src} surrogate")
        out[src] = model
    order_max = max(settings.limits.order_list(z))
    for src in build:
        part = src.split(":")[0]
        label = f"{part_possessive(part)} surrogate" + (f" ({src})" if part == "ball" else "")

        def tagged(message, label=label):  # one-line news names the part; tables go as they are
            if report is not None:
                report(message if "\n" in message else f"{label}: {message}")

        out[src], _ = surrogate_for_system(system, build_grids(order_max, settings.limits.speed_range_rpm, src),
                                           workers=workers, progress=progress, report=tagged)
    return {src: out[src] for src in wanted}


def _covers(model: WavinessSurrogate, limits, ball_count: int) -> bool:
    """Whether a surrogate covers the limits' orders and speeds."""
    from .problem import check_covers

    try:
        check_covers(model, limits, ball_count, "surrogate")
    except InvalidInputError:
        return False
    return True


def _source(model: WavinessSurrogate, kind: str, path) -> SurrogateSource:
    return SurrogateSource(kind, None if path is None else str(path), model.system_hash_,
                           {o: model.uncertainty_[o]["relative"] for o in model.uncertainty_})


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
        """Allowed amplitude per order of one part (see :func:`allocator.plots.plot_amplitudes`); returns the
        Axes."""
        from .plots import plot_amplitudes

        return plot_amplitudes(self.spec, ax=ax, part=part)

    def plot_campbell(self, ax=None):
        """Campbell diagram of the ball-pass lines and coupled bands; returns the Axes."""
        from .plots import plot_campbell

        return plot_campbell(self.spec, ax=ax)

    def plot_budget(self, ax=None):
        """Share of every requirement used, and predicted vibration against speed; returns the Axes pair."""
        from .plots import plot_budget

        return plot_budget(self.spec, ax=ax)

    def write(self, directory: str | Path, plots: bool = True, formats=None) -> list[Path]:
        """Write ``spec.json``, ``spec.csv`` and (with ``plots``) the figures (three, and one more per further part
        of a whole-bearing spec) in ``formats`` (default PNG; ``("png", "svg")`` adds vector files, see
        :func:`allocator.plots.write_figures`)."""
        files = self.spec.write(directory)
        if plots:
            from .plots import JOB_FORMATS, write_figures

            files += write_figures(self.spec, directory, formats or JOB_FORMATS)
        return files


def allocate(system: System | None = None, settings: Settings | None = None, *, surrogate=None,
             solver: str = "ipopt", cross_check: bool = True, progress=None,
             workers: int | None = None, report=None, process: str | None = None, catalog=None,
             capability_factor: float = 1.33, idle=None, part_surrogates=None) -> Allocation:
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
        IPOPT on the nonlinear surrogate (cross-checked by Clarabel, see :func:`allocator.solvers.solve`) or
        Clarabel alone on the convex variant.
    cross_check : bool
        Cross-check IPOPT with Clarabel (a failed cross-check, or one beyond its tolerance, warns with
        :class:`CrossCheckWarning`).
    progress, workers, report : optional
        For a surrogate build (see :func:`resolve_surrogate`).
    process : None, "auto" or a route name
        Process-aware allocation (:mod:`allocator.routes`): every route of ``catalog`` (``auto``) or the one
        named, its capability x ``capability_factor`` as floors, the spec yield maximised, the route with the
        lowest cost per good part chosen; the spec records it in ``spec.process``. None: the cost model alone.
    catalog : path, optional
        Process catalog TOML (default: the built-in, illustrative one).
    capability_factor : float
        Margin of a spec over what its route makes (1 to 10; default 1.33).
    idle : callable, optional
        Called once, while the cross-check runs beside a finished IPOPT (see :func:`allocator.solvers.solve`),
        with the spec as IPOPT made it (its ``solver.cross_check`` still None; the returned spec has it):
        the command line draws the figures there, which do not depend on the cross-check. Never called when
        nothing runs beside (then draw from the returned spec).
    part_surrogates : dict, optional
        With ``settings.limits.parts`` beyond the outer race: the inner race's and the balls' surrogates, keyed
        ``inner``, ``ball:in_phase``, ``ball:forward``, ``ball:backward`` (a model or its file; default the
        built-in Table 1 ones), see :func:`resolve_part_surrogates` and :class:`allocator.problem.AllocationProblem`.

    Raises
    ------
    InvalidInputError
        Bad input, or requirements no spectrum can meet (:class:`~allocator.problem.InfeasibleError`).
    SolverError
        A failed solve: no spec is ever returned from one.
    """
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
    from .routes import _validate_factor

    _validate_factor(capability_factor)  # with or without a route: a bad value is bad input either way
    if process is not None and solver != "ipopt":
        raise InvalidInputError("solver", solver, "must be 'ipopt' with a process route (Clarabel cross-checks "
                                "the route's yield)")
    whole = len(settings.limits.parts) > 1
    if part_surrogates and not whole:
        raise InvalidInputError("part_surrogates", ", ".join(part_surrogates), "need limits.parts beyond outer "
                                "(e.g. outer, inner, ball)")
    others = resolve_part_surrogates(system, settings, part_surrogates, progress=progress, workers=workers,
                                     report=report) if whole else {}
    model, source = resolve_surrogate(system, settings, surrogate, progress=progress, workers=workers,
                                      report=report)
    problem = problem_of(system, model, settings, others)
    if process is not None:
        from .routes import route_spec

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


def surrogate_for_spec(spec: Spec) -> WavinessSurrogate:
    """The surrogate a spec was made with, from its recorded source (rebuilt for the system when a built one
    has left the cache)."""
    src = spec.surrogate
    if src.kind == "file":
        return resolve_surrogate(spec.system, spec.settings, src.path)[0]
    if src.kind == "built" and src.path and Path(src.path).exists():
        return resolve_surrogate(spec.system, spec.settings, src.path)[0]
    return resolve_surrogate(spec.system, spec.settings, None)[0]


def problem_of(system: System, model: WavinessSurrogate, settings: Settings, others=None) -> AllocationProblem:
    """The allocation problem of ``settings.limits.parts``: the outer race's on ``model``, or the whole bearing's
    with the other parts' surrogates ``others`` (source -> model, :func:`resolve_part_surrogates`)."""
    return AllocationProblem(system, {"outer": model, **(others or {})}, settings)


def problem_for_spec(spec: Spec, settings: Settings | None = None) -> AllocationProblem:
    """The allocation problem a spec was solved on (same system, settings and surrogates; a whole-bearing spec's
    other parts with the built-in surrogates when the spec's record names them); ``settings``: the spec's with
    some values changed (e.g. denser speeds), same parts and orders."""
    settings = settings or spec.settings
    if len(settings.limits.parts) == 1:
        return problem_of(spec.system, surrogate_for_spec(spec), settings)
    others = resolve_part_surrogates(spec.system, settings)
    for src, rec in spec.part_surrogates.items():
        if src in others and others[src].system_hash_ != rec.get("config_hash"):
            raise InvalidInputError("part_surrogates", src, "the spec's surrogate of this part is not available "
                                    "(only the built-in ones are found again)")
    return problem_of(spec.system, surrogate_for_spec(spec), settings, others)
