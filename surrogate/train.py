"""The train job: fit the surrogate to a campaign's grid runs and validate it on its hold-out runs.

Validation metrics, per output, over the hold-out runs inside the surrogate's domain (an output the campaign
does not excite, below 1e-4 of its largest RMS, is reported as such and not judged):
- where the simulated value exceeds 1 % of that output's largest value in the campaign: the median and the
  95th percentile of the relative error (targets 2 % and 5 %);
- elsewhere: the largest absolute error as a fraction of that largest value (target 1 %).
The stated uncertainty of a prediction is rel_p95 * value + abs_p95, from the same hold-out runs.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .campaign import CampaignData, load_campaign
from .errors import InvalidInputError
from .model import OUTPUTS, WavinessSurrogate

TARGETS = {"median_rel": 0.02, "p95_rel": 0.05, "max_abs_frac": 0.01}
SIGNIFICANT = 0.01
NOT_EXCITED = 1e-4
"""An output whose largest value in the campaign stays below this fraction of the campaign's largest RMS is
negligible for every requirement (it could not reach 1 % of the dominant response amplified a hundredfold: the
axial outputs of a ball whirl pattern, 3e-6 of its radial one, the lines of orders nothing drives); it is reported
as "not excited", not judged against the targets, which judge each output on its own scale."""


def validate(model: WavinessSurrogate, data: CampaignData) -> dict:
    """Compare the model with the campaign's hold-out runs; sets ``model.uncertainty_`` and returns the report."""
    hold = [r for r in data.rows.values() if r["split"] == "holdout"]
    if not hold:
        raise InvalidInputError("campaign", "0 hold-out runs",
                                "validation needs runs held out from training; rerun the campaign with --holdout N")
    grid_rows = [r for r in data.rows.values() if r["split"] == "grid"]
    largest = {o: max(r[f"{o}_um"] for r in grid_rows) for o in OUTPUTS}
    truth = {o: [] for o in OUTPUTS}
    pred = {o: [] for o in OUTPUTS}
    used = skipped = 0
    for r in hold:
        p = model.predict(r["order"], r["amplitude_um"], r["speed_rpm"], strict=False)
        if not p.in_domain[0]:
            skipped += 1
            continue
        used += 1
        for o in OUTPUTS:
            truth[o].append(r[f"{o}_um"])
            pred[o].append(float(p.values[o][0]))
    report = {"holdout_runs": len(hold), "in_domain": used, "outside_domain": skipped, "targets": TARGETS,
              "significant_fraction": SIGNIFICANT, "outputs": {}}
    if used == 0:
        raise InvalidInputError("campaign", f"{len(hold)} hold-out runs", "none lies inside the surrogate's domain")
    scale = max(largest["radial_rms"], largest["axial_rms"])
    for o in OUTPUTS:
        t, q = np.array(truth[o]), np.array(pred[o])
        sig = t > SIGNIFICANT * largest[o]
        rel = np.abs(q[sig] - t[sig]) / t[sig]
        absf = np.abs(q[~sig] - t[~sig]) / largest[o]
        out = {"largest_um": largest[o], "excited": bool(largest[o] >= NOT_EXCITED * scale),
               "significant_runs": int(sig.sum()),
               "median_rel": float(np.median(rel)) if rel.size else None,
               "p95_rel": float(np.percentile(rel, 95)) if rel.size else None,
               "max_rel": float(rel.max()) if rel.size else None,
               "max_abs_frac": float(absf.max()) if absf.size else None}
        out["meets_targets"] = bool((rel.size == 0 or (out["median_rel"] <= TARGETS["median_rel"]
                                                       and out["p95_rel"] <= TARGETS["p95_rel"]))
                                    and (absf.size == 0 or out["max_abs_frac"] <= TARGETS["max_abs_frac"]))
        if not out["excited"]:
            out["meets_targets"] = True  # nothing to model: zero to round-off in every run
        abs_err = np.abs(q[~sig] - t[~sig])
        model.uncertainty_[o] = {
            "relative": float(np.percentile(rel, 95)) if rel.size else 0.0,
            "absolute_um": float(np.percentile(abs_err, 95)) if abs_err.size else 0.0,
        }
        report["outputs"][o] = out
    report["_parity"] = {o: (truth[o], pred[o]) for o in ("radial_rms", "axial_rms")}
    return report


def parity_plot(report: dict, path: Path) -> Path:
    """:func:`parity_figure` saved as PNG at ``path``."""
    path.parent.mkdir(parents=True, exist_ok=True)
    parity_figure(report).savefig(path, dpi=110)
    return path


def parity_figure(report: dict):
    """Relative error of the surrogate against the simulated RMS on the hold-out runs (no pyplot: no backend
    is chosen). x: the simulated value (log); y: (surrogate - simulated) / max(simulated, 1 % of the largest) in
    per cent, so that the +/- 2 % (median) and +/- 5 % (p95) targets are lines one can read, and runs too small to
    count are shown against the absolute floor that judges them."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 4.6), layout="constrained")
    axes = fig.subplots(1, 2)
    clipped = 0
    for ax, o in zip(axes, ("radial_rms", "axial_rms")):
        t, q = (np.array(x, dtype=float) for x in report["_parity"][o])
        big = report["outputs"][o]["largest_um"]
        sig = t > SIGNIFICANT * big
        err = 100.0 * (q - t) / np.maximum(t, SIGNIFICANT * big)
        pos = np.isfinite(t) & np.isfinite(q)
        floor = 1e-4 * big  # smaller values (orders that hardly excite this output) drawn at the axis' left edge
        x = np.maximum(t, floor)
        ax.semilogx(x[pos & ~sig], err[pos & ~sig], ".", color="0.6", ms=4,
                    label=f"< 1 % of largest: error / {SIGNIFICANT * big:.2g} um")
        ax.semilogx(x[pos & sig], err[pos & sig], "o", color="C0", ms=4, label="significant: error / simulated")
        ax.set_xlim(floor / 1.5, 2 * big)
        for y, style, label in ((2.0, "--", "+/- 2 % (median target)"), (5.0, ":", "+/- 5 % (p95)")):
            ax.axhline(y, color="k", ls=style, lw=0.8, label=label)
            ax.axhline(-y, color="k", ls=style, lw=0.8)
        ax.axhline(0.0, color="k", lw=0.5)
        ax.axvline(SIGNIFICANT * big, color="0.5", lw=0.6)
        worst = float(np.max(np.abs(err[pos]))) if pos.any() else 0.0
        lim = max(6.0, min(1.2 * worst, 50.0))
        ax.set_ylim(-lim, lim)
        clipped += int(np.sum(np.abs(err[pos]) > lim))
        s = report["outputs"][o]
        med = s["median_rel"]
        ax.set_title(f"{o.replace('_', ' ')}: median {100 * med:.2f} %, p95 {100 * s['p95_rel']:.2f} %"
                     if med is not None else f"{o.replace('_', ' ')}: no significant hold-out run", fontsize=10)
        ax.set_xlabel(f"simulated RMS [um] (below {floor:.1g} um: at the left edge)")
        ax.set_ylabel("surrogate error [%]")
        ax.grid(True, which="both", lw=0.3)
        ax.legend(loc="upper center", bbox_to_anchor=(0.5, -0.16), ncol=2, fontsize=7, frameon=False)
    fig.suptitle(f"Surrogate against {report['in_domain']} hold-out simulations"
                 + (f" ({clipped} beyond +/- 50 %, off the axis)" if clipped else ""))
    return fig


def train(campaign_dir: str | Path, out: str | Path, command: str | None = None) -> tuple[WavinessSurrogate, dict]:
    """Fit, validate, save the surrogate and its parity plot (``<out stem>_parity.png``)."""
    data = load_campaign(campaign_dir)
    model = WavinessSurrogate().fit(data)
    report = validate(model, data)
    parity = report.pop("_parity")
    model.validation_ = report
    if command:
        model.provenance_["train_command"] = command
    model.provenance_["campaign_command"] = data.manifest.get("command")
    out = Path(out)
    model.save(out)
    name = out.name.split(".")[0]
    plot = parity_plot({**report, "_parity": parity}, out.with_name(f"{name}_parity.png"))
    report["parity_plot"] = str(plot)
    return model, report


def validation_table(report: dict) -> str:
    """The hold-out validation of a trained surrogate as a table (relative errors in per cent); an output with
    no significant hold-out run reads "not measured", never "met"."""

    def pct(x):
        return "-" if x is None else f"{100 * x:.2f}%"

    out = [f"hold-out runs: {report['holdout_runs']} ({report['in_domain']} inside the domain)",
           f"{'output':>11} {'significant':>11} {'median_rel':>10} {'p95_rel':>8} {'max_rel':>8} "
           f"{'max_abs/largest':>15}  targets"]
    for name, st in report["outputs"].items():
        verdict = ("not excited" if not st.get("excited", True) else "not measured" if not st["significant_runs"]
                   else "met" if st["meets_targets"] else "MISSED")
        out.append(f"{name:>11} {st['significant_runs']:>11} {pct(st['median_rel']):>10} {pct(st['p95_rel']):>8} "
                   f"{pct(st['max_rel']):>8} {pct(st['max_abs_frac']):>15}  {verdict}")
    return "\n".join(out)
