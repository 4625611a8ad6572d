"""What-if cost studies: re-allocate over a range of one parameter.

Parameters and how each point is solved:
- ``radial_limit_um``, ``axial_limit_um``, ``roundness_limit_um``, ``line_limit_um``: only the constraint bounds
  change, so one built IPOPT problem is reused, each point warm-started from the previous one;
- ``speed_max_rpm`` (upper end of the operating range) and ``avoid_hz`` (one other component's natural
  frequency, with the configured margin): a new problem on the same surrogate;
- ``preload_per_ball_n`` and ``ball_count``: a new system, so a surrogate for it (built and cached the first time).
A point whose requirements cannot be met is recorded as infeasible with the reason; the sweep goes on.

With ``process`` (``"auto"`` or a route) every point is a process-aware allocation (:mod:`allocator.allocation.routes`):
its rows gain the route, the cost per good part of the order-resolved spec and of the uniform spec's best route,
and the plot shows both against the parameter: the cost-versus-function curve in process terms.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np

from surrogate.errors import InvalidInputError, SolverError
from surrogate.physics.system import System

from .allocation.building import build_spec
from .allocation.constraints import grid_step, speed_grid, stepped_grid
from .allocation.problem import AllocationProblem
from .allocation.routes import route_spec
from .allocation.solvers import solve_clarabel, solve_ipopt
from .allocation.surrogates import problem_of, resolve_part_surrogates, resolve_surrogate
from .reports.plots import plain_log_ticks, save_figure
from .settings import AvoidBand, Settings, with_overrides

BOUND_PARAMS = {"radial_limit_um", "axial_limit_um", "roundness_limit_um", "line_limit_um"}
PARAMS = sorted(BOUND_PARAMS | {"speed_max_rpm", "avoid_hz", "preload_per_ball_n", "ball_count"})
AXIS_LABELS = {"radial_limit_um": "radial RMS limit [um]", "axial_limit_um": "axial RMS limit [um]",
               "roundness_limit_um": "roundness limit [um]", "line_limit_um": "coupled line limit [um]",
               "speed_max_rpm": "top of the speed range [rpm]", "avoid_hz": "avoided frequency [Hz]",
               "preload_per_ball_n": "preload per ball [N]", "ball_count": "ball count Z [-]"}


def _point_setup(param, value, system: System, settings: Settings):
    if param in BOUND_PARAMS:
        return system, with_overrides(settings, **{param: value})
    if param == "speed_max_rpm":
        lim = settings.limits
        lo, hi = lim.speed_range_rpm
        if value < lo:
            raise InvalidInputError("values", value, f"speed_max_rpm must not be below the range start {lo:g} rpm")
        # the base grid's step, kept as the range grows: every speed of a narrower range stays checked
        base = list(lim.speeds_rpm) or speed_grid(lo, hi, lim.speed_points).tolist()
        step = grid_step(lo, hi, lim.speed_points) if hi > lo and lim.speed_points > 1 else max(hi - lo, 100.0)
        speeds = [x for x in base if x <= value] + [x for x in stepped_grid(hi, value, step).tolist()
                                                     if x > hi] + [value]
        return system, with_overrides(settings, speeds_rpm=tuple(sorted(set(speeds))),
                                      speed_range_rpm=(lo, value))
    if param == "avoid_hz":
        margin = settings.coupling.avoid[0].margin if settings.coupling.avoid else 0.05
        return system, replace(settings, coupling=replace(settings.coupling, avoid=(AvoidBand(value, margin),)))
    if param == "preload_per_ball_n":
        return replace(system, operation=replace(system.operation, preload_per_ball=value)), settings
    if param == "ball_count":
        if float(value) != int(value):
            raise InvalidInputError("values", value, "ball_count values must be integers")
        return replace(system, bearing=replace(system.bearing, ball_count=int(value))), settings
    raise InvalidInputError("param", param, f"must be one of {', '.join(PARAMS)}")


def _problem(system: System, model, settings: Settings, progress=None, report=None,
             max_build_runs: int | None = None) -> AllocationProblem:
    """The allocation problem of one sweep point: the outer race's, or the whole bearing's (limits.parts; its
    part surrogates built and cached for a new bearing, with ``progress`` and ``report``)."""
    others = resolve_part_surrogates(system, settings, progress=progress, report=report,
                                     max_build_runs=max_build_runs)  # (none: outer alone)
    return problem_of(system, model, settings, others)


@dataclass(frozen=True)
class Sweep:
    """A what-if study: one row per value of ``param`` (its status, costs, the uniform equivalent, the outer race's
    roundness, forbidden orders and amplitudes, the worst predicted vibration, the solve's figures; a process
    route's when swept with one)."""

    param: str
    rows: tuple[dict, ...]

    def to_document(self) -> dict:
        return {"param": self.param, "rows": list(self.rows)}

    def __repr__(self) -> str:
        ok = sum(r.get("status") == "optimal" for r in self.rows)
        return f"Sweep({self.param}: {len(self.rows)} values, {ok} feasible)"


MAX_VALUES = 200
"""Values one sweep may take."""


def _checked_values(param: str, values, system: System, settings: Settings) -> list[float]:
    """The values of a sweep as floats, each one a point the model takes (else one input error, before any
    work)."""
    if param not in PARAMS:
        raise InvalidInputError("param", param, f"must be one of {', '.join(PARAMS)}")
    try:
        values = [float(v) for v in values]
    except (TypeError, ValueError):
        raise InvalidInputError("values", values, "must be numbers") from None
    if not values:
        raise InvalidInputError("values", [], "must hold at least one value")
    if len(values) > MAX_VALUES:
        raise InvalidInputError("values", f"{len(values)} values", f"at most {MAX_VALUES}: each is an allocation "
                                "of its own (seconds each, minutes with a surrogate build)")
    for v in values:  # a value outside what the model takes is bad input, refused before any work
        try:
            _point_setup(param, v, system, settings)
        except InvalidInputError as exc:
            raise InvalidInputError("values", v, f"{exc.field} {exc.allowed}" if exc.field != "values"
                                    else exc.allowed) from None
    return values


def sweep(param: str, values, system: System | None = None, settings: Settings | None = None, surrogate=None,
          progress=None, with_clarabel: bool = False, build_progress=None, report=None, process: str | None = None,
          catalog=None, capability_factor: float = 1.33, max_build_runs: int | None = None) -> "Sweep":
    """Allocate at every value of one parameter (see the module docstring for ``param``).

    Parameters
    ----------
    param : str
        One of ``PARAMS``.
    values : sequence of float
        The parameter's values, in the parameter's unit (um, rpm, Hz, N, or a ball count).
    system, settings : optional
        The base case (default: the built-in Table 1 case).
    surrogate : None, path or WavinessSurrogate
        For limit, speed and frequency sweeps (see :func:`allocator.allocation.surrogates.resolve_surrogate`).
    progress : callable(n), optional
        Called with 1 after each value.
    build_progress, report, max_build_runs : optional
        Progress and news of the surrogate builds that preload and ball-count sweeps need, and the most runs one
        may take (a larger build is refused before it starts, its point records why; default: no limit).
    process, catalog, capability_factor : optional
        Process-aware points (see the module docstring and :func:`allocator.allocate`).

    Returns
    -------
    Sweep : ``param`` and ``rows``, each with ``value``, ``status`` (``optimal`` or ``infeasible: ...``), the cost
    of both specs and the allowed amplitude per order [um] (empty where infeasible).
    """
    system = System() if system is None else system
    settings = Settings() if settings is None else settings
    values = _checked_values(param, values, system, settings)
    rows = []
    base_problem = None
    warm = None
    for v in values:
        row = {"value": v}
        try:
            sys_v, set_v = _point_setup(param, v, system, settings)
            if param in BOUND_PARAMS:
                if base_problem is None:
                    model, source = resolve_surrogate(system, settings, surrogate, progress=build_progress,
                                                      report=report, max_build_runs=max_build_runs)
                    base_problem = _problem(system, model, settings, build_progress, report, max_build_runs)
                problem = base_problem
            else:
                model, source = resolve_surrogate(sys_v, set_v, surrogate, progress=build_progress,
                                                  report=report, max_build_runs=max_build_runs)
                problem = _problem(sys_v, model, set_v, build_progress, report, max_build_runs)
                warm = None
            if process is not None:
                spec, res = route_spec(problem, set_v, source, process, catalog, capability_factor)
                p = spec.process
                u = p["uniform"] or {}
                row.update(route=p["route"], cost_per_good_part=p["cost_per_good_part"], spec_yield=p["spec_yield"],
                           uniform_route=u.get("route"), uniform_cost_per_good_part=u.get("cost_per_good_part"))
            else:
                problem.check_feasible_at_floors(settings=set_v)
                res = solve_ipopt(problem, warm_start=warm, settings=set_v)
                spec = build_spec(problem, res, None, set_v, source)
            warm = res.amplitudes_um
            row.update(status="optimal", cost=spec.gain.cost_allocated, cost_uniform=spec.gain.cost_uniform,
                       uniform_equivalent_um=spec.uniform_equivalent_um,
                       roundness_tolerance_um=spec.part("outer").roundness_tolerance_um,
                       forbidden_orders=spec.part("outer").forbidden_order_numbers,
                       amplitudes_um={o.order: o.max_amplitude_um for o in spec.part("outer").orders},
                       worst_radial_um=spec.peak_predicted("radial"),
                       worst_axial_um=spec.peak_predicted("axial"),
                       ipopt_seconds=res.seconds, ipopt_iterations=res.iterations)
            if with_clarabel:
                c = solve_clarabel(problem, settings=set_v)
                row["clarabel_seconds"] = c.seconds
        except (InvalidInputError, SolverError) as exc:
            if isinstance(exc, InvalidInputError) and exc.field in ("param", "values", "surrogate"):
                raise
            row.update(status=f"infeasible: {exc}", cost=None, amplitudes_um={})
            warm = None
        rows.append(row)
        if progress:
            progress(1)
    return Sweep(param, tuple(rows))


def sweep_csv(result: "Sweep") -> str:
    orders = sorted({k for r in result.rows for k in r.get("amplitudes_um", {})})
    cols = [result.param, "status", "cost", "cost_uniform", "uniform_equivalent_um", "roundness_tolerance_um",
            "worst_radial_um", "worst_axial_um", "forbidden_orders"] + [f"A{k}_um" for k in orders]
    routes = any("route" in r for r in result.rows)
    if routes:
        cols += ["route", "cost_per_good_part", "uniform_route", "uniform_cost_per_good_part"]
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(cols)
    for r in result.rows:
        ok = r["status"] == "optimal"
        w.writerow([r["value"], r["status"]] + [(f"{r[c]:.6g}" if ok and r.get(c) is not None else "")
                                                for c in cols[2:8]]
                   + [";".join(map(str, r.get("forbidden_orders", []))) if ok else ""]
                   + [(f"{r['amplitudes_um'][k]:.6g}" if ok and k in r["amplitudes_um"] else "") for k in orders]
                   + ([r.get("route") or "", _g(r.get("cost_per_good_part")), r.get("uniform_route") or "",
                       _g(r.get("uniform_cost_per_good_part"))] if routes else []))
    return buf.getvalue()


def _g(x) -> str:
    return "" if x is None else f"{x:.6g}"


def plot_sweep(result: "Sweep", axes=None):
    """Cost of both specs and the allowed amplitudes against the swept parameter; returns the two Axes.

    ``axes``: a pair of matplotlib Axes to draw on (default: a new figure). Where both specs cost the same (the
    same route), the order-resolved curve is drawn on top of the wider, lighter uniform one, so both show; a
    route is named where it changes.
    """
    if axes is None:
        from matplotlib.figure import Figure

        fig = Figure(figsize=(12, 4.5), layout="constrained")
        axes = fig.subplots(1, 2)
    ax1, ax2 = axes
    ok = [r for r in result.rows if r["status"] == "optimal"]
    x = [r["value"] for r in ok]
    xlabel = AXIS_LABELS.get(result.param, result.param)
    under = {"color": "C1", "lw": 5, "alpha": 0.35, "zorder": 2, "label": "uniform (conventional)"}
    over = {"color": "C0", "lw": 1.4, "ms": 4, "zorder": 3, "label": "order-resolved spec"}
    if ok and "cost_per_good_part" in ok[0]:  # process terms: cost per good part of the routes chosen
        ax1.step(x, [r["uniform_cost_per_good_part"] or np.nan for r in ok], "-", where="mid", **under)
        ax1.step(x, [r["cost_per_good_part"] for r in ok], "o-", where="mid", **over)
        previous = None
        for n, r in enumerate(ok):  # the route where it changes (one label per run of equal routes)
            if r["route"] != previous:
                ax1.annotate(r["route"], (r["value"], r["cost_per_good_part"]), fontsize=7,
                             xytext=(4, 6 if n % 2 == 0 else -12), textcoords="offset points",
                             bbox={"boxstyle": "square,pad=0.1", "fc": "white", "ec": "none", "alpha": 0.85})
                previous = r["route"]
        ax1.set_ylabel("cost per good part [relative]")
    else:
        ax1.plot(x, [r["cost_uniform"] if r["cost_uniform"] else np.nan for r in ok], "-", **under)
        ax1.plot(x, [r["cost"] for r in ok], "o-", **over)
        ax1.set_ylabel("manufacturing cost [relative]")
    ax1.set_xlabel(xlabel)
    ax1.set_yscale("log")
    ax1.margins(y=0.15)
    ax1.set_title("Cost (Pareto front: cost against the limit)" if result.param in BOUND_PARAMS else "Cost")
    ax1.legend(fontsize=8, loc="best")
    ax1.grid(True, which="both", lw=0.3)
    orders = sorted({k for r in ok for k in r["amplitudes_um"]})
    n_forb = 0
    styles = ("o-", "s--", "^-.", "v:", "D-", "x--")  # symmetric pairs (7/9, 15/17) coincide: tell them apart
    for k in orders:
        ys = [r["amplitudes_um"].get(k, np.nan) for r in ok]
        if any(k in r["forbidden_orders"] for r in ok):
            ax2.plot(x, ys, styles[n_forb % len(styles)], lw=1.4, ms=5 - (n_forb % 2) * 2, mfc="none",
                     color=f"C{n_forb % 10}", label=f"order {k}", zorder=3)
            n_forb += 1
        else:
            ax2.plot(x, ys, "-", lw=0.6, color="0.7", zorder=1)
    ax2.plot(x, [r["uniform_equivalent_um"] for r in ok], "k--", lw=1, label="uniform equivalent", zorder=2)
    ax2.plot([], [], "-", lw=0.6, color="0.7", label="other orders")
    ax2.set_yscale("log")
    ax2.set_xlabel(xlabel)
    ax2.set_ylabel("allowed amplitude [um]")
    ax2.set_title("Allowed amplitudes (colour: forbidden somewhere)", fontsize=10)
    entries = n_forb + 2  # beside the data, however many orders are forbidden somewhere
    ax2.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.02, 1.0), borderaxespad=0.0,
               ncols=1 if entries <= 14 else 2)
    ax2.grid(True, which="both", lw=0.3)
    for ax in (ax1, ax2):
        plain_log_ticks(ax)
    return ax1, ax2


def write_sweep_plot(result: "Sweep", directory) -> list[Path]:
    """``sweep.png`` and ``sweep.svg`` in ``directory``."""
    ax1, _ = plot_sweep(result)
    return save_figure(ax1.figure, directory, "sweep")
