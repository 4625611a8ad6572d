"""Names of a package imported on first use (PEP 562), so that importing the package stays light."""

from __future__ import annotations

from importlib import import_module


def lazy_names(package: str, namespace: dict, where: dict[str, str]):
    """(__getattr__, __dir__) for ``package`` whose public ``where`` maps a name to its relative module."""
    public = sorted(where) + ["__version__"]

    def __getattr__(name: str):
        if name in where:
            value = getattr(import_module(where[name], package), name)
            namespace[name] = value
            return value
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def __dir__():
        return public

    return __getattr__, __dir__
