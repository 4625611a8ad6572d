"""``wavetol simulate --rig`` (docs/model.md section 11): the bands in the table and JSON, the refusal without a
[test_rig], and the allocation's refusal of rig limits (not budgeted yet)."""

import pytest

from surrogate.errors import InvalidInputError


def test_simulate_rig_prints_the_bands_and_the_allocation_refuses_rig_limits_for_now(tmp_path):
    import json
    import shutil
    import subprocess
    import sys

    import allocator
    from allocator.config import load_case

    cmd = [shutil.which("wavetol")] if shutil.which("wavetol") else [sys.executable, "-m", "allocator"]
    cfg = tmp_path / "rig.toml"
    cfg.write_text('[test_rig]\nstandard = "ISO 15242-3"\naxial_load_n = 100.0\nouter_ring_mass_kg = 0.12\n'
                   "medium_um_s = 40.0\n")
    done = subprocess.run(cmd + ["simulate", "--rig", "--config", str(cfg), "--orders", "41", "--amplitude-um", "0.01",
                                 "--json"], capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    doc = json.loads(done.stdout)
    assert doc["test_rig"]["speed_rpm"] == 1800.0 and doc["runs"][0]["speed_rpm"] == 1800.0
    assert [b["name"] for b in doc["test_rig"]["bands"]] == ["low", "medium", "high"]
    assert doc["runs"][0]["band_velocities_um_s"]["medium"] == pytest.approx(23.2055, rel=1e-3)
    text = subprocess.run(cmd + ["simulate", "--rig", "--config", str(cfg), "--orders", "41", "--amplitude-um",
                                 "0.01"], capture_output=True, text=True, timeout=300).stdout
    assert "medium 300-1800 Hz" in text and "limits [um/s]: medium 40" in text
    bare = subprocess.run(cmd + ["simulate", "--rig", "--orders", "41"], capture_output=True, text=True, timeout=300)
    assert bare.returncode == 2 and "needs a [test_rig] section" in bare.stderr and bare.stderr.count("\n") == 1
    with pytest.raises(InvalidInputError, match="test_rig.medium_um_s.*cannot be allocated yet"):
        allocator.allocate(*load_case(str(cfg)))
