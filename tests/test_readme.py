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


ROUND_OFF = 1e-9
"""Printed values below this are round-off (an RMS of 1e-13 um is zero) and compare as equal to each other."""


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
        if not (abs(fx - fy) <= 1.01 * _half_ulp(x.rstrip(",;%")) or max(abs(fx), abs(fy)) < ROUND_OFF):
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
    at = 0
    for want in expected:
        if want.strip() in ("...", ""):
            continue
        want = _norm(want)
        found = next((i for i in range(at, len(actual)) if same_line(want, actual[i])), None)
        if found is not None:
            at = found + 1
        else:
            near = "\n".join(actual[max(0, at - 2):at + 6])
            pytest.fail(f"README line {lineno} `{command}`: the line\n{want}\nis not printed (in order); "
                        f"printed near there:\n{near}")


def test_the_comparison_is_to_the_printed_precision():
    assert same_line("  7  2.8443e-02  9.033  no", "  7  2.84434e-02  9.0334  no")
    assert not same_line("  7  2.8443e-02  9.033  no", "  7  2.8446e-02  9.033  no")
    assert same_line("x 5.2510e-14", "x 5.2511e-14") and not same_line("x 0.0042 um", "x 0.006399 um")
    assert not same_line("radial PASS", "radial FAIL")


def test_the_readme_shows_the_main_job_and_its_refusals():
    commands = [c for _, c, _ in EXAMPLES]
    assert "wavetol allocate" in commands and "wavetol allocate --radial-limit-um 0.00001" in commands
