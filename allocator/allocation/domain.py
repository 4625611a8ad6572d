"""What an allocation problem's surrogates must cover, and the system a load-zone surrogate allocates:
refused in one line naming the key before anything is built."""

from __future__ import annotations

from surrogate.errors import InvalidInputError
from surrogate.model import WavinessSurrogate
from surrogate.physics.assembly import Assembly, static_equilibrium
from surrogate.physics.system import System

from ..settings import Settings
from .high_orders import rig_limits


def load_zone_equilibrium(system: System, parts, settings: Settings):
    """The static equilibrium of a bearing with a load zone, for an allocation on its load-zone surrogate: the
    outer race alone (an inner race and the balls turn through the zone; not built), without a test rig's bands
    (their high orders are the preloaded bearing's selection rule)."""
    if tuple(parts) != ("outer",):
        raise InvalidInputError("limits.parts", list(parts), "a bearing with a load zone is allocated for the "
                                "outer race alone (parts = [\"outer\"]) so far: its inner race and balls turn "
                                "through the zone")
    if settings.test_rig is not None and rig_limits(settings):
        raise InvalidInputError("test_rig", "band limits", "are not allocated on a bearing with a load zone so far "
                                "(the rig's high orders follow the selection rule of a bearing whose balls all "
                                "carry load)")
    if settings.limits.combination == "statistical":
        raise InvalidInputError("limits.combination", "statistical", "is not built for a bearing with a load zone: "
                                "each order's lines share its orientation on the seat, which the statistical "
                                "mode's independent phasors do not model; use \"worst\"")
    eq = static_equilibrium(Assembly.build(system))
    if not eq.load_zone:
        raise InvalidInputError("surrogate", "a load-zone surrogate", "models a bearing with a load zone; this one "
                                "loads every ball at rest: use its campaign surrogate")
    return eq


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
