"""The machine's rotor from ROSS (docs/model.md section 10): the own shaft against the 3-DOF model, the
[rotor] section, its modes as coupled bands, ``wavetol rotor``, and the refusal without the extra."""

import json
import sys
import warnings
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("ross", reason='the rotor extra (pip install ".[rotor]") is part of the test extra')

import allocator  # noqa: E402
from allocator.config import load_case  # noqa: E402
from allocator.errors import CrossCheckWarning  # noqa: E402
from allocator.rotor import crossings, own_shaft, rotor_from_document, rotor_modes  # noqa: E402
from surrogate.errors import InvalidInputError  # noqa: E402
from surrogate.physics.assembly import Assembly, static_equilibrium  # noqa: E402
from surrogate.physics.system import System  # noqa: E402

FLEXIBLE = (Path(__file__).resolve().parents[1] / "data" / "rotor" / "flexible_rotor.toml").read_text()


def test_the_own_shaft_as_a_short_stiff_rotor_has_the_3dof_shafts_modes():
    """Table 1's shaft as a stiff steel cylinder of its mass on wavetol's bearing stiffness: its first radial
    (cylindrical) mode within 0.5 % of the 3-DOF shaft's 208.99 Hz (the cylinder's own flexibility in series:
    -0.27 %), the axial one of 81.71 Hz too; the forward and backward conical modes split with speed."""
    system = System()
    eq = static_equilibrium(Assembly.build(system))
    modes = rotor_modes(system, speeds_rpm=[4000.0, 6000.0])
    assert modes.mass_kg == pytest.approx(56.07, rel=1e-9)
    cyl = [m for m in modes.modes if m.kind == "cylindrical"]
    axial = [m for m in modes.modes if m.kind == "axial"]
    assert len(cyl) == 2 and {m.whirl for m in cyl} == {"forward", "backward"}
    for m in cyl:
        assert m.frequency_hz[0] == pytest.approx(eq.natural_frequency("radial"), rel=5e-3)
    assert axial[0].frequency_hz[0] == pytest.approx(eq.natural_frequency("axial"), rel=5e-3)
    conical = {m.whirl: m.frequency_hz for m in modes.modes if m.kind == "conical"}
    assert conical["forward"][1] > conical["forward"][0] and conical["backward"][1] < conical["backward"][0]


def test_the_flexible_rotor_has_its_first_bending_mode_in_the_first_ball_pass_band():
    system, settings = load_case(FLEXIBLE)
    assert settings.rotor is not None and settings.rotor.bearing_stations == (0, 10)
    modes = rotor_modes(system, settings.rotor, np.linspace(4000, 6000, 11))
    first = next(m for m in modes.modes if m.kind != "axial")
    assert first.kind == "bending" and 228.0 < first.frequency_hz[0] < 343.0
    bpfo_per_rpm = 285.6333 / 5000
    met = [c for c in crossings(modes, bpfo_per_rpm, 3) if c["kind"] == "bending" and c["line"] == 1]
    assert met and all(4300 < c["speed_rpm"] < 4550 for c in met)
    # the crossing: the line's frequency equals the mode's there
    for c in met:
        assert c["frequency_hz"] == pytest.approx(bpfo_per_rpm * c["speed_rpm"], rel=1e-3)


@pytest.mark.parametrize("body, field", [
    ({"bearing_stations": [0, 4]}, "rotor.shaft"),
    ({"shaft": [{"length_mm": 50.0}], "bearing_stations": [0, 1]}, "rotor.shaft[0]"),
    ({"shaft": [{"length_mm": 50.0, "outer_diameter_mm": 40.0, "inner_diameter_mm": 45.0}],
      "bearing_stations": [0, 1]}, "rotor.shaft[0].inner_diameter_mm"),
    ({"shaft": [{"length_mm": 50.0, "outer_diameter_mm": 40.0}], "bearing_stations": [0, 3]}, "rotor.bearing_stations"),
    ({"shaft": [{"length_mm": 50.0, "outer_diameter_mm": 40.0}], "bearing_stations": [0, 1],
      "disc": [{"station": 1, "mass_kg": -2.0}]}, "rotor.disc[0].mass_kg"),
    ({"shaft": [{"length_mm": 50.0, "outer_diameter_mm": 40.0}], "bearing_stations": [0, 1], "discs": []},
     "rotor.discs"),
])
def test_a_bad_rotor_table_is_refused_naming_the_key(body, field):
    with pytest.raises(InvalidInputError) as info:
        rotor_from_document(body)
    assert info.value.field == field


def test_a_rotor_saved_by_ross_is_read_with_wavetols_bearings_at_its_nodes(tmp_path):
    from allocator.rotor import ross_rotor

    system, settings = load_case(FLEXIBLE)
    path = tmp_path / "saved_rotor.toml"
    ross_rotor(system, settings.rotor).save(str(path))
    text = FLEXIBLE[:FLEXIBLE.index("[rotor]")] + f'[rotor]\nross_file = "{path}"\n'
    system2, settings2 = load_case(text)
    assert settings2.rotor.ross_file == str(path.resolve())
    speeds = [4000.0, 6000.0]
    a, b = rotor_modes(system, settings.rotor, speeds), rotor_modes(system2, settings2.rotor, speeds)
    assert [m.kind for m in a.modes] == [m.kind for m in b.modes]
    for m, n in zip(a.modes, b.modes):
        assert n.frequency_hz == pytest.approx(m.frequency_hz, rel=1e-9)
    with pytest.raises(InvalidInputError, match="rotor.ross_file.*saved by ROSS"):
        load_case(text.replace(str(path), str(tmp_path / "none.toml")))
    with pytest.raises(InvalidInputError, match="rotor.density_kg_m3.*beside rotor.ross_file"):
        load_case(text + "density_kg_m3 = 7800.0\n")


def test_a_rotor_with_the_wrong_number_of_bearing_stations_is_refused():
    text = FLEXIBLE.replace("bearing_stations = [0, 10]", "bearing_stations = [0]")
    system, settings = load_case(text)
    with pytest.raises(InvalidInputError, match="rotor.bearing_stations.*each of the 2 bearing"):
        rotor_modes(system, settings.rotor)


def test_without_the_extra_every_rotor_feature_is_a_one_line_refusal(monkeypatch):
    monkeypatch.setitem(sys.modules, "ross", None)  # what an environment without ROSS gives on import
    with pytest.raises(InvalidInputError, match=r'optional extra: pip install "\.\[rotor\]"'):
        rotor_modes(System())


def test_the_rotor_command_prints_modes_per_speed_and_writes_the_campbell_diagram(tmp_path, capsys):
    """The command in this process (ROSS imported once for the module; a fresh process adds its 6.6 s import,
    which benchmarks/bench_rotor.py measures)."""
    from allocator.cli import main

    cfg = tmp_path / "rotor.toml"
    cfg.write_text(FLEXIBLE)
    assert main(["rotor", "--config", str(cfg), "--speed-points", "5", "--out", str(tmp_path), "--json"]) == 0
    doc = json.loads(capsys.readouterr().out)  # the only thing on stdout
    assert doc["speeds_rpm"] == [4000.0, 4500.0, 5000.0, 5500.0, 6000.0]
    assert all(len(m["frequency_hz"]) == 5 and m["whirl"] in ("forward", "backward", "none") for m in doc["modes"])
    assert {"bending", "conical", "axial"} <= {m["kind"] for m in doc["modes"]}
    assert any(c["line"] == 1 and c["kind"] == "bending" for c in doc["crossings"])
    assert (tmp_path / "rotor_campbell.png").stat().st_size > 10_000
    assert main(["rotor", "--config", str(cfg), "--speed-points", "3", "--no-plots"]) == 0
    text = capsys.readouterr().out
    assert "modes [Hz] by speed" in text and "line l = 1 meets mode" in text and "bending" in text
    assert main(["rotor", "--speed-points", "1"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--speed-points = 1" in err


@pytest.mark.slow
def test_the_allocation_forbids_the_orders_whose_line_crosses_the_bending_mode_and_verify_passes(tmp_path,
                                                                                                 monkeypatch):
    monkeypatch.setenv("WAVETOL_CACHE", str(tmp_path / "cache"))
    system, settings = load_case(FLEXIBLE)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", CrossCheckWarning)  # (recorded in the spec)
        a = allocator.allocate(system, settings)
    spec = a.spec
    bands = [b for b in spec.forbidden_frequencies if b.source.startswith("rotor mode")]
    bending = [b for b in bands if "bending" in b.source and "l = 1" in b.source]
    assert bending and all("at 44" in b.source for b in bending)  # the crossing speed, about 4420 rpm
    forbidden = {f.order: f for f in spec.part("outer").forbidden_orders}
    assert {7, 9} <= set(forbidden) and "coupling" in forbidden[7].reason
    assert not any(b.source.startswith("natural") for b in spec.forbidden_frequencies)  # the rotor's replace them
    result = allocator.verify(spec, samples=10, seed=0)
    assert result.passed, result
