"""What an allocation problem's surrogates must cover, and the system a load-zone surrogate allocates:
refused in one line naming the key before anything is built."""

from __future__ import annotations

import math

from surrogate.errors import InvalidInputError
from surrogate.model import WavinessSurrogate
from surrogate.physics.assembly import Assembly, require_every_ball_loaded, static_equilibrium
from surrogate.physics.system import System

from ..settings import Settings
from .high_orders import rig_limits


def equilibrium_for(system: System, parts, settings: Settings, outer):
    """(static equilibrium, line-resolved, load zone) of an allocation on the outer surrogate ``outer``: a
    line-resolved one (:func:`line_resolved_equilibrium`), or a campaign's for a bearing whose balls all carry
    load and whose shaft does not tilt (a 3-DOF surrogate does not see the conical modes a wave on one bearing
    drives)."""
    if getattr(outer, "line_resolved_", False):
        return line_resolved_equilibrium(system, parts, settings, outer), True, bool(outer.load_zone_)
    if settings.shaft is not None:
        raise InvalidInputError("surrogate", "a 3-DOF surrogate", "does not see a shaft that tilts: a wave on one "
                                "bearing drives its conical modes (13-15 x the 3-DOF line at the bearings near "
                                "them on Table 1's shaft); give no surrogate, and the 5-DOF one is built")
    return require_every_ball_loaded(system, "an allocation"), False, False


def line_resolved_equilibrium(system: System, parts, settings: Settings, surrogate):
    """The static equilibrium of a bearing allocated on a line-resolved surrogate (a load zone's, or a tilting
    shaft's): the races under a load zone (the balls' waves meet the zone once per cage turn; not built), without
    a test rig's bands there (under a load zone a high order drives every line), the outer race alone on a tilting
    shaft (its rig's high orders through the 5-DOF response); the statistical mode from the lines' two halves; a
    tilting shaft's surrogate for the settings' own ``[shaft]``, a load zone's for a bearing with one."""
    what = "a bearing with a load zone" if surrogate.load_zone_ else "a shaft that tilts"
    allowed = ("outer", "inner") if surrogate.load_zone_ else ("outer",)
    if not set(parts) <= set(allowed):
        raise InvalidInputError("limits.parts", list(parts), f"{what} is allocated for the "
                                + ("races (parts = [\"outer\", \"inner\"])" if surrogate.load_zone_
                                   else "outer race alone (parts = [\"outer\"])") + " so far")
    if surrogate.load_zone_ and settings.test_rig is not None and rig_limits(settings):
        raise InvalidInputError("test_rig", "band limits", f"are not allocated for {what} so far (under a load "
                                "zone a high order drives every line, and the high orders' rows in the machine "
                                "take each alone on its own line)")
    if settings.limits.combination == "statistical" and not surrogate.halves_:
        raise InvalidInputError("surrogate", "a line-resolved surrogate without its lines' halves",
                                f"cannot take the statistical mode for {what} (built before it held them): remove it "
                                "from the cache ($WAVETOL_CACHE/surrogates) and allocate again")
    eq = static_equilibrium(Assembly.build(system))
    if surrogate.load_zone_ and not eq.load_zone:
        raise InvalidInputError("surrogate", "a load-zone surrogate", "models a bearing with a load zone; this one "
                                "loads every ball at rest: use its campaign surrogate")
    if not surrogate.load_zone_ and not _same_shaft(surrogate.shaft_, settings.shaft):
        raise InvalidInputError("shaft", None if settings.shaft is None else settings.shaft.as_document(),
                                "is not the shaft the tilting-shaft surrogate was built for "
                                f"({surrogate.shaft_.as_document()})")
    return eq


def _same_shaft(a, b) -> bool:
    """Two ``[shaft]`` tables alike (to round-off: a file's millimetres back and forth)."""
    if a is None or b is None:
        return a is b
    da, db = a.as_document(), b.as_document()
    return all(math.isclose(da[k], db[k], rel_tol=1e-12, abs_tol=1e-15) for k in da)


def check_covers(surrogate: WavinessSurrogate, limits, ball_count: int, name: str = "surrogate") -> None:
    """Refuse limits whose orders or speed range the surrogate ``name`` was not trained on, naming the key."""
    orders = limits.order_list(ball_count)
    trained = set(int(k) for k in surrogate.orders_)
    missing = [k for k in orders if k not in trained]
    if missing:
        raise InvalidInputError("limits.orders" if limits.orders else "limits.order_max",
                                list(limits.orders) if limits.orders else limits.top_order(ball_count),
                                f"orders {missing[0]}..{missing[-1]} are not in the {name} "
                                f"(trained {min(trained)}-{max(trained)})")
    lo, hi = limits.speed_range_rpm
    s_lo, s_hi = float(surrogate.speeds_rpm_[0]), float(surrogate.speeds_rpm_[-1])
    if lo < s_lo * (1 - 1e-12) or hi > s_hi * (1 + 1e-12):
        raise InvalidInputError("limits.speed_range_rpm", [lo, hi],
                                f"must lie inside the {name}'s trained speeds {s_lo:g}-{s_hi:g} rpm")
