"""The spec as text: the printed table, the CSV (one row per part and order) and the process routes' table."""

from __future__ import annotations

import csv
import io
from pathlib import Path

from surrogate.errors import InvalidInputError

from ..allocation.routes import reason_excess, reason_numbers
from ..settings import PART_WORDS
from ..spec import Spec

PART_TITLES = {**PART_WORDS, "ball": "balls (every ball the same spectrum, any phases)"}
CSV_COLUMNS = ["order", "max_amplitude_um", "binding", "line", "line_frequency_min_hz", "line_frequency_max_hz",
               "widening_factor", "forbidden", "reason"]


def spec_csv(spec: Spec) -> str:
    """One row per part and order (columns ``part`` and ``CSV_COLUMNS``)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(["part"] + CSV_COLUMNS)
    for part, o in ((p, o) for p, t in spec.parts.items() for o in t.orders):
        w.writerow([part, o.order, f"{o.max_amplitude_um:.6g}", ";".join(o.binding), o.line,
                    f"{o.line_frequencies_hz[0]:.6g}", f"{o.line_frequencies_hz[1]:.6g}",
                    "" if o.widening_factor is None else f"{o.widening_factor:.4g}",
                    "true" if o.forbidden else "false", o.reason or ""])
    if spec.test_rig is not None:  # the high orders allocated for the rig's bands, after the table's
        from surrogate.physics.kinematics import frequencies, lines_hz
        from surrogate.physics.system import RPM

        lo, hi = spec.limits.speed_range_rpm
        per_rpm = frequencies(spec.system.bearing, RPM)  # [Hz/rpm]
        for o in spec.test_rig["high_orders"]:
            part = o.get("part", "outer")
            hz = (lines_hz(part, o["order"], spec.system.bearing.ball_count, per_rpm) or [0.0])[0]
            w.writerow([part, o["order"], f"{o['max_amplitude_um']:.6g}", ";".join(o["binding"]), o.get("line", ""),
                        f"{hz * lo:.6g}", f"{hz * hi:.6g}", "", "false",
                        "high order for the test rig's bands: linear regime, outside the roundness and contact "
                        "requirements"])
    return buf.getvalue()


REQUIREMENT_COLUMNS = ["kind", "requirement", "quantity", "unit", "limit", "value", "used"]


def requirements_csv(spec: Spec) -> str:
    """One row per kind of requirement at its most used constraint (the spec's budget), and per test-rig band
    limit: what it measures in words (``quantity``), its unit, limit, the allocated spec's value and the share
    used."""
    from ..allocation.combination import Kind

    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    w.writerow(REQUIREMENT_COLUMNS)
    for kind, item in spec.budget.items():
        if kind == "rig_band":
            continue  # one row per band below
        k = Kind(kind)
        w.writerow([kind, item.constraint, k.quantity, k.unit, f"{item.limit:.6g}", f"{item.value:.6g}",
                    f"{item.used:.4f}"])
    if spec.test_rig is not None:
        words = Kind.RIG_BAND.quantity
        for b in spec.test_rig["bands"]:
            if b["limit_um_s"] is not None:
                w.writerow(["rig_band", f"rig:{b['name']}", words, "um/s", f"{b['limit_um_s']:.6g}",
                            f"{b['predicted_um_s']:.6g}", f"{b['predicted_um_s'] / b['limit_um_s']:.4f}"])
            if b.get("limit_db") is not None:
                w.writerow(["rig_band", f"rig:{b['name']}:acceleration",
                            words.replace("velocity", "acceleration").replace("[um/s]", "[dB re 1 um/s^2, ISO 1683]"),
                            "dB re 1 um/s^2", f"{b['limit_db']:.6g}", f"{b['predicted_db']:.6g}",
                            f"{10 ** ((b['predicted_db'] - b['limit_db']) / 20):.4f}"])
    return buf.getvalue()

def spec_table(spec: Spec) -> str:
    """A readable table of the spec, part by part, and its gain over the uniform (roundness-only) spec."""
    u = spec.uniform_equivalent_um
    out = []
    for part, t in spec.parts.items():
        out.append(f"{PART_TITLES[part]}:")
        out.append(f"{'order':>5} {'max_amp_um':>10} {'x uniform':>9} {'line':>4} {'line_hz':>15}  binding")
        for o in t.orders:
            f = o.line_frequencies_hz
            w = "-" if o.widening_factor is None else f"{o.widening_factor:.2f}"
            mark = "  FORBIDDEN" if o.forbidden else ""
            out.append(f"{o.order:>5} {o.max_amplitude_um:>10.4f} {w:>9} {o.line:>4} "
                       f"{f[0]:>7.1f}-{f[1]:<7.1f}  {', '.join(o.binding) or '-'}{mark}")
        out.append(f"roundness tolerance (worst-case peak-to-valley of the allowed spectrum): "
                   f"{t.roundness_tolerance_um:.3f} um")
        out.append("forbidden orders (FGC2): " + ("; ".join(
            f"{x.order} ({x.max_amplitude_um:.4f} um, {x.reason})" for x in t.forbidden_orders) or "none"))
        out.append("")
    g = spec.gain
    if u:
        out.append(f"conventional spec (one cap for every order, same requirements): {u:.4f} um per order, "
                   f"outer-race roundness {g.roundness_uniform_um:.3f} um")
        out.append(f"gain: median order widened {g.median_widening_factor:.2f} x; manufacturing cost "
                   f"{g.cost_allocated:.4g} against {g.cost_uniform:.4g} "
                   f"(uniform / allocated = {g.cost_ratio_uniform_over_allocated:.2f})")
    else:
        out.append("conventional spec: no single cap meets the requirements")
    lim = spec.limits
    if lim.combination == "statistical":
        out.append(f"combination: statistical, every limit met by {100 * lim.yield_target:.2f} % of parts with "
                   "random phases (Monte Carlo calibrated)")
    else:
        out.append("combination: worst case (every limit met for every phase combination)")
    loaded = _loaded_balls(spec.system)
    if loaded is not None:
        how = ("an outer-race order's orientation on its seat one more random phase (its lines' two halves)"
               if lim.combination == "statistical" else
               "each line's forward and backward whirl at the order's worst orientation on its seat")
        inner = "; the inner race's lines turn with it and do not depend on it" if "inner" in spec.parts else ""
        out.append(f"load zone: {loaded} of {spec.system.bearing.ball_count} balls carry the load at rest, so every "
                   f"order drives every line: {how}{inner}, in the linear regime (docs/model.md 3.4, 3.5)")
    if lim.radial_measure == "transducer":
        out.append("vibration measured as: radial, the RMS one radial transducer reads at its worst mounting angle "
                   "(each line's whirl ellipse along its major axis); axial, the RMS of z; both over every line")
    else:
        out.append("vibration measured as: radial, the orbit RMS sqrt(mean(x^2 + y^2)) of the shaft (sqrt(2) x one "
                   "transducer's RMS for a circular whirl); axial, the RMS of z; both over every line")
    if spec.test_rig is not None:
        out.extend(rig_table(spec.test_rig))
    s = spec.solver
    cc = s.cross_check
    line = f"solver: {s.name} {s.status}, {s.iterations} iterations, {s.seconds * 1e3:.0f} ms"
    if cc and cc.get("status") == "failed":
        line += f"; convex cross-check (clarabel) FAILED: {cc.get('message')}"
    elif cc and "relative_difference_yield" in cc:
        line += (f"; convex cross-check (clarabel) spec yield {100 * cc['spec_yield']:.4f} % against "
                 f"{100 * cc['ipopt_spec_yield']:.4f} % (rel. difference {cc['relative_difference_yield']:.1e})")
    elif cc:
        line += f"; convex cross-check (clarabel) max rel. difference {cc['max_relative_difference']:.2e}"
    if cc and cc.get("within_tolerance") is False:
        line += f" (BEYOND its tolerance {cc['tolerance']:g}: the spec rests on the nonlinear surrogate alone)"
    out.append(line)
    if spec.process is not None:
        out.append("")
        out.append(route_table(spec.process))
        out.append(comparison_line(spec.process))
    return "\n".join(out) + "\n"


def write_spec(spec: Spec, directory: str | Path) -> list[Path]:
    """``spec.json``, ``spec.csv`` (the orders) and ``requirements.csv`` (what each requirement measures, its
    limit and the spec's value) in ``directory``."""
    d = Path(directory)
    out = spec.save(d / "spec.json")
    try:
        (d / "spec.csv").write_text(spec_csv(spec))
        (d / "requirements.csv").write_text(requirements_csv(spec))
    except OSError as exc:
        raise InvalidInputError("directory", str(d), f"cannot be written ({exc.strerror})") from None
    return [out, d / "spec.csv", d / "requirements.csv"]


def route_table(doc: dict) -> str:
    """Every route tried: cost, feasibility, spec yield and cost per good part, or why it cannot hold the function."""
    per = f"per good {doc.get('per', 'part')}"
    lines = [f"process routes (capability x {doc['capability_factor']:g} as floors, {doc['catalog']} catalog):",
             f"  {'route':<42} {'cost':>5} {'yield %':>9} {per:>13}  why not"]
    for r in doc["routes"]:
        if r["feasible"]:
            lines.append(f"  {r['route']:<42} {r['route_cost']:>5.2f} {100 * r['spec_yield']:>9.4f} "
                         f"{r['cost_per_good_part']:>13.4f}")
        else:
            lines.append(f"  {r['route']:<42} {r['route_cost']:>5.2f} {'-':>9} {'-':>13}  {reason_numbers(r['reason'])}")
    return "\n".join(lines)


def comparison_line(doc: dict) -> str:
    """One line comparing the order-resolved and the uniform spec in process terms."""
    u = doc.get("uniform") or {}
    per = f"per good {doc.get('per', 'part')}"
    head = (f"process: order-resolved spec by {doc['route']} at {doc['cost_per_good_part']:.4f} {per} "
            f"(route cost {doc['route_cost']:.2f}, spec yield {100 * doc['spec_yield']:.4f} %)")
    if not u.get("route"):
        return head + f"; the uniform spec ({u.get('cap_um', float('nan')):.4f} um) cannot be made by any route"
    saving = doc.get("saving_over_uniform", 0.0)
    tail = (f"; uniform spec ({u['cap_um']:.4f} um per order) by {u['route']} at {u['cost_per_good_part']:.4f} "
            f"{per}")
    if saving > 1e-3:
        return head + tail + f": {100 * saving:.1f} % cheaper {per}"
    cheaper = [r for r in doc["routes"] if not r["feasible"] and r["route_cost"] < doc["route_cost"]]
    why = ""
    if cheaper:
        c = min(cheaper, key=lambda r: (reason_excess(r["reason"]), -r["route_cost"]))
        why = f"; no cheaper route holds the function ({c['route']}: {reason_numbers(c['reason'])})"
    shown = 100 * saving if abs(100 * saving) >= 5e-5 else 0.0  # (round-off: never "-0.0000 %")
    return head + tail + f": {shown:.4f} % cheaper" + why


def rig_table(rig: dict) -> list[str]:
    """The test rig's lines of the text report: per band its limit, the allocated and the uniform spec's
    velocity, and the high orders allocated for it, grouped by what holds them."""
    out = [f"test rig ({rig['standard']}, {rig['speed_rpm']:g} rpm, {rig['axial_load_n']:g} N axial): RMS velocity "
           f"of the outer ring at one transducer at {rig['transducer_angle_deg']:g} deg [um/s]",
           "band     range_hz        limit  allocated  uniform   | dB re 1 um/s^2: limit allocated uniform  lines"]

    def shown(x, form):
        return "-" if x is None else format(x, form)

    for b in rig["bands"]:
        lines = f"l = {b['lines'][0]}-{b['lines'][-1]}" if b["lines"] else "none"
        out.append(f"{b['name']:<8} {b['range_hz'][0]:>5.0f}-{b['range_hz'][1]:<7.0f} "
                   f"{shown(b['limit_um_s'], '.4g'):>8} {b['predicted_um_s']:>10.4g} "
                   f"{shown(b['uniform_um_s'], '.4g'):>8}   | {shown(b.get('limit_db'), '.1f'):>21} "
                   f"{shown(b.get('predicted_db'), '.1f'):>9} {shown(b.get('uniform_db'), '.1f'):>7}  {lines}")
    high = rig["high_orders"]
    if high:
        amps = [o["max_amplitude_um"] for o in high]
        out.append(f"high orders {high[0]['order']}-{high[-1]['order']} ({len(high)} orders k = lZ - 1, lZ, lZ + 1; "
                   f"{rig['regime']}): {min(amps):.4g}-{max(amps):.4g} um, lined up {rig['high_orders_sum_um']:.3g} um")
    return out


def _loaded_balls(system) -> int | None:
    """How many balls carry load at rest when ``system`` has a load zone, else None."""
    from surrogate.physics.assembly import Assembly, static_equilibrium

    eq = static_equilibrium(Assembly.build(system))
    return int((eq.ball_loads > 0.0).sum()) if eq.load_zone else None
