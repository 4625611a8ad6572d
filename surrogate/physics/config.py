"""TOML configuration of a bearing system: ``[bearing]``, ``[material]`` and ``[operation]``.

Keys carry their unit (``ball_diameter_mm``); any key may be omitted and then takes the seed paper's Table 1
value. Unknown sections or keys, wrong types and non-physical values raise
:class:`~surrogate.errors.InvalidInputError` naming the key, its value and what is allowed.
Later stages (the allocator) add their own sections through ``extra_sections``.
"""

from __future__ import annotations

import hashlib
import json
import tomllib
from pathlib import Path
from typing import Any, Iterable

import tomli_w

from ..errors import InvalidInputError
from .system import Bearing, Material, Operation, System

_SECTIONS = {"bearing": Bearing, "material": Material, "operation": Operation}
_SPECIAL = {"bearing": {"ball_count": "ball_count"}, "operation": {"wavy_bearings": "wavy_bearings"}}


def _keymap(section: str) -> dict[str, tuple[str, float]]:
    """config key -> (dataclass field, SI per key unit)."""
    cls = _SECTIONS[section]
    out = {key: (name, scale) for name, (key, scale) in cls.KEYS.items()}
    for key, name in _SPECIAL.get(section, {}).items():
        out[key] = (name, 1.0)
    return out


def default_document() -> dict[str, dict[str, Any]]:
    """The built-in (Table 1) configuration as a TOML-ready dict with unit-suffixed keys."""
    return system_to_document(System())


def system_to_document(system: System) -> dict[str, dict[str, Any]]:
    """A :class:`System` as the nested dict of its TOML file."""
    doc: dict[str, dict[str, Any]] = {}
    for section in _SECTIONS:
        obj = getattr(system, section)
        body: dict[str, Any] = {}
        for key, (name, scale) in _keymap(section).items():
            value = getattr(obj, name)
            if name == "wavy_bearings":
                body[key] = list(value)
            elif name == "ball_count":
                body[key] = int(value)
            else:
                body[key] = float(f"{value / scale:.12g}")
        doc[section] = body
    # a stable, readable key order: the one of the issue contract
    order = {"bearing": ["ball_count", "ball_diameter_mm", "pitch_diameter_mm", "inner_groove_radius_mm",
                         "outer_groove_radius_mm", "contact_angle_deg", "bore_diameter_mm",
                         "inner_ring_diameter_mm", "outer_ring_diameter_mm"],
             "material": ["young_modulus_gpa", "poisson_ratio"],
             "operation": ["speed_rpm", "preload_per_ball_n", "shaft_mass_kg", "radial_load_n", "axial_load_n",
                           "damping_ratio", "wavy_bearings"]}
    return {s: {k: doc[s][k] for k in order[s]} for s in order}


def default_toml() -> str:
    """The built-in configuration as TOML text, with a header comment."""
    head = ("# wavetol configuration: the seed paper's Table 1 bearing (steel assumed).\n"
            "# Units are in the key names; omit any key to keep this default.\n\n")
    return head + tomli_w.dumps(default_document())


def system_from_document(doc: dict[str, Any], extra_sections: Iterable[str] = ()) -> System:
    """Build a :class:`System` from a parsed TOML document.

    Parameters
    ----------
    doc : dict
        Parsed TOML.
    extra_sections : iterable of str
        Further top-level sections that another stage reads; they are passed over here.
    """
    allowed = set(_SECTIONS) | set(extra_sections)
    for section, body in doc.items():
        if section not in allowed:
            raise InvalidInputError(f"[{section}]", InvalidInputError.NO_VALUE,
                                    f"unknown section; allowed: {', '.join(sorted(allowed))}")
        if section in _SECTIONS and not isinstance(body, dict):
            raise InvalidInputError(section, body, "must be a table ([" + section + "])")
    parts = {}
    for section, cls in _SECTIONS.items():
        body = doc.get(section, {})
        keys = _keymap(section)
        kwargs = {}
        for key, value in body.items():
            if key not in keys:
                raise InvalidInputError(f"{section}.{key}", value,
                                        f"unknown key; allowed: {', '.join(keys)}")
            name, scale = keys[key]
            if name in ("ball_count", "wavy_bearings"):
                kwargs[name] = value
            elif isinstance(value, bool) or not isinstance(value, (int, float)):
                raise InvalidInputError(f"{section}.{key}", value, "must be a number")
            else:
                kwargs[name] = value * scale
        parts[section] = cls(**kwargs)
    return System(**parts)


def read_document(path: str | Path, field: str = "--config") -> dict[str, Any]:
    """Parse a TOML file, turning I/O and syntax problems into one-line input errors."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise InvalidInputError(field, str(path), "file not found") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise InvalidInputError(field, str(path), f"cannot be read ({exc})") from None
    try:
        return tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise InvalidInputError(field, str(path), f"is not valid TOML ({exc})") from None


def load_system(path: str | Path | None = None, extra_sections: Iterable[str] = ()) -> System:
    """The system of a TOML file, or the built-in Table 1 system when ``path`` is None."""
    if path is None:
        return System()
    return system_from_document(read_document(path), extra_sections)


def system_hash(system: System) -> str:
    """SHA-256 of the canonical JSON of a system's configuration (identifies a bearing for caches)."""
    canon = json.dumps(system_to_document(system), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(canon.encode()).hexdigest()
