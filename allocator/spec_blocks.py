"""The spec's optional blocks, checked when a spec is read: ``process`` (a process-aware allocation) and
``test_rig`` (docs/model.md section 11.1): the rig, its three
bands (``name``, ``range_hz``, ``limit_um_s``, ``limit_db``, ``predicted_um_s``, ``predicted_db``,
``uniform_um_s``, ``uniform_db``, ``lines``; levels in dB re 1 um/s^2) and the high orders allocated for them
(``high_orders``: ``order``, ``part`` (absent: the outer race), ``max_amplitude_um``, ``binding``, ``line`` (the
outer race's), ``rig_line_hz``)."""

from __future__ import annotations

import copy
import math

from surrogate.errors import InvalidInputError
from surrogate.physics.waviness import MAX_AMPLITUDE_UM

PROCESS_KEYS = ("route", "steps", "route_cost", "capability_factor", "spec_yield", "cost_per_good_part",
                "governing_order", "floors_um", "uniform", "routes")


def process_block(block):
    """The optional ``process`` block: absent (None) or an object with every key of :data:`PROCESS_KEYS`."""
    if block is None:
        return None
    if not isinstance(block, dict):
        raise InvalidInputError("process", type(block).__name__, "must be a JSON object")
    missing = [k for k in PROCESS_KEYS if k not in block]
    if missing:
        raise InvalidInputError("process", ", ".join(missing), "keys missing from the process block")
    return block


def rig_block(block, settings):
    """The spec's ``test_rig`` record, checked: present exactly when the settings' rig has band limits, its
    bands the three of ISO 15242 with finite predictions, its high orders rising with amplitudes in
    (0, MAX_AMPLITUDE_UM]."""
    from surrogate.physics.rig import BANDS_HZ

    limited = settings.test_rig is not None and bool(settings.test_rig.requirements())
    if block is None:
        if limited:
            raise InvalidInputError("test_rig", None, "must record the rig's bands: the limits set band limits")
        return None
    if not isinstance(block, dict):
        raise InvalidInputError("test_rig", type(block).__name__, "must be a JSON object")
    if not limited:
        raise InvalidInputError("test_rig", "a record", "is only written when the limits set the rig's band limits")
    bands = need(block, "bands", "test_rig")
    names = [b.get("name") if isinstance(b, dict) else None for b in bands] if isinstance(bands, list) else None
    if names != [n for n, _, _ in BANDS_HZ]:
        raise InvalidInputError("test_rig.bands", names, f"must be the bands {', '.join(n for n, _, _ in BANDS_HZ)}")
    for b in bands:
        value = b.get("predicted_um_s")
        if not isinstance(value, (int, float)) or isinstance(value, bool) or not 0 <= value < math.inf:
            raise InvalidInputError(f"test_rig.bands[{b['name']}].predicted_um_s", value, "must be a finite "
                                    "velocity >= 0 [um/s]")
    high = need(block, "high_orders", "test_rig")
    if not isinstance(high, list):
        raise InvalidInputError("test_rig.high_orders", type(high).__name__, "must be a JSON list")
    orders: dict[str, list[int]] = {}
    for i, o in enumerate(high):
        k, amp = (o.get("order"), o.get("max_amplitude_um")) if isinstance(o, dict) else (None, None)
        part = o.get("part", "outer") if isinstance(o, dict) else None
        if part not in ("outer", "inner", "ball"):
            raise InvalidInputError(f"test_rig.high_orders[{i}].part", part, "must be outer, inner or ball")
        seen = orders.setdefault(part, [])
        if type(k) is not int or (seen and k <= seen[-1]):
            raise InvalidInputError(f"test_rig.high_orders[{i}].order", k, "must be an integer order, rising (each "
                                    "part's)")
        if not isinstance(amp, (int, float)) or isinstance(amp, bool) or not 0 < amp <= MAX_AMPLITUDE_UM:
            raise InvalidInputError(f"test_rig.high_orders[order {k}].max_amplitude_um", amp,
                                    f"must be a finite amplitude in (0, {MAX_AMPLITUDE_UM:g}] [um]")
        seen.append(k)
    return copy.deepcopy(block)


def need(doc: dict, key: str, where: str):
    """``doc[key]``, or one line naming the missing key (``where`` the object it belongs to, "" at the top)."""
    if not isinstance(doc, dict):
        raise InvalidInputError(where, type(doc).__name__, "must be a JSON object")
    if key not in doc:
        raise InvalidInputError(f"{where}.{key}" if where else key, InvalidInputError.NO_VALUE,
                                "is missing from the spec")
    return doc[key]
