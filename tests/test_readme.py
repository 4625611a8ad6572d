"""The README's console examples are true to the letter: each is run and its printed lines must appear, in order,
in what the command prints (numbers to the printed precision; timings and elided lines ``...`` excepted)."""

import re
import shlex
from pathlib import Path

import pytest

README = Path(__file__).parents[1] / "README.md"
SLOW = ("wavetol campaign",)
"""Examples that take minutes (a 1,700-run campaign): run with ``pytest -m slow``."""
TIMING = re.compile(r"\d+(\.\d+)? ?(ms|s)\b")


def console_examples() -> list[tuple[int, str, list[str]]]:
    """(line number, command, expected lines) of every ```console block of the README."""
    out = []
    lines = README.read_text().splitlines()
    i = 0
    while i < len(lines):
        if lines[i].strip() == "```console":
            j = i + 1
            while lines[j].strip() != "```":
                j += 1
            block = lines[i + 1:j]
            assert block and block[0].startswith("$ "), f"README line {i + 2}: a console block starts with $"
            out.append((i + 2, block[0][2:], block[1:]))
            i = j
        i += 1
    return out


def _norm(line: str) -> str:
    return TIMING.sub("<time>", line.rstrip())


def _half_ulp(token: str) -> float:
    """Half a unit in the last printed digit of a number as printed (``2.8443e-02`` -> 5e-7)."""
    mantissa, _, exponent = token.lower().partition("e")
    decimals = len(mantissa.split(".")[1]) if "." in mantissa else 0
    return 0.5 * 10.0 ** (int(exponent or 0) - decimals)


def same_line(want: str, got: str) -> bool:
    """Equal lines, numbers equal to the precision printed in the README (1 % of a unit for noise)."""
    a, b = want.split(), got.split()
    if len(a) != len(b):
        return False
    for x, y in zip(a, b):
        if x == y:
            continue
        try:
            fx, fy = float(x.rstrip(",;%")), float(y.rstrip(",;%"))
        except ValueError:
            return False
        if not (abs(fx - fy) <= 1.01 * _half_ulp(x.rstrip(",;%"))):
            return False
    return True


EXAMPLES = console_examples()


@pytest.mark.parametrize(
    "lineno, command, expected",
    [pytest.param(*e, marks=[pytest.mark.slow] if e[1].startswith(SLOW) else [], id=f"README:{e[0]}")
     for e in EXAMPLES])
def test_readme_console_example(lineno, command, expected, tmp_path, monkeypatch, capsys):
    from allocator.cli import main

    argv = shlex.split(command)
    assert argv[0] == "wavetol"
    monkeypatch.chdir(tmp_path)
    main(argv[1:])
    captured = capsys.readouterr()
    actual = [_norm(x) for x in (captured.out + captured.err).splitlines()]
    mismatch = match_block(expected, actual)
    if mismatch is not None:
        pytest.fail(f"README line {lineno} `{command}`: {mismatch}")


def match_block(expected: list[str], actual: list[str]) -> str | None:
    """None when ``actual`` shows ``expected``: its lines one after another, a ``...`` line standing for any
    number of lines left out (so a block that does not start or end with ``...`` shows the first or last lines
    printed); else what differs."""
    want = [_norm(w) for w in expected if w.strip()]
    actual = [a for a in actual if a.strip()]  # blank lines separate, they do not count
    starts = [0] if not want or want[0].strip() != "..." else list(range(len(actual) + 1))

    def fits(i: int, at: int) -> bool:
        if i == len(want):
            return at == len(actual)
        if want[i].strip() == "...":
            return any(fits(i + 1, j) for j in range(at, len(actual) + 1))
        return at < len(actual) and same_line(want[i], actual[at]) and fits(i + 1, at + 1)

    for s in starts:
        if fits(0, s):
            return None
    shown = [w for w in want if w.strip() != "..."]
    for w in shown:
        if not any(same_line(w, a) for a in actual):
            return f"the line\n{w}\nis not printed; printed:\n" + "\n".join(actual[:40])
    return ("every line is printed, but not one after another as shown (a line left out needs a `...` in its "
            "place); printed:\n" + "\n".join(actual[:60]))


def test_a_block_shows_lines_one_after_another_or_says_where_some_are_left_out():
    printed = ["a 1", "b 2", "c 3", "d 4"]
    assert match_block(["a 1", "b 2", "c 3", "d 4"], printed) is None
    assert match_block(["a 1", "...", "d 4"], printed) is None
    assert match_block(["...", "c 3", "d 4"], printed) is None
    assert match_block(["a 1", "b 2", "..."], printed) is None
    assert match_block(["a 1", "c 3", "d 4"], printed) is not None  # b left out without ...
    assert match_block(["a 1", "b 2", "c 3"], printed) is not None  # the last line left out without ...
    assert match_block(["b 2", "c 3", "d 4"], printed) is not None  # the first line left out without ...
    assert match_block(["a 1", "...", "c 3", "b 2"], printed) is not None  # out of order


def test_the_comparison_is_to_the_printed_precision():
    assert same_line("  7  2.8443e-02  9.033  no", "  7  2.84434e-02  9.0334  no")
    assert not same_line("  7  2.8443e-02  9.033  no", "  7  2.8446e-02  9.033  no")
    assert not same_line("x 5.2510e-14", "x 5.2512e-14") and not same_line("x 0.0042 um", "x 0.006399 um")
    assert same_line("x <1e-9 um", "x <1e-9 um") and not same_line("x <1e-9 um", "x 1.0000e-09 um")
    assert not same_line("radial PASS", "radial FAIL")


def test_the_readme_shows_the_main_job_and_its_refusals():
    commands = [c for _, c, _ in EXAMPLES]
    assert "wavetol allocate" in commands and "wavetol allocate --radial-limit-um 0.00001" in commands


def _flags_of(command: str) -> set[str]:
    from allocator.cli import build_parser

    flags = build_parser().commands[command].flags
    return {f for a in flags for f in a.option_strings if f.startswith("--")} - {"--help"}


def test_the_readme_flag_table_of_allocate_lists_every_flag():
    text = README.read_text()
    start = text.index("### `wavetol allocate` flags")
    table = text[start:text.index("\n\n", text.index("|---|", start))]
    listed = set(re.findall(r"(--[a-z][a-z-]*)", table))
    missing = _flags_of("allocate") - listed
    assert not missing, f"README's allocate flag table lacks {sorted(missing)}"


def _layout_blocks(package: str) -> dict[str, set[str]]:
    """The README's Layout section for one package: each entry (a module ``name.py`` or a folder ``name/``) with
    the module names its description lists (an entry's description runs to the next entry)."""
    text = README.read_text()
    layout = text[text.index("## Layout"):]
    layout = layout[layout.index("```") + 3:]
    layout = layout[:layout.index("```")]
    lines = layout.splitlines()
    start = next(i for i, ln in enumerate(lines) if ln.startswith(f"{package}/"))
    blocks: dict[str, set[str]] = {}
    current = None
    for ln in lines[start + 1:]:
        if ln and not ln.startswith(" "):
            break  # the next top-level entry
        if re.match(r"^  \S", ln):
            current = ln.split()[0]
            blocks[current] = set()
        if current is not None:
            blocks[current].update(re.findall(r"([A-Za-z_]\w*)\.py\b", ln))
    return blocks


@pytest.mark.parametrize("package", ["surrogate", "allocator"])
def test_the_readme_layout_holds_the_tree(package):
    """Every module is named in the Layout section under its own folder, and the section names no module or
    folder the tree does not hold."""
    root = README.parent / package
    blocks = _layout_blocks(package)
    missing, stale = [], []
    for path in sorted(root.rglob("*.py")):
        rel = path.relative_to(root)
        if path.name in ("__init__.py", "__main__.py") or path.name.startswith("_") or "data" in rel.parts:
            continue
        if len(rel.parts) > 1:  # in a folder: named in that folder's entry
            named = path.stem in blocks.get(f"{rel.parts[0]}/", set())
        else:  # an entry of its own, or named in a module's entry (``model.py ...; train.py ...``)
            named = path.name in blocks or any(path.stem in names for e, names in blocks.items()
                                               if not e.endswith("/"))
        if not named:
            missing.append(str(rel))
    for entry, names in blocks.items():
        folder = root / entry.rstrip("/")
        where = folder if entry.endswith("/") else root
        if entry.endswith("/") and not folder.is_dir() or not entry.endswith("/") and not (root / entry).exists():
            stale.append(entry)
        stale += [f"{entry} {n}.py" for n in names if not (where / f"{n}.py").exists()
                  and not (root / f"{n}.py").exists()]
    assert not missing, f"README's Layout section lacks {missing}"
    assert not stale, f"README's Layout section names what the tree does not hold: {stale}"
