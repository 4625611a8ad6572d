"""Work beside the main process: the convex cross-check beside IPOPT, figures beside figures.

A main job has two independent halves of about equal cost (IPOPT and the Clarabel cross-check; two sets of
figures), and the machines it runs on have at least two cores. :func:`beside` runs a call in a forked process
(``multiprocessing``, fork start method: nothing is pickled on the way in, the child shares what the parent
has built) and hands back its value, or re-raises its exception, when :meth:`Pending.result` is asked for it.

A call whose arguments are not known yet but whose imports are (the figures of a spec IPOPT has still to
find; the cross-check of a problem still to be built) can start its process early: :func:`ready` forks at
once, runs a preparation there (the imports) on a core the caller is not using, and waits for
:meth:`Ready.send` to hand it the call (pickled). :func:`prepare` / :func:`take` keep such a process for code
further down that makes the call.

Where fork is not the platform's safe default (anything but Linux), or with ``WAVETOL_SERIAL=1``, the call
runs in the calling process at once (for :func:`ready`: when it is sent): same result, one core.
"""

from __future__ import annotations

import os
import sys
import traceback

BESIDE_NICENESS = 10
"""How much lower the processes beside run than the one that started them (``os.nice``): the starting process
is a job's critical path while it works (the problem, IPOPT), and the processes beside use what it leaves.
A prepared process may ask for less (:func:`ready`); the processes a process beside starts keep its priority."""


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
        self._start(_child, (fn, args, kwargs))

    def _start(self, target, target_args, daemon=True) -> None:
        import multiprocessing as mp

        ctx = mp.get_context("fork")
        receive, send = ctx.Pipe(duplex=False)
        self._process = ctx.Process(target=target, args=(send, *target_args), daemon=daemon)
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


class Ready(Pending):
    """A process forked and prepared (:func:`ready`) that runs a call once :meth:`send` gives it."""

    def __init__(self, prepare, niceness=BESIDE_NICENESS):
        self._process = self._conn = self._calls = None
        self._done = False
        self._value = self._error = None
        self.sent = False
        if parallel_available():
            import multiprocessing as mp

            receive, self._calls = mp.get_context("fork").Pipe(duplex=False)
            # not a daemon: the call may start processes beside itself (the figures do); cancel() stops it
            self._start(_ready_child, (receive, self._calls, prepare, niceness), daemon=False)
            receive.close()

    def send(self, fn, *args, **kwargs) -> "Ready":
        """Start ``fn(*args, **kwargs)`` (pickled to the process: a module-level function and picklable
        arguments; in serial mode it runs here, at once). Returns self, whose :meth:`result` is its value."""
        if self.sent:
            raise RuntimeError("a prepared process runs one call; this one was sent already")
        self.sent = True
        if self._calls is None:
            self._finish(*_call(fn, args, kwargs))
            return self
        import pickle

        self._calls.send_bytes(pickle.dumps((fn, args, kwargs)))  # read at once by the child: never blocks long
        self._calls.close()
        return self

    def cancel(self) -> None:
        if self._calls is not None and not self._calls.closed:
            self._calls.close()  # a waiting child sees the pipe close and exits
        super().cancel()


def ready(prepare=None, niceness: int = BESIDE_NICENESS) -> Ready:
    """Fork a process now that runs ``prepare()`` (imports, caches) and then waits for one call
    (:meth:`Ready.send`), at ``niceness`` below this process. In serial mode nothing is forked and the call runs
    here when it is sent (``prepare`` is not needed: the call imports what it uses)."""
    return Ready(prepare, niceness)


_PREPARED: dict[str, Ready] = {}


def prepare(kind: str, preparation) -> None:
    """Start a prepared process (:func:`ready`) for a later call of ``kind``, which :func:`take` hands to the
    code that makes it: the command line prepares the cross-check's process (importing cvxpy) when a job starts,
    and the solver sends it the problem when it has one. Nothing happens in serial mode."""
    if parallel_available() and kind not in _PREPARED:
        _PREPARED[kind] = ready(preparation)


def take(kind: str) -> Ready | None:
    """The prepared process of ``kind`` (:func:`prepare`), once; None when there is none."""
    return _PREPARED.pop(kind, None)


def release() -> None:
    """Stop every prepared process nobody took (the end of the job that prepared them)."""
    while _PREPARED:
        _PREPARED.popitem()[1].cancel()


def beside(fn, *args, **kwargs) -> Pending:
    """Start ``fn(*args, **kwargs)`` in a forked process; its value comes from ``.result()``."""
    return Pending(fn, args, kwargs)


def _call(fn, args, kwargs):
    try:
        return True, fn(*args, **kwargs)
    except Exception as exc:  # noqa: BLE001 - handed to the parent, raised there
        return False, exc


_beside = False  # True in a process started by this module


def _lower_priority(niceness: int = BESIDE_NICENESS) -> None:
    global _beside
    if _beside:
        return
    _beside = True
    try:
        os.nice(niceness)
    except OSError:  # a platform or sandbox that refuses: same result, other timing
        pass


def _ready_child(conn, calls, parents_end, preparation, niceness):
    import pickle
    import threading

    parents_end.close()  # else the parent's closing it would never reach this process as the end of the pipe
    _lower_priority(niceness)
    received = []

    def receive():  # the call is read as it comes, or the parent's send would wait for the preparation
        try:
            received.append(calls.recv_bytes())
        except (EOFError, OSError):  # cancelled before the call came
            pass

    reader = threading.Thread(target=receive, daemon=True)
    reader.start()
    if preparation is not None:
        try:
            preparation()
        except Exception:  # noqa: BLE001 - a preparation is an optimisation: the call imports what it needs
            pass
    reader.join()
    calls.close()
    if not received:
        os._exit(0)
    if niceness < BESIDE_NICENESS:  # prepared ahead of the others; the call itself runs beside them as equals
        try:
            os.nice(BESIDE_NICENESS - niceness)
        except OSError:
            pass
    fn, args, kwargs = pickle.loads(received[0])
    _child(conn, fn, args, kwargs)


def _child(conn, fn, args, kwargs):
    import pickle

    _lower_priority()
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
