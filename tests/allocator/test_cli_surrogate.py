"""wavetol campaign / train / predict from the command line."""

import json
import shutil
import subprocess

import pytest

WAVETOL = shutil.which("wavetol")


def run(*args):
    return subprocess.run([WAVETOL, *args], capture_output=True, text=True, timeout=600)


def one_line_error(proc, needle):
    assert proc.returncode == 2, (proc.returncode, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr


def test_campaign_train_predict_round_trip(tmp_path):
    d = tmp_path / "c"
    p = run("campaign", "--orders", "8,9", "--amplitudes-um", "0.02:0.2:4", "--speeds-rpm", "4500:5500:5",
            "--holdout", "12", "--out", str(d), "--workers", "1")
    assert p.returncode == 0, p.stderr
    assert "52 of 52 runs done" in p.stdout  # 2 orders x 4 amplitudes x 5 speeds + 12
    manifest = json.loads((d / "manifest.json").read_text())
    assert manifest["command"].startswith("wavetol campaign --orders 8,9")
    out = tmp_path / "s.json.gz"
    p = run("train", "--campaign", str(d), "--out", str(out))
    assert p.returncode == 0, p.stderr
    assert "radial_rms" in p.stdout and (tmp_path / "s_parity.png").exists()
    p = run("predict", "--surrogate", str(out), "--orders", "9", "--amplitude-um", "0.13", "--speed-rpm", "4821",
            "--json")
    assert p.returncode == 0, p.stderr
    doc = json.loads(p.stdout)
    r = doc["runs"][0]
    assert {"order", "amplitude_um", "speed_rpm", "radial_rms_um", "axial_rms_um", "lines", "uncertainty"} <= set(r)
    assert r["order"] == 9 and r["radial_rms_um"] > 0.01 and 0 < r["uncertainty"]["radial_rms_um"] < 0.05 * r["radial_rms_um"]
    assert r["lines"][0]["frequency_hz"] == pytest.approx(doc["frequencies_hz"]["bpfo"], rel=1e-9)
    p = run("predict", "--surrogate", str(out), "--orders", "9", "--speed-rpm", "7000")
    one_line_error(p, "outside the trained domain")
    p = run("predict", "--surrogate", str(out), "--orders", "9", "--speed-rpm", "7000", "--allow-outside", "--json")
    assert json.loads(p.stdout)["runs"][0]["in_domain"] is False


def test_predict_with_the_builtin_surrogate():
    p = run("predict", "--orders", "9", "--amplitude-um", "0.13", "--speed-rpm", "4321", "--json")
    assert p.returncode == 0, p.stderr
    doc = json.loads(p.stdout)
    assert doc["surrogate"]["path"] == "built-in"
    assert doc["runs"][0]["radial_rms_um"] > 0.05
    p = run("predict", "--orders", "7-9")
    assert p.returncode == 0 and "radial_rms_um" in p.stdout


def test_predict_with_the_builtin_inner_race_surrogate():
    """Its lines where the inner race puts them: order 7 radially at 8 f_i - f_s, order 8 axially at 8 f_i."""
    p = run("predict", "--race", "inner", "--orders", "7,8", "--amplitude-um", "0.05", "--speed-rpm", "5000",
            "--json")
    assert p.returncode == 0, p.stderr
    doc = json.loads(p.stdout)
    f = doc["frequencies_hz"]
    r7, r8 = doc["runs"]
    assert doc["surrogate"]["race"] == "inner" and r7["race"] == "inner"
    assert r7["lines"][0]["radial_frequency_hz"] == pytest.approx(f["bpfi"] - f["shaft"], rel=1e-9)
    assert r8["lines"][0]["axial_frequency_hz"] == pytest.approx(f["bpfi"], rel=1e-9)
    assert r7["radial_rms_um"] == pytest.approx(0.024056, rel=1e-3)  # the shot orbit: 2.4056e-2 um
    assert r8["axial_rms_um"] == pytest.approx(0.0030553, rel=1e-3)
    p = run("predict", "--race", "inner", "--surrogate", _builtin_outer_file(), "--orders", "7")
    one_line_error(p, "models outer-race waviness")


def test_predict_with_a_builtin_ball_surrogate():
    """The in-phase pattern's axial line at 2 f_b; a ball query needs its pattern."""
    p = run("predict", "--race", "ball", "--ball-pattern", "in_phase", "--orders", "2", "--amplitude-um", "0.05",
            "--speed-rpm", "5000", "--json")
    assert p.returncode == 0, p.stderr
    doc = json.loads(p.stdout)
    r = doc["runs"][0]
    assert doc["surrogate"]["ball_pattern"] == "in_phase" and r["race"] == "ball"
    assert r["lines"][0]["axial_frequency_hz"] == pytest.approx(2 * doc["frequencies_hz"]["ball_spin"], rel=1e-9)
    assert r["axial_rms_um"] > 100 * (r["radial_rms_um"] or 0.0)
    one_line_error(run("predict", "--race", "ball", "--orders", "2"), "--ball-pattern")
    one_line_error(run("predict", "--ball-pattern", "forward", "--orders", "2"), "belongs to --race ball")
    from importlib import resources

    from surrogate.builtin import BUILTIN_FILES

    forward = str(resources.files("surrogate") / "data" / BUILTIN_FILES[("ball", "forward")])
    one_line_error(run("predict", "--surrogate", forward, "--race", "ball", "--ball-pattern", "in_phase",
                       "--orders", "2"), "models the pattern forward")


def _builtin_outer_file() -> str:
    from importlib import resources

    from surrogate.builtin import BUILTIN_FILE

    return str(resources.files("surrogate") / "data" / BUILTIN_FILE)


@pytest.mark.parametrize("args, needle", [
    (["campaign", "--out", "x", "--amplitudes-um", "0.2:0.1:3"], "stop must exceed start"),
    (["campaign", "--out", "x", "--amplitudes-um", "0.1:0.2:x"], "count"),
    (["campaign", "--out", "x", "--speeds-rpm", "1:2:3:cubic"], "lin or log"),
    (["campaign", "--out", "x", "--workers", "0"], "--workers"),
    (["campaign", "--out", "x", "--executor", "slurm"], "--executor"),
    (["campaign", "--out", "x", "--scheduler", "tcp://127.0.0.1:1"], "--scheduler"),
    (["campaign"], "--out"),
    (["campaign", "--out", "x", "--race", "ball"], "--ball-pattern"),
    (["campaign", "--out", "x", "--ball-pattern", "forward"], "belongs to --race ball"),
    (["train", "--campaign", "/no/such/dir", "--out", "s.json"], "not a wavetol campaign"),
    (["predict", "--surrogate", "/no/such.json"], "file not found"),
    (["predict", "--orders", "50"], "order"),
    (["predict", "--amplitude-um", "0"], "--amplitude-um"),
    (["simulate", "--orders", "8", "--also", "inner:8:0.02"], "must be PART=ORDERS:AMP"),
    (["simulate", "--orders", "8", "--also", "outer=8:0.02"], "puts the outer part in a run twice"),
    (["simulate", "--orders", "8", "--also", "inner=8:0"], "--also"),
    (["simulate", "--orders", "8", "--also", "inner=8:0.02", "--method", "periodic"], "--method = 'periodic'"),
])
def test_bad_flags_give_one_line_errors(tmp_path, args, needle):
    proc = subprocess.run([WAVETOL, *args], capture_output=True, text=True, timeout=120, cwd=tmp_path)
    one_line_error(proc, needle)


def test_the_command_line_offers_the_ball_patterns_the_simulator_knows():
    from allocator.cli.simulation import BALL_PATTERNS as offered
    from surrogate.physics.waviness import BALL_PATTERNS

    assert offered == BALL_PATTERNS


def test_simulate_with_several_parts_wavy_at_once_shows_the_races_intermodulation():
    """--also inner=8:0.02 beside outer order 8 at 0.02 um, 4900 rpm: the axial line at |2 Z f_c - 8 f_s| =
    93.5 Hz that neither race makes alone (docs/model.md 7.2; the allocation budgets it at 0.000454 um)."""
    both = run("simulate", "--orders", "8", "--amplitude-um", "0.02", "--speed-rpm", "4900", "--also",
               "inner=8:0.02", "--json")
    alone = run("simulate", "--orders", "8", "--amplitude-um", "0.02", "--speed-rpm", "4900", "--method",
                "transient", "--json")
    assert both.returncode == 0 and alone.returncode == 0, both.stderr + alone.stderr
    r = json.loads(both.stdout)["runs"][0]
    assert r["race"] == "outer+inner" and r["converged"]
    assert [p["race"] for p in r["parts"]] == ["outer", "inner"]

    def line(run):
        return max((ln["axial_um"] for ln in run["lines"] if abs(ln["frequency_hz"] - 93.5) < 1.0), default=0.0)

    assert line(r) == pytest.approx(0.000485, rel=0.03)
    assert line(json.loads(alone.stdout)["runs"][0]) < 1e-6
