"""The surrogates that ship with wavetol: the seed paper's Table 1 bearing, outer race, inner race and balls (one
per ball phase pattern; see ``data/README.md``)."""

from __future__ import annotations

from functools import lru_cache
from importlib import resources

from .errors import InvalidInputError
from .model import WavinessSurrogate
from .physics.waviness import BALL_PATTERNS

BUILTIN_FILES = {("outer", None): "table1.surrogate.json.gz", ("inner", None): "table1_inner.surrogate.json.gz",
                 **{("ball", p): f"table1_ball_{p}.surrogate.json.gz" for p in BALL_PATTERNS}}
BUILTIN_FILE = BUILTIN_FILES[("outer", None)]


def builtin_surrogate(race: str = "outer", ball_pattern: str | None = None) -> WavinessSurrogate:
    """The shipped Table 1 surrogate of ``race`` ("outer", the default, "inner" or "ball" with its
    ``ball_pattern``: "in_phase", "forward" or "backward"), loaded once per process: every spelling of a call
    (``builtin_surrogate()``, ``builtin_surrogate("outer", None)``) returns the same model, so that a spec can
    tell the built-in one from a model handed over."""
    return _load(race, ball_pattern)


@lru_cache(maxsize=None)  # one entry per file: the wrapper passes both arguments, whatever the caller's spelling
def _load(race: str, ball_pattern: str | None) -> WavinessSurrogate:
    if race == "ball" and ball_pattern not in BALL_PATTERNS:
        raise InvalidInputError("ball_pattern", ball_pattern, f"must be one of {', '.join(BALL_PATTERNS)} for the "
                                "balls' built-in surrogates")
    key = (race, ball_pattern if race == "ball" else None)
    if race != "ball" and ball_pattern is not None:
        raise InvalidInputError("ball_pattern", ball_pattern, "belongs to race 'ball'")
    if key not in BUILTIN_FILES:
        races = sorted({r for r, _ in BUILTIN_FILES})
        raise InvalidInputError("race", race, f"has no built-in surrogate; built in: {', '.join(races)}")
    ref = resources.files("surrogate") / "data" / BUILTIN_FILES[key]
    with resources.as_file(ref) as path:
        if not path.exists():
            raise InvalidInputError("built-in surrogate", str(path), "is missing from this installation")
        return WavinessSurrogate.load(path)
