"""Plots take the Axes they are given and return them; saving is separate."""


def test_a_plot_draws_on_the_axes_it_is_given(default_allocation):
    from matplotlib.figure import Figure

    import allocator

    spec, _ = default_allocation
    fig = Figure()
    ax = fig.add_subplot()
    assert allocator.plot_amplitudes(spec, ax=ax) is ax
    assert len(ax.patches) >= len(spec.orders)  # one bar per order
    ax2 = Figure().subplots(1, 2)
    assert allocator.plot_budget(spec, ax=ax2) == tuple(ax2)
