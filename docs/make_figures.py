"""Writes the figures the README shows (docs/figures/*.png) from the built-in case; run after a change to a plot.

    python docs/make_figures.py

Each is exactly what ``wavetol allocate`` (amplitudes, campbell, budget), ``wavetol sweep --param
axial_limit_um --values 0.001:0.004:7`` (sweep) and ``wavetol train`` (parity, from a small campaign) write.
"""

from pathlib import Path

import allocator
from allocator.reports.plots import save_figure, write_figures
from allocator.sweeps import plot_sweep, sweep

HERE = Path(__file__).parent / "figures"


def main() -> None:
    spec = allocator.allocate().spec
    write_figures(spec, HERE)  # PNG, as `wavetol allocate` writes them
    from matplotlib.figure import Figure

    fig = Figure(figsize=(12, 4.5), layout="constrained")
    plot_sweep(sweep("axial_limit_um", [0.001, 0.0015, 0.002, 0.0025, 0.003, 0.0035, 0.004]), fig.subplots(1, 2))
    save_figure(fig, HERE, "sweep", formats=("png",))
    print("wrote", ", ".join(sorted(p.name for p in HERE.glob("*.png"))))


if __name__ == "__main__":
    main()
