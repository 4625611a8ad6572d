"""The surrogate that ships with wavetol: the seed paper's Table 1 bearing (see ``data/README.md``)."""

from __future__ import annotations

from functools import lru_cache
from importlib import resources

from .errors import InvalidInputError
from .model import WavinessSurrogate

BUILTIN_FILE = "table1.surrogate.json.gz"


@lru_cache(maxsize=1)
def builtin_surrogate() -> WavinessSurrogate:
    """The shipped Table 1 surrogate (loaded once)."""
    ref = resources.files("surrogate") / "data" / BUILTIN_FILE
    with resources.as_file(ref) as path:
        if not path.exists():
            raise InvalidInputError("built-in surrogate", str(path), "is missing from this installation")
        return WavinessSurrogate.load(path)
