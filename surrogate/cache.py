"""Where wavetol keeps what it computed once: ``$WAVETOL_CACHE``, default ``~/.cache/wavetol``.

Built surrogates (``surrogates/``), function-acceptance tables (``function/``) and the compiled simulator kernel
(``numba/``) live there, never inside the installed package (a cache file left in site-packages after an
uninstall would turn the package directory into a namespace package that shadows a later editable install).
"""

from __future__ import annotations

import os
from pathlib import Path


def cache_root() -> Path:
    return Path(os.environ.get("WAVETOL_CACHE", Path.home() / ".cache" / "wavetol"))
