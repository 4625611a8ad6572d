"""cvxpy, imported without ``scipy.stats`` (most of a cold main job's cross-check start-up).

``import cvxpy`` takes about 1.5 s on the development machine, of which about 0.9 s is ``scipy.stats``: cvxpy
imports it for one function, ``scipy.stats.entropy``, which only the ``quantum_rel_entr`` atom evaluates (the
allocation never uses that atom). :func:`load_cvxpy` imports cvxpy with a stand-in for ``scipy.stats`` whose
``entropy`` imports the real module the first time it is called; any other name asked of the stand-in while
cvxpy imports loads the real module at once. The stand-in is gone from ``sys.modules`` when the import ends, so
everything else that imports ``scipy.stats`` gets the real one. Where ``scipy.stats`` is already imported, or a
later cvxpy stops needing it, this is a plain ``import cvxpy``.
"""

from __future__ import annotations

import importlib
import sys
import types

DEFERRED = "scipy.stats"
DEFERRED_NAMES = ("entropy",)
"""The names cvxpy takes from ``scipy.stats`` at import; any other loads the real module."""


class _Deferred(types.ModuleType):
    """Stands in for ``scipy.stats`` while cvxpy imports."""

    def __getattr__(self, name):
        if name in DEFERRED_NAMES:
            return _forward(name)
        if name.startswith("__"):
            raise AttributeError(name)
        return getattr(_real(), name)


def _real():
    if isinstance(sys.modules.get(DEFERRED), _Deferred):
        _remove_stand_in()
    return importlib.import_module(DEFERRED)


def _forward(name):
    def forwarded(*args, **kwargs):
        return getattr(_real(), name)(*args, **kwargs)

    forwarded.__name__ = forwarded.__qualname__ = name
    forwarded.__doc__ = f"{DEFERRED}.{name}, imported on first call."
    return forwarded


def _remove_stand_in() -> None:
    stand_in = sys.modules.pop(DEFERRED, None)
    parent = sys.modules.get(DEFERRED.rpartition(".")[0])
    if parent is not None and parent.__dict__.get("stats") is stand_in:
        del parent.__dict__["stats"]


def load_cvxpy():
    """The ``cvxpy`` module (imported once per process; see the module's docstring). Should cvxpy's import fail
    with the stand-in (a later cvxpy importing a submodule of ``scipy.stats``, say), what it imported is dropped
    and cvxpy is imported plainly."""
    if "cvxpy" in sys.modules or DEFERRED in sys.modules:
        return importlib.import_module("cvxpy")
    sys.modules[DEFERRED] = _Deferred(DEFERRED, "stand-in while cvxpy imports (allocator.cvxpy_loader)")
    try:
        return importlib.import_module("cvxpy")
    except ImportError:
        for name in [m for m in sys.modules if m == "cvxpy" or m.startswith("cvxpy.")]:
            del sys.modules[name]
        if isinstance(sys.modules.get(DEFERRED), _Deferred):
            _remove_stand_in()
        return importlib.import_module("cvxpy")
    finally:
        if isinstance(sys.modules.get(DEFERRED), _Deferred):
            _remove_stand_in()
