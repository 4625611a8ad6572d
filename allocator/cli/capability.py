"""``wavetol capability``: a process's capability from measured parts, as a catalog entry."""

from __future__ import annotations

from pathlib import Path

from . import parsing
from ._common import print_json


def add_parsers(sub):
    p = sub.add_parser("capability", help="learn a process's capability from measured parts (a catalog entry)",
                       description="Fit the amplitude distribution of every order (Rayleigh) from parts measured "
                                   "after a process, with each order's quantile and its confidence interval from "
                                   "the part count; recognise odd lobes and chatter; write the [[process]] entry "
                                   "that allocate --process auto --catalog reads.")
    p.add_argument("profiles", nargs="+", metavar="PROFILE", help="profile files or folders of them (whole circles)")
    p.add_argument("--name", required=True, help="the process's name in the catalog")
    p.add_argument("--relative-cost", required=True, type=parsing.strict_float, metavar="X",
                   help="its cost per part, in the catalog's units (1 = hard turning in the built-in one)")
    p.add_argument("--quantile", type=parsing.strict_float, default=0.9973, metavar="Q",
                   help="share of parts within the amplitude written (default 0.9973, a 3-sigma process)")
    p.add_argument("--confidence", type=parsing.strict_float, default=None, metavar="C",
                   help="of each order's interval (default 0.99: a study states many order intervals at once)")
    p.add_argument("--max-order", type=parsing.strict_int, default=50, metavar="K",
                   help="highest order studied; the last band ends there (default 50)")
    p.add_argument("--before", nargs="+", metavar="PROFILE",
                   help="parts measured before this step (a chain step): its residual fraction of the incoming "
                        "waviness (default: none, a process that makes the ring on its own)")
    p.add_argument("--units", choices=("um", "nm", "mm"), default="um",
                   help="unit of the deviation column of instrument exports (default um)")
    p.add_argument("--amplitude-convention", choices=("half", "full"), default=None,
                   help="harmonic tables: amplitude as half (default) or full peak-to-valley of the harmonic")
    p.add_argument("--out", metavar="FILE", help="write the catalog entry (TOML) to FILE (default: print it)")
    p.add_argument("--append", action="store_true", default=None,
                   help="add the entry to the catalog --out names (it must read as a catalog and not hold the "
                        "name yet)")
    p.add_argument("--json", action="store_true", help="print the study as JSON")
    p.set_defaults(func=cmd_capability)


def cmd_capability(args) -> int:
    from ..allocation.catalog import load_catalog
    from ..shopfloor.capability import capability_study
    from ..shopfloor.profiles import collect, read_profile
    from surrogate.errors import InvalidInputError

    def read(paths):
        return [read_profile(f, units=args.units, amplitude_convention=args.amplitude_convention)
                for f in collect(paths)]

    confidence = {} if args.confidence is None else {"confidence": args.confidence}  # (the API's default)
    study = capability_study(read(args.profiles), args.name, args.relative_cost, args.quantile,
                             max_order=args.max_order, before=read(args.before) if args.before else None, **confidence)
    entry = study.catalog_entry()
    if args.out:
        out = Path(args.out)
        if args.append:
            if not out.exists():
                raise InvalidInputError("--out", str(out), "does not exist: --append adds to an existing catalog")
            procs, _ = load_catalog(out)
            if study.name in procs:
                raise InvalidInputError("--name", study.name, f"is already a process of {out}: choose another "
                                        "name")
            text = out.read_text()
            text = text + ("" if text.endswith("\n") else "\n") + "\n" + entry
        else:
            if out.exists():
                raise InvalidInputError("--out", str(out), "exists: give --append to add this process to it, or "
                                        "write another file")
            text = entry
        _write_catalog(out, text)
    if args.json:
        print_json(study.to_document())
        return 0
    _print_study(study)
    if not args.out:
        print("")
        print(entry, end="")
    else:
        print(f"\nwrote the [[process]] {study.name!r} to {args.out}")
    return 0


def _write_catalog(out: Path, text: str) -> None:
    """Write the catalog whole, and only once it reads back as one (a temporary file beside it, renamed)."""
    import os
    import tempfile

    from ..allocation.catalog import load_catalog
    from surrogate.errors import InvalidInputError

    out.parent.mkdir(parents=True, exist_ok=True)
    try:
        fd, tmp = tempfile.mkstemp(dir=out.parent, prefix=f".{out.name}.", suffix=".toml")
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
    except OSError as exc:
        raise InvalidInputError("--out", str(out), f"cannot be written ({exc.strerror})") from None
    try:
        load_catalog(tmp)
        os.replace(tmp, out)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def _print_study(s) -> None:
    print(f"{s.name}: {s.parts} parts; Rayleigh quantile {s.quantile:g} per order, {100 * s.confidence:g} % "
          "intervals")
    print(f"{'order':>5} {'quantile_um':>12} {'interval_um':>21} {'fit p':>6} {'phase p':>7}  signature")
    for o in s.orders:
        print(f"{o.order:>5} {o.quantile_um:>12.5f} {o.interval_um[0]:>10.5f}-{o.interval_um[1]:<10.5f} "
              f"{o.fit_pvalue:>6.3f} {o.phase_pvalue:>7.3f}  {o.signature or ''}")
    if s.odd_lobes:
        print(f"odd lobes: orders {', '.join(map(str, s.odd_lobes[0]))} at {s.odd_lobes[1]:.5f} um")
    if s.chatter_orders:
        print(f"chatter: orders {', '.join(map(str, s.chatter_orders))}")
    if s.misfit_orders:
        print(f"the Rayleigh model is rejected at 5 % on orders {', '.join(map(str, s.misfit_orders))} (about 1 in "
              "10 orders by chance, both tests together): look at those orders' parts before relying on them")
    if s.before_parts:
        print(f"chain step: keeps {s.residual_fraction:.3f} of the incoming waviness (largest ratio after / before "
              f"over the orders, {s.before_parts} parts before)")
