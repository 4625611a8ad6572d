"""The ``wavetol`` command line: thin wrappers around the library's jobs.

Every user error ends in one line on stderr (``wavetol simulate: error: ...``) and exit status 2; a numerical
failure in one line and exit status 1; never a traceback.
"""

from __future__ import annotations

import argparse
import csv
import io
import json
import sys
from pathlib import Path

import numpy as np

from surrogate.errors import InvalidInputError, SolverError, WavetolError
from surrogate.physics.simulate import Options, grid_runs, simulate
from surrogate.physics.system import RPM

from . import parsing
from .config import full_default_toml, load_config


def load_system(path):
    """The bearing system of a configuration file (which may also hold the allocation sections)."""
    return load_config(path)[0]

EXIT_USAGE = 2
EXIT_FAILURE = 1


class _Parser(argparse.ArgumentParser):
    """argparse with one-line errors."""

    def error(self, message):  # noqa: D401 - argparse API
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="wavetol", description="Order-resolved waviness tolerances for ball-bearing raceways.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)

    p = sub.add_parser("config", help="print the built-in configuration (Table 1 bearing) as TOML",
                       description="Print the built-in configuration as TOML, to copy and edit.")
    p.set_defaults(func=cmd_config)

    p = sub.add_parser("simulate", help="simulate waviness-induced vibration with the full nonlinear model",
                       description="Simulate the runs orders x amplitudes x speeds and print the "
                                   "waviness-induced vibration (the run minus the same run on perfect races).")
    p.add_argument("--config", metavar="PATH", help="TOML configuration (default: built-in Table 1 bearing)")
    _run_flags(p, None, "default: operation.speed_rpm of the config")
    p.add_argument("--race", choices=("outer", "inner"), default="outer", help="wavy race (default outer)")
    p.add_argument("--method", choices=("auto", "periodic", "transient"), default="auto",
                   help="steady state by periodic shooting (outer race) or transient integration (default auto)")
    p.add_argument("--json", action="store_true", help="print one JSON document on stdout instead of a table")
    p.add_argument("--out", metavar="FILE", help="also write the results to FILE (.json or .csv)")
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("campaign", help="run (or resume) a simulation campaign into a directory",
                       description="Simulate the runs orders x amplitudes x speeds (plus optional random hold-out "
                                   "runs), writing each result as it finishes. Running the same command again "
                                   "resumes: only missing runs are computed.")
    p.add_argument("--config", metavar="PATH", help="TOML configuration (default: built-in Table 1 bearing)")
    p.add_argument("--orders", default="1-40", metavar="LIST", help="waviness orders (default 1-40)")
    p.add_argument("--amplitudes-um", default="0.02:0.8:8", metavar="GRID",
                   help="amplitudes [um]: start:stop:count[:lin|log] (default geometric) or a list "
                        "(default 0.02:0.8:8)")
    p.add_argument("--speeds-rpm", default="2000:6000:5", metavar="GRID",
                   help="speeds [rpm]: start:stop:count[:lin|log] (default even) or a list (default 2000:6000:5)")
    p.add_argument("--race", choices=("outer", "inner"), default="outer", help="wavy race (default outer)")
    p.add_argument("--holdout", type=int, default=0, metavar="N",
                   help="add N random off-grid runs for validating a surrogate (default 0)")
    p.add_argument("--seed", type=int, default=0, help="seed of the hold-out draw (default 0)")
    p.add_argument("--out", required=True, metavar="DIR", help="campaign directory (created, or resumed)")
    p.add_argument("--workers", type=int, default=None, metavar="N", help="worker processes (default: all cores)")
    p.add_argument("--executor", choices=("local", "dask"), default="local",
                   help="local process pool, or a dask.distributed cluster (default local)")
    p.add_argument("--scheduler", metavar="ADDRESS",
                   help="dask scheduler address, e.g. tcp://10.0.0.5:8786 (dask only; default a LocalCluster)")
    p.set_defaults(func=cmd_campaign)

    p = sub.add_parser("train", help="fit the surrogate to a campaign and validate it on its hold-out runs",
                       description="Fit the order-resolved surrogate to a campaign's grid runs, validate it on the "
                                   "campaign's hold-out runs, save it (JSON, gzip when FILE ends in .gz) and a "
                                   "parity plot beside it.")
    p.add_argument("--campaign", required=True, metavar="DIR", help="campaign directory (from wavetol campaign)")
    p.add_argument("--out", required=True, metavar="FILE", help="surrogate file, e.g. table1.surrogate.json.gz")
    p.add_argument("--json", action="store_true", help="print the validation report as JSON")
    p.set_defaults(func=cmd_train)

    p = sub.add_parser("predict", help="vibration predicted by the surrogate (fast; same JSON shape as simulate)",
                       description="Predict the waviness-induced vibration of orders x amplitudes x speeds with a "
                                   "trained surrogate, each value with its stated uncertainty.")
    p.add_argument("--surrogate", metavar="FILE", help="surrogate file (default: the built-in Table 1 surrogate)")
    _run_flags(p, "5000", "default 5000")
    p.add_argument("--allow-outside", action="store_true",
                   help="report queries outside the trained domain as null with in_domain false, instead of refusing")
    p.add_argument("--json", action="store_true", help="print one JSON document on stdout instead of a table")
    p.set_defaults(func=cmd_predict)

    p = sub.add_parser("allocate", help="allocate order-resolved waviness tolerances (the main job)",
                       description="Maximise the allowed waviness amplitude of every order (minimum manufacturing "
                                   "cost) under the vibration limits, natural-frequency coupling avoidance, "
                                   "roundness and contact; print the spec and write spec.json, spec.csv and plots.")
    p.add_argument("--config", metavar="PATH", help="TOML configuration (default: built-in Table 1 case)")
    p.add_argument("--surrogate", metavar="FILE",
                   help="surrogate file (default: the built-in one, or one built and cached for the configuration)")
    p.add_argument("--radial-limit-um", type=float, metavar="X", help="radial RMS limit [um] (what-if)")
    p.add_argument("--axial-limit-um", type=float, metavar="X", help="axial RMS limit [um] (what-if)")
    p.add_argument("--speed-rpm", metavar="RANGE",
                   help="operating speeds [rpm]: min:max, min:max:points, or a list 3000,4500,6000 (what-if)")
    p.add_argument("--avoid-hz", action="append", metavar="F:MARGIN",
                   help="avoid a component's natural frequency F [Hz] within a relative MARGIN, e.g. 571:0.05; "
                        "repeatable; replaces [[coupling.avoid]]; 'none' clears it")
    p.add_argument("--solver", choices=("ipopt", "clarabel"), default="ipopt",
                   help="ipopt (nonlinear surrogate, cross-checked by clarabel) or clarabel (convex variant)")
    p.add_argument("--out", default="wavetol-out", metavar="DIR", help="output directory (default ./wavetol-out)")
    p.add_argument("--no-plots", action="store_true", help="write spec.json and spec.csv only")
    p.add_argument("--json", action="store_true", help="print the spec as JSON on stdout instead of the table")
    p.set_defaults(func=cmd_allocate)

    p = sub.add_parser("verify", help="check a spec by full simulation of random-phase profiles",
                       description="Simulate profiles with every order at its allowed amplitude and random phases, "
                                   "at every speed of the spec, and compare with the limits and coupling lines.")
    p.add_argument("--spec", required=True, metavar="FILE", help="spec.json from wavetol allocate")
    p.add_argument("--samples", type=int, default=50, metavar="N", help="random-phase profiles (default 50)")
    p.add_argument("--seed", type=int, default=0, help="seed of the phases (default 0)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=cmd_verify)

    p = sub.add_parser("check", help="accept or reject measured parts against a spec",
                       description="Read measured roundness profiles (CSV with angle_deg,deviation_um, or a plain "
                                   "two-column instrument export; files or folders), compute the amplitude per UPR "
                                   "and compare every order with the spec. Exit 0 all pass, 1 some fail, 2 bad input.")
    p.add_argument("profiles", nargs="+", metavar="PROFILE", help="profile files or folders of them")
    p.add_argument("--spec", required=True, metavar="FILE", help="spec.json from wavetol allocate")
    p.add_argument("--cutoff-upr", type=float, metavar="UPR",
                   help="ISO 16610-21 Gaussian filter cut-off [UPR], e.g. 50 (default: no filter)")
    p.add_argument("--out", metavar="FILE", help="write every part x order result to a CSV file")
    p.add_argument("--no-predict", action="store_true", help="skip the surrogate's vibration prediction")
    p.add_argument("--json", action="store_true", help="print the results as JSON")
    p.set_defaults(func=cmd_check)

    p = sub.add_parser("processes", help="which raceway processes and chains hold a spec, cheapest first",
                       description="Compare the capability envelopes of a process catalog (built-in or --catalog) "
                                   "with the spec and with its conventional uniform equivalent.")
    p.add_argument("--spec", required=True, metavar="FILE", help="spec.json from wavetol allocate")
    p.add_argument("--catalog", metavar="FILE", help="process catalog TOML (default: the built-in one)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=cmd_processes)

    p = sub.add_parser("sweep", help="what-if cost study: re-allocate over a range of one parameter",
                       description="Re-allocate at every value of one parameter (warm-started) and write a table "
                                   "and plots of cost and allowed amplitudes against it.")
    p.add_argument("--param", required=True, help="radial_limit_um, axial_limit_um, roundness_limit_um, "
                   "line_limit_um, speed_max_rpm, avoid_hz, preload_per_ball_n or ball_count")
    p.add_argument("--values", required=True, metavar="GRID", help="start:stop:count[:lin|log] or a list")
    p.add_argument("--config", metavar="PATH", help="TOML configuration (default: built-in Table 1 case)")
    p.add_argument("--surrogate", metavar="FILE", help="surrogate file (limit, speed and frequency sweeps)")
    p.add_argument("--out", default="wavetol-out", metavar="DIR", help="output directory (default ./wavetol-out)")
    p.add_argument("--json", action="store_true", help="print the sweep as JSON")
    p.set_defaults(func=cmd_sweep)
    return parser


def _run_flags(p, speed_default, speed_note):
    """The orders x amplitudes x speeds flags shared by simulate and predict."""
    p.add_argument("--orders", default="1-25", metavar="LIST", help="waviness orders, e.g. 1-25 or 7,9,15-17 "
                   "(default 1-25)")
    p.add_argument("--amplitude-um", default="0.05", metavar="LIST",
                   help="waviness amplitudes [um], e.g. 0.05,0.1 (default 0.05)")
    p.add_argument("--speed-rpm", default=speed_default, metavar="LIST",
                   help=f"shaft speeds [rpm], e.g. 5000,3000 ({speed_note})")


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help(sys.stderr)
        return EXIT_USAGE
    prog = f"wavetol {args.command}"
    try:
        return int(args.func(args) or 0)
    except InvalidInputError as exc:
        print(f"{prog}: error: {exc}", file=sys.stderr)
        return EXIT_USAGE
    except SolverError as exc:
        print(f"{prog}: failed: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    except WavetolError as exc:
        print(f"{prog}: failed: {exc}", file=sys.stderr)
        return EXIT_FAILURE
    except KeyboardInterrupt:
        print(f"{prog}: interrupted", file=sys.stderr)
        return 130
    except Exception as exc:  # last resort: one line, never a traceback
        print(f"{prog}: internal error: {type(exc).__name__}: {exc}", file=sys.stderr)
        return EXIT_FAILURE


def cmd_config(args) -> int:
    sys.stdout.write(full_default_toml())
    return 0


def cmd_simulate(args) -> int:
    system = load_system(args.config)
    orders = parsing.int_list("--orders", args.orders, lo=1, hi=10000)
    amps_um = parsing.float_list("--amplitude-um", args.amplitude_um, lo=0.0, lo_open=False)
    if args.speed_rpm is None:
        speeds_rpm = [system.operation.speed_rpm]
    else:
        speeds_rpm = parsing.float_list("--speed-rpm", args.speed_rpm, lo=0.0, lo_open=True)
    out_path = Path(args.out) if args.out else None
    if out_path is not None and out_path.suffix.lower() not in (".json", ".csv"):
        raise InvalidInputError("--out", args.out, "must end in .json or .csv")
    runs = grid_runs(orders, [a * 1e-6 for a in amps_um], [s * RPM for s in speeds_rpm], args.race)
    bar = _progress(len(runs), "simulate")
    try:
        sim = simulate(system, runs, Options(method=args.method, chunk_size=64), progress=bar.update)
    finally:
        bar.close()
    doc = sim.as_dict()
    if out_path is not None:
        _write(out_path, doc)
    if args.json:
        json.dump(doc, sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        sys.stdout.write(_table(doc))
    bad = [r for r in sim.results if not r.converged]
    if bad:
        print(f"wavetol simulate: warning: {len(bad)} run(s) did not reach a steady state", file=sys.stderr)
    return 0


def cmd_campaign(args) -> int:
    from surrogate.campaign import Grid, run_campaign

    system = load_system(args.config)
    orders = parsing.int_list("--orders", args.orders, lo=1, hi=10000)
    amps = parsing.grid("--amplitudes-um", args.amplitudes_um, "log")
    speeds = parsing.grid("--speeds-rpm", args.speeds_rpm, "lin")
    if args.workers is not None and args.workers < 1:
        raise InvalidInputError("--workers", args.workers, "must be an integer >= 1")
    if args.holdout < 0:
        raise InvalidInputError("--holdout", args.holdout, "must be an integer >= 0")
    grid = Grid(tuple(orders), tuple(a * 1e-6 for a in amps), tuple(s * RPM for s in speeds), args.race,
                args.holdout, args.seed)
    bar = _progress(None, "campaign")
    state = {"first": True}

    def progress(done, total):
        if state["first"]:
            bar.reset(total=total)
            bar.update(done)
            bar.refresh()
            state["first"] = False
        else:
            bar.update(done - bar.n)

    try:
        report = run_campaign(system, grid, args.out, workers=args.workers, executor=args.executor,
                              scheduler=args.scheduler, progress=progress, command=_command_line())
    except KeyboardInterrupt:
        bar.close()
        print(f"wavetol campaign: interrupted; finished runs are in {args.out}; run the same command to resume",
              file=sys.stderr)
        return 130
    finally:
        bar.close()
    msg = (f"campaign {args.out}: {report.done} of {report.total} runs done "
           f"({report.already_done} found on disk, {report.computed} computed now)")
    if report.dropped_torn_row:
        msg += "; a torn last row from an interrupted run was dropped and recomputed"
    print(msg)
    if report.failures:
        print(f"{len(report.failures)} run(s) failed (listed in {args.out}/failures.csv):", file=sys.stderr)
        for f in report.failures[:20]:
            print(f"  run {f['run_id']}: order {f['order']}, {f['amplitude_um']} um, {f['speed_rpm']} rpm: "
                  f"{f['error']}", file=sys.stderr)
        return EXIT_FAILURE
    return 0


def _command_line() -> str:
    import shlex

    return "wavetol " + " ".join(shlex.quote(a) for a in sys.argv[1:])


def cmd_train(args) -> int:
    from surrogate.train import train

    model, report = train(args.campaign, args.out, command=_command_line())
    if args.json:
        json.dump(report, sys.stdout, indent=2)
        sys.stdout.write("\n")
        return 0
    print(f"surrogate written to {args.out} (parity plot {report['parity_plot']})")
    print(f"hold-out runs: {report['holdout_runs']} ({report['in_domain']} inside the domain)")
    print(f"{'output':>11} {'significant':>11} {'median_rel':>10} {'p95_rel':>8} {'max_rel':>8} {'max_abs/largest':>15}  targets")
    for name, s in report["outputs"].items():
        def pct(x):
            return "-" if x is None else f"{100 * x:.2f}%"
        print(f"{name:>11} {s['significant_runs']:>11} {pct(s['median_rel']):>10} {pct(s['p95_rel']):>8} "
              f"{pct(s['max_rel']):>8} {pct(s['max_abs_frac']):>15}  {'met' if s['meets_targets'] else 'MISSED'}")
    return 0


def cmd_predict(args) -> int:
    from surrogate.builtin import builtin_surrogate
    from surrogate.physics.kinematics import frequencies
    from surrogate.model import WavinessSurrogate

    model = WavinessSurrogate.load(args.surrogate) if args.surrogate else builtin_surrogate()
    orders = parsing.int_list("--orders", args.orders, lo=1, hi=10000)
    amps = parsing.float_list("--amplitude-um", args.amplitude_um, lo=0.0, lo_open=True)
    speeds = parsing.float_list("--speed-rpm", args.speed_rpm, lo=0.0, lo_open=True)
    system = model.system_
    runs = []
    for k in orders:
        for a in amps:
            for rpm in speeds:
                p = model.predict(k, a, rpm, strict=not args.allow_outside)
                runs.append(_prediction_run(model, k, a, rpm, p))
    f0 = frequencies(system.bearing, speeds[0] * RPM)
    doc = {"frequencies_hz": f0.as_dict(),
           "natural_frequencies_hz": _natural(system),
           "surrogate": {"path": args.surrogate or "built-in", "config_hash": model.system_hash_},
           "runs": runs}
    if args.json:
        json.dump(doc, sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        sys.stdout.write(_prediction_table(doc))
    return 0


def _natural(system) -> dict:
    from surrogate.physics.assembly import Assembly, static_equilibrium

    eq = static_equilibrium(Assembly.build(system))
    return {"radial": eq.natural_frequency("radial"), "axial": eq.natural_frequency("axial")}


def _prediction_run(model, order, amp_um, rpm, p) -> dict:
    def val(name):
        x = float(p.values[name][0])
        return None if np.isnan(x) else x

    def unc(name):
        x = float(p.uncertainty[name][0])
        return None if np.isnan(x) else x

    f_bp = model.frf_.bpfo_per_rpm * rpm
    lines = [{"l": l, "frequency_hz": l * f_bp, "radial_um": val(f"l{l}_radial"), "axial_um": val(f"l{l}_axial")}
             for l in (1, 2, 3)]
    inside = bool(p.in_domain[0])
    return {"order": order, "amplitude_um": amp_um, "speed_rpm": rpm, "race": "outer",
            "radial_rms_um": val("radial_rms"), "axial_rms_um": val("axial_rms"), "lines": lines,
            "min_ball_load_n": val("min_ball_load_n"), "contact_lost": False if inside else None,
            "in_domain": inside,
            "uncertainty": {"radial_rms_um": unc("radial_rms"), "axial_rms_um": unc("axial_rms"),
                            "lines": [{"l": l, "radial_um": unc(f"l{l}_radial"), "axial_um": unc(f"l{l}_axial")}
                                      for l in (1, 2, 3)]}}


def _prediction_table(doc: dict) -> str:
    f = doc["frequencies_hz"]
    out = [f"surrogate: {doc['surrogate']['path']}   BPFO {f['bpfo']:.2f} Hz at the first speed", "",
           f"{'order':>5} {'amp_um':>8} {'speed_rpm':>9} {'radial_rms_um':>13} {'+/-':>9} {'axial_rms_um':>12} "
           f"{'+/-':>9} {'min_load_n':>10}"]
    for r in doc["runs"]:
        if not r["in_domain"]:
            out.append(f"{r['order']:>5} {r['amplitude_um']:>8.4g} {r['speed_rpm']:>9.1f}   outside the trained domain")
            continue
        u = r["uncertainty"]
        out.append(f"{r['order']:>5} {r['amplitude_um']:>8.4g} {r['speed_rpm']:>9.1f} {r['radial_rms_um']:>13.4e} "
                   f"{u['radial_rms_um']:>9.1e} {r['axial_rms_um']:>12.4e} {u['axial_rms_um']:>9.1e} "
                   f"{r['min_ball_load_n']:>10.3f}")
    return "\n".join(out) + "\n"


def cmd_allocate(args) -> int:
    from dataclasses import replace

    from .allocate import allocate, resolve_surrogate, write_outputs
    from .settings import AvoidBand, with_overrides
    from .spec import spec_table

    system, settings = load_config(args.config)
    changes = {"radial_limit_um": args.radial_limit_um, "axial_limit_um": args.axial_limit_um}
    for flag, val in (("--radial-limit-um", args.radial_limit_um), ("--axial-limit-um", args.axial_limit_um)):
        if val is not None and not (val > 0 and np.isfinite(val)):
            raise InvalidInputError(flag, val, "must be a positive number")
    if args.speed_rpm and ":" not in args.speed_rpm:
        changes["speeds_rpm"] = tuple(parsing.float_list("--speed-rpm", args.speed_rpm, lo=0.0, lo_open=True))
        changes["speed_range_rpm"] = (min(changes["speeds_rpm"]), max(changes["speeds_rpm"]))
    elif args.speed_rpm:
        parts = args.speed_rpm.split(":")
        if len(parts) not in (2, 3):
            raise InvalidInputError("--speed-rpm", args.speed_rpm, "must be min:max or min:max:points")
        lo, hi = (parsing.float_list("--speed-rpm", x, lo=0.0, lo_open=True)[0] for x in parts[:2])
        if hi < lo:
            raise InvalidInputError("--speed-rpm", args.speed_rpm, "max must not be below min")
        changes["speed_range_rpm"] = (lo, hi)
        changes["speeds_rpm"] = ()
        if len(parts) == 3:
            changes["speed_points"] = parsing.int_list("--speed-rpm", parts[2], lo=1, hi=1000)[0]
    settings = with_overrides(settings, **changes)
    if args.avoid_hz:
        bands = []
        for item in args.avoid_hz:
            if item.strip().lower() == "none":
                continue
            f, _, m = item.partition(":")
            freq = parsing.float_list("--avoid-hz", f, lo=0.0, lo_open=True)[0]
            margin = parsing.float_list("--avoid-hz", m, lo=0.0)[0] if m else 0.05
            if margin >= 1:
                raise InvalidInputError("--avoid-hz", item, "margin must lie in [0, 1)")
            bands.append(AvoidBand(freq, margin))
        settings = replace(settings, coupling=replace(settings.coupling, avoid=tuple(bands)))
    bar = _progress(None, "surrogate for this configuration")

    def progress(done, total):
        if bar.total != total:
            bar.reset(total=total)
        bar.update(done - bar.n)

    try:
        model, label = resolve_surrogate(system, settings, args.surrogate, progress=progress)
    finally:
        bar.close()
    spec, problem = allocate(system, settings, model, solver=args.solver, label=label)
    files = write_outputs(spec, problem, args.out, plots=not args.no_plots)
    if args.json:
        json.dump(spec, sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        sys.stdout.write(spec_table(spec))
        print(f"wrote {', '.join(str(f) for f in files)}")
    return 0


def cmd_verify(args) -> int:
    from .spec import load_spec
    from .verify import verify_spec

    spec = load_spec(args.spec)
    n = args.samples * len(spec["speeds_rpm"])
    bar = _progress(n, "verify")
    try:
        result = verify_spec(spec, samples=args.samples, seed=args.seed, progress=bar.update)
    finally:
        bar.close()
    if args.json:
        json.dump(result, sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        print(f"{result['runs']} runs ({result['samples']} random-phase profiles x {len(spec['speeds_rpm'])} speeds), "
              "full model")
        for k, w in result["worst"].items():
            print(f"  {k:>8}: worst {w['value_um']:.4g} um against limit {w['limit_um']:.4g} um "
                  f"({'pass' if w['passed'] else 'FAIL'})")
        for k, d in result["ratio_to_limit"].items():
            print(f"  {k:>8} / limit over samples: median {d['median']:.3f}, p95 {d['p95']:.3f}, max {d['max']:.3f}")
        print(f"  smallest ball load {result['min_ball_load_n']:.2f} N; runs with contact lost: "
              f"{result['contact_lost_runs']}")
        print("PASSED" if result["passed"] else "FAILED")
    return 0 if result["passed"] else EXIT_FAILURE


def cmd_check(args) -> int:
    from .shopfloor.check import SpecChecker, results_csv, summarise
    from .shopfloor.profiles import collect, read_profile
    from .spec import load_spec

    spec = load_spec(args.spec)
    files = collect(args.profiles)
    profiles = [read_profile(f) for f in files]  # every file is read (and refused) before any is judged
    checker = SpecChecker(spec, args.cutoff_upr, predict=not args.no_predict)
    results = [checker.check(p) for p in profiles]
    summary = summarise(results)
    if args.out:
        try:
            Path(args.out).write_text(results_csv(results))
        except OSError as exc:
            raise InvalidInputError("--out", args.out, f"cannot be written ({exc.strerror})") from None
    if args.json:
        json.dump({"summary": summary, "parts": [{"part": r.part, "passed": r.passed, "rows": r.rows,
                                                  "predicted": r.predicted} for r in results]}, sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        if len(results) == 1:
            r = results[0]
            print(f"{'order':>9} {'measured_um':>11} {'allowed_um':>10} {'margin_um':>10} status  reason")
            for row in r.rows:
                print(f"{str(row['order']):>9} {row['measured_um']:>11.4f} {row['allowed_um']:>10.4f} "
                      f"{row['margin_um']:>10.4f} {row['status']:>6}  {row['reason']}")
        for r in results:
            fails = [x for x in r.rows if x["status"] == "FAIL"]
            pred = "; ".join(f"{k} {v['value']:.3g} um (limit {v['limit']:.3g}) at {v['speed_rpm']:.0f} rpm"
                             for k, v in r.predicted.items())
            detail = ", ".join(f"{x['order']}: {x['measured_um']:.4f} > {x['allowed_um']:.4f}" for x in fails[:5])
            print(f"{r.part}: {'PASS' if r.passed else 'FAIL'}" + (f" ({detail})" if fails else "")
                  + (f"; predicted {pred}" if pred else ""))
        y = summary["yield"]
        print(f"yield: {summary['passed']} of {summary['parts']} parts ({100 * y:.1f} %)")
        if summary["rejecting_orders"]:
            print("orders rejecting parts most often: " + ", ".join(
                f"{x['order']} ({x['parts']})" for x in summary["rejecting_orders"][:8]))
    return 0 if summary["failed"] == 0 else EXIT_FAILURE


def cmd_processes(args) -> int:
    from .shopfloor.processes import select
    from .spec import load_spec

    res = select(load_spec(args.spec), args.catalog)
    if args.json:
        json.dump(res, sys.stdout, indent=2)
        sys.stdout.write("\n")
        return 0
    print(f"{'route':<45} {'cost':>5} {'spec':>5} {'uniform':>7}  governing order (capability / allowed)")
    for r in res["routes"]:
        print(f"{r['route']:<45} {r['relative_cost']:>5.2f} {'yes' if r['meets_spec'] else 'no':>5} "
              f"{'yes' if r['meets_uniform'] else 'no':>7}  {r['governing_order']} ({r['governing_ratio']:.2f})")
    c, cu = res["cheapest"], res["cheapest_for_uniform_spec"]
    print("")
    print(f"cheapest route meeting the order-resolved spec: {c['route']} (cost {c['relative_cost']:.2f})"
          if c else "no route in the catalog meets the spec")
    print(f"cheapest route meeting the conventional uniform spec ({res['uniform_equivalent_um']:.4f} um per order): "
          f"{cu['route']} (cost {cu['relative_cost']:.2f})" if cu else
          f"no route in the catalog meets the conventional uniform spec ({res['uniform_equivalent_um']:.4f} um)")
    return 0


def cmd_sweep(args) -> int:
    from .sweep import PARAMS, plot_sweep, sweep, sweep_csv

    if args.param not in PARAMS:
        raise InvalidInputError("--param", args.param, f"must be one of {', '.join(PARAMS)}")
    system, settings = load_config(args.config)
    values = parsing.grid("--values", args.values, "lin")
    bar = _progress(len(values), f"sweep {args.param}")
    try:
        result = sweep(args.param, values, system, settings, args.surrogate, progress=bar.update)
    finally:
        bar.close()
    out = Path(args.out)
    try:
        out.mkdir(parents=True, exist_ok=True)
        (out / "sweep.csv").write_text(sweep_csv(result))
        (out / "sweep.json").write_text(json.dumps(result, indent=2) + "\n")
    except OSError as exc:
        raise InvalidInputError("--out", str(out), f"cannot be written ({exc.strerror})") from None
    files = plot_sweep(result, out)
    if args.json:
        json.dump(result, sys.stdout, indent=2)
        sys.stdout.write("\n")
    else:
        print(f"{args.param:>18} {'cost':>9} {'uniform':>9} {'ratio':>6} {'cap_um':>8}  forbidden / status")
        for r in result["rows"]:
            if r["status"] != "optimal":
                print(f"{r['value']:>18.6g}   {r['status']}")
                continue
            cu = r["cost_uniform"]
            print(f"{r['value']:>18.6g} {r['cost']:>9.4g} {cu if cu else float('nan'):>9.4g} "
                  f"{(cu / r['cost']) if cu else float('nan'):>6.2f} {r['uniform_equivalent_um'] or float('nan'):>8.4f}  "
                  f"{','.join(map(str, r['forbidden_orders'])) or '-'}")
        print(f"wrote {out / 'sweep.csv'}, {out / 'sweep.json'}, {', '.join(str(f) for f in files)}")
    return 0


def _progress(total: int | None, desc: str):
    from tqdm.auto import tqdm

    # shown on a terminal only (disable=None), never mixed into stdout
    return tqdm(total=total, desc=desc, unit="run", file=sys.stderr, disable=None, leave=False)


RUN_COLUMNS = ("order", "amplitude_um", "speed_rpm", "race", "radial_rms_um", "axial_rms_um",
               "radial_velocity_rms_mm_s", "axial_velocity_rms_mm_s", "radial_offset_um", "axial_offset_um",
               "strongest_line_hz", "min_ball_load_n", "contact_lost", "method", "converged")


def _run_row(run: dict) -> dict:
    row = {k: run.get(k) for k in RUN_COLUMNS if k != "strongest_line_hz"}
    lines = run["lines"]
    row["strongest_line_hz"] = (max(lines, key=lambda ln: max(ln["radial_um"], ln["axial_um"]))["frequency_hz"]
                                if lines else None)
    return {k: row[k] for k in RUN_COLUMNS}


def _write(path: Path, doc: dict) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        if path.suffix.lower() == ".json":
            path.write_text(json.dumps(doc, indent=2) + "\n")
        else:
            buf = io.StringIO()
            writer = csv.DictWriter(buf, fieldnames=RUN_COLUMNS)
            writer.writeheader()
            for run in doc["runs"]:
                writer.writerow(_run_row(run))
            path.write_text(buf.getvalue())
    except OSError as exc:
        raise InvalidInputError("--out", str(path), f"cannot be written ({exc.strerror})") from None


def _table(doc: dict) -> str:
    f = doc["frequencies_hz"]
    nat = doc["natural_frequencies_hz"]
    out = [f"shaft {f['shaft']:.2f} Hz  cage {f['cage']:.2f} Hz  BPFO {f['bpfo']:.2f} Hz  "
           f"BPFI {f['bpfi']:.2f} Hz  ball spin {f['ball_spin']:.2f} Hz",
           f"natural frequencies: radial {nat['radial']:.1f} Hz, axial {nat['axial']:.1f} Hz",
           ""]
    head = (f"{'order':>5} {'amp_um':>8} {'speed_rpm':>9} {'race':>5} {'radial_rms_um':>13} {'axial_rms_um':>12} "
            f"{'rad_vel_mm_s':>12} {'ax_vel_mm_s':>11} {'line_hz':>9} {'min_load_n':>10} {'lost':>4}")
    out.append(head)
    for run in doc["runs"]:
        row = _run_row(run)
        line = row["strongest_line_hz"]
        out.append(f"{row['order']:>5} {row['amplitude_um']:>8.4g} {row['speed_rpm']:>9.1f} {row['race']:>5} "
                   f"{row['radial_rms_um']:>13.4e} {row['axial_rms_um']:>12.4e} "
                   f"{row['radial_velocity_rms_mm_s']:>12.4e} {row['axial_velocity_rms_mm_s']:>11.4e} "
                   f"{(f'{line:.2f}' if line is not None else '-'):>9} {row['min_ball_load_n']:>10.3f} "
                   f"{'yes' if row['contact_lost'] else 'no':>4}")
    return "\n".join(out) + "\n"
