"""Figures read as an engineer reads them: each check below is a defect someone found in a written figure.

- no text struck through by a line, no two texts on top of each other;
- the data fill the axes (no empty half), no limit drawn on the frame;
- a legend inside the axes covers no data;
- one length unit per figure; plain tick labels on log axes; every kind of marker in the legend;
- words, not identifiers: no configuration paths (``coupling.avoid[0]``), no constraint ids (``radial@4000rpm``).
"""

from __future__ import annotations

import re

import numpy as np
import pytest

LENGTH_UNIT = re.compile(r"(?<![A-Za-z])(nm|um|µm|mm)(?![A-Za-z/])")
IDENTIFIER = re.compile(r"\w+\.\w+\[\d+\]|@\d+(\.\d+)?rpm|:l\d+:|\d+(\.\d+)?Hz:")
FILL = 0.75
"""The least fraction of an axis's span the data cover (log axes in decades)."""


def _draw(fig):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    if not isinstance(fig.canvas, FigureCanvasAgg):
        FigureCanvasAgg(fig)
    fig.canvas.draw()
    return fig.canvas.get_renderer()


def _visible_texts(ax):
    return [t for t in ax.texts if t.get_visible() and t.get_text().strip()]


def _drawn_lines(ax):
    return [ln for ln in ax.lines if ln.get_visible() and len(ln.get_xydata())]


def _is_data(artist, ax) -> bool:
    """Drawn in data coordinates in both directions (not an axhline / axvline / span across the axes)."""
    return artist.get_transform() == ax.transData


def _points(line, step_px=1.0) -> np.ndarray:
    """The display points of a line, its segments sampled every ``step_px`` where it is drawn as a line."""
    xy = np.asarray(line.get_xydata(), dtype=float)
    pts = line.get_transform().transform(xy)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if line.get_linestyle() in ("None", "", " ") or len(pts) < 2:
        return pts
    out = [pts[:1]]
    for a, b in zip(pts[:-1], pts[1:]):
        n = max(1, int(np.hypot(*(b - a)) / step_px))
        t = np.linspace(0.0, 1.0, n + 1)[1:, None]
        out.append(a + t * (b - a))
    return np.concatenate(out)


def _inside(pts, box, shrink=1.5) -> bool:
    return bool(np.any((pts[:, 0] > box.x0 + shrink) & (pts[:, 0] < box.x1 - shrink)
                       & (pts[:, 1] > box.y0 + shrink) & (pts[:, 1] < box.y1 - shrink)))


def defects(fig) -> list[str]:
    """What is wrong with a figure, in words (empty: nothing found)."""
    from matplotlib.patches import Rectangle
    from matplotlib.text import Text

    renderer = _draw(fig)
    found = []
    for ax in fig.axes:
        title = ax.get_title() or ax.get_ylabel()
        texts = _visible_texts(ax)
        lines = _drawn_lines(ax)
        boxes = [(t, t.get_window_extent(renderer)) for t in texts]
        for t, box in boxes:
            for ln in lines:
                if ln.get_linestyle() not in ("None", "", " ") and _inside(_points(ln), box):
                    found.append(f"{title}: the text {t.get_text()!r} is struck through by a line")
                    break
        for i, (t, a) in enumerate(boxes):
            for u, b in boxes[i + 1:]:
                if a.overlaps(b):
                    found.append(f"{title}: the texts {t.get_text()!r} and {u.get_text()!r} overlap")
        legend = ax.get_legend()
        frame = ax.get_window_extent(renderer)
        if legend is not None:
            lbox = legend.get_window_extent(renderer)
            if lbox.overlaps(frame):
                for ln in lines:
                    if _is_data(ln, ax) and _inside(_points(ln, 3.0), lbox, shrink=0.0):
                        found.append(f"{title}: the legend covers the data ({ln.get_label()!r})")
                        break
                for p in ax.patches:
                    if isinstance(p, Rectangle) and _is_data(p, ax) and p.get_window_extent(renderer).overlaps(lbox):
                        found.append(f"{title}: the legend covers a bar")
                        break
            markers = {h.get_marker() for h in legend.legend_handles if hasattr(h, "get_marker")}
        else:
            markers = set()
        for ln in lines:  # every kind of marker drawn alone (checks, crossings) is explained in the legend
            if (ln.get_linestyle() in ("None", "", " ") and ln.get_marker() not in (None, "None", "")
                    and ln.get_marker() not in markers and _is_data(ln, ax)):
                found.append(f"{title}: the marker {ln.get_marker()!r} is not in the legend")
        # the data fill the axes: bars, data lines and markers; a horizontal limit counts for y, a vertical for x
        xs, ys = [], []
        for ln in lines:
            pts = _points(ln, 50.0)
            if _is_data(ln, ax):
                xs.append(pts[:, 0]), ys.append(pts[:, 1])
            elif ln.get_transform() == ax.get_yaxis_transform():  # axhline: y in data
                ys.append(pts[:, 1])
            elif ln.get_transform() == ax.get_xaxis_transform():  # axvline: x in data
                xs.append(pts[:, 0])
            else:  # in axes coordinates (a strip of markers): both
                xs.append(pts[:, 0]), ys.append(pts[:, 1])
        for p in ax.patches:
            if isinstance(p, Rectangle) and _is_data(p, ax):
                box = p.get_window_extent(renderer)
                xs.append(np.array([box.x0, box.x1])), ys.append(np.array([box.y0, box.y1]))
        for name, values, lo, size in (("x", xs, frame.x0, frame.width), ("y", ys, frame.y0, frame.height)):
            v = np.concatenate(values) if values else np.zeros(0)
            v = v[np.isfinite(v) & (v >= lo - 1) & (v <= lo + size + 1)]
            if len(v) and (v.max() - lo) / size < FILL:
                found.append(f"{title}: the data reach {100 * (v.max() - lo) / size:.0f} % of the {name} axis "
                             "(its far part is empty)")
        for ln in lines:  # a limit (a horizontal line of data) drawn on the frame
            if _is_data(ln, ax) and len(ln.get_xydata()) > 1:
                ys = _points(ln)[:, 1]
                if np.ptp(ys) < 0.5 and (min(abs(ys[0] - frame.y1), abs(ys[0] - frame.y0)) < 0.03 * frame.height):
                    found.append(f"{title}: the line {ln.get_label()!r} lies on the frame")
        data = [ln for ln in lines if _is_data(ln, ax) and len(ln.get_xydata()) > 1]
        for i, a in enumerate(data):  # a curve hidden under another drawn on the same points
            for j, b in enumerate(data):
                if i == j or len(a.get_xydata()) != len(b.get_xydata()):
                    continue
                pa, pb = _points(a), _points(b)
                if len(pa) == len(pb) and np.allclose(pa, pb, atol=1.0, equal_nan=True):
                    top, bottom = (a, b) if (a.get_zorder(), i) > (b.get_zorder(), j) else (b, a)
                    no_marker = bottom.get_marker() in (None, "None", "")
                    covered = no_marker or (bottom.get_marker() == top.get_marker()
                                            and bottom.get_markersize() <= top.get_markersize())
                    if (top is a and not bottom.get_label().startswith("_") and top.get_linestyle() == "-"
                            and top.get_linewidth() >= bottom.get_linewidth() and covered):
                        found.append(f"{title}: {bottom.get_label()!r} is hidden under {top.get_label()!r}")
        for axis in (ax.xaxis, ax.yaxis):
            if axis.get_scale() == "log":
                for label in axis.get_ticklabels(which="both"):
                    if label.get_visible() and re.search(r"times|\^|\\", label.get_text()):
                        found.append(f"{title}: the log tick label {label.get_text()!r} is not a plain number")
    boxes = [(ax, ax.get_tightbbox(renderer)) for ax in fig.axes if ax.get_visible()]
    for i, (a, box) in enumerate(boxes):
        if not (box.x0 >= fig.bbox.x0 - 1 and box.x1 <= fig.bbox.x1 + 1 and box.y0 >= fig.bbox.y0 - 1
                and box.y1 <= fig.bbox.y1 + 1):
            found.append(f"{a.get_title()}: drawn beyond the canvas (clipped)")
        for b, other in boxes[i + 1:]:
            if box.overlaps(other) and not (a.get_position().overlaps(b.get_position())):
                inter = min(box.x1, other.x1) - max(box.x0, other.x0)
                if inter > 2:
                    found.append(f"{a.get_title()} and {b.get_title()}: the panels' texts run into each other")
    words = [t.get_text() for t in fig.findobj(Text) if t.get_visible() and t.get_text().strip()]
    units = {m.group(1).replace("µm", "um") for w in words for m in LENGTH_UNIT.finditer(w)}
    if len(units) > 1:
        found.append(f"lengths in {sorted(units)} within one figure")
    found += [f"an identifier where words belong: {w!r}" for w in words if IDENTIFIER.search(w)]
    return found


@pytest.fixture(scope="module")
def process_spec():
    import allocator

    return allocator.allocate(process="auto", cross_check=False).spec


@pytest.mark.parametrize("name", ["amplitudes", "campbell", "budget"])
def test_the_figures_of_the_main_job_have_no_defect(default_allocation, process_spec, name):
    from allocator.reports.plots import figure

    for spec in (default_allocation[0], process_spec):
        assert defects(figure(spec, name)) == []


def test_the_sweep_figures_have_no_defect():
    """A sweep whose forbidden orders change with the limit (many coloured curves), in cost and in process terms
    (a route label per point)."""
    from matplotlib.figure import Figure

    from allocator.sweeps import plot_sweep, sweep

    for kwargs in ({}, {"process": "auto"}):
        res = sweep("radial_limit_um", [0.006, 0.017, 0.03, 0.05], **kwargs)  # infeasible, lapping, honing
        fig = Figure(figsize=(12, 4.5), layout="constrained")
        plot_sweep(res, fig.subplots(1, 2))
        assert defects(fig) == [], kwargs


def test_the_checks_find_each_defect_they_name():
    """Each check fails on a figure that has its defect."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(6, 4))
    ax = fig.subplots()
    ax.plot([0, 40], [0, 10], label="line")
    ax.annotate("struck", (20, 5), ha="center", va="center")
    ax.annotate("a", (1, 9)), ax.annotate("a too", (1, 9))
    ax.plot([2, 3], [4, 6], "D", ls="none")
    ax.set_xlim(0, 40)
    ax.set_xlabel("shift [nm]"), ax.set_ylabel("amplitude [um]")
    ax.axhline(10, color="k", label="coupling.avoid[0] 571 Hz")
    ax.set_ylim(0, 10)
    ax.legend(loc="center")
    found = " | ".join(defects(fig))
    for needle in ("struck through", "overlap", "'D' is not in the legend", "lengths in",
                   "coupling.avoid[0]", "the legend covers the data"):
        assert needle in found, needle
    fig = Figure()
    ax = fig.subplots()
    ax.plot([1, 2, 3, 4], [1, 2, 3, 4])
    ax.plot([1, 4], [4, 4], label="limit")
    ax.set_yscale("log")
    ax.set_ylim(1, 4)
    ax.set_xlim(0, 20)
    found = " | ".join(defects(fig))
    assert "the data reach 20 % of the x axis" in found
    assert "lies on the frame" in found
    assert "not a plain number" in found
    fig = Figure()
    ax = fig.subplots()
    ax.plot([1, 2, 3], [1, 2, 3], lw=1, label="order-resolved")
    ax.plot([1, 2, 3], [1, 2, 3], lw=2, label="uniform")
    assert "'order-resolved' is hidden under 'uniform'" in " | ".join(defects(fig))
