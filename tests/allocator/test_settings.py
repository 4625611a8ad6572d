"""Allocation settings from TOML: defaults, overrides and one-line errors."""

import tomllib

import pytest

from allocator.config import full_default_toml, load_case
from allocator.settings import AvoidBand, Settings, settings_from_document
from surrogate.errors import InvalidInputError
from surrogate.physics.system import System


def test_full_default_toml_round_trips():
    doc = tomllib.loads(full_default_toml())
    assert {"bearing", "material", "operation", "limits", "coupling", "cost", "process"} <= set(doc)
    assert settings_from_document(doc) == Settings()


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
