"""The automatic surrogate build: coarse grid first, refined while the hold-out validation misses its targets."""

from types import SimpleNamespace

import allocator.allocation.autobuild as autobuild
from allocator.allocation.autobuild import GRID_LEVELS, build_grid, build_grids, meets_targets


def _validation(*met):
    return {"outputs": {f"out{i}": {"meets_targets": m} for i, m in enumerate(met)}}


def test_levels_are_coarse_first_and_end_at_the_builtin_resolution():
    grids = build_grids(34, (4000.0, 6000.0))
    assert [len(g.amplitudes) for g in grids] == [a for a, _ in GRID_LEVELS]
    assert [len(g.speeds) for g in grids] == [5, 9, 17]  # 500, 250, 125 rpm over 4000-6000
    runs = [len(g.orders) * len(g.amplitudes) * len(g.speeds) for g in grids]
    assert runs == sorted(runs) and runs[0] == 34 * 4 * 5
    assert len(build_grid(10, (5000.0, 5100.0)).speeds) == 5  # cubic splines need 4 nodes: never fewer than 5


def test_meets_targets_needs_every_output():
    assert meets_targets(_validation(True, True))
    assert not meets_targets(_validation(True, False))
    assert not meets_targets(None) and not meets_targets({})


def test_the_first_grid_that_meets_the_targets_is_used(monkeypatch):
    grids = build_grids(6, (4000.0, 6000.0))
    verdicts = {0: _validation(True, False), 1: _validation(True, True), 2: _validation(True, True)}
    built = []

    def fake_build(system, grid, workers, progress, say):
        level = grids.index(grid)
        built.append(level)
        return SimpleNamespace(validation_=verdicts[level], level=level), f"level{level}"

    monkeypatch.setattr(autobuild, "_build_one", fake_build)
    said = []
    model, where = autobuild.surrogate_for_system(None, grids, report=said.append)
    assert (model.level, where, built) == (1, "level1", [0, 1])
    assert len(said) == 1 and "misses its hold-out targets; refining the grid" in said[0]


def test_the_last_grid_stands_whatever_its_validation(monkeypatch):
    grids = build_grids(6, (4000.0, 6000.0))

    def fake_build(system, grid, workers, progress, say):
        return SimpleNamespace(validation_=_validation(False), level=grids.index(grid)), "x"

    monkeypatch.setattr(autobuild, "_build_one", fake_build)
    model, _ = autobuild.surrogate_for_system(None, grids)
    assert model.level == len(grids) - 1  # its table (printed by the build) shows what it missed


def test_the_grids_of_a_whole_bearing_carry_their_race_and_ball_pattern():
    for source, race, pattern in (("outer", "outer", None), ("inner", "inner", None),
                                  ("ball:forward", "ball", "forward")):
        grids = build_grids(12, (4000.0, 6000.0), source)
        assert {(g.race, g.ball_pattern) for g in grids} == {(race, pattern)}
    keys = {str(build_grids(12, (4000.0, 6000.0), s)[0].as_dict()) for s in ("outer", "inner", "ball:in_phase")}
    assert len(keys) == 3  # one cache entry per part surrogate


def test_a_new_bearing_builds_the_part_surrogates_it_lacks(monkeypatch):
    """A whole-bearing allocation of a bearing with no built-in part surrogates builds every missing one (as the
    outer race's), naming the part in its news; a part surrogate given is used as it is."""
    from dataclasses import replace

    from allocator.allocation import surrogates as pipeline
    from allocator.settings import Settings, with_overrides
    from surrogate.builtin import builtin_surrogate
    from surrogate.physics.system import System

    system = System()
    system = replace(system, bearing=replace(system.bearing, ball_count=9))
    built, said = [], []

    def fake(system_, grids, workers=None, progress=None, report=None, build=True):
        g = grids[0]
        built.append((g.race, g.ball_pattern))
        report(f"building {g.race}")
        return SimpleNamespace(race=g.race), None

    monkeypatch.setattr(pipeline, "surrogate_for_system", fake)
    settings = with_overrides(Settings(), parts=("outer", "inner", "ball"))
    out = pipeline.resolve_part_surrogates(system, settings, report=said.append)
    assert list(out) == ["inner", "ball:in_phase", "ball:forward", "ball:backward"]
    assert built == [("inner", None), ("ball", "in_phase"), ("ball", "forward"), ("ball", "backward")]
    assert said[0] == "inner race's surrogate: building inner" and said[2].startswith("balls' surrogate (ball:fo")
    # Table 1: the built-in part surrogates, nothing built
    built.clear()
    table1 = pipeline.resolve_part_surrogates(System(), settings)
    assert not built and table1["inner"] is builtin_surrogate("inner")
