"""The order-resolved tolerance spec: what a design engineer puts on the drawing.

Built from a solved :class:`~allocator.problem.AllocationProblem`:
- ``orders``: per order the allowed amplitude, the constraints that bind it, and its ball-pass line;
  an order is bound by a kind of constraint when the multipliers times the gradients of that kind carry at least
  ``BINDING_SHARE`` of the order's marginal cost (KKT stationarity), listed largest share first; by ``process``
  at its floor, by ``contact`` at the surrogate's loss-of-contact domain limit;
- ``roundness_tolerance_um``: the peak-to-valley roundness of the worst-case profile of the allowed spectrum,
  2 sum A_k (FGC1);
- ``forbidden_orders`` (FGC2): orders held below ``forbid_ratio`` of what roundness alone would allow them;
- ``uniform_equivalent_um``: the conventional spec, the largest single cap for every order that meets the same
  requirements, and the gain over it.
"""

from __future__ import annotations

import csv
import io
import json
import math
from pathlib import Path

import numpy as np

from surrogate.physics.config import system_hash, system_to_document
from surrogate.errors import InvalidInputError

from .problem import AllocationProblem
from .solvers import SolveResult

BINDING_SHARE = 0.10
FORMAT = "wavetol-spec"
VERSION = 1
CSV_COLUMNS = ["order", "max_amplitude_um", "binding", "line", "line_frequency_min_hz", "line_frequency_max_hz",
               "widening_factor", "forbidden", "reason"]


def binding_of(problem: AllocationProblem, result: SolveResult, dg: np.ndarray):
    """Per order: the constraint kinds that hold it, largest KKT share first (see module docstring), and the
    name of the single constraint with the largest share (None when no constraint carries any)."""
    kinds_out, worst_out = [], []
    for j in range(len(problem.orders)):
        terms = result.multipliers * dg[:, j]
        total = float(terms[terms > 0].sum())
        share: dict[str, float] = {}
        if total > 0:
            for c, t in zip(problem.constraints, terms):
                if t > 0:
                    share[c.kind] = share.get(c.kind, 0.0) + float(t) / total
        kinds = [k for k, v in sorted(share.items(), key=lambda kv: -kv[1]) if v >= BINDING_SHARE]
        if result.lower_active[j]:
            kinds.append("process")
        if result.upper_active[j] and "contact" not in kinds:
            kinds.append("contact")
        kinds_out.append(kinds)
        worst_out.append(problem.constraints[int(np.argmax(terms))].name if total > 0 else None)
    return kinds_out, worst_out


def uniform_equivalent(problem: AllocationProblem, settings=None, iterations: int = 60) -> float | None:
    """Largest u with every order at u meeting every requirement (bisection; None if even the floors fail)."""
    ev = problem._evaluator_cached()
    ubg = problem.upper_bounds(settings)
    n = len(problem.orders)

    def ok(u):
        return bool(np.all(np.array(ev(np.full(n, u))[0]).ravel() <= ubg * (1 + 1e-12)))

    lo = float(problem.lower.max())
    hi = float(problem.upper.min())
    if hi < lo or not ok(lo):
        return None
    if ok(hi):
        return hi
    for _ in range(iterations):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if ok(mid) else (lo, mid)
    return lo


def build_spec(problem: AllocationProblem, result: SolveResult, cross_check: dict | None, settings=None,
               surrogate_label: str = "built-in") -> dict:
    """The spec document (JSON-ready) of a solved problem."""
    settings = settings or problem.settings
    ev = problem._evaluator_cached()
    a = result.amplitudes_um
    g, cost, dg = (np.array(x) for x in ev(a))
    g = g.ravel()
    ubg = problem.upper_bounds(settings)
    phys = problem.physical_values(g)
    limits_phys = problem.physical_values(ubg)
    binding, worst_of = binding_of(problem, result, np.asarray(dg))
    lim = settings.limits
    u = uniform_equivalent(problem, settings)
    n = len(problem.orders)
    sum_cap = min(lim.roundness_limit_um / 2.0,
                  lim.contact_fraction * problem.preload_deflection_um / problem.cos_alpha0)
    roundness_only = np.minimum(sum_cap / n, problem.upper)
    s_lo, s_hi = lim.speed_range_rpm
    orders, forbidden = [], []
    cost_model = settings.cost
    for j, k in enumerate(problem.orders):
        l = problem.line_of[k]
        f_lo, f_hi = l * problem.bpfo_per_rpm * s_lo, l * problem.bpfo_per_rpm * s_hi
        is_forbidden = bool(a[j] < lim.forbid_ratio * roundness_only[j])
        reason = None
        if is_forbidden:
            why = [b for b in binding[j] if b not in ("roundness", "contact")] or binding[j]
            reason = f"held by {', '.join(why)}" + (f" ({worst_of[j]})" if worst_of[j] else "")
            forbidden.append({"order": k, "max_amplitude_um": float(a[j]),
                              "roundness_alone_um": float(roundness_only[j]), "reason": reason})
        orders.append({"order": k, "max_amplitude_um": float(a[j]), "binding": binding[j], "line": l,
                       "line_frequencies_hz": [f_lo, f_hi],
                       "widening_factor": (float(a[j] / u) if u else None),
                       "forbidden": is_forbidden, "reason": reason})
    predicted = []
    for s in problem.speeds_rpm:
        row = {"speed_rpm": float(s)}
        for c, val, limv in zip(problem.constraints, phys, limits_phys):
            if c.speed_rpm == s and c.kind in ("radial", "axial", "radial_velocity", "axial_velocity"):
                key = {"radial": "radial_rms_um", "axial": "axial_rms_um",
                       "radial_velocity": "radial_velocity_rms_mm_s",
                       "axial_velocity": "axial_velocity_rms_mm_s"}[c.kind]
                row[key] = float(val)
                row[key.replace("_rms", "_limit")] = float(limv)
        predicted.append(row)
    coupling = [{"constraint": c.name, "band": c.detail["band"], "band_hz": c.detail["band_hz"],
                 "line": c.detail["line"], "direction": c.detail["direction"], "speed_rpm": float(c.speed_rpm),
                 "frequency_hz": c.detail["frequency_hz"], "line_um": float(val), "limit_um": float(limv)}
                for c, val, limv in zip(problem.constraints, phys, limits_phys) if c.kind == "coupling"]
    budget = {kind: {"used": used, "constraint": problem.constraints[i].name, "value": float(phys[i]),
                     "limit": float(limits_phys[i])}
              for kind, (i, used) in problem.worst_per_kind(phys, limits_phys).items()}
    cost_alloc = float(np.sum(cost_model.value(a, np_=np)))
    cost_uniform = float(np.sum(cost_model.value(np.full(n, u), np_=np))) if u else None
    sur = problem.surrogate
    return {
        "format": FORMAT, "version": VERSION,
        "system": {"config": system_to_document(problem.system), "config_hash": system_hash(problem.system)},
        "surrogate": {"source": surrogate_label, "config_hash": sur.system_hash_,
                      "stated_relative_error": {o: sur.uncertainty_[o]["relative"] for o in sur.uncertainty_}},
        "orders": orders,
        "roundness_tolerance_um": float(2.0 * a.sum()),
        "forbidden_orders": forbidden,
        "forbidden_frequencies_hz": [{"source": b["source"], "frequency_hz": b["frequency_hz"],
                                      "band_hz": [b["low_hz"], b["high_hz"]],
                                      "line_limit_um": settings.coupling.line_limit_um,
                                      "directions": list(b["directions"])} for b in problem.bands],
        "uniform_equivalent_um": u,
        "gain": {"cost_allocated": cost_alloc, "cost_uniform": cost_uniform,
                 "cost_ratio_uniform_over_allocated": (cost_uniform / cost_alloc) if cost_uniform else None,
                 "median_widening_factor": (float(np.median(a / u)) if u else None),
                 "roundness_uniform_um": (2.0 * n * u) if u else None},
        "predicted": predicted,
        "coupling_lines": coupling,
        "budget": budget,
        "speeds_rpm": problem.speeds_rpm.tolist(),
        "limits": settings.as_document(),
        "cost": {"model": cost_model.model, "total": cost_alloc},
        "solver": {"name": result.solver, "status": result.status, "iterations": result.iterations,
                   "seconds": result.seconds, "cross_check": cross_check},
    }


def spec_csv(spec: dict) -> str:
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(CSV_COLUMNS)
    for o in spec["orders"]:
        w.writerow([o["order"], f"{o['max_amplitude_um']:.6g}", ";".join(o["binding"]), o["line"],
                    f"{o['line_frequencies_hz'][0]:.6g}", f"{o['line_frequencies_hz'][1]:.6g}",
                    "" if o["widening_factor"] is None else f"{o['widening_factor']:.4g}",
                    "true" if o["forbidden"] else "false", o["reason"] or ""])
    return buf.getvalue()


def write_spec(spec: dict, directory: str | Path) -> list[Path]:
    d = Path(directory)
    try:
        d.mkdir(parents=True, exist_ok=True)
        (d / "spec.json").write_text(json.dumps(spec, indent=2) + "\n")
        (d / "spec.csv").write_text(spec_csv(spec))
    except OSError as exc:
        raise InvalidInputError("--out", str(d), f"cannot be written ({exc.strerror})") from None
    return [d / "spec.json", d / "spec.csv"]


def load_spec(path: str | Path) -> dict:
    p = Path(path)
    try:
        doc = json.loads(p.read_text())
    except FileNotFoundError:
        raise InvalidInputError("--spec", str(path), "file not found") from None
    except (OSError, json.JSONDecodeError) as exc:
        raise InvalidInputError("--spec", str(path), f"is not readable JSON ({exc})") from None
    if doc.get("format") != FORMAT or doc.get("version") != VERSION:
        raise InvalidInputError("--spec", str(path), f"must be a {FORMAT} file of version {VERSION}")
    return doc


def spec_table(spec: dict) -> str:
    """A readable table of the spec and its gain over the uniform (roundness-only) spec."""
    u = spec["uniform_equivalent_um"]
    out = [f"{'order':>5} {'max_amp_um':>10} {'x uniform':>9} {'line':>4} {'line_hz':>15}  binding"]
    for o in spec["orders"]:
        f = o["line_frequencies_hz"]
        w = "-" if o["widening_factor"] is None else f"{o['widening_factor']:.2f}"
        mark = "  FORBIDDEN" if o["forbidden"] else ""
        out.append(f"{o['order']:>5} {o['max_amplitude_um']:>10.4f} {w:>9} {o['line']:>4} "
                   f"{f[0]:>7.1f}-{f[1]:<7.1f}  {', '.join(o['binding']) or '-'}{mark}")
    g = spec["gain"]
    out.append("")
    out.append(f"roundness tolerance (worst-case peak-to-valley of the allowed spectrum): "
               f"{spec['roundness_tolerance_um']:.3f} um")
    if u:
        out.append(f"conventional spec (one cap for every order, same requirements): {u:.4f} um per order, "
                   f"roundness {g['roundness_uniform_um']:.3f} um")
        out.append(f"gain: median order widened {g['median_widening_factor']:.2f} x; manufacturing cost "
                   f"{g['cost_allocated']:.4g} against {g['cost_uniform']:.4g} "
                   f"(uniform / allocated = {g['cost_ratio_uniform_over_allocated']:.2f})")
    else:
        out.append("conventional spec: no single cap meets the requirements")
    if spec["forbidden_orders"]:
        out.append("forbidden orders (FGC2): " + "; ".join(
            f"{f['order']} ({f['max_amplitude_um']:.4f} um, {f['reason']})" for f in spec["forbidden_orders"]))
    s = spec["solver"]
    cc = s["cross_check"]
    out.append(f"solver: {s['name']} {s['status']}, {s['iterations']} iterations, {s['seconds'] * 1e3:.0f} ms"
               + (f"; convex cross-check (clarabel) max rel. difference {cc['max_relative_difference']:.2e}"
                  if cc else ""))
    return "\n".join(out) + "\n"
