"""Allocation settings from TOML: defaults, overrides and one-line errors."""

import tomllib
from dataclasses import fields, replace

import pytest

from allocator.config import full_default_toml, load_case
from allocator.settings import AvoidBand, Limits, Settings, settings_from_document
from surrogate.errors import InvalidInputError
from surrogate.physics.system import System


def test_full_default_toml_round_trips():
    doc = tomllib.loads(full_default_toml())
    assert {"bearing", "material", "operation", "limits", "coupling", "cost", "process"} <= set(doc)
    assert settings_from_document(doc) == replace(Settings(), limits=replace(Limits(), forbid_ratio=0.333333))


def test_the_printed_configuration_says_unit_and_range_of_every_key():
    """Every key on a line of its own with a comment ``[unit] meaning; range``, tidy numbers, no sentinel."""
    text = full_default_toml()
    doc = tomllib.loads(text)
    lines = {ln.split("=")[0].strip("# ").strip(): ln for ln in text.splitlines() if "=" in ln and "  # [" in ln}
    for key in ("radial_velocity_limit_mm_s", "order_max", "forbid_ratio", "speed_range_rpm", "ball_count",
                "young_modulus_gpa", "line_limit_um", "floor_um"):
        assert key in lines, key
    assert {f.name for f in fields(Limits)} <= set(lines)
    assert "[mm/s]" in lines["radial_velocity_limit_mm_s"] and lines["radial_velocity_limit_mm_s"].startswith("#")
    assert "[rpm]" in lines["speed_range_rpm"] and "[10, 100000]" in lines["speed_range_rpm"]
    assert doc["limits"]["order_max"] == "4Z+2" and doc["limits"]["forbid_ratio"] == 0.333333
    assert "3333333" not in text and "= 0  #" not in text


def test_order_max_is_a_number_or_a_rule_in_the_ball_count():
    assert Limits().top_order(8) == 34 and Limits(order_max="2Z-1").top_order(10) == 19
    assert Limits(order_max=0).order_max == "4Z+2"  # the old spelling of the default still reads
    assert Limits(order_max=12).order_list(8) == list(range(2, 13))
    for bad in ("4X+2", "0Z", -1, 501):
        with pytest.raises(InvalidInputError, match="^limits.order_max"):
            Limits(order_max=bad)
    with pytest.raises(InvalidInputError, match="must be >= order_min"):
        Limits(order_min=10, order_max="Z-2").order_list(8)


def test_config_file_with_allocation_sections(tmp_path):
    p = tmp_path / "c.toml"
    p.write_text("[operation]\nspeed_rpm = 4000.0\n[limits]\nradial_limit_um = 0.03\nspeed_range_rpm = [3000.0, 5000.0]\n"
                 "[[coupling.avoid]]\nfrequency_hz = 400.0\nmargin = 0.1\n[cost]\nmodel = 'exponential'\n"
                 "[process.floor_per_order_um]\n9 = 0.004\n")
    system, settings = load_case(p)
    assert system.operation.speed_rpm == pytest.approx(4000.0)
    assert settings.limits.radial_limit_um == 0.03 and settings.limits.speed_range_rpm == (3000.0, 5000.0)
    assert settings.coupling.avoid == (AvoidBand(400.0, 0.1),)
    assert settings.cost.model == "exponential"
    assert settings.process.floor(9) == 0.004 and settings.process.floor(8) == settings.process.floor_um
    assert load_case(None) == (System(), Settings())


@pytest.mark.parametrize("doc, needle", [
    ({"limits": {"radial_limit_um": -1}}, "limits.radial_limit_um = -1"),
    ({"limits": {"contact_fraction": 1.5}}, "limits.contact_fraction = 1.5"),
    ({"limits": {"speed_range_rpm": [5000, 3000]}}, "limits.speed_range_rpm"),
    ({"limits": {"speed_range_rpm": 5000}}, "limits.speed_range_rpm"),
    ({"limits": {"orders": [7, 7]}}, "limits.orders"),
    ({"limits": {"bogus": 1}}, "limits.bogus = 1"),
    ({"coupling": {"avoid": [{"frequency_hz": -5}]}}, "coupling.avoid.frequency_hz = -5"),
    ({"coupling": {"avoid": [{"freq": 5}]}}, "coupling.avoid.freq"),
    ({"coupling": {"lines": 7}}, "coupling.lines = 7"),
    ({"cost": {"model": "quadratic"}}, "cost.model = 'quadratic'"),
    ({"cost": {"model": "table", "table": [[0.01, 1.0]]}}, "cost.table"),
    ({"cost": {"model": "table", "table": [[0.01, 1.0], [0.1, 2.0]]}}, "must not rise"),
    ({"process": {"floor_um": 0}}, "process.floor_um = 0"),
    ({"process": {"floor_per_order_um": {"x": 1.0}}}, "process.floor_per_order_um"),
])
def test_bad_settings_are_named(doc, needle):
    with pytest.raises(InvalidInputError) as info:
        settings_from_document(doc)
    assert needle in str(info.value) and "\n" not in str(info.value)


@pytest.mark.parametrize("body, line, start", [
    ("[bearing]\nball_count = 0\n", 2, "bearing.ball_count = 0 is not allowed"),
    ("[bearing]\nball_count = 8\n\n[limits]\naxial_limit_um = 0.002\nradial_limit_um = -1\n", 6,
     "limits.radial_limit_um = -1.0 is not allowed"),
    ("[limits]\nradial_limit_um = 0.02\n[[coupling.avoid]]\nfrequency_hz = 500\n[[coupling.avoid]]\n"
     "frequency_hz = 600\nmargin = 3\n", 7, "coupling.avoid.margin = 3.0 is not allowed"),
    ("[operation]\n# a comment\n  preload_per_ball_n = -5  # N\n", 3, "operation.preload_per_ball_n"),
])
def test_a_configuration_files_errors_name_the_file_and_line(tmp_path, body, line, start):
    """README: a file's errors read ``FILE: line N: what is wrong``; the same TOML given as text names the key
    alone."""
    from allocator.config import load_case
    from surrogate.errors import FileInputError

    path = tmp_path / "case.toml"
    path.write_text(body)
    with pytest.raises(FileInputError) as info:
        load_case(path)
    assert str(info.value).startswith(f"{path}: line {line}: {start}"), str(info.value)
    with pytest.raises(InvalidInputError) as info:
        load_case(body)
    assert str(info.value).startswith(start.split(" = ")[0])
