"""Parsing of the numbers a person types on the command line: single values, lists and ranges (``1-25``,
``7,9,15-17``, ``0.05,0.1``, ``start:stop:count``).

Every number is a plain decimal number (:func:`surrogate._validate.parse_number`): ``0_02`` (Python's float()
reads 2.0), ``0,02`` where one value is expected, ``nan`` and ``inf`` are refused naming the flag, never read as
another number.
"""

from __future__ import annotations

import argparse

from surrogate._validate import INTEGER_RULE, NUMBER_RULE, parse_integer, parse_number
from surrogate.errors import InvalidInputError

MAX_ITEMS = 100_000


def int_list(flag: str, text: str, lo: int | None = None, hi: int | None = None) -> list[int]:
    """Integers from comma-separated items, each a number or an inclusive range ``a-b``; order kept, no repeats."""
    out: list[int] = []
    for item in _items(flag, text):
        if "-" in item:
            a, _, b = item.partition("-")
            first, last = _int(flag, a, text), _int(flag, b, text)
            if last < first:
                raise InvalidInputError(flag, text, f"range {item} runs backwards; write it as {last}-{first}")
            if last - first >= MAX_ITEMS:
                raise InvalidInputError(flag, text, f"at most {MAX_ITEMS} values")
            out.extend(range(first, last + 1))
        else:
            out.append(_int(flag, item, text))
    for v in out:
        if (lo is not None and v < lo) or (hi is not None and v > hi):
            raise InvalidInputError(flag, text, f"every value must lie in [{lo}, {hi}] (got {v})")
    seen = set()
    return [v for v in out if not (v in seen or seen.add(v))]


def float_list(flag: str, text: str, lo: float | None = None, lo_open: bool = False) -> list[float]:
    """Finite floats from a comma-separated list, each above ``lo`` (strictly when ``lo_open``)."""
    out = []
    for item in _items(flag, text):
        v = parse_number(item)
        if v is None:
            raise InvalidInputError(flag, text, f"'{item}' is not {NUMBER_RULE}; a list is comma-separated")
        if lo is not None and (v <= lo if lo_open else v < lo):
            raise InvalidInputError(flag, text, f"every value must be {'>' if lo_open else '>='} {lo:g} (got {v:g})")
        out.append(v)
    return out


def _items(flag: str, text: str) -> list[str]:
    items = [s.strip() for s in str(text).split(",")]
    if not items or any(not s for s in items):
        raise InvalidInputError(flag, text, "must be a comma-separated list with no empty items")
    return items


def _int(flag: str, s: str, text: str) -> int:
    v = parse_integer(s)
    if v is None:
        raise InvalidInputError(flag, text, f"'{s.strip()}' is not {INTEGER_RULE}; use e.g. 1-25 or 7,9,15-17")
    return v


def number(flag: str, text: str, lo: float | None = None, lo_open: bool = False) -> float:
    """One number (not a list: ``571,5`` is refused, not read as 571)."""
    if "," in str(text):
        raise InvalidInputError(flag, text, f"must be one number, {NUMBER_RULE}")
    return float_list(flag, text, lo=lo, lo_open=lo_open)[0]


def strict_float(text: str) -> float:
    """argparse ``type`` of a number flag: :data:`NUMBER_RULE`, or a one-line usage error."""
    v = parse_number(text)
    if v is None:
        raise argparse.ArgumentTypeError(f"{text!r} is not {NUMBER_RULE}")
    return v


def strict_int(text: str) -> int:
    """argparse ``type`` of an integer flag: :data:`INTEGER_RULE`, or a one-line usage error."""
    v = parse_integer(text)
    if v is None:
        raise argparse.ArgumentTypeError(f"{text!r} is not {INTEGER_RULE}")
    return v


def grid(flag: str, text: str, spacing: str, lo: float = 0.0) -> list[float]:
    """Values from ``start:stop:count[:lin|log]`` or a comma list; every value must exceed ``lo``.

    ``spacing`` is the default when the fourth field is absent ("log": geometric, "lin": even).
    """
    text = str(text)
    if ":" not in text:
        return float_list(flag, text, lo=lo, lo_open=True)
    parts = [p.strip() for p in text.split(":")]
    if len(parts) not in (3, 4):
        raise InvalidInputError(flag, text, "must be start:stop:count[:lin|log] or a comma-separated list")
    if len(parts) == 4:
        spacing = parts[3]
        if spacing not in ("lin", "log"):
            raise InvalidInputError(flag, text, f"spacing '{spacing}' must be lin or log")
    start, stop = (number(flag, p, lo=lo, lo_open=True) for p in parts[:2])
    count = parse_integer(parts[2])
    if count is None:
        raise InvalidInputError(flag, text, f"count '{parts[2]}' must be an integer >= 1")
    if count < 1 or count > MAX_ITEMS:
        raise InvalidInputError(flag, text, f"count must lie in [1, {MAX_ITEMS}]")
    if count == 1:
        if start != stop:
            raise InvalidInputError(flag, text, "a count of 1 needs start == stop")
        return [start]
    if stop <= start:
        raise InvalidInputError(flag, text, "stop must exceed start")
    if spacing == "log":
        vals = [start * (stop / start) ** (i / (count - 1)) for i in range(count)]
    else:
        vals = [start + (stop - start) * i / (count - 1) for i in range(count)]
    return [float(f"{v:.12g}") for v in vals]
