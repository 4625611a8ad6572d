"""Small validation helpers shared by the frozen dataclasses.

Each check raises :class:`~surrogate.errors.InvalidInputError` naming the field the way a user wrote it
(config key with its unit suffix) and the value in those units.
"""

from __future__ import annotations

import math
import numbers

from .errors import InvalidInputError


def real(field: str, value: object) -> float:
    """Return ``value`` as a finite float or raise naming ``field``."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InvalidInputError(field, value, "must be a number")
    value = float(value)
    if not math.isfinite(value):
        raise InvalidInputError(field, value, "must be finite")
    return value


def integer(field: str, value: object) -> int:
    """Return ``value`` as an int or raise naming ``field`` (floats with a fraction are refused)."""
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InvalidInputError(field, value, "must be an integer")
    if isinstance(value, numbers.Integral):
        return int(value)
    if math.isfinite(value) and float(value).is_integer():
        return int(value)
    raise InvalidInputError(field, value, "must be an integer")


def in_range(field: str, value: float, lo: float | None = None, hi: float | None = None,
             lo_open: bool = False, hi_open: bool = False, why: str = "") -> None:
    """Check ``lo <(=) value <(=) hi`` and raise naming the interval otherwise."""
    value = _tidy(value)
    ok = True
    if lo is not None:
        ok &= value > lo if lo_open else value >= lo
    if hi is not None:
        ok &= value < hi if hi_open else value <= hi
    if ok:
        return
    left = "(" if lo_open else "["
    right = ")" if hi_open or hi is None else "]"
    lo_s = "-inf" if lo is None else f"{lo:g}"
    hi_s = "inf" if hi is None else f"{hi:g}"
    allowed = f"must lie in {left}{lo_s}, {hi_s}{right}"
    if why:
        allowed += f" ({why})"
    raise InvalidInputError(field, value, allowed)


def _tidy(value: float) -> float | int:
    """Round away unit-conversion noise (59.99999999999999 deg -> 60.0); integers stay integers."""
    if isinstance(value, numbers.Integral):
        return int(value)
    return float(f"{value:.12g}")
