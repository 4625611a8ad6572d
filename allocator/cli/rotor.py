"""``wavetol rotor``: the rotor's modes over the speed range (ROSS, an optional extra) and its Campbell diagram."""

from __future__ import annotations

from . import parsing
from ._common import print_json


def add_parsers(sub):
    p = sub.add_parser("rotor", help="the rotor's natural frequencies over the speed range (ROSS; optional extra)",
                       description="Model the configuration's [rotor] (or its own shaft as a short stiff rotor) in "
                                   "ROSS on wavetol's bearing stiffness, print its modes at each speed of the range "
                                   "with their whirl and kind, the ball-pass lines' crossings, and write the "
                                   "Campbell diagram. Needs the optional extra: pip install \".[rotor]\".")
    p.add_argument("--config", metavar="PATH", help="TOML configuration (default: built-in Table 1 bearing)")
    p.add_argument("--speed-points", type=parsing.strict_int, default=21, metavar="N",
                   help="speeds over limits.speed_range_rpm (default 21)")
    p.add_argument("--out", metavar="DIR", default="wavetol-out",
                   help="directory of rotor_campbell.png (default ./wavetol-out)")
    p.add_argument("--svg", action="store_true", help="also write the diagram as SVG")
    p.add_argument("--no-plots", action="store_true", help="write no diagram")
    p.add_argument("--json", action="store_true", help="print one JSON document instead of the table")
    p.set_defaults(func=cmd_rotor)


def cmd_rotor(args) -> int:
    import numpy as np

    from surrogate.errors import InvalidInputError
    from surrogate.physics.kinematics import frequencies
    from surrogate.physics.system import RPM

    from ..config import load_case
    from ..rotor import crossings, rotor_modes

    if not 2 <= args.speed_points <= 201:
        raise InvalidInputError("--speed-points", args.speed_points, "must be an integer from 2 to 201")
    system, settings = load_case(args.config)
    lo, hi = settings.limits.speed_range_rpm
    speeds = np.linspace(lo, hi, args.speed_points)
    modes = rotor_modes(system, settings.rotor, speeds)
    bpfo_per_rpm = frequencies(system.bearing, RPM).bpfo
    met = crossings(modes, bpfo_per_rpm, settings.coupling.lines)
    files = []
    if not args.no_plots:
        from ..reports.plots import save_figure

        files = save_figure(campbell_figure(modes, bpfo_per_rpm, settings.coupling.lines, met), args.out,
                            "rotor_campbell", formats=("png", "svg") if args.svg else ("png",))
    if args.json:
        print_json({**modes.to_document(), "crossings": met, "files": [str(f) for f in files]})
        return 0
    print(modes.table())
    for c in met:
        print(f"  line l = {c['line']} meets mode {c['mode']} ({c['kind']}, {c['whirl']} whirl) at "
              f"{c['speed_rpm']:.0f} rpm, {c['frequency_hz']:.1f} Hz")
    if not met:
        print(f"  no ball-pass line l = 1..{settings.coupling.lines} meets a mode in {lo:g}-{hi:g} rpm")
    for f in files:
        print(f"wrote {f}")
    return 0


def campbell_figure(modes, bpfo_per_rpm: float, lines: int, met):
    """The Campbell diagram: the modes against speed (forward solid, backward dashed) with the ball-pass lines
    l Z f_c over them and their crossings marked."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8, 5), layout="constrained")
    FigureCanvasAgg(fig)
    ax = fig.add_subplot()
    s = modes.speeds_rpm
    top = 1.3 * lines * bpfo_per_rpm * s[-1]  # the lines' reach: modes above it meet none
    shown = 0
    for i, m in enumerate(modes.modes):
        if m.kind == "torsional" or min(m.frequency_hz) > top:
            continue
        shown += 1
        ax.plot(s, m.frequency_hz, "--" if m.whirl == "backward" else "-", color=f"C{i % 10}",
                label=f"mode {i + 1}: {m.kind}, {m.whirl}" if m.whirl != "none" else f"mode {i + 1}: {m.kind}")
    for l in range(1, lines + 1):
        ax.plot(s, [l * bpfo_per_rpm * x for x in s], color="0.4", lw=0.8)
        ax.annotate(f"{l} Z f_c", (s[-1], l * bpfo_per_rpm * s[-1]), fontsize=8, color="0.3",
                    xytext=(-2, 3), textcoords="offset points", ha="right", va="bottom")
    for c in met:
        ax.plot(c["speed_rpm"], c["frequency_hz"], "o", mfc="none", mec="crimson", ms=8)
    ax.set_xlabel("shaft speed [rpm]")
    ax.set_ylabel("frequency [Hz]")
    ax.set_ylim(0, top)
    ax.set_title(f"Campbell diagram of the rotor ({modes.source})", fontsize=9)
    if shown:
        ax.legend(fontsize=7, loc="upper left")
    return fig
