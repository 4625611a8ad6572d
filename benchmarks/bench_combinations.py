"""The combination matrix (issue 42): bearing kind x shaft model x parts x requirements x combination mode x process
route, each cell allocated (and with ``--verify N`` verified by full simulation with N random samples).

Every cell is one configuration built here from the project's own examples: Table 1's preloaded angular-contact
pair (the built-in case) and the 6205-like deep-groove bearing under a radial load (a load zone,
``tests/data/kinds/deep_groove_load_zone.toml``, its coupled line limit at 0.04 um: at 1.5 nm no ring at its floors
meets the 261 Hz mode); the rigid 3-DOF shaft or Table 1's tilting shaft (``tests/data/tilt/table1_tilt.toml``);
the outer race, the races, the whole bearing; the machine's limits, with the rig's bands
(``tests/data/rig/table1_rig.toml``), with velocity limits; worst case or statistical; no process or
``process = "auto"``. A cell ends allocated (IPOPT's status, the cross-check's difference), refused (the one-line
reason: a refusal by the physics, the requirements or the code, to be read), or failed (an internal error: a bug).

Each cell's record is appended to ``--out`` (JSON lines) as it finishes, so a stopped run resumes; cells run in
``--workers`` processes. Prints the matrix's counts and every refusal.

Run: ``python benchmarks/bench_combinations.py --out combos.jsonl [--workers 2] [--verify 1] [--only SUBSTRING]``.
"""

from __future__ import annotations

import argparse
import itertools
import json
import time
import traceback
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
DATA = ROOT / "tests" / "data"

KINDS = {
    "angular pair": "",
    "deep groove, load zone": (DATA / "kinds" / "deep_groove_load_zone.toml").read_text()
    + "line_limit_um = 0.04\n",
}
SHAFTS = {"rigid": "", "tilting": "[shaft]\n" + (DATA / "tilt" / "table1_tilt.toml").read_text().split("[shaft]")[1]}
"""(the tilting shaft's example with its coupled line limit, 30 nm: at 2 nm floors orders 7 and 9 make 15.6 nm on
the conical mode; a kind's own line limit, set after it, wins)"""
PARTS = {"outer": ["outer"], "races": ["outer", "inner"], "whole": ["outer", "inner", "ball"]}
REQUIREMENTS = {"machine": "", "rig": "[test_rig]" + (DATA / "rig" / "table1_rig.toml").read_text().split("[test_rig]")[1],
                "velocity": None}
VELOCITY = {"angular pair": (0.025, 0.003), "deep groove, load zone": (0.3, 0.05)}
MODES = ("worst", "statistical")
ROUTES = ("none", "auto")


def cells(only: str | None = None):
    for kind, shaft, parts, req, mode, route in itertools.product(KINDS, SHAFTS, PARTS, REQUIREMENTS, MODES, ROUTES):
        name = f"{kind} | {shaft} | {parts} | {req} | {mode} | {route}"
        if only and only not in name:
            continue
        yield name, (kind, shaft, parts, req, mode, route)


def config_text(kind, shaft, parts, req, mode) -> str:
    """The cell's configuration: one TOML document with each table once, a key set later winning (the kind's
    over the shaft's example)."""
    tables: dict[str, dict[str, str]] = {}
    current = None
    for chunk in (SHAFTS[shaft], KINDS[kind], REQUIREMENTS[req] or ""):
        for line in chunk.splitlines():
            s = line.strip()
            if not s or s.startswith("#"):
                continue
            if s.startswith("["):
                current = s
                tables.setdefault(current, {})
            else:
                key = s.split("=")[0].strip()
                tables.setdefault(current, {})[key] = s
    limits = tables.setdefault("[limits]", {})
    limits["parts"] = f"parts = {json.dumps(PARTS[parts])}"
    limits["combination"] = f'combination = "{mode}"'
    if req == "velocity":
        r, a = VELOCITY[kind]
        limits["v_r"] = f"radial_velocity_limit_mm_s = {r}"
        limits["v_a"] = f"axial_velocity_limit_mm_s = {a}"
    return "\n".join(f"{t}\n" + "\n".join(body.values()) for t, body in tables.items()) + "\n"


def run_cell(name, key, verify_samples: int) -> dict:
    import warnings

    import allocator
    from allocator.config import load_case
    from surrogate.errors import WavetolError

    kind, shaft, parts, req, mode, route = key
    record = {"cell": name, "kind": kind, "shaft": shaft, "parts": parts, "requirements": req, "mode": mode,
              "route": route}
    t0 = time.perf_counter()
    try:
        system, settings = load_case(config_text(kind, shaft, parts, req, mode))
        with warnings.catch_warnings(record=True) as seen:
            warnings.simplefilter("always")
            a = allocator.allocate(system, settings, process="auto" if route == "auto" else None)
        spec = a.spec
        cc = spec.solver.cross_check or {}
        record.update(outcome="allocated", ipopt=spec.solver.status, iterations=spec.solver.iterations,
                      cross_check=cc.get("max_relative_difference"), within=cc.get("within_tolerance"),
                      warnings=sorted({str(w.message)[:160] for w in seen}))
        if verify_samples:
            from allocator.verification.verify import verify

            v = verify(spec, samples=verify_samples)
            record.update(verified=bool(v.passed))
            if spec.test_rig is not None:
                from allocator.verification.rig import verify_rig

                record.update(rig_verified=bool(verify_rig(spec, samples=verify_samples)["passed"]))
    except WavetolError as exc:
        record.update(outcome="refused", reason=str(exc))
    except Exception as exc:  # noqa: BLE001 - a failed cell is recorded, the matrix goes on
        record.update(outcome="failed", reason=f"{type(exc).__name__}: {exc}",
                      traceback=traceback.format_exc()[-2000:])
    record["seconds"] = time.perf_counter() - t0
    return record


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, required=True, help="JSON lines, appended (a stopped run resumes)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--verify", type=int, default=0, help="random samples of each verification (0: none)")
    ap.add_argument("--only", help="cells whose name holds this")
    args = ap.parse_args()
    done = {}
    if args.out.exists():
        for line in args.out.read_text().splitlines():
            try:
                r = json.loads(line)
                done[r["cell"]] = r
            except (ValueError, KeyError):
                continue  # a torn last line
    todo = [(n, k) for n, k in cells(args.only) if n not in done]
    print(f"{len(done)} cells done, {len(todo)} to run")
    with ProcessPoolExecutor(args.workers) as pool, args.out.open("a") as fh:
        futures = {pool.submit(run_cell, n, k, args.verify): n for n, k in todo}
        for f in as_completed(futures):
            r = f.result()
            done[r["cell"]] = r
            fh.write(json.dumps(r) + "\n")
            fh.flush()
            print(f"{r['outcome']:>9} {r['seconds']:7.1f} s  {r['cell']}", flush=True)
    rows = [done[n] for n, _ in cells(args.only) if n in done]
    counts = {o: sum(r["outcome"] == o for r in rows) for o in ("allocated", "refused", "failed")}
    print(f"\n{len(rows)} cells: " + ", ".join(f"{v} {k}" for k, v in counts.items()))
    ok = [r for r in rows if r["outcome"] == "allocated"]
    print(f"IPOPT Solve_Succeeded in {sum(r['ipopt'] == 'Solve_Succeeded' for r in ok)} of {len(ok)}; cross-check "
          f"within tolerance in {sum(bool(r['within']) for r in ok)}")
    if any("verified" in r for r in ok):
        print(f"verified: {sum(bool(r.get('verified')) for r in ok)} of {len(ok)}")
    reasons: dict[str, list[str]] = {}
    for r in rows:
        if r["outcome"] != "allocated":
            reasons.setdefault(f"{r['outcome']}: {r['reason'][:220]}", []).append(r["cell"])
    for why, names in sorted(reasons.items(), key=lambda x: -len(x[1])):
        print(f"\n{len(names)} x {why}")
        for n in names[:4]:
            print("    ", n)


if __name__ == "__main__":
    main()
