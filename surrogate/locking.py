"""Writing that survives a crash: one job per directory, and files replaced whole.

:func:`hold_directory`: an advisory lock (``flock``) held by the process that writes in a directory, with its pid
inside. The kernel releases it when the process ends, however it ends (kill -9 included), so a lock left by a
dead job never blocks the next one; a second job started while the first runs is refused at once, naming the
first's pid. :func:`write_atomically`: a file written through a temporary file beside it and a rename.
"""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

from .errors import InvalidInputError

LOCK = ".lock"


def hold_directory(directory: str | Path, job: str, field: str = "directory"):
    """The lock on ``directory`` for ``job`` (an open file: closing it releases), or an input error naming
    ``field``, the directory and the pid of the process that holds it. None where the platform has no flock."""
    try:
        import fcntl
    except ImportError:  # no flock on this platform: run unlocked
        return None
    directory = Path(directory)
    fh = open(directory / LOCK, "a+")
    try:
        fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
    except OSError:
        fh.seek(0)
        holder = fh.read().strip() or "unknown"
        fh.close()
        raise InvalidInputError(field, str(directory), f"is in use by another {job} (pid {holder}); wait for it to "
                                "finish, or write elsewhere") from None
    fh.truncate(0)
    fh.write(f"{os.getpid()}\n")
    fh.flush()
    return fh


def write_atomically(path: str | Path, text: str) -> None:
    """Write ``text`` to ``path`` through a temporary file beside it (a name of its own: two writers never share
    it), flushed to disk, then renamed over ``path``: a crash leaves the old file or the new one, never a torn one.
    OSError as the file system gives it (the temporary file removed)."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
    try:
        with os.fdopen(fd, "w") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_document(path: str | Path, doc: dict) -> Path:
    """Write a JSON document as gzip (``.json.gz``) or plain JSON (``.json``), whole or not at all: through a
    temporary file beside ``path``, renamed over it (an interrupted save leaves the earlier file, never half of
    one); a path that cannot be written is one input error naming it."""
    import gzip
    import json

    path = Path(path)
    data = json.dumps(doc, separators=(",", ":")).encode("utf-8")
    tmp = None
    try:
        path.parent.mkdir(parents=True, exist_ok=True)
        fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=f".{path.name}.", suffix=".tmp")
        with os.fdopen(fd, "wb") as raw:
            if path.suffix == ".gz":
                with gzip.GzipFile(fileobj=raw, mode="wb") as fh:
                    fh.write(data)
            else:
                raw.write(data)
        os.replace(tmp, path)
        tmp = None
    except OSError as exc:
        raise InvalidInputError("path", str(path), f"cannot be written ({exc.strerror})") from None
    finally:
        if tmp is not None:
            Path(tmp).unlink(missing_ok=True)
    return path


__all__ = ["LOCK", "hold_directory", "write_atomically", "write_document"]
