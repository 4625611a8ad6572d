"""``wavetol config``, ``allocate``, ``verify`` and ``sweep``: the allocation commands."""

from __future__ import annotations

import sys
from dataclasses import replace
from pathlib import Path

from surrogate.errors import InvalidInputError

from . import parsing
from ._common import (EXIT_FAILURE, LIMIT_FLAGS, add_spec_argument, build_progress, json_text,
                      print_json, progress_bar, report, use_file_backend, write_text)


def add_limit_flags(p) -> None:
    from ..settings import Settings

    defaults = Settings().as_document()
    for flag, key, kind, meaning in LIMIT_FLAGS:
        section, name = key.split(".")
        default = defaults[section].get(name)
        shown = "none" if default is None else ("[] (the range)" if default == [] else f"{default:.6g}"
                                                if isinstance(default, float) else str(default))
        p.add_argument(flag, dest=key.replace(".", "__"), type={float: parsing.strict_float, int: parsing.strict_int}.get(kind, str),
                       metavar="LIST" if kind == "orders" else ("N" if kind is int else "X"),
                       help=f"{meaning} (default: {key} of --config; built in {shown})")


def limit_overrides(args) -> dict:
    """The limit flags given, as with_overrides keyword arguments (validated there, under the flag's name)."""
    out = {}
    for flag, key, kind, _ in LIMIT_FLAGS:
        value = getattr(args, key.replace(".", "__"))
        if value is None:
            continue
        if kind == "orders":
            value = tuple(parsing.int_list(flag, value, lo=1, hi=500))
        elif kind is str and value.strip().isdigit():
            value = int(value)
            if value == 0:  # 0 is the configuration's old spelling of "4Z+2"; on the command line it is a mistake
                raise InvalidInputError(flag, value, "must be an order >= 1 or a rule in Z such as 4Z+2")
        out[key.split(".")[1] if key != "coupling.lines" else "lines"] = value
    return out


def add_config_parser(sub):
    p = sub.add_parser("config", help="print the built-in configuration (Table 1 bearing) as TOML",
                       description="Print the built-in configuration as TOML, to copy and edit. Exit status 0.")
    p.set_defaults(func=cmd_config)


def add_parsers(sub):
    _add_allocate(sub)
    _add_verify_and_sweep(sub)


def _add_allocate(sub) -> None:
    """``wavetol allocate``: the main job."""
    p = sub.add_parser("allocate", help="allocate order-resolved waviness tolerances (the main job)",
                       description="Maximise the allowed waviness amplitude of every order (minimum manufacturing "
                                   "cost) under the vibration limits, natural-frequency coupling avoidance, "
                                   "roundness and contact; print the spec and write spec.json, spec.csv and plots.")
    p.add_argument("--config", metavar="PATH", help="TOML configuration (default: built-in Table 1 case)")
    p.add_argument("--surrogate", metavar="FILE",
                   help="surrogate file (default: the built-in one, or one built and cached for the configuration)")
    add_limit_flags(p)
    p.add_argument("--speed-rpm", metavar="RANGE",
                   help="operating speeds [rpm]: min:max, min:max:points, or a list 3000,4500,6000 (default: "
                        "limits.speed_range_rpm and speed_points of --config; built in 4000:6000:11)")
    p.add_argument("--parts", metavar="LIST",
                   help="parts allocated together, sharing every limit: outer, or the whole bearing "
                        "outer,inner,ball (default: limits.parts of --config; built in outer)")
    p.add_argument("--part-roundness-um", metavar="LIST",
                   help="with --parts: roundness limits of the inner race or the balls instead of "
                        "--roundness-limit-um, e.g. ball=0.25,inner=0.5 [um] (default: limits.part_roundness_um "
                        "of --config; built in none)")
    p.add_argument("--part-surrogate", action="append", metavar="SOURCE=FILE",
                   help="with --parts: the surrogate of one part's source (inner, ball:in_phase, ball:forward, "
                        "ball:backward); repeatable (default: the built-in Table 1 ones)")
    p.add_argument("--rig-bands-um-s", metavar="LOW,MEDIUM,HIGH",
                   help="the ISO 15242 test rig's band limits [um/s RMS velocity at one transducer; 'none' leaves a "
                        "band without a limit], beside the machine's: needs a [test_rig] section in --config (default: its "
                        "low_um_s, medium_um_s, high_um_s; built in none)")
    p.add_argument("--rig-bands-db", metavar="LOW,MEDIUM,HIGH",
                   help="the test rig's band limits on the RMS acceleration level [dB re 1 um/s^2, ISO 1683's "
                        "reference; 'none' leaves a band without one], beside --rig-bands-um-s (default: [test_rig] "
                        "low_db, medium_db, high_db; built in none)")
    p.add_argument("--avoid-hz", action="append", metavar="F:MARGIN",
                   help="avoid a component's natural frequency F [Hz] within a relative MARGIN, e.g. 571:0.05; "
                        "repeatable; MARGIN defaults to 0.05; replaces [[coupling.avoid]]; 'none' clears it "
                        "(default: [[coupling.avoid]] of --config; built in 571:0.05)")
    p.add_argument("--radial-measure", choices=("orbit", "transducer"),
                   help="what the radial limits limit: the shaft's orbit RMS sqrt(mean(x^2 + y^2)), or one radial "
                        "transducer's RMS at its worst mounting angle (default: limits.radial_measure of --config; "
                        "built in orbit)")
    p.add_argument("--combination", choices=("worst", "statistical"),
                   help="worst: every limit holds for every phase combination; statistical: for at least "
                        "--yield of parts with random phases (default: limits.combination of --config; built in "
                        "worst)")
    p.add_argument("--yield", dest="yield_target", type=parsing.strict_float, metavar="P",
                   help="statistical mode: fraction of parts that must meet every limit [-] (default: "
                        "limits.yield_target of --config; built in 0.9973)")
    p.add_argument("--process", metavar="ROUTE",
                   help="process-aware allocation: 'auto' tries every route of the catalog (processes and chains), "
                        "its capability x --capability-factor as floors, and keeps the lowest cost per good part; "
                        "a route name ('honing', 'grinding -> superfinishing') forces one; with --parts, one "
                        "route per ring (every pair, cheapest per good bearing; the balls keep the cost model) "
                        "(default: none, the cost model alone)")
    p.add_argument("--catalog", metavar="FILE",
                   help="process catalog TOML for --process (default: the built-in, illustrative one)")
    p.add_argument("--capability-factor", type=parsing.strict_float, default=None, metavar="F",
                   help="margin of the spec over what the route makes, 1 to 10 [-] (default 1.33)")
    p.add_argument("--solver", choices=("ipopt", "clarabel"), default="ipopt",
                   help="ipopt (nonlinear surrogate, cross-checked by clarabel) or clarabel (convex variant) "
                        "(default ipopt)")
    p.add_argument("--out", default="wavetol-out", metavar="DIR", help="output directory (default ./wavetol-out)")
    p.add_argument("--drawing", action="store_true",
                   help="also print the spec for the drawing (UPR bands, limits rounded down to --resolution-um, "
                        "checked again) and write drawing.csv")
    p.add_argument("--resolution-um", type=parsing.strict_float, default=None, metavar="R",
                   help="instrument resolution for --drawing [um] (default 0.001)")
    p.add_argument("--no-plots", action="store_true", help="write spec.json and spec.csv only (default: the "
                                                             "figures too, as PNG)")
    p.add_argument("--svg", action="store_true",
                   help="also write every figure as SVG, vector with text as text, for reports and drawings "
                        "(default: PNG only)")
    p.add_argument("--json", action="store_true", help="print the spec as JSON on stdout instead of the table")
    p.add_argument("--yes", action="store_true",
                   help="start a surrogate build of any size (without it a build of more than 5000 runs, minutes to "
                        "hours, is refused before it starts)")
    p.set_defaults(func=cmd_allocate)


def _add_verify_and_sweep(sub) -> None:
    """``wavetol verify`` and ``wavetol sweep``."""
    p = sub.add_parser("verify", help="check a spec by full simulation of random-phase profiles",
                       description="Simulate profiles with every order at its allowed amplitude and random phases "
                                   "over the operating range (at most 25 rpm apart, every crossing and band edge), "
                                   "search the phases adversarially, and compare with the limits and coupling "
                                   "lines. Exit 0 passed, 1 failed, 2 bad input.")
    add_spec_argument(p)
    p.add_argument("--samples", type=parsing.strict_int, default=50, metavar="N", help="random-phase profiles (default 50)")
    p.add_argument("--seed", type=parsing.strict_int, default=0, help="seed of the phases (default 0)")
    p.add_argument("--no-adversarial", action="store_true",
                   help="skip the adversarial phase search (random phases only)")
    p.add_argument("--json", action="store_true", help="print the result as JSON")
    p.set_defaults(func=cmd_verify)

    p = sub.add_parser("sweep", help="what-if cost study: re-allocate over a range of one parameter",
                       description="Re-allocate at every value of one parameter (warm-started) and write a table "
                                   "and plots of cost and allowed amplitudes against it.")
    p.add_argument("--param", required=True, help="radial_limit_um, axial_limit_um, roundness_limit_um, "
                   "line_limit_um, speed_max_rpm, avoid_hz, preload_per_ball_n or ball_count")
    p.add_argument("--values", required=True, metavar="GRID", help="start:stop:count[:lin|log] or a list")
    p.add_argument("--config", metavar="PATH", help="TOML configuration (default: built-in Table 1 case)")
    p.add_argument("--surrogate", metavar="FILE", help="surrogate file for limit, speed and frequency sweeps "
                   "(default: the built-in one, or one built and cached for the configuration)")
    p.add_argument("--process", metavar="ROUTE", help="process-aware points ('auto' or a route, as for allocate): "
                   "plots the cost per good part of both specs (default: none, the cost model alone)")
    p.add_argument("--catalog", metavar="FILE", help="process catalog TOML for --process (default: built-in)")
    p.add_argument("--capability-factor", type=parsing.strict_float, default=None, metavar="F",
                   help="margin over the route's capability, 1 to 10 [-] (default 1.33)")
    p.add_argument("--out", default="wavetol-out", metavar="DIR", help="output directory (default ./wavetol-out)")
    p.add_argument("--json", action="store_true", help="print the sweep as JSON")
    p.add_argument("--yes", action="store_true",
                   help="start a surrogate build of any size (without it a build of more than 5000 runs, minutes to "
                        "hours, is refused before it starts)")
    p.set_defaults(func=cmd_sweep)


def cmd_config(args) -> int:
    from ..config import full_default_toml

    sys.stdout.write(full_default_toml())
    return 0


FIGURES_NICENESS = 5
"""The figures' process runs below the job (niceness 0) and above the cross-check (10): the figures wait for
its imports, which must be done when IPOPT is, and are the job's last step."""


class FiguresBeside:
    """The figures of a main job, drawn while the cross-check still runs beside IPOPT (time a cold job would
    otherwise spend after it; ``benchmarks/bench_cold_start.py``): from the spec as IPOPT made it, which the figures share with the final one (they
    show no cross-check). Their process is forked when the job starts and imports matplotlib while this one
    builds the problem (:func:`allocator.background.ready`). ``files`` stays None when nothing ran beside (serial
    mode, process routes): the job then draws from the final spec."""

    def __init__(self, directory, formats):
        from ..background import parallel_available, ready

        self.directory = directory
        self.formats = formats
        # ahead of the cross-check's process (niceness 10): its imports must be done when IPOPT is
        self._drawing = ready(_prepare_figures, niceness=FIGURES_NICENESS) if parallel_available() else None

    def __call__(self, provisional) -> None:
        if self._drawing is not None:
            self._drawing.send(_write_figures, provisional, self.directory, self.formats)

    @property
    def files(self) -> list[Path] | None:
        """The files drawn beside (waited for), or None when the job must draw them."""
        if self._drawing is None or not self._drawing.sent:
            return None
        return self._drawing.result()

    def close(self) -> None:
        """Stop the drawing process if it was never used."""
        if self._drawing is not None and not self._drawing.sent:
            self._drawing.cancel()

    def settle(self) -> None:
        """A failed job: let figures already sent finish (their process and the one beside it write files), so
        that setting the directory's results aside afterwards catches them too."""
        if self._drawing is not None and self._drawing.sent:
            try:
                self._drawing.result()
            except Exception:  # noqa: BLE001 - the job's own failure is the one reported
                pass


def _prepare_figures() -> None:
    """The figures' imports (matplotlib's, on a core the job does not use yet). Nothing is drawn: a font
    matplotlib opens before a fork must not be used after it (the processes would read one file descriptor)."""
    import matplotlib.backends.backend_agg  # noqa: F401
    import matplotlib.figure  # noqa: F401

    from ..reports import plots  # noqa: F401


def _write_figures(spec, directory, formats):
    from ..reports.plots import write_figures

    return write_figures(spec, directory, formats)


def job_formats(args) -> tuple[str, ...]:
    """The figure formats of ``wavetol allocate`` (PNG, and SVG with --svg)."""
    return ("png", "svg") if args.svg else ("png",)


def _build_budget(args) -> int | None:
    """The largest surrogate build a command starts unasked (none with ``--yes``)."""
    from ..allocation.autobuild import BUILD_CONFIRM_RUNS

    return None if args.yes else BUILD_CONFIRM_RUNS


def _factor(args) -> dict:
    """The capability factor as a keyword, when given (else the library's default)."""
    return {} if args.capability_factor is None else {"capability_factor": args.capability_factor}


def cmd_allocate(args) -> int:
    from ..background import release

    if not args.no_plots:
        use_file_backend()
    figures = None
    try:
        from ..job import allocate  # noqa: F401 - imported before the forks below: they share it

        figures = None if args.no_plots else FiguresBeside(args.out, job_formats(args))  # imports matplotlib now
        return _allocate(args, figures)
    finally:
        if figures is not None:
            figures.close()
        release()


def _settings_of(args, settings):
    """(the settings with every flag of ``wavetol allocate`` applied, the --part-surrogate files by source)."""
    from ..settings import AvoidBand, with_overrides

    changes = {"combination": args.combination, "yield_target": args.yield_target,
               "radial_measure": getattr(args, "radial_measure", None), **limit_overrides(args)}
    if args.parts is not None:
        changes["parts"] = args.parts
    if args.part_roundness_um is not None:
        changes["part_roundness_um"] = args.part_roundness_um
    part_surrogates = {}
    for item in args.part_surrogate or ():
        src, eq, path = item.partition("=")
        if not eq or not path.strip():
            raise InvalidInputError("--part-surrogate", item, "must be SOURCE=FILE, e.g. inner=inner.surrogate.json.gz")
        part_surrogates[src.strip()] = path.strip()
    if args.speed_rpm and ":" not in args.speed_rpm:
        changes["speeds_rpm"] = tuple(parsing.float_list("--speed-rpm", args.speed_rpm, lo=0.0, lo_open=True))
        changes["speed_range_rpm"] = (min(changes["speeds_rpm"]), max(changes["speeds_rpm"]))
    elif args.speed_rpm:
        parts = args.speed_rpm.split(":")
        if len(parts) not in (2, 3):
            raise InvalidInputError("--speed-rpm", args.speed_rpm, "must be min:max or min:max:points")
        lo, hi = (parsing.number("--speed-rpm", x, lo=0.0, lo_open=True) for x in parts[:2])
        if hi < lo:
            raise InvalidInputError("--speed-rpm", args.speed_rpm, "max must not be below min")
        changes["speed_range_rpm"] = (lo, hi)
        changes["speeds_rpm"] = ()
        if len(parts) == 3:
            points = parsing.int_list("--speed-rpm", parts[2], lo=1, hi=1000)
            if len(points) != 1 or "-" in parts[2]:
                raise InvalidInputError("--speed-rpm", args.speed_rpm, "the number of points must be one integer")
            changes["speed_points"] = points[0]
    settings = with_overrides(settings, **changes)
    for flag, suffix in (("rig_bands_um_s", "um_s"), ("rig_bands_db", "db")):
        if getattr(args, flag, None):
            settings = _with_rig_bands(settings, getattr(args, flag), suffix)
    if args.avoid_hz:
        bands = []
        for item in args.avoid_hz:
            if item.strip().lower() == "none":
                continue
            f, _, m = item.partition(":")
            freq = parsing.number("--avoid-hz", f, lo=0.0, lo_open=True)
            margin = parsing.number("--avoid-hz", m, lo=0.0) if m else 0.05
            if margin >= 1:
                raise InvalidInputError("--avoid-hz", item, "margin must lie in [0, 1)")
            bands.append(AvoidBand(freq, margin))
        settings = replace(settings, coupling=replace(settings.coupling, avoid=tuple(bands)))
    return settings, part_surrogates


def _with_rig_bands(settings, text: str, suffix: str):
    """``--rig-bands-um-s`` / ``--rig-bands-db LOW,MEDIUM,HIGH``: the rig's band limits replaced ('none' for a band
    without one), checked as the [test_rig] keys are."""
    flag = f"--rig-bands-{suffix.replace('_', '-')}"
    unit = "um/s" if suffix == "um_s" else "dB re 1 um/s^2"
    rig = settings.test_rig
    if rig is None:
        raise InvalidInputError(flag, text, "needs a [test_rig] section in --config (axial_load_n, "
                                "outer_ring_mass_kg: the rig the bands are measured on)")
    items = [x.strip() for x in text.split(",")]
    if len(items) != 3:
        raise InvalidInputError(flag, text, f"must be three limits LOW,MEDIUM,HIGH [{unit}] ('none' for a band "
                                "without one)")
    values = {}
    for name, item in zip(("low", "medium", "high"), items):
        values[f"{name}_{suffix}"] = None if item.lower() == "none" else (
            parsing.number(flag, item, lo=0.0, lo_open=True) if suffix == "um_s" else parsing.number(flag, item))
    try:
        return replace(settings, test_rig=replace(rig, **values))
    except InvalidInputError as exc:
        raise InvalidInputError(flag, text, f"{exc.field}: {exc.allowed}") from None


def _allocate(args, figures) -> int:
    from ..allocation.solvers import prepare_cross_check
    from ..config import load_case
    from ..job import allocate
    from ..outputs import JobOutput
    from ..reports.drawing import drawing as draw
    from ..reports.text import spec_table

    system, settings = load_case(args.config)
    settings, part_surrogates = _settings_of(args, settings)
    if args.solver == "ipopt" and args.process is None and settings.limits.combination == "worst":
        prepare_cross_check()  # cvxpy imported beside us while the problem is built
    with JobOutput(args.out, "allocate") as out:  # one job at a time; its files together or not at all
        if figures is not None:
            figures.directory = out.staging
        progress, close = build_progress("surrogate campaign")
        try:
            result = allocate(system, settings, surrogate=args.surrogate, solver=args.solver, progress=progress,
                              report=report, process=args.process, catalog=args.catalog,
                              idle=figures, **_factor(args),
                              part_surrogates=part_surrogates or None, max_build_runs=_build_budget(args))
            given = {} if args.resolution_um is None else {"resolution_um": args.resolution_um}
            drawing = draw(result.spec, problem=result.problem, **given) if args.drawing else None
            drawn = None if figures is None else figures.files  # a failure to draw is a failure of the job
        except BaseException:
            if figures is not None:
                figures.settle()  # (its files land in the staging folder, which goes with the job)
            raise
        finally:
            close()
        staged = result.write(out.staging, plots=not args.no_plots and drawn is None, formats=job_formats(args))
        staged += drawn or []
        if drawing is not None:
            write_text(out.staging / "drawing.csv", drawing.csv())
            staged.append(out.staging / "drawing.csv")
        files = out.publish(staged)
    if args.json:
        print_json(result.spec.to_document())
    else:
        sys.stdout.write(spec_table(result.spec))
        if drawing is not None:
            sys.stdout.write("\n" + drawing.table())
        print(f"wrote {', '.join(str(f) for f in files)}")  # the table ends on the process comparison
    return 0


def cmd_verify(args) -> int:
    from ..spec import Spec
    from ..verification import verify

    spec = Spec.load(args.spec, trust_edited=args.trust_edited)
    bar = progress_bar(None, "verify")
    try:
        result = verify(spec, samples=args.samples, seed=args.seed, progress=bar.update,
                        adversarial=not args.no_adversarial)
    finally:
        bar.close()
    if args.json:
        print_json(result.to_document())
    else:
        from ..settings import PART_WORDS

        parts = ", ".join(PART_WORDS[p] for p in result.parts)
        print(f"{result.runs} runs ({result.samples} random-phase profiles of each part ({parts}) x "
              f"{result.speeds_checked} speeds, at most 25 rpm apart with every crossing and band edge), full model")
        for k, w in result.worst.items():
            print(f"  {k:>8}: worst {w['value_um']:.4g} um against limit {w['limit_um']:.4g} um at "
                  f"{w['speed_rpm']:.0f} rpm ({'pass' if w['passed'] else 'FAIL'})")
        for k, d in result.ratio_to_limit.items():
            print(f"  {k:>8} / limit over samples: median {d['median']:.3f}, p95 {d['p95']:.3f}, max {d['max']:.3f}")
        for k, a in result.adversarial.items():
            how = ", superposed; all at once below"
            print(f"  {k:>8}: adversarial phases reach {a['ratio_to_limit']:.3f} of the limit at "
                  f"{a['speed_rpm']:.0f} rpm{how} ({'pass' if a['passed'] else 'FAIL'})")
        if result.all_at_once:
            print(f"  every part wavy at once ({', '.join(result.parts)}; the random samples above are the parts' "
                  "runs superposed, exact for one part):")
            for c in result.all_at_once:
                print(f"  {c['requirement']:>8}, {c['phases']}: {c['value_um']:.4g} um against {c['limit_um']:.4g} "
                      f"um at {c['speed_rpm']:.0f} rpm, superposition {c['superposed_um']:.4g} um "
                      f"({'pass' if c['passed'] else 'FAIL'})")
        if result.exceedance is not None:  # a statistical spec: the exceedance decides
            ex = result.exceedance
            for k, e in ex["limits"].items():
                lo, hi = e["ci95"]
                print(f"  {k:>8}: exceeded by {e['exceeded']} of {e['samples']} samples ({100 * e['fraction']:.1f} %, "
                      f"95 % interval {100 * lo:.1f}-{100 * hi:.1f} %; allowed {100 * ex['allowed_fraction']:.2f} %: "
                      f"{'consistent' if e['consistent_with_yield'] else 'NOT consistent'} with the yield)")
        if result.test_rig is not None:
            r = result.test_rig
            print(f"  test rig: the whole outer race ({r['orders']} orders) on the rig, {r['runs']} full simulations "
                  "(each line's orders in step at the transducer, and random phases):")
            for b in r["bands"]:
                parts = []
                if b["limit_um_s"] is not None:
                    parts.append(f"{b['worst_um_s']:.4g} um/s against {b['limit_um_s']:.4g} um/s "
                                 f"({b['ratio_to_limit']:.3f} x)")
                if b["limit_db"] is not None:
                    parts.append(f"{b['worst_db']:.2f} dB against {b['limit_db']:.2f} dB re 1 um/s^2")
                if parts:
                    print(f"  {b['name']:>8} band: " + "; ".join(parts) + f" ({'pass' if b['passed'] else 'FAIL'})")
        if result.load_zone:
            print(f"  a load zone: balls outside it carry nothing by design ({result.contact_lost_runs} runs touch "
                  "zero load there); the loaded balls' approach is the spec's contact requirement")
        else:
            print(f"  smallest ball load {result.min_ball_load_n:.2f} N; runs with contact lost: "
                  f"{result.contact_lost_runs}")
        print("PASSED" if result.passed else "FAILED")
    return 0 if result.passed else EXIT_FAILURE


def cmd_sweep(args) -> int:
    from ..config import load_case
    from ..outputs import JobOutput
    from ..sweeps import PARAMS, sweep, sweep_csv, write_sweep_plot

    if args.param not in PARAMS:
        raise InvalidInputError("--param", args.param, f"must be one of {', '.join(PARAMS)}")
    system, settings = load_case(args.config)
    values = parsing.grid("--values", args.values, "lin")
    with JobOutput(args.out, "sweep") as job:  # one job at a time; its files together or not at all
        bar = progress_bar(len(values), f"sweep {args.param}")
        build, close_build = build_progress("surrogate campaign")
        try:
            result = sweep(args.param, values, system, settings, args.surrogate, progress=bar.update,
                           build_progress=build, report=report, process=args.process, catalog=args.catalog,
                           max_build_runs=_build_budget(args), **_factor(args))
        finally:
            close_build()
            bar.close()
        write_text(job.staging / "sweep.csv", sweep_csv(result))
        write_text(job.staging / "sweep.json", json_text(result.to_document()))
        use_file_backend()
        staged = [job.staging / "sweep.csv", job.staging / "sweep.json", *write_sweep_plot(result, job.staging)]
        written = job.publish(staged)
    out = Path(args.out)
    files = written[2:]
    if args.json:
        print_json(result.to_document())
    else:
        if args.process:
            print(f"{args.param:>18} {'route (order-resolved)':<32} {'per good part':>13}   {'route (uniform)':<32} "
                  f"{'per good part':>13}")
        else:
            print(f"{args.param:>18} {'cost':>9} {'uniform':>9} {'ratio':>6} {'cap_um':>8}  forbidden / status")
        for r in result.rows:
            if r["status"] != "optimal":
                print(f"{r['value']:>18.6g}   {r['status']}")
            elif args.process:
                cu = r["uniform_cost_per_good_part"]
                print(f"{r['value']:>18.6g} {r['route']:<32} {r['cost_per_good_part']:>13.4f}   "
                      f"{r['uniform_route'] or 'no route makes it':<32} {f'{cu:.4f}' if cu else '-':>13}")
            else:
                cu = r["cost_uniform"]
                print(f"{r['value']:>18.6g} {r['cost']:>9.4g} {cu if cu else float('nan'):>9.4g} "
                      f"{(cu / r['cost']) if cu else float('nan'):>6.2f} "
                      f"{r['uniform_equivalent_um'] or float('nan'):>8.4f}  "
                      f"{','.join(map(str, r['forbidden_orders'])) or '-'}")
        print(f"wrote {out / 'sweep.csv'}, {out / 'sweep.json'}, {', '.join(str(f) for f in files)}")
    return 0
