"""The names of lines in constraints' names: the selection rule's inner-race and ball lines, and an inner race's
own lines under a load zone."""

from __future__ import annotations

import math


def line_name(part: str, harmonic: int, sideband: int) -> str:
    """``inner:1Zfi+fs``, ``inner:2Zfi``, ``ball:2fb+fc``, ``ball:4fb``: a line in a constraint's name."""
    sign = {1: "+", -1: "-", 0: ""}[int(math.copysign(1, sideband)) if sideband else 0]
    if part == "inner":
        base = "" if harmonic == 0 else f"{harmonic}Zfi"
        side = f"{sign}fs" if sideband else ""
        return f"inner:{base}{side}".replace(":+", ":")
    side = f"{sign}fc" if sideband else ""
    return f"ball:{harmonic}fb{side}"


def line_resolved_name(part: str, order: int, hz_per_rpm: float, bpfo_per_rpm: float) -> str:
    """``inner:|1Zfc-9fs|``: an inner race's line-resolved line |p Z f_c - k f_s| (a load zone) in a constraint's
    name."""
    shaft = 1.0 / 60.0
    p = min(((order * shaft + s * hz_per_rpm) / bpfo_per_rpm for s in (1.0, -1.0)), key=lambda x: abs(x - round(x)))
    return f"{part}:|{int(round(p))}Zfc-{int(order)}fs|"
