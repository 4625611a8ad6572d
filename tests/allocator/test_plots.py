"""Plots take the Axes they are given and return them; saving is separate."""


def test_a_plot_draws_on_the_axes_it_is_given(default_allocation):
    from matplotlib.figure import Figure

    import allocator

    spec, _ = default_allocation
    fig = Figure()
    ax = fig.add_subplot()
    assert allocator.plot_amplitudes(spec, ax=ax) is ax
    assert len(ax.patches) >= len(spec.part("outer").orders)  # one bar per order
    ax2 = Figure().subplots(1, 2)
    assert allocator.plot_budget(spec, ax=ax2) == tuple(ax2)


def test_every_figure_is_readable(default_allocation, tmp_path):
    """Rendered from the real spec: no text outside the canvas, every axis label with its unit, the amplitude
    legend beside the bars and not on them, the forbidden orders well above the axis floor."""
    from matplotlib.figure import Figure

    from allocator.reports.plots import FIGURES, figure
    from allocator.sweeps import plot_sweep, sweep

    spec, _ = default_allocation
    figures = [figure(spec, name) for name, *_ in FIGURES]  # as written, with their fixed margins
    res = sweep("axial_limit_um", [0.002, 0.003])
    fig = Figure(figsize=(12, 4.5), layout="constrained")
    plot_sweep(res, fig.subplots(1, 2))
    figures.append(fig)
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    for fig in figures:
        FigureCanvasAgg(fig)  # a canvas of its own: no global backend chosen
        fig.canvas.draw()
        renderer = fig.canvas.get_renderer()
        canvas = fig.bbox
        for ax in fig.axes:  # what is drawn: titles, labels, tick labels in view, legends, annotations
            box = ax.get_tightbbox(renderer)
            assert (box.x0 >= canvas.x0 - 1 and box.x1 <= canvas.x1 + 1 and box.y0 >= canvas.y0 - 1
                    and box.y1 <= canvas.y1 + 1), f"something drawn outside the canvas: {ax.get_title()!r}"
        for ax in fig.axes:
            assert ax.get_xlabel(), "every plot names its x axis"
            for label in (ax.get_xlabel(), ax.get_ylabel()):  # (a category axis carries no label)
                assert not label or ("[" in label and "]" in label), f"axis label without a unit: {label!r}"
    amp_ax = figures[0].axes[0]
    legend_box = amp_ax.get_legend().get_window_extent(figures[0].canvas.get_renderer())
    assert not legend_box.overlaps(amp_ax.get_window_extent(figures[0].canvas.get_renderer()))
    y0, _ = amp_ax.get_ylim()
    assert min(spec.part("outer").amplitudes_um) >= 3 * y0  # the forbidden orders are bars, not stubs


def test_the_measured_margins_follow_the_words_of_the_spec(default_allocation):
    """The margins that depend on the spec (the amplitude legend, the budget's requirement names) are measured:
    a process spec's legend and a velocity requirement's longer name stay on the canvas and off the axes."""
    from dataclasses import replace

    from allocator import allocate
    from allocator.reports.plots import figure

    spec, _ = default_allocation
    base = spec.settings
    wide = allocate(settings=replace(base, limits=replace(base.limits, radial_velocity_limit_mm_s=0.05)),
                    process="auto", cross_check=False).spec
    assert "radial_velocity" in wide.budget
    for name in ("amplitudes", "budget"):
        plain, long = figure(spec, name), figure(wide, name)
        for fig in (plain, long):
            fig.canvas.draw()
            renderer = fig.canvas.get_renderer()
            for ax in fig.axes:
                box = ax.get_tightbbox(renderer)
                assert fig.bbox.x0 - 1 <= box.x0 and box.x1 <= fig.bbox.x1 + 1, (name, ax.get_title())
            if name == "amplitudes":  # the legend beside the bars, wherever its width puts them
                ax = fig.axes[0]
                assert not ax.get_legend().get_window_extent(renderer).overlaps(ax.get_window_extent(renderer))
        if name == "budget":  # the margin is the widest requirement's words: measured, neither cut nor loose
            for fig in (plain, long):
                renderer = fig.canvas.get_renderer()
                left = min(t.get_window_extent(renderer).x0 for t in fig.axes[0].get_yticklabels())
                assert 0 <= left <= 3 * 8 * fig.dpi / 72, left


def test_both_formats_share_one_layout_and_the_figure_keeps_its_engine(default_allocation, tmp_path):
    """save_figure solves a constrained layout once (for the PNG), the SVG reuses it, and its text stays text."""
    import re

    from matplotlib.figure import Figure
    from matplotlib.layout_engine import ConstrainedLayoutEngine

    import allocator
    from allocator.reports.plots import save_figure

    spec, _ = default_allocation
    fig = Figure(figsize=(10, 4.5), layout="constrained")
    allocator.plot_amplitudes(spec, ax=fig.subplots())
    png, svg = save_figure(fig, tmp_path, "a")
    assert isinstance(fig.get_layout_engine(), ConstrainedLayoutEngine)
    x0, y0, w, h = fig.axes[0].get_position().bounds
    assert 0.02 < x0 < 0.2 and 0.5 < w < 0.95  # laid out (not the default subplot box), legend to the right
    width_pt = float(re.search(r'width="([\d.]+)pt"', svg.read_text()).group(1))
    assert width_pt == 720.0 and png.read_bytes()[:4] == b"\x89PNG"
    assert ">Order-resolved waviness tolerance: outer race</text>" in svg.read_text()


def test_the_figures_use_no_mathtext(default_allocation):
    """A forked child must not read fonts its parent opened: matplotlib empties its font cache after a fork, not
    mathtext's, so no figure text or marker of a spec may be mathtext (``$...$``)."""
    from matplotlib.text import Text

    from allocator.reports.plots import FIGURES, figure

    spec = default_allocation[0]
    for name, *_ in FIGURES:
        fig = figure(spec, name)
        fig.canvas.draw()
        texts = [t.get_text() for t in fig.findobj(Text)]
        markers = [str(ln.get_marker()) for ax in fig.axes for ln in ax.lines]
        assert not [t for t in texts + markers if t.count("$") >= 2], name
