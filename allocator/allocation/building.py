"""Building the spec of a solved problem: what binds each order (KKT shares), FGC1 and FGC2, the uniform
equivalent and the gain over it, the predicted vibration and the budget.

- an order is bound by a kind of constraint when the multipliers times the gradients of that kind carry at least
  ``BINDING_SHARE`` of the order's marginal cost (KKT stationarity), listed largest share first; by ``process``
  at its floor, by ``contact`` at the surrogate's loss-of-contact domain limit;
- ``roundness_tolerance_um`` of a part: the peak-to-valley roundness of the worst-case profile of its allowed
  spectrum, 2 sum A_k (FGC1);
- ``forbidden_orders`` (FGC2): orders held below ``forbid_ratio`` of what roundness alone would allow them;
- ``uniform_equivalent_um``: the conventional spec, the largest single cap for every order that meets the same
  requirements, and the gain over it.
"""

from __future__ import annotations

import math

import numpy as np

from surrogate.errors import SolverError
from surrogate.physics.config import system_hash, system_to_document
from surrogate.physics.rig import BANDS_HZ, acceleration_db

from ..spec import FORMAT, VERSION, Spec, SurrogateSource, plain
from .combination import Kind
from .problem import AllocationProblem
from .solvers import SolveResult, evaluator_of

BINDING_SHARE = 0.10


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
                    share[c.kind.value] = share.get(c.kind.value, 0.0) + float(t) / total
        kinds = [k for k, v in sorted(share.items(), key=lambda kv: -kv[1]) if v >= BINDING_SHARE]
        if result.lower_active[j]:
            kinds.append("process")
        if result.upper_active[j] and j >= problem.low_count:
            kinds.append("linear_regime")  # a high order's bound (allocator.allocation.high_orders)
        elif result.upper_active[j] and "contact" not in kinds:
            kinds.append("contact")
        kinds_out.append(kinds)
        worst_out.append(problem.constraints[int(np.argmax(terms))].name if total > 0 else None)
    return kinds_out, worst_out


def uniform_equivalent(problem: AllocationProblem, settings=None, iterations: int = 60,
                       kappa2=None) -> float | None:
    """Largest u with every order at u meeting every requirement (bisection; None if even the floors fail);
    ``kappa2``: the statistical mode's factors (default 1)."""
    values = problem.constraint_values()
    ubg = problem.upper_bounds(settings)
    n = len(problem.orders)

    def ok(u):
        return bool(np.all(values(np.full(n, u), kappa2) <= ubg * (1 + 1e-12)))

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
               source: "SurrogateSource | None" = None, process: dict | None = None,
               uniform_um: float | None = None, lower=None) -> "Spec":
    """The :class:`Spec` of a solved problem (``source``: where its surrogate came from; built-in by default;
    ``process``: the route block of a process-aware allocation; ``lower``: the floors it was solved on, default
    the problem's). Every requirement is evaluated with the statistical factors the solve used
    (``result.kappa2``)."""
    settings = settings or problem.settings
    ev = evaluator_of(problem)
    a = result.amplitudes_um
    g, cost, dg = (np.array(x) for x in ev(a, result.kappa2))
    g = g.ravel()
    ubg = problem.upper_bounds(settings)
    phys = problem.physical_values(g)
    limits_phys = problem.physical_values(ubg)
    binding, worst_of = binding_of(problem, result, np.asarray(dg))
    lim = settings.limits
    u = uniform_um if uniform_um is not None else uniform_equivalent(problem, settings, kappa2=result.kappa2)
    n = len(problem.orders)
    roundness_only = roundness_only_um(problem, settings, lower)
    tables = _order_tables(problem, a, binding, worst_of, roundness_only, u, lim)
    predicted, coupling, budget = _checks(problem, phys, limits_phys)
    cost_model = settings.cost
    cost_alloc = float(np.sum(cost_model.value(a, np_=np)))
    cost_uniform = float(np.sum(cost_model.value(np.full(n, u), np_=np))) if u else None
    sur = problem.surrogate
    kind, path = ("built-in", None) if source is None else (source.kind, source.path)
    return Spec.from_document({
        "format": FORMAT, "version": VERSION,
        "system": {"config": system_to_document(problem.system), "config_hash": system_hash(problem.system)},
        "surrogate": {"kind": kind, "path": path, "config_hash": sur.system_hash_,
                      "stated_relative_error": {o: sur.uncertainty_[o]["relative"] for o in sur.uncertainty_}},
        "parts": tables,
        "forbidden_frequencies_hz": [{"source": b["source"], "frequency_hz": b["frequency_hz"],
                                      "band_hz": [b["low_hz"], b["high_hz"]],
                                      "line_limit_um": settings.coupling.line_limit_um,
                                      "directions": list(b["directions"])} for b in problem.bands],
        "uniform_equivalent_um": u,
        "gain": {"cost_allocated": cost_alloc, "cost_uniform": cost_uniform,
                 "cost_ratio_uniform_over_allocated": (cost_uniform / cost_alloc) if cost_uniform else None,
                 "median_widening_factor": (float(np.median(a / u)) if u else None),
                 "roundness_uniform_um": (2.0 * len([j for j in problem.part_columns("outer")
                                                      if j < problem.low_count]) * u) if u else None},
        "predicted": predicted,
        "coupling_lines": coupling,
        "budget": budget,
        "speeds_rpm": problem.speeds_rpm.tolist(),
        "limits": settings.as_document(),
        "cost": {"model": cost_model.model, "total": cost_alloc},
        "part_surrogates": {src: {"config_hash": m.system_hash_, "stated_relative_error":
                                  {o: m.uncertainty_[o]["relative"] for o in m.uncertainty_}}
                            for src, m in problem.surrogates.items() if src != "outer"},
        "solver": {"name": result.solver, "status": result.status, "iterations": result.iterations,
                   "seconds": result.seconds, "cross_check": cross_check},
        **({"process": plain(process)} if process is not None else {}),
        **({"test_rig": rig_record(problem, a, binding, u)} if problem.rig is not None else {}),
        **({"products": products_record(result)} if result.reserve_rms else {}),
    })


def products_record(result) -> dict:
    """The spec's ``products`` block: the RMS each requirement reserves for the lines the parts make together
    (its largest over the speeds) and their strongest line per coupled band (:mod:`.product_reserve`)."""
    worst: dict = {}
    for name, v in result.reserve_rms.items():
        kind = name.split("@")[0]
        worst[kind] = max(worst.get(kind, 0.0), float(v))
    return {"rms_reserve": worst, "bands": [b.to_document() for b in result.products],
            "meaning": "every product of two orders the combination rule does not hold (of two parts, or of the "
                       "inner race or the balls with themselves; under a load zone, of each race with itself) at "
                       "the allowed amplitudes, at its worst: its mean square is reserved from each RMS limit (and "
                       "under a load zone its amplitude from each coupled line it lies on); its line in each "
                       "coupled band is within the band's line limit"}


def rig_record(problem: AllocationProblem, a, binding, u=None) -> dict:
    """The spec's ``test_rig`` block: the rig, its three bands (range, limit or None, predicted RMS velocity at
    the allocated amplitudes and at the uniform spec's) and the high orders allocated for them (linear regime,
    docs/model.md section 11.1)."""
    rig, response = problem.rig.rig, problem.rig.response
    rows = {q: response.band_rows(problem.columns, q) for q in ("velocity", "acceleration")}
    uniform = np.full(len(a), u) if u else None
    bands = []
    for name, lo, hi in BANDS_HZ:
        m, lines = rows["velocity"][name]
        m_a = rows["acceleration"][name][0]
        bands.append({"name": name, "range_hz": [lo, hi], "limit_um_s": rig.limits_um_s()[name],
                      "limit_db": rig.limits_db()[name],
                      "predicted_um_s": float(np.linalg.norm(m @ a)),
                      "predicted_db": acceleration_db(float(np.linalg.norm(m_a @ a))),
                      "uniform_um_s": float(np.linalg.norm(m @ uniform)) if u else None,
                      "uniform_db": acceleration_db(float(np.linalg.norm(m_a @ uniform))) if u else None,
                      "lines": sorted({response.line(k) for p, k in problem.columns if p == "outer"
                                       and response.drives(k) and lo <= response.line_hz(k) < hi}),
                      "lines_hz": [float(f) for f in lines]})
    high = []
    for j in problem.high_columns:
        part, k = problem.columns[j]
        on_rig = response.part_lines(part, k)
        high.append({"order": int(k), **({} if part == "outer" else {"part": part}), "max_amplitude_um": float(a[j]),
                     "binding": binding[j], **({"line": response.line(k)} if part == "outer" else {}),
                     "rig_line_hz": float(on_rig[0][0]) if on_rig else None})
    return {"standard": rig.standard, "speed_rpm": rig.speed_rpm, "axial_load_n": rig.axial_load_n,
            "outer_ring_mass_kg": rig.outer_ring_mass_kg, "transducer_angle_deg": rig.transducer_angle_deg,
            "bpfo_hz": response.bpfo_hz,
            "natural_radial_hz": math.sqrt(response.stiffness_n_m / response.mass_kg) / (2.0 * math.pi),
            "bands": bands, "high_orders": high,
            "high_orders_sum_um": float(sum(a[j] for j in problem.high_columns)),
            "regime": (f"orders above {problem.orders[problem.low_count - 1]} in the linear regime (their "
                       "small-amplitude response); outside the roundness and contact requirements")
            if high else None}


def _order_tables(problem: AllocationProblem, a, binding, worst_of, roundness_only, u, lim) -> dict:
    """Every part's order table as JSON: per order its amplitude, binding kinds, line and FGC2 verdict; the part's
    roundness tolerance (FGC1) and forbidden orders."""
    s_lo, s_hi = lim.speed_range_rpm
    tables = {p: {"orders": [], "forbidden_orders": []} for p in problem.parts}
    for j, (part, k) in enumerate(problem.columns[:problem.low_count]):
        l, hz_per_rpm = problem.main_line(j)
        f_lo, f_hi = hz_per_rpm * s_lo, hz_per_rpm * s_hi
        is_forbidden = bool(a[j] < lim.forbid_ratio * roundness_only[j])
        reason = None
        if is_forbidden:
            why = [b for b in binding[j] if b not in ("roundness", "contact")] or binding[j]
            reason = f"held by {', '.join(why)}" + (f" ({worst_of[j]})" if worst_of[j] else "")
            tables[part]["forbidden_orders"].append({"order": k, "max_amplitude_um": float(a[j]),
                                                     "roundness_alone_um": float(roundness_only[j]),
                                                     "reason": reason})
        tables[part]["orders"].append({"order": k, "max_amplitude_um": float(a[j]), "binding": binding[j],
                                       "line": l, "line_frequencies_hz": [f_lo, f_hi],
                                       "widening_factor": (float(a[j] / u) if u else None),
                                       "forbidden": is_forbidden, "reason": reason})
    for table in tables.values():
        table["roundness_tolerance_um"] = float(2.0 * sum(o["max_amplitude_um"] for o in table["orders"]))
    return tables


def _checks(problem: AllocationProblem, phys, limits_phys) -> tuple[list, list, dict]:
    """(predicted vibration per speed, coupling lines, budget per kind of requirement) as JSON, in the
    constraints' own units."""
    predicted = []
    for s in problem.speeds_rpm:
        row = {"speed_rpm": float(s)}
        for c, val, limv in zip(problem.constraints, phys, limits_phys):
            if c.speed_rpm == s and c.kind.is_rms:
                key = {"radial": "radial_rms_um", "axial": "axial_rms_um",
                       "radial_velocity": "radial_velocity_rms_mm_s",
                       "axial_velocity": "axial_velocity_rms_mm_s"}[c.kind]
                row[key] = float(val)
                row[key.replace("_rms", "_limit")] = float(limv)
        predicted.append(row)
    coupling = [{"constraint": c.name, "band": c.detail["band"], "band_hz": c.detail["band_hz"],
                 "line": c.detail["line"], "direction": c.detail["direction"], "speed_rpm": float(c.speed_rpm),
                 "frequency_hz": c.detail["frequency_hz"], "line_um": float(val), "limit_um": float(limv),
                 **({} if c.detail["label"].startswith("l") else {"part_line": c.detail["label"]})}
                for c, val, limv in zip(problem.constraints, phys, limits_phys) if c.kind == "coupling"]
    budget = {str(kind): {"used": used, "constraint": problem.constraints[i].name, "value": float(phys[i]),
                          "limit": float(limits_phys[i])}
              for kind, (i, used) in problem.worst_per_kind(phys, limits_phys).items()}
    return predicted, coupling, budget


def roundness_only_um(problem: AllocationProblem, settings=None, lower=None) -> np.ndarray:
    """What roundness and contact alone would allow each amplitude [um] (FGC2's reference): the cost model's
    optimum under the plain requirements only (every vibration and coupling limit dropped), by IPOPT."""
    import casadi as ca

    settings = settings or problem.settings
    plain = [i for i, c in enumerate(problem.constraints) if c.kind in (Kind.ROUNDNESS, Kind.CONTACT)]
    rows = np.array([problem.plain_row(problem.constraints[i]) / problem.constraints[i].limit for i in plain])
    a = ca.MX.sym("a", len(problem.orders))
    nlp = {"x": a, "f": problem.cost_expression(a), "g": ca.mtimes(ca.DM(rows), a)}
    solver = ca.nlpsol("roundness_only", "ipopt", nlp, {"ipopt.print_level": 0, "print_time": False,
                                                         "ipopt.sb": "yes", "ipopt.tol": 1e-12,
                                                         "ipopt.bound_relax_factor": 0.0})
    ubg = problem.upper_bounds(settings)[plain]
    lower = problem.lower if lower is None else lower
    sol = solver(x0=lower, lbx=lower, ubx=problem.upper, lbg=-np.inf, ubg=ubg)
    if not solver.stats().get("success", False):
        raise SolverError(f"IPOPT (roundness-only reference) failed: {solver.stats().get('return_status')}; "
                          "no spec written")
    return np.array(sol["x"]).ravel()
