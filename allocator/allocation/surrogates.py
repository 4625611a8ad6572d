"""Resolving surrogates: the model for each source a system and its parts need, and for a spec the models it was
made with (built-in, from a file, or built once and cached for the configuration), and the problem a spec was
solved on.

A job that allocates may build a surrogate for a new configuration (``build=True``); the shop-floor tools and
the reports never do (``build=False``): they find the spec's surrogates or refuse in one line.
"""

from __future__ import annotations

from pathlib import Path

from surrogate.builtin import builtin_surrogate
from surrogate.errors import InvalidInputError
from surrogate.model import WavinessSurrogate
from surrogate.protocol import is_surrogate
from surrogate.physics.config import system_hash
from surrogate.physics.system import System

from ..settings import Settings, part_possessive
from ..spec import Spec, SurrogateSource
from .autobuild import (build_grids, has_load_zone, line_resolved_surrogate_for_system, surrogate_for_system,
                        verified_surrogate)
from .domain import check_covers
from .problem import AllocationProblem
from .responses import builtin_part_surrogates, part_of, sources


def resolve_surrogate(system: System, settings: Settings, surrogate=None, progress=None,
                      workers: int | None = None, report=None,
                      build: bool = True,
                      max_build_runs: int | None = None) -> tuple[WavinessSurrogate, SurrogateSource]:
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
        if is_surrogate(surrogate):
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
    z = system.bearing.ball_count
    shaft, load_zone = settings.shaft, has_load_zone(system)
    if shaft is not None or load_zone:
        # every order on every line (a load zone, docs/model.md 3.4) or through the 5-DOF shaft (3.3): the linear,
        # line-resolved surrogate
        if shaft is not None and load_zone:
            raise InvalidInputError("shaft", "a load zone", "a shaft that tilts is allocated on bearings whose balls "
                                    "all carry load (its 5-DOF response is time-invariant); a load zone with tilt "
                                    "is not built")
        model, where = line_resolved_surrogate_for_system(system, settings.limits.order_list(z),
                                                          settings.limits.speed_range_rpm, shaft, report=report,
                                                          build=build)
        return model, _source(model, "built", str(where))
    builtin = builtin_surrogate()
    if builtin.system_hash_ == system_hash(system) and _covers(builtin, settings.limits, z):
        return builtin, _source(builtin, "built-in", None)
    grids = build_grids(max(settings.limits.order_list(z)), settings.limits.speed_range_rpm)
    model, where = surrogate_for_system(system, grids, workers=workers, progress=progress, report=report,
                                        build=build, max_runs=max_build_runs)
    return model, _source(model, "built", str(where))


def resolve_part_surrogates(system: System, settings: Settings, part_surrogates=None, progress=None,
                            workers: int | None = None, report=None,
                            build: bool = True,
                            max_build_runs: int | None = None) -> dict[str, WavinessSurrogate]:
    """The surrogates a whole-bearing allocation needs besides the outer race's (``limits.parts``;
    :func:`allocator.allocation.responses.sources`): ``part_surrogates`` maps a source (``inner``, ``ball:forward``, ...)
    to a model or its file; a source not given is the built-in Table 1 one when it covers the system, orders and
    speeds, else one built and cached for this configuration like the outer race's (``progress``, ``workers``,
    ``report``: as :func:`resolve_surrogate`'s). A given one is refused when trained for another system or when it
    does not cover the limits' orders and speeds (before any surrogate is built: no campaign is run for an
    allocation that cannot go on)."""
    given = dict(part_surrogates or {})
    wanted = [src for p in settings.limits.parts if p != "outer" for src in sources(p)]
    if wanted and settings.shaft is not None:  # before any build: the 5-DOF surrogate is the outer race's
        raise InvalidInputError("limits.parts", list(settings.limits.parts), "a shaft that tilts is allocated for "
                                "the outer race alone (parts = [\"outer\"]) so far")
    unknown = sorted(set(given) - set(wanted))
    if unknown:
        raise InvalidInputError("part_surrogates", unknown[0], f"must be one of the sources the parts need: "
                                f"{', '.join(wanted) or 'none (limits.parts is outer alone)'}")
    if wanted and has_load_zone(system):
        return _load_zone_part_surrogates(system, settings, given, wanted, report, build)
    out, to_build = {}, []
    h = system_hash(system)
    z = system.bearing.ball_count
    for src in wanted:
        model = given.get(src)
        if model is None:
            builtin = builtin_part_surrogates([src.split(":")[0]])[src] if builtin_surrogate().system_hash_ == h \
                else None
            if builtin is None or not _covers(builtin, settings.limits, z):
                to_build.append(src)  # built below, once every given one has been checked
                continue
            model = builtin
        elif not is_surrogate(model):
            model = WavinessSurrogate.load(model)
        out[src] = _checked_part(model, src, system, settings)
    order_max = max(settings.limits.order_list(z))
    for src in to_build:
        part = src.split(":")[0]
        label = f"{part_possessive(part)} surrogate" + (f" ({src})" if part == "ball" else "")

        def tagged(message, label=label):  # one-line news names the part; tables go as they are
            if report is not None:
                report(message if "\n" in message else f"{label}: {message}")

        out[src], _ = surrogate_for_system(system, build_grids(order_max, settings.limits.speed_range_rpm, src),
                                           workers=workers, progress=progress, report=tagged, build=build,
                                           max_runs=max_build_runs)
    return {src: out[src] for src in wanted}


def _load_zone_part_surrogates(system: System, settings: Settings, given: dict, wanted, report, build: bool) -> dict:
    """The line-resolved surrogates of the parts besides the outer race under a load zone: the inner race's by
    Hill's shifted harmonics (given, or from the cache, or built in seconds). The balls' are not built: each
    ball carries its waves round the zone over a whole cage turn, not a ball pass (refused in one line)."""
    if any(part_of(src) == "ball" for src in wanted):
        raise InvalidInputError("limits.parts", list(settings.limits.parts), "the balls under a load zone are not "
                                "built (a ball's waves meet the zone once per cage turn: Hill's method over a cage "
                                "period); allocate the races, parts = [\"outer\", \"inner\"]")
    z = system.bearing.ball_count
    out = {}
    for src in wanted:
        model = given.get(src)
        if model is None:
            model, _ = line_resolved_surrogate_for_system(system, settings.limits.order_list(z),
                                                          settings.limits.speed_range_rpm, report=report,
                                                          build=build, race=src)
        if not getattr(model, "line_resolved_", False) or model.race_ != src or not model.load_zone_:
            raise InvalidInputError(f"part_surrogates[{src!r}]", f"a {model.part} surrogate", "must be the "
                                    f"{src} race's load-zone surrogate (surrogate.load_zone)")
        out[src] = _checked_part(model, src, system, settings)
    return out


def _checked_part(model, src: str, system: System, settings: Settings):
    """``model`` for the source ``src``, refused when trained for another system or short of the limits' orders
    and speeds."""
    if model.system_hash_ != system_hash(system):
        raise InvalidInputError(f"part_surrogates[{src!r}]", model.system_hash_[:12], "was trained for another "
                                "bearing or operating point than the system")
    check_covers(model, settings.limits, system.bearing.ball_count, f"{src} surrogate")
    return model


def _covers(model: WavinessSurrogate, limits, ball_count: int) -> bool:
    """Whether a surrogate covers the limits' orders and speeds."""
    try:
        check_covers(model, limits, ball_count, "surrogate")
    except InvalidInputError:
        return False
    return True


def _source(model: WavinessSurrogate, kind: str, path) -> SurrogateSource:
    return SurrogateSource(kind, None if path is None else str(path), model.system_hash_,
                           {o: model.uncertainty_[o]["relative"] for o in model.uncertainty_})


def surrogate_for_spec(spec: Spec, build: bool = True) -> WavinessSurrogate:
    """The surrogate a spec was made with, from its recorded source (rebuilt for the system when a built one
    has left the cache)."""
    src = spec.surrogate
    if src.kind == "file":
        return resolve_surrogate(spec.system, spec.settings, src.path)[0]
    if src.kind == "built" and src.path and Path(src.path).exists():
        # a cached build is used only under its seal (an edited one loosened orders 7 and 9 to 0.0152 um)
        try:
            model = verified_surrogate(spec.system, Path(src.path))
        except InvalidInputError:
            if not build:
                raise
        else:
            return resolve_surrogate(spec.system, spec.settings, model)[0]
    return resolve_surrogate(spec.system, spec.settings, None, build=build)[0]


def problem_of(system: System, model: WavinessSurrogate, settings: Settings, others=None) -> AllocationProblem:
    """The allocation problem of ``settings.limits.parts``: the outer race's on ``model``, or the whole bearing's
    with the other parts' surrogates ``others`` (source -> model, :func:`resolve_part_surrogates`)."""
    return AllocationProblem(system, {"outer": model, **(others or {})}, settings)


def problem_for_spec(spec: Spec, settings: Settings | None = None, build: bool = True) -> AllocationProblem:
    """The allocation problem a spec was solved on (same system, settings and surrogates; a whole-bearing spec's
    other parts with the built-in surrogates when the spec's record names them); ``settings``: the spec's with
    some values changed (e.g. denser speeds), same parts and orders."""
    settings = settings or spec.settings
    others = resolve_part_surrogates(spec.system, settings, build=build)  # (none for the outer race alone)
    for src, rec in spec.part_surrogates.items():
        if src in others and others[src].system_hash_ != rec.get("config_hash"):
            raise InvalidInputError("part_surrogates", src, "the spec's surrogate of this part is not available "
                                    "(only the built-in ones are found again)")
    return problem_of(spec.system, surrogate_for_spec(spec, build=build), settings, others)
