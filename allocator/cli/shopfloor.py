"""``wavetol check`` and ``processes``: the shop-floor commands."""

from __future__ import annotations

from . import parsing
from ._common import EXIT_FAILURE, add_spec_argument, build_progress, print_json, report, write_text


def add_parsers(sub):
    p = sub.add_parser("check", help="accept or reject measured parts against a spec",
                       description="Read measured roundness profiles (CSV with angle_deg,deviation_um, or a plain "
                                   "two-column instrument export; files or folders), compute the amplitude and "
                                   "phase per UPR and accept each part by the spec's per-order limits (--accept "
                                   "spec) or by its own predicted vibration against every requirement of the spec "
                                   "(--accept function). Exit 0 all accepted, 1 some rejected, 2 bad input.")
    p.add_argument("profiles", nargs="+", metavar="PROFILE", help="profile files or folders of them")
    add_spec_argument(p)
    p.add_argument("--accept", choices=("spec", "function"), default="spec",
                   help="spec: every order within its allowed amplitude (a sufficient condition; default); "
                        "function: the bearing the part makes with mates at their allowed amplitudes, within every "
                        "requirement over the operating range: a ring with its measured phases (its phasors "
                        "simulated once per spec, cached), a ball and the mates at their worst phases")
    p.add_argument("--cutoff-upr", type=parsing.strict_float, metavar="UPR",
                   help="filter cut-off [UPR]: the standard series 15, 50, 150, 500, 1500 (default: no filter); "
                        "one that does not measure some of the spec's orders is refused, naming them and the "
                        "cut-off they need")
    p.add_argument("--filter", choices=("gaussian", "2cr"), default=None,
                   help="with --cutoff-upr: the ISO 16610-21 Gaussian filter (50 %% at the cut-off; the default) "
                        "or the 2CR filter (75 %% at the cut-off), both without phase shift")
    p.add_argument("--partial-orders", action="store_true", default=None,
                   help="with --cutoff-upr, spec mode: judge parts on the orders the cut-off measures, the others "
                        "reported UNMEASURED")
    p.add_argument("--uncertainty-um", type=parsing.strict_float, default=0.0, metavar="U",
                   help="measurement uncertainty [um] (ISO 14253-1): accept only within limit - U (default 0)")
    p.add_argument("--units", choices=("um", "nm", "mm"), default="um",
                   help="unit of the deviation column of instrument exports (default um)")
    p.add_argument("--amplitude-convention", choices=("half", "full"), default=None,
                   help="harmonic tables (upr,amplitude_um[,phase_deg]): each amplitude is half the harmonic's "
                        "peak-to-valley, the sine's amplitude (half, the default), or its whole peak-to-valley "
                        "(full); refused for other profiles")
    p.add_argument("--partial", action="store_true",
                   help="accept profiles that do not go all the way round: harmonics fitted by least squares "
                        "over the arc measured (orders longer than the arc are not resolved)")
    p.add_argument("--out", metavar="FILE", help="write every part x order result to a CSV file (default: none)")
    p.add_argument("--no-predict", action="store_true",
                   help="spec mode: skip the surrogate's vibration prediction")
    p.add_argument("--part", choices=("outer", "inner", "ball"), default="outer",
                   help="a whole-bearing spec: the part the profiles are of, checked against its table (spec mode) "
                        "or in a bearing whose other parts sit at their allowed amplitudes (the prediction, and "
                        "function mode; default outer)")
    p.add_argument("--json", action="store_true", help="print the results as JSON")
    p.set_defaults(func=cmd_check)

    p = sub.add_parser("processes", help="which raceway processes and chains hold a spec, cheapest first",
                       description="Compare the capability envelopes of a process catalog (built-in or --catalog) "
                                   "with the spec and with its conventional uniform equivalent.")
    add_spec_argument(p)
    p.add_argument("--catalog", metavar="FILE", help="process catalog TOML (default: the built-in one)")
    p.add_argument("--part", choices=("outer", "inner", "ball"), default="outer",
                   help="a whole-bearing spec: the part whose table the routes must hold (the balls need a "
                        "--catalog of ball processes; default outer)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=cmd_processes)


def cmd_check(args) -> int:
    from ..shopfloor.check import checker
    from ..shopfloor.profiles import collect, read_profile
    from ..shopfloor.results import results_csv, summarise
    from ..spec import Spec

    spec = Spec.load(args.spec, trust_edited=args.trust_edited)
    profiles = [read_profile(f, units=args.units, partial=args.partial, amplitude_convention=args.amplitude_convention)
                for f in collect(args.profiles)]
    close = None
    progress = None
    if args.accept == "function":
        from ..shopfloor.phasors import FunctionModel
        from ..shopfloor.spec_mode import cutoff_refusal

        # one of the spec's parts and a cut-off that measures its orders, or refused before any simulation
        cutoff_refusal(spec.part(args.part), args.cutoff_upr, args.filter or "gaussian", False, "function")
        if (FunctionModel.knows(spec, args.part) and spec.settings.shaft is None
                and not FunctionModel.cache_path(spec, args.part).exists()):  # (a tilting shaft's: no runs)
            n = FunctionModel.runs_needed(spec, args.part)
            report(f"functional acceptance: simulating this spec's {args.part} line phasors once ({n} single-order "
                   f"runs), cached in {FunctionModel.cache_path(spec, args.part).parent}")
            step, close = build_progress("phasors")
            done = {"n": 0}

            def progress(k):
                done["n"] += k
                step(done["n"], n)
    chk = checker(spec, args.accept, args.cutoff_upr, predict=not args.no_predict,
                  uncertainty_um=args.uncertainty_um, progress=progress, part=args.part,
                  filter_kind=args.filter or "gaussian", partial_orders=bool(args.partial_orders))
    if close:
        close()
    results = [chk.check(p) for p in profiles]
    summary = summarise(results)
    if args.out:
        write_text(args.out, results_csv(results))
    if args.json:
        print_json({"summary": summary.to_document(), "parts": [r.to_document() for r in results]})
    else:
        _print_check(args, results, summary)
    return 0 if summary.rejected == 0 else EXIT_FAILURE


def _num(value, width: int) -> str:
    return f"{'-':>{width}}" if value is None else f"{value:>{width}.4f}"


def _print_check(args, results, summary) -> None:
    if len(results) == 1:
        r = results[0]
        head = "requirement" if r.mode == "function" else "order"
        value = "predicted" if r.mode == "function" else "measured_um"
        width = 22 if r.mode == "function" else 9
        print(f"{head:>{width}} {value:>11} {'allowed':>10} {'margin':>10} status  reason")
        for row in r.rows:
            shown = row["measured_um"] if row.get("predicted_um") is None else row["predicted_um"]
            print(f"{str(row['order']):>{width}} {_num(shown, 11)} {row['allowed_um']:>10.4f} "
                  f"{_num(row['margin_um'], 10)} {row['status']:>6}  {row['reason']}")
    for r in results:
        fails = [x for x in r.rows if x["status"] == "FAIL"]
        if r.mode == "function":
            value = {id(x): x["measured_um"] if x.get("predicted_um") is None else x["predicted_um"] for x in r.rows}
            judged = [x for x in r.rows if value[id(x)] is not None]
            worst = max(judged, key=lambda x: value[id(x)] / x["allowed_um"]) if judged else None
            detail = ", ".join(f"{x['order']}: {value[id(x)]:.4g} > {x['allowed_um']:.4g}" for x in fails[:5])
            verdict = "ACCEPT" if r.accepted else "REJECT"
            print(f"{r.part}: {verdict}" + (f" ({detail})" if fails else
                                              "" if worst is None else f" (closest: {worst['order']} at "
                                              f"{100 * value[id(worst)] / worst['allowed_um']:.0f} % of its "
                                              "limit)")
                  + (f"; unchecked orders {r.unchecked_orders}" if r.unchecked_orders else ""))
            continue
        pred = "; ".join(f"{k} {v['value']:.3g} um (limit {v['limit']:.3g}) at {v['speed_rpm']:.0f} rpm"
                         for k, v in r.predicted.items())
        detail = ", ".join(f"{x['order']}: {x['measured_um']:.4f} > {x['allowed_um']:.4f}" for x in fails[:5])
        print(f"{r.part}: {'PASS' if r.accepted else 'FAIL'}" + (f" ({detail})" if fails else "")
              + (f"; predicted {pred}" if pred else "")
              + (f"; {len(r.unchecked_orders)} orders not resolved by the {r.coverage_deg:.1f} deg measured "
                 "(not accepted on them)" if r.unchecked_orders else ""))
    from ..shopfloor.profiles import FILTER_NAMES

    name = FILTER_NAMES[args.filter or "gaussian"]
    cut = f"{name} filter {args.cutoff_upr:g} UPR" if args.cutoff_upr else "no filter"
    if args.accept == "function":
        f = (results[0].function or {}) if results else {}
        own = ("its measured harmonics and phases, every order it resolves" if f.get("phases", "measured") ==
               "measured" else "its measured amplitudes at their worst phases (its orientation in the bearing is "
               "not measured), orders beyond the spec's against its largest-order limit")
        mates = f.get("mates") or []
        print(f"measurement: {cut}; uncertainty {args.uncertainty_um:g} um on every harmonic; acceptance by "
              f"function: the vibration of the bearing each {args.part} part makes, from {own}"
              + (f", with the other parts ({', '.join(mates)}) at their allowed amplitudes and worst phases"
                 if mates else "") + ", over the spec's whole speed range")
    else:
        lost = results[0].unmeasured_orders if results else []
        print(f"measurement: {cut}; uncertainty {args.uncertainty_um:g} um (accepted within limit - U); "
              f"every order each profile resolves checked, those outside the spec's orders against its "
              f"largest-order limit" + (f"; orders {', '.join(map(str, lost))} not measured by the filter "
                                        "(--partial-orders): parts judged on the others" if lost else ""))
    y = summary.yield_
    print(f"accepted: {summary.accepted} of {summary.parts} parts ({100 * y:.1f} %)")
    if summary.rejecting_orders:
        print("orders rejecting parts most often: " + ", ".join(
            f"{x['order']} ({x['parts']})" for x in summary.rejecting_orders[:8]))
    if any(r.unchecked_orders and r.coverage_deg < 360.0 for r in results):
        print("a part measured over a partial arc is not accepted on the orders the arc does not resolve: "
              "measure the whole circle")
    elif args.accept == "spec" and summary.rejected:
        print("a part rejected here may still work: --accept function judges it by its own predicted vibration")


def cmd_processes(args) -> int:
    from ..shopfloor.processes import select_processes
    from ..spec import Spec

    spec = Spec.load(args.spec, trust_edited=args.trust_edited)
    res = select_processes(spec, args.catalog, part=args.part)
    if args.json:
        print_json(res.to_document())
        return 0
    from ..settings import PART_WORDS

    print(f"{PART_WORDS[args.part]}:")
    print(f"{'route':<45} {'cost':>5} {'spec':>5} {'uniform':>7}  governing order (capability / allowed)")
    for r in res.routes:
        print(f"{r['route']:<45} {r['relative_cost']:>5.2f} {'yes' if r['meets_spec'] else 'no':>5} "
              f"{'yes' if r['meets_uniform'] else 'no':>7}  {r['governing_order']} ({r['governing_ratio']:.2f})")
    c, cu = res.cheapest, res.cheapest_for_uniform_spec
    print("")
    print(f"cheapest route meeting the order-resolved spec: {c['route']} (cost {c['relative_cost']:.2f})"
          if c else "no route in the catalog meets the spec")
    print(f"cheapest route meeting the conventional uniform spec ({res.uniform_equivalent_um:.4f} um per order): "
          f"{cu['route']} (cost {cu['relative_cost']:.2f})" if cu else
          f"no route in the catalog meets the conventional uniform spec ({res.uniform_equivalent_um:.4f} um)")
    return 0
