"""The surrogates that ship with wavetol: the seed paper's Table 1 bearing, outer and inner race (see
``data/README.md``)."""

from __future__ import annotations

from functools import lru_cache
from importlib import resources

from .errors import InvalidInputError
from .model import WavinessSurrogate

BUILTIN_FILES = {"outer": "table1.surrogate.json.gz", "inner": "table1_inner.surrogate.json.gz"}
BUILTIN_FILE = BUILTIN_FILES["outer"]


@lru_cache(maxsize=len(BUILTIN_FILES))
def builtin_surrogate(race: str = "outer") -> WavinessSurrogate:
    """The shipped Table 1 surrogate of ``race`` ("outer", the default, or "inner"), loaded once."""
    if race not in BUILTIN_FILES:
        raise InvalidInputError("race", race, f"has no built-in surrogate; built in: {', '.join(BUILTIN_FILES)}")
    ref = resources.files("surrogate") / "data" / BUILTIN_FILES[race]
    with resources.as_file(ref) as path:
        if not path.exists():
            raise InvalidInputError("built-in surrogate", str(path), "is missing from this installation")
        return WavinessSurrogate.load(path)
