"""wavetol allocate / verify / config from the command line."""

import json
import os
import shutil
import subprocess
import tomllib
from pathlib import Path

import pytest

from allocator.allocation.autobuild import GRID_LEVELS, meets_targets
from surrogate.model import WavinessSurrogate

WAVETOL = shutil.which("wavetol")


def run(*args, cwd=None, env=None):
    return subprocess.run([WAVETOL, *args], capture_output=True, text=True, timeout=900, cwd=cwd, env=env)


def one_line_error(proc, needle, status=2):
    assert proc.returncode == status, (proc.returncode, proc.stderr)
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and needle in lines[0], proc.stderr
    assert "Traceback" not in proc.stderr


def test_allocate_with_no_arguments_writes_the_spec(tmp_path):
    p = run("allocate", cwd=tmp_path)
    assert p.returncode == 0, p.stderr
    assert "FORBIDDEN" in p.stdout and "conventional spec" in p.stdout
    out = tmp_path / "wavetol-out"
    for name in ("spec.json", "spec.csv", "amplitudes.png", "campbell.png", "budget.png"):
        assert (out / name).exists(), name
    assert not list(out.glob("*.svg"))  # vector figures on request (--svg)
    spec = json.loads((out / "spec.json").read_text())
    assert spec["surrogate"]["source"] == "built-in"
    v = run("verify", "--spec", str(out / "spec.json"), "--samples", "2", "--json")
    assert v.returncode == 0, v.stderr
    res = json.loads(v.stdout)
    assert res["passed"] and res["samples"] == 2 and {"radial", "axial"} <= set(res["worst"])


def test_allocate_what_if_flags_and_json(tmp_path):
    p = run("allocate", "--radial-limit-um", "0.03", "--axial-limit-um", "0.003", "--speed-rpm", "4500:6000:7",
            "--avoid-hz", "400:0.05", "--avoid-hz", "700:0.02", "--solver", "clarabel", "--json", "--no-plots",
            "--out", str(tmp_path / "o"))
    assert p.returncode == 0, p.stderr
    spec = json.loads(p.stdout)
    lim = spec["limits"]
    assert lim["limits"]["radial_limit_um"] == 0.03 and lim["limits"]["speed_range_rpm"] == [4500.0, 6000.0]
    assert [b["frequency_hz"] for b in lim["coupling"]["avoid"]] == [400.0, 700.0]
    assert spec["solver"]["name"] == "clarabel"
    assert not (tmp_path / "o" / "amplitudes.png").exists()


def test_allocate_on_a_list_of_speeds(tmp_path):
    p = run("allocate", "--speed-rpm", "4200,5000,5800", "--json", "--no-plots", "--out", str(tmp_path / "o"))
    assert p.returncode == 0, p.stderr
    spec = json.loads(p.stdout)
    assert {4200.0, 5000.0, 5800.0} <= set(spec["speeds_rpm"])
    assert spec["limits"]["limits"]["speed_range_rpm"] == [4200.0, 5800.0]


def test_infeasible_requirements_write_no_spec(tmp_path):
    """... and leave none from an earlier run standing in the directory: it is set aside as spec.json.stale."""
    from allocator.cli import main

    out = tmp_path / "o"
    assert main(["allocate", "--out", str(out), "--no-plots", "--json"]) == 0
    earlier = (out / "spec.json").read_text()
    p = run("allocate", "--radial-limit-um", "0.00001", "--out", str(out))
    one_line_error(p, "--radial-limit-um = 1e-05 is not allowed: cannot be met")
    assert "process floor" in p.stderr
    assert not (out / "spec.json").exists() and not (out / "spec.csv").exists()
    assert (out / "spec.json.stale").read_text() == earlier


def test_svg_figures_on_request_and_an_earlier_jobs_figures_set_aside(tmp_path, capsys):
    """--svg adds a vector copy of every figure (text as text); a later job without it sets those SVGs aside as
    *.stale, since they show the earlier spec, and --no-plots does the same with the PNGs."""
    from allocator.cli import main

    out = tmp_path / "o"
    assert main(["allocate", "--out", str(out), "--svg"]) == 0
    wrote = capsys.readouterr().out.strip().splitlines()[-1]
    assert wrote.endswith("budget.png, " + str(out / "budget.svg"))
    svg = (out / "amplitudes.svg").read_text()
    assert "<svg" in svg[:400] and ">Order-resolved waviness tolerance: outer race</text>" in svg
    assert main(["allocate", "--out", str(out), "--radial-limit-um", "0.03"]) == 0
    assert sorted(p.name for p in out.glob("*.svg")) == []
    assert sorted(p.name for p in out.glob("*.svg.stale")) == ["amplitudes.svg.stale", "budget.svg.stale",
                                                               "campbell.svg.stale"]
    assert main(["allocate", "--out", str(out), "--no-plots"]) == 0
    assert not list(out.glob("*.png")) and (out / "amplitudes.png.stale").exists() and (out / "spec.json").exists()


def test_a_job_that_fails_after_its_figures_were_sent_leaves_no_figure_standing(tmp_path, capsys):
    """The figures are drawn beside the job from IPOPT's spec; when the job fails later (here the drawing's
    rounding breaks the spec), those figures are waited for and set aside with the rest: no figure of a spec
    that was not written stands in the directory."""
    from allocator.cli import main

    out = tmp_path / "o"
    assert main(["allocate", "--out", str(out), "--drawing", "--resolution-um", "0.05"]) == 2
    assert "--resolution-um" in capsys.readouterr().err
    assert not list(out.glob("*.png")) and not (out / "spec.json").exists()
    assert not list(out.glob("*.png.stale"))  # drawn into the job's staging folder, which went with the job
    assert not list(out.glob(".wavetol-staging-*"))


def test_debug_shows_the_traceback_of_an_internal_error_only(monkeypatch, capsys):
    from allocator.cli import build_parser, main

    def bug(args):
        raise ZeroDivisionError("a bug")

    parser = build_parser()
    sub = next(a for a in parser._actions if a.__class__.__name__ == "_SubParsersAction")
    sub.choices["config"].set_defaults(func=bug)
    monkeypatch.setattr("allocator.cli.build_parser", lambda: parser)
    assert main(["config"]) == 1
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "internal error: ZeroDivisionError: a bug" in err and "Traceback" not in err
    assert main(["--debug", "config"]) == 1
    assert "Traceback (most recent call last)" in capsys.readouterr().err
    monkeypatch.setenv("WAVETOL_DEBUG", "1")
    assert main(["config"]) == 1
    assert "Traceback" in capsys.readouterr().err


def test_a_surrogate_of_another_bearing_is_refused(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[operation]\npreload_per_ball_n = 12.0\n")
    import surrogate
    from surrogate.builtin import BUILTIN_FILE

    builtin = os.path.join(os.path.dirname(surrogate.__file__), "data", BUILTIN_FILE)
    p = run("allocate", "--config", str(cfg), "--surrogate", builtin, "--out", str(tmp_path / "o"))
    one_line_error(p, "trained for another bearing")


def test_another_bearing_gets_its_own_surrogate_built_and_cached(tmp_path):
    cfg = tmp_path / "c.toml"
    cfg.write_text("[operation]\npreload_per_ball_n = 12.0\n[limits]\norder_max = 10\n"
                   "speed_range_rpm = [5000.0, 5300.0]\nspeed_points = 3\n[coupling]\navoid = []\n")
    env = dict(os.environ, WAVETOL_CACHE=str(tmp_path / "cache"))
    p = run("allocate", "--config", str(cfg), "--json", "--no-plots", "--out", str(tmp_path / "o"), env=env)
    assert p.returncode == 0, p.stderr
    spec = json.loads(p.stdout)
    assert spec["surrogate"]["source"].startswith("built for this configuration")
    assert [o["order"] for o in spec["parts"]["outer"]["orders"]] == list(range(2, 11))
    cached = list((tmp_path / "cache" / "surrogates").glob("*/surrogate.json.gz"))
    used = Path(spec["surrogate"]["path"])
    assert used in cached and 1 <= len(cached) <= len(GRID_LEVELS)
    # the surrogate used meets its hold-out targets (a coarser grid that missed them was refined, and said so)
    assert meets_targets(WavinessSurrogate.load(used).validation_)
    err = p.stderr
    assert err.count("misses its hold-out targets; refining the grid") == len(cached) - 1
    # the build says what it does even off a terminal: start (runs, where, one-time), progress per 10 %,
    # training, validation
    assert "building the surrogate for this configuration:" in err and "one-time build" in err
    assert all(str(c.parent) in err for c in cached)
    assert "surrogate campaign:" in err and "(100 %)" in err
    assert "training the surrogate" in err and "hold-out runs:" in err and "median_rel" in err
    again = run("allocate", "--config", str(cfg), "--json", "--no-plots", "--out", str(tmp_path / "o2"), env=env)
    assert again.returncode == 0 and json.loads(again.stdout)["parts"] == spec["parts"]
    assert "building the surrogate" not in again.stderr  # reused from the cache


def test_config_prints_every_section():
    p = run("config")
    doc = tomllib.loads(p.stdout)
    assert {"bearing", "operation", "limits", "coupling", "cost", "process"} <= set(doc)


@pytest.mark.parametrize("args, needle", [
    (["allocate", "--radial-limit-um", "-1"], "--radial-limit-um"),
    (["allocate", "--speed-rpm", "6000:4000"], "--speed-rpm"),
    (["allocate", "--speed-rpm", "0:200"], "--speed-rpm"),
    (["allocate", "--avoid-hz", "abc:0.1"], "--avoid-hz"),
    (["allocate", "--avoid-hz", "500:1.5"], "--avoid-hz"),
    (["allocate", "--solver", "gurobi"], "--solver"),
    (["allocate", "--surrogate", "/nope.json"], "file not found"),
    (["verify", "--spec", "/nope.json"], "file not found"),
    (["verify", "--spec", "x.json", "--samples", "0"], "--spec"),
])
def test_bad_allocate_flags(tmp_path, args, needle):
    (tmp_path / "x.json").write_text("{}")
    one_line_error(run(*args, cwd=tmp_path), needle)


def test_the_figures_are_drawn_while_the_cross_check_runs(tmp_path, monkeypatch):
    """With the cross-check beside IPOPT, the figures come from the spec as IPOPT made it (no cross-check yet),
    and they are the final spec's figures; serially they are drawn from the final spec."""
    from allocator.background import parallel_available
    from allocator.cli import main
    from allocator.reports import plots
    from allocator.spec import Spec

    record = tmp_path / "seen.jsonl"  # the figures are drawn in another process: it writes what it saw here
    real = plots.write_figures

    def recording(spec, directory, *args, **kwargs):
        with open(record, "a") as f:
            f.write(json.dumps(spec.solver.cross_check) + "\n")
        return real(spec, directory, *args, **kwargs)

    def seen():
        return [json.loads(line) for line in record.read_text().splitlines()]

    monkeypatch.setattr(plots, "write_figures", recording)
    assert main(["allocate", "--out", str(tmp_path / "beside")]) == 0
    final = Spec.load(tmp_path / "beside" / "spec.json")
    assert final.solver.cross_check["status"] == "optimal"
    assert seen() == ([None] if parallel_available() else [final.solver.cross_check])
    monkeypatch.setenv("WAVETOL_SERIAL", "1")
    assert main(["allocate", "--out", str(tmp_path / "serial")]) == 0
    assert seen()[-1]["status"] == "optimal" and len(seen()) == 2
    for name in ("amplitudes.png", "campbell.png", "budget.png"):
        assert (tmp_path / "beside" / name).read_bytes() == (tmp_path / "serial" / name).read_bytes()
