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
