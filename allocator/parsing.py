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
    start, stop = (float_list(flag, p, lo=lo, lo_open=True)[0] for p in parts[:2])
    try:
        count = int(parts[2])
    except ValueError:
        raise InvalidInputError(flag, text, f"count '{parts[2]}' must be an integer >= 1") from None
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
