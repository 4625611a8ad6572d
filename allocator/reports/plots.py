"""Plots of a spec: allowed amplitudes, Campbell diagram, vibration budget.

Each function draws on the Axes it is given (or on a new pyplot figure when ``ax`` is None) and returns the
Axes; saving is separate (:func:`save_figure`, :func:`write_figures`). Importing this module never chooses a
matplotlib backend; :func:`write_figures` draws on plain :class:`matplotlib.figure.Figure` objects, which need
none.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from ..background import beside, parallel_available
from ..settings import PART_WORDS
from ..spec import Spec

KIND_COLOURS = {"radial": "C3", "axial": "C1", "coupling": "C4", "roundness": "C0", "contact": "C2",
                "process": "0.5", "radial_velocity": "C5", "axial_velocity": "C6"}
FORMATS = ("png", "svg")
"""The formats :func:`save_figure` writes by default."""
JOB_FORMATS = ("png",)
"""The formats :func:`write_figures` (a main job's figures) writes unless asked for more: PNG to look at; SVG
(vector, text as text, for reports and drawings) on request, ``formats=FORMATS`` or ``wavetol allocate --svg``
(its drawing is about a quarter of a cold job's CPU)."""


def _axes(ax, figsize, ncols=1):
    """``ax`` as given, or new Axes on a pyplot figure (the backend is whatever matplotlib chose)."""
    if ax is not None:
        return ax
    import matplotlib.pyplot as plt

    _, ax = plt.subplots(1, ncols, figsize=figsize, layout="constrained")
    return ax


DPI = 110
"""Resolution of the PNG figures [dots per inch]; :func:`figure` lays a figure out at this resolution, since text
widths do not scale in proportion to it (hinting: a label 195 px wide at 100 dpi is 229 px at 110)."""


def save_figure(fig, directory: str | Path, name: str, formats=FORMATS, dpi: int = DPI) -> list[Path]:
    """Save ``fig`` as ``directory/name.png`` and ``.svg``; returns the paths.

    A figure with a layout engine (constrained layout) is laid out once, for the first format, and the others
    keep that layout; the figure gets its engine back afterwards. SVG text is written as text (selectable and
    editable, under half the file), not as glyph outlines."""
    import matplotlib

    from surrogate.errors import InvalidInputError

    d = Path(directory)
    out = []
    try:
        d.mkdir(parents=True, exist_ok=True)
        engine = fig.get_layout_engine()
        try:
            for i, ext in enumerate(formats):
                p = d / f"{name}.{ext}"
                with matplotlib.rc_context({"svg.fonttype": "none"}):
                    fig.savefig(p, dpi=dpi)
                out.append(p)
                if i == 0 and engine is not None:
                    # the layout is solved: the other formats keep it (None, not "none": a placeholder engine
                    # would still cost a draw without rendering per format)
                    fig.set_layout_engine(None)
        finally:
            if engine is not None and fig.get_layout_engine() is not engine:
                fig.set_layout_engine(engine)
    except OSError as exc:
        raise InvalidInputError("directory", str(d), f"cannot be written ({exc.strerror})") from None
    return out


DRAW_CPU_S = {"amplitudes": (0.06, 0.23, 0.09), "campbell": (0.03, 0.18, 0.07), "budget": (0.04, 0.26, 0.13),
              "rig": (0.04, 0.24, 0.12)}
"""CPU seconds to build each figure and to save it as PNG and as SVG (development machine, warm process): what
:func:`write_figures` balances its two processes by."""


def write_figures(spec: Spec, directory: str | Path, formats=JOB_FORMATS) -> list[Path]:
    """The figures of a spec (:func:`figure_names`) in ``directory``, in ``formats`` (default PNG; any of
    :data:`FORMATS`); no pyplot, no backend needed.

    About half of the files are drawn here and the others in a process beside this one
    (:mod:`allocator.background`): drawing is most of a main job's time, and the files are independent
    (:func:`split_drawing`). The files come back in the order of the figures, then of ``formats``."""
    import matplotlib.figure  # noqa: F401 - imported once, before the fork: the child shares it

    formats = tuple(formats)
    if not formats or any(f not in FORMATS for f in formats):
        from surrogate.errors import InvalidInputError

        raise InvalidInputError("formats", list(formats), f"must be some of {', '.join(FORMATS)}")
    names = figure_names(spec)
    if not parallel_available():
        return _draw(spec, directory, [(n, formats) for n in names])
    here, there = split_drawing(names, formats)
    pending = beside(_draw, spec, directory, there)
    try:
        files = _draw(spec, directory, here)
    except BaseException:
        pending.cancel()
        raise
    files += pending.result()
    rank = {(n, f): i for i, (n, f) in enumerate((n, f) for n in names for f in formats)}
    return sorted(files, key=lambda p: rank[(p.stem, p.suffix[1:])])


def split_drawing(names, formats=JOB_FORMATS) -> tuple[list, list]:
    """Two lists of (figure, formats) of about equal CPU (:data:`DRAW_CPU_S`): the files, largest first, each to
    the lighter list, a figure's build counted once per list that saves it."""
    load = [0.0, 0.0]
    parts: list[dict] = [{}, {}]
    column = {f: 1 + FORMATS.index(f) for f in formats}
    units = sorted(((n, f, DRAW_CPU_S[n.partition("_")[0]]) for n in names for f in formats),
                   key=lambda u: -u[2][column[u[1]]])
    for name, f, cost in units:
        extra = [cost[column[f]] + (0.0 if name in part else cost[0]) for part in parts]
        j = min((0, 1), key=lambda j: load[j] + extra[j])
        load[j] += extra[j]
        parts[j].setdefault(name, []).append(f)
    return tuple([(n, tuple(f for f in formats if f in part[n])) for n in names if n in part] for part in parts)


def figure_names(spec: Spec) -> list[str]:
    """The figures :func:`write_figures` draws: :data:`FIGURES`, and for a whole-bearing spec the allowed
    amplitudes of every other part (``amplitudes_inner``, ``amplitudes_ball``)."""
    return ([f[0] for f in FIGURES] + [f"amplitudes_{p}" for p in spec.parts if p != "outer"]
            + ([RIG_FIGURE[0]] if spec.test_rig is not None else []))


def figure(spec: Spec, name: str):
    """The figure ``name`` (one of :data:`FIGURES`) of a spec, drawn and laid out as :func:`write_figures`
    saves it: a plain :class:`matplotlib.figure.Figure` with an Agg canvas.

    The margins are fixed per figure, with the two that depend on the spec's words (the amplitude legend's
    width, the budget's longest requirement name) measured from those words alone: a general layout engine
    would measure every artist of the figure, twice per format, for most of a main job's drawing time."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    base, _, part = name.partition("_")
    entry = {f[0]: f for f in FIGURES + (RIG_FIGURE,)}.get(base)
    if entry is None or (part and (base != "amplitudes" or part not in spec.parts)):
        raise ValueError(f"figure {name!r}: must be one of {', '.join(figure_names(spec))}")
    _, func, size, ncols, margins = entry
    fig = Figure(figsize=size, dpi=DPI)
    FigureCanvasAgg(fig)
    ax = fig.subplots(1, ncols)
    import matplotlib

    with matplotlib.rc_context({"axes.titley": 1.0}):  # where matplotlib would put it, without measuring
        func(spec, ax=ax, **({"part": part} if part else {}))
    margins = dict(margins)
    renderer = fig.canvas.get_renderer()
    width_px = fig.bbox.width
    pad_px = 8 * fig.dpi / 72
    if base == "amplitudes":  # the legend stands right of the axes: the axes end where it begins
        legend = ax.get_legend()
        margins["right"] = 1 - (legend.get_window_extent(renderer).width + 2 * pad_px) / width_px
    elif name == "budget":  # the requirement names label the bars from the left
        widest = max((t.get_window_extent(renderer).width for t in ax[0].get_yticklabels()), default=0.0)
        margins["left"] = (widest + 2 * pad_px) / width_px
    fig.subplots_adjust(**margins)
    return fig


def _draw(spec: Spec, directory, tasks) -> list[Path]:
    """Draw and save ``tasks``, a list of (figure name, formats)."""
    files = []
    for name, formats in tasks:
        files += save_figure(figure(spec, name), directory, name, formats=formats)
    return files


def _readable_log_axis(ax, lo: float, hi: float, axis: str = "y") -> None:
    """A log axis from lo to hi with ticks at 1, 2 and 5 of each decade (and 1.5, 3, 7 where it spans less than
    one decade), printed as plain numbers, never as powers of ten."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    which = ax.yaxis if axis == "y" else ax.xaxis
    (ax.set_yscale if axis == "y" else ax.set_xscale)("log")
    (ax.set_ylim if axis == "y" else ax.set_xlim)(lo, hi)
    subs = (1.0, 2.0, 5.0) if hi / lo > 10.0 else (1.0, 1.5, 2.0, 3.0, 5.0, 7.0)
    which.set_major_locator(LogLocator(base=10.0, subs=subs))
    which.set_major_formatter(FuncFormatter(lambda v, _: f"{v:g}"))
    which.set_minor_formatter(NullFormatter())


def plain_log_ticks(ax, axis: str = "y") -> None:
    """Plain numbers on a log axis already drawn (its limits kept): :func:`_readable_log_axis`."""
    lo, hi = ax.get_ylim() if axis == "y" else ax.get_xlim()
    _readable_log_axis(ax, lo, hi, axis)


def band_words(source: str, frequency_hz: float) -> str:
    """A coupled band as a person names it: ``natural radial mode 209.0 Hz``, ``571 Hz component`` (the spec's
    ``coupling.avoid[0]`` is an identifier of the configuration, not a name)."""
    if source.startswith("coupling.avoid"):
        return f"{frequency_hz:.0f} Hz component"
    return f"{source} {frequency_hz:.1f} Hz"


KIND_WORDS = {"radial": "radial orbit RMS", "axial": "axial RMS", "radial_velocity": "radial orbit RMS velocity",
              "axial_velocity": "axial RMS velocity"}
"""The requirements in a figure's words (the radial RMS is the shaft's orbit RMS: ``allocator.settings.QUANTITIES``)."""


def requirement_words(name: str) -> str:
    """A constraint id in a few words, after its kind: ``radial@4000rpm`` -> ``at 4000 rpm``,
    ``coupling:571.0Hz:l2:radial@4748rpm`` -> ``l = 2 radial line, 571 Hz band, 4748 rpm``."""
    import re

    m = re.fullmatch(r"([a-z_]+)@([\d.]+)rpm", name)
    if m:
        return f"at {float(m.group(2)):.0f} rpm"
    m = re.fullmatch(r"coupling:([\d.]+)Hz:l(\d+):([a-z_]+)@([\d.]+)rpm", name)
    if m:
        return f"l = {m.group(2)} {m.group(3)} line, {float(m.group(1)):.0f} Hz band, {float(m.group(4)):.0f} rpm"
    m = re.fullmatch(r"coupling:([\d.]+)Hz:(.+)@([\d.]+)rpm", name)
    if m:
        return f"{m.group(2).replace(':', ' ')} line, {float(m.group(1)):.0f} Hz band, {float(m.group(3)):.0f} rpm"
    return name.replace("_", " ")


def plot_amplitudes(spec: Spec, ax=None, part: str = "outer"):
    """Allowed amplitude per order [um] (log scale) beside the uniform equivalent and the process floor; bar
    colour: the dominant binding kind; the strip along the top: every requirement that binds the order (one row
    per kind); red outline and x at the bar's top: a forbidden order (FGC2).

    Returns the Axes.
    """
    ax = _axes(ax, (10, 4.5))
    from matplotlib.lines import Line2D
    from matplotlib.patches import Rectangle

    table = spec.part(part)
    orders = table.order_numbers
    amps = table.amplitudes_um
    colours = [KIND_COLOURS.get(o.binding[0] if o.binding else "roundness", "C0") for o in table.orders]
    forbidden = {f.order for f in table.forbidden_orders}
    edges = ["red" if k in forbidden else "k" for k in orders]
    widths = [1.8 if k in forbidden else 0.4 for k in orders]
    ax.bar(orders, amps, color=colours, edgecolor=edges, linewidth=widths)
    routed = spec.process is not None and (part in spec.process.get("parts", {}) or
                                          ("parts" not in spec.process and part == "outer"))
    if routed:  # a process-aware spec: the route's capability x factor (a whole bearing's: per ring)
        block = spec.process["parts"][part] if "parts" in spec.process else spec.process
        floors = np.asarray(block["floors_um"], dtype=float)
    else:
        floors = np.array([spec.settings.process.floor(k) for k in orders])
    used = [k for k in KIND_COLOURS if any(k in o.binding for o in table.orders)]
    u = spec.uniform_equivalent_um
    # the bars fill the axes up to the strip of binding kinds (rows of 5 % of the axes height each)
    strip = 0.055 * len(used) + 0.02
    top_data = max(float(amps.max()), u or 0.0) * 1.08
    lo = 10 ** math.floor(math.log10(min(floors.min(), amps.min()) * 0.8))
    hi = 10 ** (math.log10(lo) + (math.log10(top_data) - math.log10(lo)) / (1.0 - strip))
    _readable_log_axis(ax, lo, hi)
    strip_axes = ax.get_xaxis_transform()  # x in orders, y in axes fractions
    for i, kind in enumerate(used):
        y = 1.0 - 0.055 * (i + 0.5) - 0.01
        ks = [k for k, o in zip(orders, table.orders) if kind in o.binding]
        ax.plot(ks, [y] * len(ks), "s", ls="none", ms=4.2, color=KIND_COLOURS.get(kind, "0.3"), mec="k", mew=0.3,
                transform=strip_axes, clip_on=False)
    ax.axhline(10 ** (math.log10(lo) + (1.0 - strip) * (math.log10(hi) - math.log10(lo))), color="0.6", lw=0.6)
    handles = []
    if u:
        handles.append(ax.axhline(u, color="k", ls="--", lw=1, label=f"uniform equivalent {u:.4f} um"))
    floor_label = (f"route floors: {block['route']} x {spec.process['capability_factor']:g}" if routed
                   else (f"process floor {floors[0]:.4g} um" if np.ptp(floors) == 0 else "process floors"))
    handles.append(ax.step(orders, floors, where="mid", color="0.15", lw=1.5, ls="-.", label=floor_label)[0])
    fk = [f.order for f in table.forbidden_orders]
    if fk:
        ax.plot(fk, [f.max_amplitude_um for f in table.forbidden_orders], "x", ls="none", color="red", ms=9, mew=2.2)
    ax.set_xlabel("waviness order k (undulations per revolution) [UPR]")
    ax.set_ylabel("allowed amplitude [um]")
    whose = PART_WORDS[part]
    ax.set_title(f"Order-resolved waviness tolerance: {whose}")
    handles += [Rectangle((0, 0), 1, 1, color=KIND_COLOURS[k], label=f"held by {k}") for k in used]
    handles += [Line2D([], [], ls="none", marker="s", ms=4.2, color="0.6", mec="k", mew=0.3,
                       label="top strip: every requirement\nthat binds the order")]
    if fk:
        handles.append(Line2D([], [], ls="none", marker="x", ms=9, mew=2.2, color="red",
                              label="forbidden order (FGC2),\nat its allowed amplitude"))
    ax.legend(handles=handles, fontsize=8, loc="upper left", bbox_to_anchor=(1.01, 1.0), borderaxespad=0.0)
    ax.set_xlim(min(orders) - 1, max(orders) + 1)
    ax.grid(True, axis="y", which="major", lw=0.3)
    return ax


def plot_campbell(spec: Spec, ax=None):
    """Ball-pass lines l Z f_c [Hz] against speed [rpm] (the l the spec checks), with natural and avoided
    frequencies and their margins; circles: the coupling checks (red: the one that binds), diamonds: where a
    line enters or leaves a band.

    Returns the Axes.
    """
    ax = _axes(ax, (9, 5))
    lines = spec.settings.coupling.lines
    bpfo_per_rpm = spec.bpfo_per_rpm
    lo, hi = spec.limits.speed_range_rpm
    s = np.linspace(lo * 0.7, hi * 1.15, 200)
    ax.axvspan(lo, hi, color="0.93", label="operating range")
    for l in range(1, lines + 1):
        ax.plot(s, l * bpfo_per_rpm * s, color="k", lw=1)
        # above its own line, at the right end: a line rising to the right stays below the label
        ax.annotate(f"l = {l} ({l} Z f_c)", (s[-1], l * bpfo_per_rpm * s[-1]), xytext=(-6, 7),
                    textcoords="offset points", fontsize=8, va="bottom", ha="right",
                    bbox={"boxstyle": "square,pad=0.1", "fc": "white", "ec": "none", "alpha": 0.85})
    crossings = False
    for b in spec.forbidden_frequencies:
        colour = ("C3" if b.source.startswith("natural radial") else "C1" if b.source.startswith("natural axial")
                  else "C4")
        ax.axhspan(b.band_hz[0], b.band_hz[1], color=colour, alpha=0.3, lw=0)
        for edge in b.band_hz:
            ax.axhline(edge, color=colour, lw=0.6, ls="--")
        ax.axhline(b.frequency_hz, color=colour, lw=1, label=f"{band_words(b.source, b.frequency_hz)} "
                   f"+/- {100 * (b.band_hz[1] / b.frequency_hz - 1):.0f} %")
        for l in range(1, lines + 1):  # where a checked line enters or leaves the band
            for edge in b.band_hz:
                rpm = edge / (l * bpfo_per_rpm)
                if lo <= rpm <= hi:
                    ax.plot(rpm, edge, "D", color=colour, ms=6, mec="k", mew=0.5, zorder=4)
                    crossings = True
    _draw_modes_at_speed(ax, spec, s)
    part_lines = _draw_part_lines(ax, spec, s)
    checks = sorted(spec.coupling_lines, key=lambda c: c.line_um / c.limit_um)
    kinds = set()
    for binds in (False, True):  # the coupling checks, one artist for those that bind and one for the others
        xy = [(c.speed_rpm, c.frequency_hz) for c in checks if (c.line_um >= c.limit_um * 0.999) == binds]
        if xy:
            x, y = zip(*xy)
            ax.plot(x, y, "o", ls="none", color="r" if binds else "C4", ms=8 if binds else 4, mec="k", mew=0.5,
                    zorder=5 if binds else 3)
            kinds.add(binds)
    if checks and checks[-1].line_um >= checks[-1].limit_um * 0.999:
        c = checks[-1]
        ax.annotate(f"binding: l = {c.line} {c.direction} line at {c.speed_rpm:.0f} rpm, {c.line_um:.4f} um",
                    (c.speed_rpm, c.frequency_hz), xytext=(14, -22), textcoords="offset points", fontsize=8,
                    color="r", arrowprops={"arrowstyle": "-", "color": "r", "lw": 0.6},
                    bbox={"boxstyle": "square,pad=0.1", "fc": "white", "ec": "none", "alpha": 0.85})
    ax.set_xlim(s[0], s[-1])
    ax.set_ylim(0, max([lines * bpfo_per_rpm] + list(part_lines.values())) * s[-1] * 1.12)
    ax.set_xlabel("shaft speed [rpm]")
    ax.set_ylabel("frequency [Hz]")
    ax.set_title("Campbell diagram: checked " + ("lines of every part" if part_lines else "ball-pass lines")
                 + ", natural and avoided frequencies")
    _campbell_legend(ax, kinds, crossings)
    ax.grid(True, lw=0.3)
    return ax


MODES_AT_SPEED_NODES = 5
"""Speeds at which the Campbell diagram balances the balls for its bending modes (10 ms each on Table 1)."""


def _draw_modes_at_speed(ax, spec: Spec, s) -> None:
    """The 3-DOF shaft's modes with the balls' inertia (docs/model.md 3.2) over the speeds ``s``, dash-dotted in
    their bands' colours, where they leave the modes at rest by more than 0.5 %: the Campbell diagram's modes
    bend with speed (a light preload against a large centrifugal force softens the shaft)."""
    from surrogate.physics.assembly import Assembly, static_equilibrium
    from surrogate.physics.speed import modes_along

    asm = Assembly.build(spec.system)
    rest = static_equilibrium(asm).modes
    curves = modes_along(asm, s, MODES_AT_SPEED_NODES, spec.system.material.density)
    for kind, colour in (("radial", "C3"), ("axial", "C1")):  # (the cage at speed: the lines move 0.3-0.6 %)
        f0 = sorted(m.frequency for m in rest if m.kind == kind)
        f = curves[kind]
        if not f0 or np.all(np.abs(f / np.asarray(f0)[None, :] - 1) < 0.005):
            continue
        for i in range(f.shape[1]):
            ax.plot(s, f[:, i], color=colour, lw=1.2, ls="-.",
                    label=f"natural {kind} mode, balls with mass (at speed)" if i == 0 else None)


def _draw_part_lines(ax, spec: Spec, s) -> dict:
    """The other parts' checked lines (and, faint, the races' intermodulation lines) over the speeds ``s``;
    returns every one drawn, label -> frequency per rpm [Hz/rpm]."""
    part_lines = {}
    for c in spec.coupling_lines:
        if c.part_line and not c.part_line.startswith("outer"):
            part_lines.setdefault(c.part_line, c.frequency_hz / c.speed_rpm)
    pair_lines = {k: v for k, v in part_lines.items() if k.startswith("races")}  # second order: drawn faint
    for i, per_rpm in enumerate(sorted(pair_lines.values())):
        ax.plot(s, per_rpm * s, color="0.55", lw=0.5, ls=":",
                label="races' intermodulation (a + b = l Z)" if i == 0 else None)
    part_lines = {k: v for k, v in part_lines.items() if k not in pair_lines}
    for i, (label, per_rpm) in enumerate(sorted(part_lines.items(), key=lambda x: x[1])):
        colour = "C2" if label.startswith("inner") else "C9"
        ax.plot(s, per_rpm * s, color=colour, lw=0.8, ls="--", label=label if i < 8 else None)
    part_lines.update(pair_lines)
    return part_lines


def _campbell_legend(ax, kinds: set, crossings) -> None:
    """The legend: the lines drawn, and one marker per kind of coupling check and for the band crossings."""
    from matplotlib.lines import Line2D

    handles, _ = ax.get_legend_handles_labels()
    if False in kinds:
        handles.append(Line2D([], [], ls="none", marker="o", ms=4, color="C4", mec="k", mew=0.5,
                              label="coupling check (a line in a band)"))
    if True in kinds:
        handles.append(Line2D([], [], ls="none", marker="o", ms=8, color="r", mec="k", mew=0.5,
                              label="coupling check that binds"))
    if crossings:
        handles.append(Line2D([], [], ls="none", marker="D", ms=6, color="0.6", mec="k", mew=0.5,
                              label="a line enters or leaves a band"))
    ax.legend(handles=handles, fontsize=7, loc="upper left")


def plot_budget(spec: Spec, ax=None):
    """Fraction of each requirement used by the allowed spectrum (worst speed), and vibration [um] against
    speed [rpm]. ``ax``: a pair of Axes. Returns the pair."""
    ax1, ax2 = _axes(ax, (11, 4.2), ncols=2)
    kinds = list(spec.budget)
    used = [spec.budget[k].used for k in kinds]
    labels = []
    for k in kinds:  # what each requirement is, in words, beside its bar's name
        item = spec.budget[k]
        if k == "contact":
            words = f"sum A_k {item.value:.3f} of {item.limit:.3f} um"
        elif k == "roundness":
            words = f"2 sum A_k {item.value:.3f} of {item.limit:.3f} um"
        else:
            words = requirement_words(item.constraint)
        labels.append(f"{KIND_WORDS.get(k, k.replace('_', ' '))}\n{words}")
    ax1.barh(range(len(kinds)), used, color=[KIND_COLOURS.get(k, "C0") for k in kinds])
    ax1.set_yticks(range(len(kinds)), labels, fontsize=7.5)
    ax1.axvline(1.0, color="k", lw=1)
    ax1.set_xlabel("used / allowed [-]")
    ax1.set_xlim(0, max(1.08, max(used) * 1.05))
    ax1.set_xticks([0, 0.25, 0.5, 0.75, 1.0])
    ax1.set_title("Budget used per requirement (worst case over speed)")
    for y, val in enumerate(used):
        ax1.annotate(f"{100 * val:.0f} %", (0.02, y), va="center", fontsize=8, fontweight="bold",
                     color="white" if val > 0.2 else "k")
    sp = [p.speed_rpm for p in spec.predicted]
    values = []
    for key, colour in (("radial", "C3"), ("axial", "C1")):
        vals = [getattr(p, f"{key}_rms_um") for p in spec.predicted]
        lim = [getattr(p, f"{key}_limit_um") for p in spec.predicted]
        ax2.plot(sp, vals, "o-", color=colour, ms=3, label=KIND_WORDS[key])
        ax2.plot(sp, lim, "--", color=colour, lw=1, label=f"{key} limit")
        values += vals + lim
    positive = [v for v in values if v > 0]
    if positive:  # the limits inside the frame, not on it
        _readable_log_axis(ax2, min(positive) / 1.6, max(positive) * 1.6)
    ax2.set_xlabel("shaft speed [rpm]")
    ax2.set_ylabel("waviness-induced RMS [um]")
    ax2.set_title("Predicted vibration of the allowed spectrum")
    ax2.legend(fontsize=8, loc="best")
    ax2.grid(True, which="both", lw=0.3)
    return ax1, ax2


def plot_rig(spec: Spec, ax=None):
    """The test rig: (left) RMS velocity per band at one transducer, the allocated spec's and the uniform one's
    against the band limits; (right) the rig's Campbell diagram, its ball-pass lines l Z f_c over speed against
    its radial mode and the bands, the test speed marked. Returns the Axes pair."""
    rig = spec.test_rig
    if rig is None:
        raise ValueError("the rig figure needs a spec allocated with the test rig's band limits")
    ax = _axes(ax, (11, 4.2), ncols=2)
    left, right = ax
    names = [b["name"] for b in rig["bands"]]
    x = np.arange(len(names))
    alloc = [b["predicted_um_s"] for b in rig["bands"]]
    uni = [b["uniform_um_s"] or np.nan for b in rig["bands"]]
    left.bar(x - 0.2, alloc, 0.4, label="allocated spec", color="tab:blue")
    left.bar(x + 0.2, uni, 0.4, label="uniform spec", color="tab:gray")
    for i, b in enumerate(rig["bands"]):
        if b["limit_um_s"] is not None:
            left.hlines(b["limit_um_s"], i - 0.45, i + 0.45, colors="tab:red",
                        label="band limit" if i == min(j for j, c in enumerate(rig["bands"])
                                                       if c["limit_um_s"] is not None) else None)
    left.set_xticks(x, [f"{b['name']}\n{b['range_hz'][0]:.0f}-{b['range_hz'][1]:.0f} Hz" for b in rig["bands"]])
    left.set_yscale("log")
    left.set_xlabel("band of ISO 15242 [Hz]")
    left.set_ylabel("RMS velocity at the transducer [um/s]")
    left.set_title(f"{rig['standard']} at {rig['speed_rpm']:g} rpm, {rig['axial_load_n']:g} N axial")
    left.legend(fontsize=8)
    speed = rig["speed_rpm"]
    rpm = np.linspace(0.0, 1.5 * speed, 50)
    per_rpm = rig["bpfo_hz"] / speed
    top = max((max(b["lines"]) for b in rig["bands"] if b["lines"]), default=3)
    for l in sorted({1, 2, 5, 10, 20, 50, top} & set(range(1, top + 1))):
        right.plot(rpm, l * per_rpm * rpm, color="tab:blue", lw=0.8)
        right.annotate(f"l = {l}", (rpm[-1], l * per_rpm * rpm[-1]), fontsize=7, va="center")
    for (name, lo, hi), shade in zip([(b["name"], *b["range_hz"]) for b in rig["bands"]], ("0.95", "0.88", "0.95")):
        right.axhspan(lo, hi, color=shade, zorder=0)
        right.text(rpm[1], lo * 1.08, name, fontsize=7)
    right.axhline(rig["natural_radial_hz"], color="tab:red", ls="--", label=f"radial mode {rig['natural_radial_hz']:.0f} Hz")
    right.axvline(speed, color="k", lw=0.8, label=f"test speed {speed:g} rpm")
    right.set_yscale("log")
    right.set_ylim(20.0, 2.0e4)
    right.set_xlabel("speed [rpm]")
    right.set_ylabel("frequency [Hz]")
    right.set_title("the rig's Campbell diagram")
    right.legend(fontsize=8, loc="lower right")
    return ax


FIGURES = (("amplitudes", plot_amplitudes, (10, 4.5), 1, {"left": 0.075, "bottom": 0.11, "top": 0.935}),
           ("campbell", plot_campbell, (9, 5), 1, {"left": 0.08, "right": 0.985, "bottom": 0.10, "top": 0.94}),
           ("budget", plot_budget, (11, 4.2), 2, {"right": 0.99, "bottom": 0.115, "top": 0.93, "wspace": 0.32}))
RIG_FIGURE = ("rig", plot_rig, (11, 4.2), 2, {"left": 0.07, "right": 0.955, "bottom": 0.2, "top": 0.92,
                                              "wspace": 0.25})
"""The test rig's figure, drawn for a spec allocated with its band limits."""
"""The figures of a spec: file name, plotting function, size [in], number of Axes and margins (figure
fractions; :func:`figure` measures the amplitude figure's right and the budget's left one)."""
