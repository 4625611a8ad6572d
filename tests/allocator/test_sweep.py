"""What-if sweeps: warm-started limit sweeps, structural sweeps, infeasible points recorded."""

import csv
import io
import json
import shutil
import subprocess

import pytest

from allocator.settings import Settings
from allocator.sweeps import sweep, sweep_csv
from surrogate.errors import InvalidInputError
from surrogate.physics.system import System

WAVETOL = shutil.which("wavetol")


def test_radial_limit_sweep_is_monotone_and_records_infeasible_points():
    res = sweep("radial_limit_um", [0.001, 0.01, 0.02, 0.04], System(), Settings())
    rows = res.rows
    assert rows[0]["status"].startswith("infeasible") and "radial_limit_um" in rows[0]["status"]
    costs = [r["cost"] for r in rows[1:]]
    assert all(b <= a for a, b in zip(costs, costs[1:])), "a looser limit never costs more"
    assert all(r["cost_uniform"] > r["cost"] for r in rows[1:])
    assert 7 in rows[1]["forbidden_orders"]
    table = list(csv.DictReader(io.StringIO(sweep_csv(res))))
    assert len(table) == 4 and table[0]["cost"] == "" and float(table[2]["A9_um"]) > float(table[1]["A9_um"])


def test_avoided_frequency_sweep_moves_the_coupling():
    res = sweep("avoid_hz", [450.0, 700.0], System(), Settings())
    a450, a700 = (r["amplitudes_um"] for r in res.rows)
    # 450 Hz meets the l = 2 line at 4725 rpm (orders 15, 17), 700 Hz the l = 2 line above the range only
    assert a450[15] < a700[15]


def test_unknown_parameter():
    with pytest.raises(InvalidInputError, match="^param = 'colour'"):
        sweep("colour", [1.0], System(), Settings())


def test_cli_sweep_writes_table_and_plots(tmp_path):
    p = subprocess.run([WAVETOL, "sweep", "--param", "axial_limit_um", "--values", "0.002:0.004:3", "--out",
                        str(tmp_path)], capture_output=True, text=True, timeout=300)
    assert p.returncode == 0, p.stderr
    for name in ("sweep.csv", "sweep.json", "sweep.png", "sweep.svg"):
        assert (tmp_path / name).exists()
    assert len(json.loads((tmp_path / "sweep.json").read_text())["rows"]) == 3
    bad = subprocess.run([WAVETOL, "sweep", "--param", "colour", "--values", "1,2"], capture_output=True, text=True)
    assert bad.returncode == 2 and "--param" in bad.stderr and len(bad.stderr.strip().splitlines()) == 1


@pytest.mark.slow
def test_preload_sweep_builds_a_surrogate_per_system(tmp_path, monkeypatch):
    """A new preload is a new system: its surrogate is built (small grid here) and cached."""
    from allocator.config import load_case

    monkeypatch.setenv("WAVETOL_CACHE", str(tmp_path / "cache"))
    cfg = tmp_path / "c.toml"
    cfg.write_text("[limits]\norder_max = 10\nspeed_range_rpm = [5000.0, 5300.0]\nspeed_points = 3\n"
                   "[coupling]\navoid = []\n")
    system, settings = load_case(cfg)
    res = sweep("preload_per_ball_n", [12.0, 16.0], system, settings)
    assert [r["status"] for r in res.rows] == ["optimal", "optimal"]
    from surrogate.model import WavinessSurrogate

    cached = [WavinessSurrogate.load(p) for p in (tmp_path / "cache" / "surrogates").glob("*/surrogate.json.gz")]
    assert len({m.system_hash_ for m in cached}) == 2  # one system each (a grid refined for it adds files)
    # a stiffer preload moves the radial resonance up, towards the speed range: orders 7 and 9 get tighter
    a12, a16 = (r["amplitudes_um"] for r in res.rows)
    assert a16[9] < a12[9]


def test_a_wider_speed_range_never_costs_less():
    """Every speed a narrower range checks stays checked in a wider one (same grid step, band edges exact)."""
    res = sweep("speed_max_rpm", [5500.0, 6000.0, 6500.0, 7000.0], System(), Settings())
    costs = [r["cost"] for r in res.rows]
    assert all(r["status"] == "optimal" for r in res.rows)
    assert all(b >= a * (1 - 1e-9) for a, b in zip(costs, costs[1:])), costs
