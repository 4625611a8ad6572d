"""The coupling check at the natural frequency each speed has (docs/model.md section 3.2): balls with mass soften
a lightly preloaded shaft as the speed rises, so its modes bend on the Campbell diagram and a line may meet a mode
at a speed where the massless mode lies outside the margin."""

import dataclasses

import numpy as np
import pytest

from allocator.allocation.combination import Kind
from allocator.allocation.constraints import coupled_bands
from allocator.allocation.problem import AllocationProblem
from allocator.settings import Settings
from surrogate.builtin import builtin_surrogate
from surrogate.physics.assembly import Assembly, static_equilibrium
from surrogate.physics.kinematics import frequencies
from surrogate.physics.speed import modes_along, speed_equilibrium
from surrogate.physics.system import RPM, System


def table1_bands(speed_range_rpm):
    system, settings = System(), Settings()
    settings = dataclasses.replace(settings, limits=dataclasses.replace(settings.limits,
                                                                         speed_range_rpm=speed_range_rpm))
    eq = static_equilibrium(Assembly.build(system))
    bpfo_per_rpm = frequencies(system.bearing, RPM).bpfo
    return system, settings, coupled_bands(system, settings, eq, bpfo_per_rpm), bpfo_per_rpm


def test_on_table_1s_range_no_line_comes_near_a_mode_at_speed_and_the_bands_stay_as_they_were():
    """4000-6000 rpm: the radial mode at speed (183-162 Hz) lies further below the first line (228-343 Hz) than
    the massless one (209 Hz): the bands are the massless modes' and the avoided one, as before."""
    _, _, bands, _ = table1_bands((4000.0, 6000.0))
    assert [b["source"] for b in bands] == ["natural radial mode", "natural axial mode", "coupling.avoid[0]"]


def test_a_line_that_meets_the_softened_mode_is_checked_where_the_massless_mode_is_not():
    """3100-3400 rpm: the first line (177-194 Hz) never enters the massless mode's band (198.5-219.4 Hz), but
    meets the mode at speed near 3355 rpm, where the balls' centrifugal force has softened it to 191.8 Hz: that
    band is added, at the frequency the balls balanced at that speed give, and the allocation checks the line
    there."""
    system, settings, bands, bpfo_per_rpm = table1_bands((3100.0, 3400.0))
    massless = next(b for b in bands if b["source"] == "natural radial mode")
    assert 3400 * bpfo_per_rpm < massless["low_hz"]
    (at_speed,) = [b for b in bands if "at speed" in b["source"]]
    s = at_speed["crossing_speed_rpm"]
    assert at_speed["source"] == f"natural radial mode at speed (balls with mass) met by l = 1 at {s:.0f} rpm"
    state = speed_equilibrium(Assembly.build(system), s)
    radial = [m["frequency_hz"] for m in state.natural_frequencies_hz if m["kind"] == "radial"]
    assert at_speed["frequency_hz"] == pytest.approx(np.mean(radial), rel=1e-4)
    assert abs(s * bpfo_per_rpm - at_speed["frequency_hz"]) < 0.01 * at_speed["frequency_hz"]
    assert at_speed["directions"] == ("radial",)
    problem = AllocationProblem(system, builtin_surrogate(), settings)
    checks = [c for c in problem.constraints if c.kind == Kind.COUPLING and c.detail["band"] == at_speed["source"]]
    assert checks and all(c.detail["line"] == 1 and c.detail["direction"] == "radial" for c in checks)
    assert all(at_speed["low_hz"] <= c.detail["frequency_hz"] <= at_speed["high_hz"] for c in checks)


def test_the_modes_followed_between_the_balanced_speeds_are_the_balanced_modes():
    asm = Assembly.build(System())
    speeds = np.linspace(4000.0, 6000.0, 17)
    followed = modes_along(asm, speeds, nodes=9)
    for s, f in zip(speeds[1::4], followed["radial"][1::4]):
        direct = sorted(m["frequency_hz"] for m in speed_equilibrium(asm, s).natural_frequencies_hz
                        if m["kind"] == "radial")
        assert f == pytest.approx(direct, rel=1e-4)
