"""The house's structure, counted from the code's own imports and definitions (no code is run).

Prints, for ``allocator/`` (and ``surrogate/`` beside it):
- import cycles between modules (every import counted, function-local ones too: a lazy import hides a cycle, it
  does not remove it), and between folders (a folder's modules taken as one);
- imports that run back up (from a module to one on a higher floor; floors from the import graph without its
  cycles, so there are none without a cycle);
- lines that branch on the number of parts or on the outer race being special (``len(... parts)``,
  ``more_parts``, int-or-tuple keys, result shapes told apart by their keys), outside the version-1 spec reader;
- lines that branch on a variant of the machine (issue 42: the shaft model, the load state, the combination mode,
  the test rig, the balls as a part, several wavy rings) outside that variant's own modules, per variant;
- modules over 650 lines and functions over 80 lines.

Run: ``python benchmarks/bench_house.py [--list]`` (``--list`` prints every finding, not only the counts).
"""

from __future__ import annotations

import argparse
import ast
import re
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent  # (--root: another checkout, e.g. the code before a redesign)
MAX_MODULE_LINES = 650
MAX_FUNCTION_LINES = 80
PART_COUNT_BRANCHES = [
    r"len\([^()]*\.parts\)\s*(==|>|<|!=|>=|<=)",
    r"len\([^()]*\[[\"']parts[\"']\]\)",
    r"\bmore_parts\b",
    r"isinstance\([^,()]*key[^,()]*,\s*\(?\s*int",
    r"[\"'](parts|all_at_once)[\"']\s+in\s+(result|res|doc|report)\b",
    r"\bwhole\s*=\s*(len|bool)\(",
    r"parts\s*==\s*\(\s*[\"']outer[\"']\s*,?\s*\)",
]
"""What a line that branches on the number of parts (or on the outer race being special) looks like."""
V1_READER = ("allocator/spec.py", "_part_tables")

VARIANTS = {
    "shaft model": ([r"\bshaft\s+is\s+(not\s+)?None", r"\btilting_shaft\b", r"\.shaft_\b"],
                    ["surrogate/tilt_surrogate.py", "surrogate/physics/tilt.py", "surrogate/physics/tilt_dynamics.py"]),
    "load state": ([r"\bload_zone_?\b", r"\bhas_load_zone\b"],
                   ["surrogate/load_zone.py", "surrogate/physics/hill.py", "surrogate/physics/hill_products.py",
                    "allocator/allocation/zone_products.py"]),
    "combination mode": ([r"\bstatistical\b"], ["allocator/allocation/statistical.py"]),
    "test rig": ([r"\btest_rig\b", r"\brig\s+is\s+(not\s+)?None", r"\bself\.rig\b"],
                 ["surrogate/physics/rig.py", "allocator/allocation/high_orders.py", "allocator/verification/rig.py"]),
    "balls as a part": ([r"[=!]=\s*[\"']ball[\"']", r"[\"']ball[\"']\s*[=!]="],
                        ["surrogate/physics/waviness.py"]),
    "wavy rings": ([r"\bwavy_bearings\b", r"\bwavy_mask\b"], ["surrogate/physics/rings.py"]),
}
"""Variant -> (what a line that names the variant looks like, the variant's own modules)."""
BRANCH = re.compile(r"\b(if|elif|else|while|and|or|not|is)\b|[=!]=|\bgetattr\(")
"""A line that names a variant branches on it when it also holds a condition."""


def modules(package: str) -> dict[str, Path]:
    out = {}
    for path in sorted((ROOT / package).rglob("*.py")):
        rel = path.relative_to(ROOT).with_suffix("")
        parts = list(rel.parts)
        if parts[-1] == "__init__":
            parts = parts[:-1]
        out[".".join(parts)] = path
    return out


def imports(name: str, path: Path, known: set[str]) -> set[str]:
    """The project modules ``name`` imports anywhere in its file (function-local imports too)."""
    tree = ast.parse(path.read_text())
    package = name.split(".") if path.name == "__init__.py" else name.split(".")[:-1]
    out = set()
    for node in ast.walk(tree):
        targets = []
        if isinstance(node, ast.Import):
            targets = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                base = ".".join(package[:len(package) - node.level + 1] + ([base] if base else []))
            # a submodule named in the import is what is imported (its package is merely initialised)
            targets = [f"{base}.{a.name}" if f"{base}.{a.name}" in known else base for a in node.names]
        for t in targets:
            while t and t not in known:
                t = t.rpartition(".")[0]
            if t and t != name:
                out.add(t)
    return out


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one node (Tarjan)."""
    index, low, stack, on, out, counter = {}, {}, [], set(), [], [0]

    def visit(v):
        index[v] = low[v] = counter[0]
        counter[0] += 1
        stack.append(v)
        on.add(v)
        for w in graph.get(v, ()):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            comp = []
            while True:
                w = stack.pop()
                on.discard(w)
                comp.append(w)
                if w == v:
                    break
            if len(comp) > 1:
                out.append(sorted(comp))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def back_up(graph: dict[str, set[str]], comps: list[list[str]]) -> list[tuple[str, str]]:
    """Imports that run from a lower floor to a higher one: with floors from the graph with its cycles' edges
    taken out, exactly the edges inside a cycle that point up."""
    member = {v: i for i, c in enumerate(comps) for v in c}
    floor: dict[str, int] = {}

    def height(v, seen=()):
        if v in floor:
            return floor[v]
        below = [w for w in graph.get(v, ()) if w not in seen and not (v in member and member.get(w) == member[v])]
        floor[v] = 1 + max((height(w, seen + (v,)) for w in below), default=0)
        return floor[v]

    for v in graph:
        height(v)
    return sorted((v, w) for v in graph for w in graph[v] if floor.get(w, 0) > floor[v])


def folder_of(name: str, package: str) -> str:
    parts = name.split(".")
    return ".".join(parts[:2]) if len(parts) > 2 else name


def part_count_lines() -> list[str]:
    out = []
    for path in sorted((ROOT / "allocator").rglob("*.py")):
        rel = str(path.relative_to(ROOT))
        tree = ast.parse(path.read_text())
        reader = set()
        if rel == V1_READER[0]:
            for node in ast.walk(tree):
                if isinstance(node, ast.FunctionDef) and node.name == V1_READER[1]:
                    reader = set(range(node.lineno, node.end_lineno + 1))
        for n, line in enumerate(path.read_text().splitlines(), 1):
            code = line.split("#")[0]
            if n in reader or code.strip().startswith(('"', "'")):
                continue
            if any(re.search(p, code) for p in PART_COUNT_BRANCHES):
                out.append(f"{rel}:{n}: {line.strip()}")
    return out


def variant_lines() -> dict[str, list[str]]:
    """Variant -> the code lines outside its own modules that match its patterns (docstrings and comments left
    out)."""
    out: dict[str, list[str]] = {v: [] for v in VARIANTS}
    for package in ("allocator", "surrogate"):
        for path in sorted((ROOT / package).rglob("*.py")):
            rel = str(path.relative_to(ROOT))
            text = path.read_text()
            strings = set()
            for node in ast.walk(ast.parse(text)):
                if isinstance(node, ast.Expr) and isinstance(node.value, ast.Constant) and \
                        isinstance(node.value.value, str):
                    strings.update(range(node.lineno, node.end_lineno + 1))
            for n, line in enumerate(text.splitlines(), 1):
                code = line.split("#")[0]
                if n in strings or not code.strip():
                    continue
                for variant, (patterns, own) in VARIANTS.items():
                    if rel not in own and BRANCH.search(code) and any(re.search(p, code) for p in patterns):
                        out[variant].append(f"{rel}:{n}: {line.strip()}")
    return out


def long_definitions() -> tuple[list[str], list[str]]:
    big_modules, big_functions = [], []
    for package in ("allocator", "surrogate"):
        for path in sorted((ROOT / package).rglob("*.py")):
            rel = str(path.relative_to(ROOT))
            text = path.read_text()
            n = len(text.splitlines())
            if n > MAX_MODULE_LINES:
                big_modules.append(f"{rel}: {n} lines")
            for node in ast.walk(ast.parse(text)):
                if isinstance(node, (ast.FunctionDef, ast.AsyncFunctionDef)):
                    length = node.end_lineno - node.lineno + 1
                    if length > MAX_FUNCTION_LINES:
                        big_functions.append(f"{rel}:{node.lineno} {node.name}: {length} lines")
    return big_modules, big_functions


def main() -> None:
    global ROOT
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--list", action="store_true", help="print every finding")
    ap.add_argument("--root", type=Path, default=ROOT, help="the checkout to measure (default: this one)")
    args = ap.parse_args()
    ROOT = args.root.resolve()
    rows = []
    for package in ("allocator", "surrogate"):
        mods = modules(package)
        graph = {m: imports(m, p, set(mods)) for m, p in mods.items()}
        graph = {m: {w for w in ws if w != package} for m, ws in graph.items() if m != package}
        comps = cycles(graph)
        ups = back_up(graph, comps)
        folders: dict[str, set[str]] = {}
        for v, ws in graph.items():
            fv = folder_of(v, package)
            folders.setdefault(fv, set()).update(folder_of(w, package) for w in ws if folder_of(w, package) != fv)
        fcomps = cycles(folders)
        rows.append((package, len(mods), sum(len(w) for w in graph.values()), comps, ups, fcomps))
    print(f"{'package':>10} {'modules':>7} {'imports':>7} {'cycles':>6} {'back up':>7} {'folder cycles':>13}")
    for package, n, e, comps, ups, fcomps in rows:
        print(f"{package:>10} {n:>7} {e:>7} {len(comps):>6} {len(ups):>7} {len(fcomps):>13}")
        if args.list:
            for c in comps:
                print("    cycle:", " <-> ".join(c))
            for v, w in ups:
                print(f"    back up: {v} -> {w}")
            for c in fcomps:
                print("    folder cycle:", " <-> ".join(c))
    branches = part_count_lines()
    big_modules, big_functions = long_definitions()
    print(f"lines branching on the number of parts (outside the version-1 reader): {len(branches)}")
    print(f"modules over {MAX_MODULE_LINES} lines: {len(big_modules)}; functions over {MAX_FUNCTION_LINES} "
          f"lines: {len(big_functions)}")
    variants = variant_lines()
    print("lines branching on a variant outside its own modules: "
          + ", ".join(f"{v} {len(lines)} ({len({ln.split(':')[0] for ln in lines})} files)"
                      for v, lines in variants.items()))
    if args.list:
        for line in branches + big_modules + big_functions + [ln for lines in variants.values() for ln in lines]:
            print("   ", line)


if __name__ == "__main__":
    main()
