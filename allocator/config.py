"""The full configuration file: the bearing system (``surrogate.physics.config``) and the allocation sections."""

from __future__ import annotations

from pathlib import Path

import tomli_w

from surrogate.physics.config import default_document, read_document, system_from_document
from surrogate.physics.system import System

from .settings import SECTIONS, Settings, settings_from_document


def load_case(path_or_text: str | Path | None = None) -> tuple[System, Settings]:
    """System and allocation settings of a TOML configuration, a file path or the TOML text itself (built-in
    defaults when None)."""
    if path_or_text is None:
        return System(), Settings()
    doc = read_document(path_or_text)
    return system_from_document(doc, extra_sections=SECTIONS), settings_from_document(doc)


def load_settings(path_or_text: str | Path | None = None) -> Settings:
    """The allocation settings (``[limits]``, ``[coupling]``, ``[cost]``, ``[process]``) of a TOML configuration,
    a file path or the TOML text; the bearing sections are checked too. Defaults when None."""
    return load_case(path_or_text)[1]


def full_default_toml() -> str:
    """Every section of the built-in configuration as TOML."""
    doc = default_document()
    doc.update(Settings().as_document())
    head = ("# wavetol configuration: the seed paper's Table 1 bearing (steel assumed) and the allocation defaults.\n"
            "# Units are in the key names; omit any key to keep its default.\n\n")
    return head + tomli_w.dumps(doc)
