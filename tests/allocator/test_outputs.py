"""A job's output directory: one job at a time, its files together or not at all (allocator.outputs)."""

import os
import signal
import subprocess
import sys
import time

import pytest

from allocator.cli import main
from allocator.outputs import JobOutput
from allocator.spec import Spec

WAVETOL = [sys.executable, "-c", "import sys; from allocator.cli import main; sys.exit(main(sys.argv[1:]))"]


def test_a_second_job_into_a_directory_in_use_is_refused_naming_the_first(tmp_path, capsys):
    """Two allocate into one --out both exited 0 (6 of 6), mixing their files. The second is refused at once."""
    with JobOutput(tmp_path / "out", "allocate"):
        assert main(["allocate", "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err
    assert f"is in use by another wavetol allocate (pid {os.getpid()})" in err and "--out" in err
    assert not (tmp_path / "out" / "spec.json").exists()


def test_files_are_published_together_the_spec_last_and_a_failure_leaves_no_spec(tmp_path):
    d = tmp_path / "out"
    with JobOutput(d, "allocate") as job:
        for name in ("spec.json", "spec.csv", "amplitudes.png", "amplitudes.svg"):
            (job.staging / name).write_text(name)
        assert not (d / "spec.json").exists()  # nothing lands before publish
        files = job.publish([job.staging / n for n in ("spec.json", "spec.csv", "amplitudes.png",
                                                       "amplitudes.svg")])
    assert [f.name for f in files] == ["spec.json", "spec.csv", "amplitudes.png", "amplitudes.svg"]
    assert (d / "spec.json").stat().st_ctime_ns >= max((d / n).stat().st_ctime_ns for n in ("spec.csv",
                                                                                             "amplitudes.png"))
    with JobOutput(d, "allocate") as job:  # a later job without an SVG: the earlier SVG is set aside
        (job.staging / "spec.json").write_text("new")
        job.publish([job.staging / "spec.json"])
    assert (d / "spec.json").read_text() == "new" and not (d / "amplitudes.svg").exists()
    assert (d / "amplitudes.svg.stale").exists()
    with pytest.raises(RuntimeError):
        with JobOutput(d, "allocate") as job:
            (job.staging / "spec.json").write_text("never")
            raise RuntimeError("the job failed")
    assert not (d / "spec.json").exists() and (d / "spec.json.stale").read_text() == "new"
    assert not list(d.glob(".wavetol-staging-*"))  # the staging folders go with their jobs


@pytest.mark.parametrize("delay_s", [0.9, pytest.param(0.3, marks=pytest.mark.slow),
                                     pytest.param(1.6, marks=pytest.mark.slow)])
def test_kill_9_mid_allocate_leaves_the_earlier_result_or_none(tmp_path, delay_s):
    """kill -9 of a second allocate into the same --out left its figures beside the first job's spec (1 of 11).
    Killed at any moment, the directory holds either a whole spec with its own figures or no spec
    (benchmarks/bench_kill.py: 50 moments)."""
    env = {**os.environ, "WAVETOL_CACHE": str(tmp_path / "cache")}
    out = tmp_path / "out"
    cmd = [*WAVETOL, "allocate", "--out", str(out)]
    subprocess.run(cmd, check=True, capture_output=True, env=env, cwd=tmp_path)
    p = subprocess.Popen(cmd + ["--radial-limit-um", "0.021"], env=env, cwd=tmp_path, stdout=subprocess.DEVNULL,
                         stderr=subprocess.DEVNULL, start_new_session=True)
    time.sleep(delay_s)
    if p.poll() is None:
        os.killpg(p.pid, signal.SIGKILL)
    p.wait()
    spec = out / "spec.json"
    if spec.exists():
        Spec.load(spec)  # whole
        t = spec.stat().st_ctime_ns
        assert all((out / n).stat().st_ctime_ns <= t for n in ("spec.csv", "amplitudes.png", "campbell.png",
                                                               "budget.png") if (out / n).exists())
    assert main(["allocate", "--out", str(out), "--no-plots"]) == 0  # and the next job takes the directory
