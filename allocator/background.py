"""Work beside the main process: the convex cross-check beside IPOPT, figures beside figures.

A main job has two independent halves of about equal cost (IPOPT and the Clarabel cross-check; two sets of
figures), and the machines it runs on have at least two cores. :func:`beside` runs a call in a forked process
(``multiprocessing``, fork start method: nothing is pickled on the way in, the child shares what the parent
has built) and hands back its value, or re-raises its exception, when :meth:`Pending.result` is asked for it.

Where fork is not the platform's safe default (anything but Linux), or with ``WAVETOL_SERIAL=1``, the call
runs in the calling process at once: same result, one core.
"""

from __future__ import annotations

import os
import sys
import traceback


def parallel_available() -> bool:
    """True when :func:`beside` forks (Linux, and ``WAVETOL_SERIAL`` not set)."""
    return sys.platform.startswith("linux") and os.environ.get("WAVETOL_SERIAL", "") in ("", "0")


class Pending:
    """The value of a call running beside this process (or already computed here)."""

    def __init__(self, fn, args, kwargs):
        self._process = self._conn = None
        self._done = False
        self._value = self._error = None
        if not parallel_available():
            self._finish(*_call(fn, args, kwargs))
            return
        import multiprocessing as mp

        ctx = mp.get_context("fork")
        receive, send = ctx.Pipe(duplex=False)
        self._process = ctx.Process(target=_child, args=(send, fn, args, kwargs), daemon=True)
        self._process.start()
        send.close()
        self._conn = receive

    def _finish(self, ok, payload):
        self._done = True
        if ok:
            self._value = payload
        else:
            self._error = payload

    def result(self):
        """The call's value; its exception is raised here."""
        if not self._done:
            try:
                self._finish(*self._conn.recv())
            except EOFError:  # the child died without a word (killed, out of memory)
                self._process.join()
                self._finish(False, RuntimeError(f"a background process exited with code "
                                                 f"{self._process.exitcode} before it reported"))
            finally:
                self._conn.close()
                if self._process.is_alive():
                    self._process.join()
        if self._error is not None:
            raise self._error
        return self._value

    def cancel(self) -> None:
        """Stop the child if it still runs (the parent failed and will not ask for the value)."""
        if self._process is not None and self._process.is_alive():
            self._process.terminate()
            self._process.join()
        if self._conn is not None:
            self._conn.close()
        self._done = True


def beside(fn, *args, **kwargs) -> Pending:
    """Start ``fn(*args, **kwargs)`` in a forked process; its value comes from ``.result()``."""
    return Pending(fn, args, kwargs)


def _call(fn, args, kwargs):
    try:
        return True, fn(*args, **kwargs)
    except Exception as exc:  # noqa: BLE001 - handed to the parent, raised there
        return False, exc


def _child(conn, fn, args, kwargs):
    import pickle

    ok, payload = _call(fn, args, kwargs)
    try:
        message = pickle.dumps((ok, payload))
        pickle.loads(message)
    except Exception:  # noqa: BLE001 - an unpicklable value or exception: say what it was
        text = "".join(traceback.format_exception_only(type(payload), payload)).strip() if not ok else \
            f"an unpicklable result of type {type(payload).__name__}"
        message = pickle.dumps((False, RuntimeError(f"in a background process: {text}")))
    conn.send_bytes(message)
    conn.close()
    os._exit(0)  # no atexit handlers, no flushing of the parent's buffers a second time
