"""The one exception module of wavetol.

Every error a user can cause is an :class:`InvalidInputError`; every numerical failure is a
:class:`SolverError`. Both subclass built-ins so that ordinary ``except ValueError`` code still works.
"""

from __future__ import annotations


class WavetolError(Exception):
    """Base class of all wavetol errors."""

    def __reduce__(self):  # picklable whatever the subclass's __init__ takes (errors cross process boundaries)
        return _rebuild, (type(self), str(self), dict(self.__dict__))


def _rebuild(cls, message: str, state: dict) -> WavetolError:
    error = cls.__new__(cls)
    Exception.__init__(error, message)
    error.__dict__.update(state)
    return error


class InvalidInputError(WavetolError, ValueError):
    """Input outside what the model accepts.

    Parameters
    ----------
    field : str
        The name a user knows the input by (a config key such as ``bearing.ball_count`` or a CLI flag).
    value : object
        The offending value, in the units of ``field``.
    allowed : str
        What would have been accepted.
    """

    NO_VALUE = object()

    def __init__(self, field: str, value: object, allowed: str):
        if type(value).__module__ == "numpy" and hasattr(value, "item") and getattr(value, "ndim", 1) == 0:
            value = value.item()  # a numpy scalar reads as 0.399, not np.float64(0.399)
        self.field = field
        self.value = value
        self.allowed = allowed
        shown = field if value is self.NO_VALUE else f"{field} = {value!r}"
        super().__init__(f"{shown} is not allowed: {allowed}")

    def renamed(self, field: str) -> "InvalidInputError":
        """The same error under another name for the field (the command line names its flags)."""
        new = type(self).__new__(type(self))
        InvalidInputError.__init__(new, field, self.value, self.allowed)
        return new


class FileInputError(InvalidInputError):
    """What is wrong in a file, read as ``FILE: line N: what is wrong`` (``FILE: what is wrong`` when it is the
    file as a whole). ``field`` is the file's path, ``line`` the 1-based line or None."""

    def __init__(self, path: object, what: str, line: int | None = None, value: object = InvalidInputError.NO_VALUE):
        InvalidInputError.__init__(self, str(path), value, what)
        self.line = line
        shown = "" if value is self.NO_VALUE else f"{value!r}: "
        Exception.__init__(self, f"{path}: {'' if line is None else f'line {line}: '}{shown}{what}")

    def renamed(self, field: str) -> "FileInputError":  # a file is named by its path, whatever flag gave it
        return self


class SolverError(WavetolError, RuntimeError):
    """A numerical method failed (no convergence, failed optimisation, ...)."""


class CacheWarning(UserWarning):
    """A cached artefact was damaged, edited or built from something else, and is rebuilt (the message says
    which file)."""
