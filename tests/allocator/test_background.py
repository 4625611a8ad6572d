"""Work beside the main process (allocator.background): values, errors and dead children come back."""

import os
import signal

import pytest

from allocator.background import beside, parallel_available
from surrogate.errors import FileInputError, InvalidInputError

pytestmark = pytest.mark.skipif(not parallel_available(), reason="fork is used on Linux only")


def _pid_and(x):
    return os.getpid(), x * 2


def _fail():
    raise FileInputError("parts.csv", "no such column", line=3)


def _die():
    os.kill(os.getpid(), signal.SIGKILL)


def test_the_value_comes_from_another_process():
    pid, value = beside(_pid_and, 21).result()
    assert value == 42 and pid != os.getpid()


def test_an_error_is_raised_in_the_parent_with_its_fields():
    with pytest.raises(FileInputError) as info:
        beside(_fail).result()
    assert str(info.value) == "parts.csv: line 3: no such column" and info.value.line == 3
    assert isinstance(info.value, InvalidInputError)


def test_a_killed_child_is_a_named_failure_not_a_hang():
    with pytest.raises(RuntimeError, match="exited with code -9"):
        beside(_die).result()


def test_serial_mode_runs_in_this_process(monkeypatch):
    monkeypatch.setenv("WAVETOL_SERIAL", "1")
    assert not parallel_available()
    pid, value = beside(_pid_and, 1).result()
    assert pid == os.getpid() and value == 2


def _prepared_marker(path):
    path.write_text(str(os.getpid()))


def _read_marker(path):
    return os.getpid(), path.read_text(), os.getpriority(os.PRIO_PROCESS, 0)


def test_a_prepared_process_runs_its_preparation_then_the_call_it_is_sent(tmp_path):
    """ready(): the preparation runs at once in the child (here: it writes its pid), the call sent later runs in
    the same child, at a lower priority than the parent's; a large argument is not held up by the preparation."""
    from functools import partial

    from allocator.background import BESIDE_NICENESS, ready

    marker = tmp_path / "prepared"
    process = ready(partial(_prepared_marker, marker))
    big = b"x" * 1_000_000  # far beyond a pipe's buffer: send must not wait for the child to read
    pid, written, niceness = process.send(_read_marker, marker).result()
    assert pid != os.getpid() and written == str(pid)
    assert niceness >= os.getpriority(os.PRIO_PROCESS, 0) + min(BESIDE_NICENESS, 19 - os.getpriority(
        os.PRIO_PROCESS, 0))
    assert ready().send(len, big).result() == len(big)


def test_a_prepared_process_is_taken_once_and_released_when_unused(tmp_path):
    from allocator.background import prepare, release, take

    prepare("test kind", None)
    first = take("test kind")
    assert first is not None and take("test kind") is None
    assert first.send(_pid_and, 2).result()[1] == 4
    prepare("unused kind", None)
    waiting = take("unused kind")
    prepare("unused kind", None)
    release()  # the prepared, untaken one stops
    assert take("unused kind") is None
    waiting.cancel()
    assert not waiting._process.is_alive()


def test_a_prepared_call_is_sent_once_and_runs_here_in_serial_mode(monkeypatch):
    from allocator.background import ready

    process = ready()
    process.send(_pid_and, 3).result()
    with pytest.raises(RuntimeError, match="sent already"):
        process.send(_pid_and, 3)
    monkeypatch.setenv("WAVETOL_SERIAL", "1")
    pid, value = ready().send(_pid_and, 5).result()
    assert pid == os.getpid() and value == 10


def test_figures_drawn_beside_a_process_that_drew_before_are_intact(default_allocation, tmp_path):
    """Fonts opened before a fork must not be read by both processes (glyphs corrupted, 'FT_Load_Glyph failed'):
    a process that drew a figure draws the figures beside itself, again and again, byte-equal to the figures
    drawn in one process (matplotlib empties its font cache in a forked child; the figures use no mathtext, whose
    own cache of fonts it does not empty)."""
    from allocator.reports.plots import figure, write_figures

    spec = default_allocation[0]
    figure(spec, "amplitudes").savefig(tmp_path / "before.png")  # fonts opened here
    files = [write_figures(spec, tmp_path / f"beside{i}") for i in range(3)]
    with pytest.MonkeyPatch.context() as mp:
        mp.setenv("WAVETOL_SERIAL", "1")
        serial = write_figures(spec, tmp_path / "serial")
    for run in files:
        assert [p.name for p in run] == [p.name for p in serial]
        for p, q in zip(run, serial):
            if p.suffix == ".png":
                assert p.read_bytes() == q.read_bytes()
