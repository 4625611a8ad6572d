"""Parsing of the list and range flags of the command line (``1-25``, ``7,9,15-17``, ``0.05,0.1``)."""

from __future__ import annotations

import math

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
        try:
            v = float(item)
        except ValueError:
            raise InvalidInputError(flag, text, f"'{item}' is not a number; give a comma-separated list") from None
        if not math.isfinite(v):
            raise InvalidInputError(flag, text, f"'{item}' is not finite")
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
    try:
        return int(s)
    except ValueError:
        raise InvalidInputError(flag, text, f"'{s}' is not an integer; use e.g. 1-25 or 7,9,15-17") from None
