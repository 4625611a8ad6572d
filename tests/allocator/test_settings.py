"""Allocation settings from TOML: defaults, overrides and one-line errors."""

import tomllib
from dataclasses import fields, replace

import pytest

from allocator.config import full_default_toml, load_case
from allocator.settings import AvoidBand, Limits, Settings, settings_from_document, with_overrides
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


def test_explicit_lists_have_caps_with_their_reasons(tmp_path):
    """4,000 listed speeds took 3.6 GB, 300 avoided bands 2.65 GB, a sweep of 1,000 values or a catalog of 300
    processes ran unbounded: each list has a cap, stated with why, refused before any work."""
    from allocator.allocation.catalog import MAX_PROCESSES, load_catalog
    from allocator.settings import MAX_AVOID_BANDS, MAX_SPEEDS, Coupling, Limits
    from allocator.sweeps import MAX_VALUES, sweep

    with pytest.raises(InvalidInputError, match=f"^limits.speeds_rpm = '{MAX_SPEEDS + 1} speeds'.*at most"):
        Limits(speeds_rpm=tuple(4000.0 + i for i in range(MAX_SPEEDS + 1)))
    assert len(Limits(speeds_rpm=tuple(4000.0 + i for i in range(MAX_SPEEDS))).speeds_rpm) == MAX_SPEEDS
    with pytest.raises(InvalidInputError, match="^coupling.avoid = '51 bands'"):
        Coupling(avoid=tuple(AvoidBand(500.0 + i, 0.01) for i in range(MAX_AVOID_BANDS + 1)))
    with pytest.raises(InvalidInputError, match=f"^values = '{MAX_VALUES + 1} values'"):
        sweep("radial_limit_um", [0.02] * (MAX_VALUES + 1))
    cat = tmp_path / "c.toml"
    cat.write_text("".join(f'[[process]]\nname = "p{i}"\nrelative_cost = 1.0\n'
                           'bands = [{upr = [1, 500], amplitude_um = 0.1}]\n' for i in range(MAX_PROCESSES + 1)))
    with pytest.raises(InvalidInputError, match="lists 51 \\[\\[process\\]\\]; at most 50"):
        load_catalog(cat)


@pytest.mark.parametrize("key", ["radial_limit_um", "axial_limit_um", "roundness_limit_um"])
def test_a_limit_below_a_picometre_is_refused_by_name(key):
    """5e-324 um (the smallest float) made the normalised constraints infinite and the convex solver fail on NaN:
    no requirement goes below SMALLEST_LIMIT."""
    from allocator.settings import SMALLEST_LIMIT

    with pytest.raises(InvalidInputError, match=r"must lie in \[1e-06, ") as exc:
        with_overrides(Settings(), **{key: 5e-324})
    assert exc.value.field == f"limits.{key}" and SMALLEST_LIMIT == 1e-6
    assert getattr(with_overrides(Settings(), **{key: SMALLEST_LIMIT}).limits, key) == SMALLEST_LIMIT


def test_an_order_rule_past_the_highest_order_is_refused_by_its_key():
    """order_max = "100Z" gave order 800 for 8 balls, refused deep in a surrogate build as '--orders = 800' (a flag
    the user never gave): the rule is refused by its own key, before any work."""
    limits = with_overrides(Settings(), order_max="100Z").limits
    with pytest.raises(InvalidInputError, match=r"100Z = 800' is not allowed: must give orders up to 500") as exc:
        limits.order_list(8)
    assert exc.value.field == "limits.order_max"
    assert with_overrides(Settings(), order_max="62Z+4").limits.order_list(8)[-1] == 500


def test_an_exponential_cost_scale_that_underflows_is_refused_by_its_key():
    """scale_um = 1e-9 made exp(-A / scale) 0 at every amplitude: IPOPT ended on a NaN cost, the spec was written
    with "objective": NaN, and the report crashed. Below 1e-4 um it is refused, with the reason."""
    from allocator.settings import CostModel

    with pytest.raises(InvalidInputError, match=r"^cost.scale_um = 1e-09 is not allowed: .*underflows"):
        CostModel(model="exponential", scale_um=1e-9)
    assert CostModel(model="exponential", scale_um=2e-4).scale_um == 2e-4
