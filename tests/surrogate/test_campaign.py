"""Campaigns: rows written once, resume after a real kill, refusals, corruption, executors agree, failures."""

import csv
import os
import shutil
import signal
import subprocess
import time

import pytest

import surrogate.campaign as campaign_mod
from surrogate.campaign import FAILURES, MANIFEST, RUN_COLUMNS, RUNS, Grid, load_campaign, read_rows, run_campaign
from surrogate.errors import InvalidInputError
from surrogate.physics.system import RPM, Operation, System

WAVETOL = shutil.which("wavetol")


def small_grid(**kw):
    args = dict(orders=(7, 8, 9), amplitudes=(0.05e-6, 0.1e-6), speeds=(4000 * RPM, 5000 * RPM), holdout=2)
    args.update(kw)
    return Grid(**args)


def ids(directory):
    with open(directory / RUNS) as fh:
        return [int(r["run_id"]) for r in csv.DictReader(fh)]


def test_rows_are_written_once_and_a_rerun_computes_nothing(tmp_path, table1):
    g = small_grid()
    first = run_campaign(table1, g, tmp_path, workers=1)
    assert first.computed == first.total == 14 and not first.failures
    again = run_campaign(table1, g, tmp_path, workers=1)
    assert again.computed == 0 and again.already_done == 14
    assert sorted(ids(tmp_path)) == list(range(14))
    data = load_campaign(tmp_path)
    assert data.complete and data.system == table1
    assert {r["split"] for r in data.rows.values()} == {"grid", "holdout"}
    # the rows carry the simulate fields, with the ball-pass lines
    row = next(r for r in data.rows.values() if r["order"] == 9 and r["split"] == "grid")
    assert row["radial_rms_um"] > 0.01 and row["l1_radial_um"] == pytest.approx(row["radial_rms_um"], rel=1e-3)


def test_a_killed_campaign_resumes_with_every_run_exactly_once(tmp_path):
    out = tmp_path / "c"
    cmd = [WAVETOL, "campaign", "--orders", "1-40", "--amplitude-um", "0.05,0.1,0.2", "--speed-rpm",
           "3000:6000:4", "--out", str(out), "--workers", "2"]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.monotonic() + 120
    try:
        while time.monotonic() < deadline:
            if (out / RUNS).exists() and len(ids(out)) >= 60:
                break
            assert proc.poll() is None, "campaign finished before it could be killed"
            time.sleep(0.05)
        else:
            pytest.fail("campaign produced no rows in time")
    finally:
        os.killpg(proc.pid, signal.SIGKILL)  # the parent and its worker processes, mid-run
        proc.wait()
    done_before = len(ids(out))
    assert 0 < done_before < 480
    with open(out / RUNS, "a") as fh:  # and a torn row, as a kill in the middle of a write leaves it
        fh.write("999,grid,3,0.1,3000.0,ou")
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0, res.stderr
    assert "torn last row" in res.stdout
    got = ids(out)
    assert sorted(got) == list(range(480)), "every run present exactly once"
    assert load_campaign(out).complete


def test_resuming_with_another_configuration_is_refused(tmp_path, table1):
    g = small_grid(holdout=0)
    run_campaign(table1, g, tmp_path, workers=1)
    other = System(operation=Operation(speed=3000 * RPM, preload_per_ball=12.0))
    with pytest.raises(InvalidInputError, match="another configuration"):
        run_campaign(other, g, tmp_path, workers=1)
    with pytest.raises(InvalidInputError, match="another run grid"):
        run_campaign(table1, small_grid(holdout=0, orders=(7, 8)), tmp_path, workers=1)


def test_a_corrupt_row_is_detected_and_named(tmp_path, table1):
    run_campaign(table1, small_grid(holdout=0), tmp_path, workers=1)
    path = tmp_path / RUNS
    lines = path.read_text().splitlines(keepends=True)
    lines[3] = lines[3].replace(",0.1,", ",0.2,", 1)  # a changed amplitude, checksum left as it was
    path.write_text("".join(lines))
    with pytest.raises(InvalidInputError, match=r"runs.csv: line 4: crc32 .*checksum mismatch"):
        load_campaign(tmp_path)
    with pytest.raises(InvalidInputError, match="checksum"):
        run_campaign(table1, small_grid(holdout=0), tmp_path, workers=1)
    path.write_text("".join(lines[:2]) + lines[2][:-1] + ",extra\n" + "".join(lines[4:]))
    with pytest.raises(InvalidInputError, match="runs.csv: line 3: holds"):
        read_rows(path)


def test_a_truncated_file_is_not_used_silently(tmp_path, table1):
    run_campaign(table1, small_grid(holdout=0), tmp_path, workers=1)
    path = tmp_path / RUNS
    text = path.read_text()
    path.write_text(text[:-40])  # cut inside the last row
    with pytest.raises(InvalidInputError, match="torn"):
        load_campaign(tmp_path)
    report = run_campaign(table1, small_grid(holdout=0), tmp_path, workers=1)
    assert report.dropped_torn_row and report.computed == 1
    assert sorted(ids(tmp_path)) == list(range(12))


def test_foreign_files_are_refused(tmp_path, table1):
    (tmp_path / RUNS).write_text("a,b\n")
    with pytest.raises(InvalidInputError, match="without a manifest"):
        run_campaign(table1, small_grid(), tmp_path, workers=1)
    (tmp_path / MANIFEST).write_text("{}")
    with pytest.raises(InvalidInputError, match="wavetol-campaign manifest"):
        run_campaign(table1, small_grid(), tmp_path, workers=1)


def test_dask_local_cluster_gives_the_local_executor_results(tmp_path, table1):
    g = small_grid(holdout=1)
    run_campaign(table1, g, tmp_path / "local", workers=2, executor="local")
    run_campaign(table1, g, tmp_path / "dask", workers=2, executor="dask")
    a, b = load_campaign(tmp_path / "local").rows, load_campaign(tmp_path / "dask").rows
    assert a.keys() == b.keys()
    for rid in a:
        for col in RUN_COLUMNS:
            if col not in ("crc32",):
                assert a[rid][col] == b[rid][col], (rid, col)


def test_a_failing_run_is_reported_and_the_rest_goes_on(tmp_path, table1, monkeypatch):
    real = campaign_mod.simulate_rings

    def flaky(system, runs, options):
        if any(r.waviness.orders[0] == 8 and r.waviness.amplitudes[0] > 0.08e-6 for r in runs):
            raise RuntimeError("solver exploded")
        return real(system, runs, options)

    monkeypatch.setattr(campaign_mod, "simulate_rings", flaky)
    g = small_grid(holdout=0)
    report = run_campaign(table1, g, tmp_path, workers=1)
    assert len(report.failures) == 2 and report.computed == 10
    f = report.failures[0]
    assert f["order"] == 8 and f["amplitude_um"] == 0.1 and "solver exploded" in f["error"]
    with open(tmp_path / FAILURES) as fh:
        assert len(list(csv.DictReader(fh))) == 2
    monkeypatch.setattr(campaign_mod, "simulate_rings", real)
    again = run_campaign(table1, g, tmp_path, workers=1)
    assert again.computed == 2 and not again.failures and not (tmp_path / FAILURES).exists()


def test_numbers_do_not_depend_on_how_runs_are_batched(tmp_path, table1):
    g = small_grid(holdout=0)
    run_campaign(table1, g, tmp_path / "a", workers=1, batch_size=1)
    run_campaign(table1, g, tmp_path / "b", workers=1, batch_size=32)
    a, b = load_campaign(tmp_path / "a").rows, load_campaign(tmp_path / "b").rows
    for rid in a:
        assert a[rid]["radial_rms_um"] == b[rid]["radial_rms_um"]
        assert a[rid]["axial_rms_um"] == b[rid]["axial_rms_um"]


def test_bad_arguments(tmp_path, table1):
    """The library names its own arguments (the command line maps them to flags)."""
    with pytest.raises(InvalidInputError, match="^executor = 'slurm'"):
        run_campaign(table1, small_grid(), tmp_path, executor="slurm")
    with pytest.raises(InvalidInputError, match="^scheduler = "):
        run_campaign(table1, small_grid(), tmp_path, scheduler="tcp://127.0.0.1:1")
    with pytest.raises(InvalidInputError, match="^workers = 0"):
        run_campaign(table1, small_grid(), tmp_path, workers=0)
    with pytest.raises(InvalidInputError, match="^amplitudes_um = "):
        Grid((9,), (0.0,), (5000 * RPM,))


def test_ctrl_c_stops_cleanly_and_the_campaign_resumes(tmp_path):
    """SIGINT to the whole process group (a terminal's Ctrl-C): one line, exit 130, nothing finished is lost."""
    out = tmp_path / "c"
    cmd = [WAVETOL, "campaign", "--orders", "1-40", "--amplitude-um", "0.05,0.1,0.2", "--speed-rpm",
           "2000:6000:9", "--out", str(out), "--workers", "2"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True)
    deadline = time.monotonic() + 120
    while not ((out / RUNS).exists() and len(ids(out)) >= 60):
        assert proc.poll() is None and time.monotonic() < deadline, "campaign ended before the interrupt"
        time.sleep(0.05)
    os.killpg(proc.pid, signal.SIGINT)
    _, err = proc.communicate(timeout=120)
    assert proc.returncode == 130
    assert err.strip().splitlines() == [f"wavetol campaign: interrupted; finished runs are in {out}; run the same "
                                        "command to resume"]
    before = len(ids(out))
    res = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    assert res.returncode == 0 and f"({before} found on disk, {1080 - before} computed now)" in res.stdout, res.stderr
    assert sorted(ids(out)) == list(range(1080))


def test_an_unreachable_dask_scheduler_is_a_one_line_error(tmp_path):
    res = subprocess.run([WAVETOL, "campaign", "--orders", "9", "--amplitudes-um", "0.05", "--speeds-rpm", "5000",
                          "--out", str(tmp_path / "c"), "--executor", "dask", "--scheduler", "tcp://127.0.0.1:9"],
                         capture_output=True, text=True, timeout=120)
    assert res.returncode == 2
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1 and "--scheduler" in lines[0] and "cannot be reached" in lines[0], res.stderr


def test_the_dask_executor_without_dask_is_a_one_line_refusal(tmp_path, table1, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "dask.distributed", None)  # as if the extra were not installed
    with pytest.raises(InvalidInputError, match="^executor = 'dask' .*needs the dask extra"):
        run_campaign(table1, small_grid(), tmp_path, executor="dask")


def test_a_directory_in_use_is_refused_at_once_naming_the_holder(tmp_path, table1):
    """Two concurrent campaigns once both exited 0 with every run twice; now the second is refused."""
    held = campaign_mod._acquire_lock(tmp_path)
    try:
        with pytest.raises(InvalidInputError, match=rf"is in use by another campaign \(pid {os.getpid()}\)"):
            run_campaign(table1, small_grid(), tmp_path, workers=1)
    finally:
        held.close()
    report = run_campaign(table1, small_grid(), tmp_path, workers=1)  # released: the campaign runs
    assert report.computed == 14 and sorted(ids(tmp_path)) == list(range(14))


def test_torn_headers_and_empty_manifests_are_repaired_when_nothing_was_lost(tmp_path, table1):
    g = small_grid(holdout=0)
    for torn_header in (b"", b"run_id,spl"):
        d = tmp_path / f"h{len(torn_header)}"
        d.mkdir()
        (d / RUNS).write_bytes(torn_header)  # a crash while the header was written
        assert run_campaign(table1, g, d, workers=1).computed == 12
        (d / MANIFEST).write_text("")  # a torn manifest with runs on disk: refused, with the way out
        with pytest.raises(InvalidInputError, match=rf"manifest.json: is empty or damaged and 12 runs are on disk.*"
                                                    rf"mv {d} {d}.damaged"):
            run_campaign(table1, g, d, workers=1)
    d = tmp_path / "empty"
    d.mkdir()
    (d / MANIFEST).write_text('{"form')  # damaged, but no run on disk: nothing lost, repaired
    assert run_campaign(table1, g, d, workers=1).computed == 12


def test_a_full_disk_is_a_named_failure_and_the_campaign_resumes(tmp_path, table1, monkeypatch):
    import errno

    from surrogate.errors import WavetolError

    calls = {"n": 0}
    real_fsync = os.fsync

    def failing_fsync(fd):
        calls["n"] += 1
        if calls["n"] == 3:
            raise OSError(errno.ENOSPC, "No space left on device")
        real_fsync(fd)

    monkeypatch.setattr(campaign_mod.os, "fsync", failing_fsync)
    with pytest.raises(WavetolError, match=r"runs.csv: no space left on the device after \d+ of 14 runs.*resume"):
        run_campaign(table1, small_grid(), tmp_path, workers=1, batch_size=2)
    monkeypatch.setattr(campaign_mod.os, "fsync", real_fsync)
    report = run_campaign(table1, small_grid(), tmp_path, workers=1)
    assert report.already_done > 0 and sorted(ids(tmp_path)) == list(range(14))


def test_unwritable_or_empty_directories_are_input_errors(tmp_path, table1):
    blocker = tmp_path / "file"
    blocker.write_text("x")
    with pytest.raises(InvalidInputError, match="cannot be created or written"):
        run_campaign(table1, small_grid(), blocker / "sub", workers=1)
    with pytest.raises(InvalidInputError, match="must name a directory"):
        run_campaign(table1, small_grid(), "", workers=1)
