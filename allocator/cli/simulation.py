"""``wavetol simulate``, ``campaign``, ``train`` and ``predict``: the commands of the surrogate package."""

from __future__ import annotations

import csv
import io
import sys
from pathlib import Path

from surrogate.errors import InvalidInputError

from . import parsing
from ._common import (EXIT_FAILURE, EXIT_INTERRUPTED, command_line, counter, json_text, print_json, progress_bar,
                      write_text)

BALL_PATTERNS = ("in_phase", "forward", "backward")
"""surrogate.physics.waviness.BALL_PATTERNS, written out: importing it would import numpy for --help."""


def _config_system(path):
    """The bearing system of a configuration file (which may also hold the allocation sections)."""
    from ..config import load_case

    return load_case(path)[0]


def _system_flags(p) -> None:
    """``simulate``'s flags that change what is simulated: the static state, the test rig."""
    p.add_argument("--static", action="store_true",
                   help="print the static and modal state instead (deflections, every ball's loads and contact "
                        "angles, Hertz spring constants, stiffness matrix, natural and characteristic frequencies "
                        "at one --speed-rpm); no waviness is simulated")
    p.add_argument("--rig", action="store_true",
                   help="simulate on the configuration's [test_rig] (ISO 15242: a single bearing under the rig's "
                        "axial load, the outer ring moving) at its speed, and add each run's RMS velocity at the "
                        "transducer in the low, medium and high bands (outer race)")


def add_parsers(sub):
    p = sub.add_parser("simulate", help="simulate waviness-induced vibration with the full nonlinear model",
                       description="Simulate the runs orders x amplitudes x speeds and print the "
                                   "waviness-induced vibration (the run minus the same run on perfect races).")
    p.add_argument("--config", metavar="PATH", help="TOML configuration (default: built-in Table 1 bearing)")
    _run_flags(p, None, "default: operation.speed_rpm of the config")
    p.add_argument("--race", choices=("outer", "inner", "ball"), default="outer",
                   help="wavy part: outer or inner race, or the balls (every ball the same spectrum, independent "
                        "random phases drawn with --ball-seed; default outer)")
    p.add_argument("--ball-seed", type=parsing.strict_int, default=0, metavar="S",
                   help="seed of the balls' random phases, --race ball (default 0)")
    p.add_argument("--ball-pattern", choices=BALL_PATTERNS,
                   help="--race ball: the balls' phases as one of the patterns that bound every phase set, "
                        "instead of random ones (docs/model.md 4.5; default: random phases from --ball-seed)")
    p.add_argument("--method", choices=("auto", "periodic", "transient"), default="auto",
                   help="steady state by shooting (outer race; inner race and balls without a radial load) or "
                   "transient integration (default auto: shooting where it applies)")
    p.add_argument("--also", action="append", metavar="PART=ORDERS:AMP",
                   help="another part wavy in every run at once, e.g. inner=8:0.02 or ball=2,4:0.05 (orders at "
                        "AMP um, phase 0; the balls' phases from --ball-seed); repeatable, each part once; such "
                        "runs are transients (docs/model.md 7.2; default: the --race part alone)")
    p.add_argument("--json", action="store_true", help="print one JSON document on stdout instead of a table")
    p.add_argument("--out", metavar="FILE", help="also write the results to FILE (.json or .csv; default: none)")
    _system_flags(p)
    p.set_defaults(func=cmd_simulate)

    p = sub.add_parser("campaign", help="run (or resume) a simulation campaign into a directory",
                       description="Simulate the runs orders x amplitudes x speeds (plus optional random hold-out "
                                   "runs), writing each result as it finishes. Running the same command again "
                                   "resumes: only missing runs are computed.")
    p.add_argument("--config", metavar="PATH", help="TOML configuration (default: built-in Table 1 bearing)")
    p.add_argument("--orders", default="1-40", metavar="LIST", help="waviness orders, e.g. 1-40 or 7,9,15-17 (default 1-40)")
    p.add_argument("--amplitude-um", "--amplitudes-um", dest="amplitudes_um", default="0.02:0.8:8", metavar="GRID",
                   help="amplitudes [um]: start:stop:count[:lin|log] (default geometric) or a list "
                        "(default 0.02:0.8:8)")
    p.add_argument("--speed-rpm", "--speeds-rpm", dest="speeds_rpm", default="2000:6000:5", metavar="GRID",
                   help="speeds [rpm]: start:stop:count[:lin|log] (default even) or a list (default 2000:6000:5)")
    p.add_argument("--race", choices=("outer", "inner", "ball"), default="outer",
                   help="wavy race, or the balls (default outer)")
    p.add_argument("--ball-pattern", choices=BALL_PATTERNS,
                   help="balls: the phase pattern every run's balls carry: in_phase bounds the axial line, forward "
                        "and backward the two whirls (docs/model.md 4.5; no default: needed with --race ball)")
    p.add_argument("--holdout", type=parsing.strict_int, default=0, metavar="N",
                   help="add N random off-grid runs for validating a surrogate (default 0)")
    p.add_argument("--seed", type=parsing.strict_int, default=0, help="seed of the hold-out draw (default 0)")
    p.add_argument("--out", required=True, metavar="DIR", help="campaign directory (created, or resumed)")
    p.add_argument("--workers", type=parsing.strict_int, default=None, metavar="N", help="worker processes (default: all cores)")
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
    p.add_argument("--surrogate", metavar="FILE", help="surrogate file (default: the built-in Table 1 surrogate "
                   "of --race)")
    p.add_argument("--race", choices=("outer", "inner", "ball"), help="wavy race (or the balls) of the built-in "
                   "surrogate (default outer; a --surrogate file models the part it was trained on)")
    p.add_argument("--ball-pattern", choices=BALL_PATTERNS,
                   help="with --race ball: the phase pattern of the built-in ball surrogate (docs/model.md 4.5; no "
                        "default: needed with --race ball)")
    _run_flags(p, "5000", "default 5000")
    p.add_argument("--allow-outside", action="store_true",
                   help="report queries outside the trained domain as null with in_domain false, instead of refusing")
    p.add_argument("--json", action="store_true", help="print one JSON document on stdout instead of a table")
    p.set_defaults(func=cmd_predict)


def _also_parts(args) -> tuple:
    """The --also parts as Waviness (phase 0 per order; the balls' phases by --ball-seed / --ball-pattern)."""
    from surrogate.physics.waviness import Waviness

    out, seen = [], {args.race}
    for item in args.also or ():
        part, eq, rest = item.partition("=")
        part = part.strip()
        orders_text, colon, amp_text = rest.rpartition(":")
        if not eq or not colon or part not in ("outer", "inner", "ball"):
            raise InvalidInputError("--also", item, "must be PART=ORDERS:AMP with PART outer, inner or ball, e.g. "
                                                    "inner=8:0.02")
        if part in seen:
            raise InvalidInputError("--also", item, f"puts the {part} part in a run twice (--race is {args.race})")
        seen.add(part)
        orders = parsing.int_list("--also", orders_text, lo=1, hi=500)
        amp = parsing.float_list("--also", amp_text, lo=0.0, lo_open=True)
        if len(amp) != 1:
            raise InvalidInputError("--also", item, "must give one amplitude [um] after the colon")
        ball = part == "ball"
        out.append(Waviness(tuple(orders), (amp[0] * 1e-6,) * len(orders), (0.0,) * len(orders), part,
                            seed=args.ball_seed if ball else 0, ball_pattern=args.ball_pattern if ball else None))
    return tuple(out)


def _check_ball_pattern(args, needed: bool) -> None:
    """--ball-pattern belongs to --race ball, and is ``needed`` there."""
    if args.race != "ball" and args.ball_pattern is not None:
        raise InvalidInputError("--ball-pattern", args.ball_pattern, "belongs to --race ball")
    if needed and args.race == "ball" and args.ball_pattern is None:
        raise InvalidInputError("--ball-pattern", None, f"is needed with --race ball: {', '.join(BALL_PATTERNS)}")


def _run_flags(p, speed_default, speed_note):
    """The orders x amplitudes x speeds flags shared by simulate and predict."""
    p.add_argument("--orders", default="1-25", metavar="LIST", help="waviness orders, e.g. 1-25 or 7,9,15-17 "
                   "(default 1-25)")
    p.add_argument("--amplitude-um", default="0.05", metavar="LIST",
                   help="waviness amplitudes [um], e.g. 0.05,0.1 (default 0.05)")
    p.add_argument("--speed-rpm", default=speed_default, metavar="LIST",
                   help=f"shaft speeds [rpm], e.g. 5000,3000 ({speed_note})")


def cmd_simulate(args) -> int:
    from surrogate.physics.simulate import Options, grid_runs, simulate
    from surrogate.physics.system import RPM

    from ..config import load_case

    system, settings = load_case(args.config)
    rig = _rig(args, system, settings.test_rig) if args.rig else None
    if rig is not None:
        system = rig[1]
    if args.static:
        return _static(system, args, settings.shaft)
    orders = parsing.int_list("--orders", args.orders, lo=1, hi=500)
    amps_um = parsing.float_list("--amplitude-um", args.amplitude_um, lo=0.0, lo_open=False)
    if args.speed_rpm is None:
        speeds_rpm = [system.operation.speed_rpm]
    else:
        speeds_rpm = parsing.float_list("--speed-rpm", args.speed_rpm, lo=0.0, lo_open=True)
    out_path = Path(args.out) if args.out else None
    if out_path is not None and out_path.suffix.lower() not in (".json", ".csv"):
        raise InvalidInputError("--out", args.out, "must end in .json or .csv")
    if not 0 <= args.ball_seed < 2 ** 63:
        raise InvalidInputError("--ball-seed", args.ball_seed, "must be an integer from 0 to 2^63 - 1")
    _check_ball_pattern(args, needed=False)
    runs = grid_runs(orders, [a * 1e-6 for a in amps_um], [s * RPM for s in speeds_rpm], args.race,
                     seed=args.ball_seed if args.race == "ball" else 0, ball_pattern=args.ball_pattern)
    also = _also_parts(args)
    if also:
        from dataclasses import replace

        if args.method == "periodic":
            raise InvalidInputError("--method", "periodic", "cannot shoot runs with several parts wavy at once "
                                                            "(--also): use auto or transient")
        runs = [replace(r, also=also) for r in runs]
    tilting = settings.shaft is not None and rig is None
    bar = progress_bar(len(runs), "simulate")
    try:
        if tilting:
            sim = _on_tilting_shaft(system, settings.shaft, runs, args, bar.update)
        else:
            sim = simulate(system, runs, Options(method=args.method, chunk_size=64), progress=bar.update)
    finally:
        bar.close()
    doc = sim.as_dict()
    if tilting:
        doc["measured_at"] = ("the bearing whose radial RMS is the larger, on the 5-DOF shaft of the configuration's "
                              "[shaft] (docs/model.md 3.3)")
    doc["runs"] = [_reported(run) for run in doc["runs"]]
    if rig is not None:
        _add_bands(doc, sim, rig[0])
    if out_path is not None:
        _write(out_path, doc)
    if args.json:
        print_json(doc)
    else:
        sys.stdout.write(_table(doc))
        if "measured_at" in doc:
            print(f"vibration at {doc['measured_at']}")
    bad = [r for r in sim.results if not r.converged]
    if bad:
        print(f"wavetol simulate: warning: {len(bad)} run(s) did not reach a steady state", file=sys.stderr)
    return 0


def _on_tilting_shaft(system, shaft, runs, args, progress):
    """The runs on the 5-DOF shaft (:func:`surrogate.physics.tilt_dynamics.run_results`) as a Simulation: outer-race
    waviness alone, periodic."""
    from surrogate.physics.assembly import Assembly, static_equilibrium
    from surrogate.physics.kinematics import frequencies
    from surrogate.physics.simulate import Options, Simulation
    from surrogate.physics.tilt_dynamics import run_results

    if args.race != "outer" or args.also:
        raise InvalidInputError("--race", args.race if args.race != "outer" else "--also", "a shaft that tilts "
                                "([shaft]) is simulated with outer-race waviness alone: leave out --race and --also")
    if args.method == "transient":
        raise InvalidInputError("--method", "transient", "the 5-DOF shaft's runs are periodic orbits: use auto")
    results = run_results(system, shaft, runs, progress=progress)
    eq = static_equilibrium(Assembly.build(system))
    return Simulation(system, eq, frequencies(system.bearing, runs[0].speed), tuple(results), 0, Options())


def _rig(args, system, rig):
    """(rig, its system) of ``--rig``: the configuration's [test_rig], refused without one; its speed unless
    --speed-rpm says otherwise."""
    from surrogate.physics.rig import rig_system

    if rig is None:
        raise InvalidInputError("--rig", True, "needs a [test_rig] section in --config (axial_load_n, "
                                "outer_ring_mass_kg, ...)")
    if args.race != "outer" or args.also:
        raise InvalidInputError("--rig", True, "simulates outer-race waviness on the rig: leave out --race and --also")
    if args.speed_rpm is None:
        args.speed_rpm = f"{rig.speed_rpm:g}"
    return rig, rig_system(system, rig)


def _add_bands(doc, sim, rig) -> None:
    """Each run's band velocities at the rig's transducer (``band_velocities_um_s``) and acceleration levels
    (``band_accelerations_db``, dB re 1 um/s^2; null for a band without a line), against the rig's limits."""
    from surrogate.physics.rig import BANDS_HZ, band_accelerations_db, band_velocities_um_s

    limits, levels = rig.limits_um_s(), rig.limits_db()
    doc["test_rig"] = {"standard": rig.standard, "speed_rpm": rig.speed_rpm, "axial_load_n": rig.axial_load_n,
                       "outer_ring_mass_kg": rig.outer_ring_mass_kg, "transducer_angle_deg": rig.transducer_angle_deg,
                       "bands": [{"name": n, "range_hz": [lo, hi], "limit_um_s": limits[n], "limit_db": levels[n]}
                                 for n, lo, hi in BANDS_HZ],
                       "acceleration_reference": "dB re 1 um/s^2 (ISO 1683)"}
    for run, res in zip(doc["runs"], sim.results):
        run["band_velocities_um_s"] = band_velocities_um_s(res.lines, rig.transducer_angle_deg)
        run["band_accelerations_db"] = band_accelerations_db(res.lines, rig.transducer_angle_deg)


def _static(system, args, shaft=None) -> int:
    """``simulate --static``: the static and modal state at one speed (:func:`surrogate.static_state`), with the
    configuration's [shaft] the 5-DOF modes too."""
    from surrogate.physics.static import static_state

    speed = None
    if args.speed_rpm is not None:
        speeds = parsing.float_list("--speed-rpm", args.speed_rpm, lo=0.0, lo_open=True)
        if len(speeds) != 1:
            raise InvalidInputError("--speed-rpm", args.speed_rpm, "takes one speed with --static")
        speed = speeds[0]
    if args.also or args.race != "outer" or args.ball_pattern is not None:
        raise InvalidInputError("--static", True, "reports the bearing on perfect races: leave out --race, "
                                "--ball-pattern and --also")
    state = static_state(system, speed, shaft)
    doc = {"static": state.to_document()}
    if args.out:
        if Path(args.out).suffix.lower() != ".json":
            raise InvalidInputError("--out", args.out, "must end in .json with --static")
        write_text(args.out, json_text(doc))
    if args.json:
        print_json(doc)
    else:
        print(state.table())
    return 0


def cmd_campaign(args) -> int:
    from surrogate.campaign import Grid, run_campaign
    from surrogate.physics.system import RPM

    system = _config_system(args.config)
    orders = parsing.int_list("--orders", args.orders, lo=1, hi=500)
    amps = parsing.grid("--amplitude-um", args.amplitudes_um, "log")
    speeds = parsing.grid("--speed-rpm", args.speeds_rpm, "lin")
    if args.workers is not None and args.workers < 1:
        raise InvalidInputError("--workers", args.workers, "must be an integer >= 1")
    if args.holdout < 0:
        raise InvalidInputError("--holdout", args.holdout, "must be an integer >= 0")
    _check_ball_pattern(args, needed=True)
    grid = Grid(tuple(orders), tuple(a * 1e-6 for a in amps), tuple(s * RPM for s in speeds), args.race,
                args.holdout, args.seed, args.ball_pattern)
    bar = progress_bar(None, "campaign")
    try:
        report = run_campaign(system, grid, args.out, workers=args.workers, executor=args.executor,
                              scheduler=args.scheduler, progress=counter(bar), command=command_line())
    except KeyboardInterrupt:
        bar.close()
        print(f"wavetol campaign: interrupted; finished runs are in {args.out}; run the same command to resume",
              file=sys.stderr)
        return EXIT_INTERRUPTED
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


def cmd_train(args) -> int:
    from surrogate.train import train, validation_table

    model, report = train(args.campaign, args.out, command=command_line())
    if args.json:
        print_json(report)
        return 0
    print(f"surrogate written to {args.out} (parity plot {report['parity_plot']})")
    print(validation_table(report))
    return 0


def cmd_predict(args) -> int:
    from surrogate.builtin import builtin_surrogate
    from surrogate.model import WavinessSurrogate
    from surrogate.physics.kinematics import frequencies
    from surrogate.physics.system import RPM

    _check_ball_pattern(args, needed=not args.surrogate)
    if args.surrogate:
        model = WavinessSurrogate.load(args.surrogate)
        if args.race and model.race_ != args.race:
            raise InvalidInputError("--race", args.race, f"the surrogate {args.surrogate} models {model.part} "
                                    "waviness")
        if args.ball_pattern and model.ball_pattern_ != args.ball_pattern:
            raise InvalidInputError("--ball-pattern", args.ball_pattern, f"the surrogate {args.surrogate} models "
                                    f"the pattern {model.ball_pattern_}")
    else:
        model = builtin_surrogate(args.race or "outer", args.ball_pattern)
    orders = parsing.int_list("--orders", args.orders, lo=1, hi=500)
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
           "surrogate": {"path": args.surrogate or "built-in", "race": model.race_,
                         "ball_pattern": model.ball_pattern_,
                         "config_hash": model.system_hash_},
           "runs": runs}
    if args.json:
        print_json(doc)
    else:
        sys.stdout.write(_prediction_table(doc))
    return 0


def _natural(system) -> dict:
    from surrogate.physics.assembly import Assembly, static_equilibrium

    eq = static_equilibrium(Assembly.build(system))
    return {"radial": eq.natural_frequency("radial"), "axial": eq.natural_frequency("axial")}


def _prediction_run(model, order, amp_um, rpm, p) -> dict:
    import numpy as np

    def val(name):
        x = float(p.values[name][0])
        return None if np.isnan(x) else x

    def unc(name):
        x = float(p.uncertainty[name][0])
        return None if np.isnan(x) else x

    def line(l):
        f_r = float(model.line_frequency_hz(order, f"l{l}_radial", rpm))
        f_a = float(model.line_frequency_hz(order, f"l{l}_axial", rpm))
        return {"l": l, "frequency_hz": f_r, "radial_frequency_hz": f_r, "axial_frequency_hz": f_a,
                "radial_um": val(f"l{l}_radial"), "axial_um": val(f"l{l}_axial")}

    lines = [line(l) for l in (1, 2, 3)]
    inside = bool(p.in_domain[0])
    return {"order": order, "amplitude_um": amp_um, "speed_rpm": rpm, "race": model.race_,
            "radial_rms_um": val("radial_rms"), "axial_rms_um": val("axial_rms"), "lines": lines,
            "min_ball_load_n": val("min_ball_load_n"), "contact_lost": False if inside else None,
            "in_domain": inside,
            "uncertainty": {"radial_rms_um": unc("radial_rms"), "axial_rms_um": unc("axial_rms"),
                            "lines": [{"l": l, "radial_um": unc(f"l{l}_radial"), "axial_um": unc(f"l{l}_axial")}
                                      for l in (1, 2, 3)]}}


def _prediction_table(doc: dict) -> str:
    f = doc["frequencies_hz"]
    race = doc["runs"][0]["race"] if doc["runs"] else "outer"
    base = {"inner": f"BPFI {f['bpfi']:.2f} Hz", "ball": f"ball spin {f['ball_spin']:.2f} Hz"}.get(
        race, f"BPFO {f['bpfo']:.2f} Hz")
    if doc["surrogate"].get("ball_pattern"):
        race += f", pattern {doc['surrogate']['ball_pattern']}"
    out = [f"surrogate: {doc['surrogate']['path']} ({race} race)   {base} at the first speed", "",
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


TABLE_COLUMNS = ("order", "amplitude_um", "speed_rpm", "race", "radial_rms_um", "axial_rms_um",
               "radial_velocity_rms_mm_s", "axial_velocity_rms_mm_s", "radial_offset_um", "axial_offset_um",
               "strongest_line_hz", "min_ball_load_n", "contact_lost", "method", "converged")


RESPONSE_KEYS = ("radial_rms_um", "axial_rms_um", "radial_velocity_rms_mm_s", "axial_velocity_rms_mm_s",
                 "radial_offset_um", "axial_offset_um", "min_ball_load_n")


def _reported(run: dict) -> dict:
    """A run as reported: one that did not reach a steady state has null values (and no lines), never numbers
    that look like results."""
    if run["converged"]:
        return run
    return {**run, **{k: None for k in RESPONSE_KEYS}, "lines": [], "ball_pass_lines": []}


def _run_row(run: dict) -> dict:
    row = {k: run.get(k) for k in TABLE_COLUMNS if k != "strongest_line_hz"}
    lines = run["lines"]
    row["strongest_line_hz"] = (max(lines, key=lambda ln: max(ln["radial_um"], ln["axial_um"]))["frequency_hz"]
                                if lines else None)
    return {k: row[k] for k in TABLE_COLUMNS}


def _write(path: Path, doc: dict) -> None:
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        if path.suffix.lower() == ".json":
            path.write_text(json_text(doc))
        else:
            buf = io.StringIO()
            writer = csv.DictWriter(buf, fieldnames=TABLE_COLUMNS)
            writer.writeheader()
            for run in doc["runs"]:
                writer.writerow(_run_row(run))
            path.write_text(buf.getvalue())
    except OSError as exc:
        raise InvalidInputError("--out", str(path), f"cannot be written ({exc.strerror})") from None


RESOLUTION = 1e-9
"""Responses below this [um, mm/s] are printed as ``<1e-9``: far below any limit, and round-off of the
integration whose digits change from one machine or library version to the next (the JSON and CSV keep them)."""


def _value(x: float, width: int) -> str:
    return f"{'<1e-9':>{width}}" if abs(x) < RESOLUTION else f"{x:>{width}.4e}"


def _table(doc: dict) -> str:
    f = doc["frequencies_hz"]
    nat = doc["natural_frequencies_hz"]
    out = [f"shaft {f['shaft']:.2f} Hz  cage {f['cage']:.2f} Hz  BPFO {f['bpfo']:.2f} Hz  "
           f"BPFI {f['bpfi']:.2f} Hz  ball spin {f['ball_spin']:.2f} Hz",
           f"natural frequencies: radial {nat['radial']:.1f} Hz, axial {nat['axial']:.1f} Hz",
           ""]
    w = max([5] + [len(str(run["race"])) for run in doc["runs"]])  # "outer+inner" with --also
    head = (f"{'order':>5} {'amp_um':>8} {'speed_rpm':>9} {'race':>{w}} {'radial_rms_um':>13} {'axial_rms_um':>12} "
            f"{'rad_vel_mm_s':>12} {'ax_vel_mm_s':>11} {'line_hz':>9} {'min_load_n':>10} {'lost':>4}")
    out.append(head)
    for run in doc["runs"]:
        row = _run_row(run)
        line = row["strongest_line_hz"]
        if row["radial_rms_um"] is None:
            out.append(f"{row['order']:>5} {row['amplitude_um']:>8.4g} {row['speed_rpm']:>9.1f} {row['race']:>{w}} "
                       "  no steady state reached: no values")
            continue
        out.append(f"{row['order']:>5} {row['amplitude_um']:>8.4g} {row['speed_rpm']:>9.1f} {row['race']:>{w}} "
                   f"{_value(row['radial_rms_um'], 13)} {_value(row['axial_rms_um'], 12)} "
                   f"{_value(row['radial_velocity_rms_mm_s'], 12)} {_value(row['axial_velocity_rms_mm_s'], 11)} "
                   f"{(f'{line:.2f}' if line is not None else '-'):>9} {row['min_ball_load_n']:>10.3f} "
                   f"{'yes' if row['contact_lost'] else 'no':>4}")
    if "test_rig" in doc:
        out += _rig_table(doc)
    return "\n".join(out) + "\n"


def _band_label(band: dict) -> str:
    lo, hi = band["range_hz"]
    return f"{band['name']} {lo:g}-{hi:g} Hz"


def _rig_table(doc: dict) -> list[str]:
    """The rig's band velocities of every run, each band against its limit where the rig gives one."""
    rig = doc["test_rig"]
    bands = rig["bands"]
    out = ["", f"test rig ({rig['standard']}, {rig['speed_rpm']:g} rpm, {rig['axial_load_n']:g} N axial, outer ring "
               f"{rig['outer_ring_mass_kg']:g} kg): RMS velocity at the transducer ({rig['transducer_angle_deg']:g} "
               "deg) [um/s]",
           f"{'order':>5} {'amp_um':>8} " + " ".join(f"{_band_label(b):>20}" for b in bands)]
    for run in doc["runs"]:
        v = run["band_velocities_um_s"]
        order = str(run["orders"][0]) if len(run["orders"]) == 1 else ",".join(map(str, run["orders"]))
        out.append(f"{order:>5} {run['amplitudes_um'][0]:>8.4g} " + " ".join(f"{v[b['name']]:>20.5g}" for b in bands))
    limits = [f"{b['name']} {b['limit_um_s']:g}" for b in bands if b["limit_um_s"] is not None]
    if limits:
        out.append("limits [um/s]: " + ", ".join(limits))
    out.append("RMS acceleration level at the transducer [dB re 1 um/s^2, ISO 1683]:")
    for run in doc["runs"]:
        v = run["band_accelerations_db"]
        order = str(run["orders"][0]) if len(run["orders"]) == 1 else ",".join(map(str, run["orders"]))
        out.append(f"{order:>5} {run['amplitudes_um'][0]:>8.4g} " + " ".join(
            f"{'-' if v[b['name']] is None else format(v[b['name']], '.2f'):>20}" for b in bands))
    levels = [f"{b['name']} {b['limit_db']:g}" for b in bands if b.get("limit_db") is not None]
    if levels:
        out.append("limits [dB re 1 um/s^2]: " + ", ".join(levels))
    return out
