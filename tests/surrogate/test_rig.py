"""The ISO 15242 test rig as a bearing system (docs/model.md section 11): band velocities at the transducer
against the closed form of the rig's linear response, and the [test_rig] section's checks."""

import math

import pytest

import surrogate
from surrogate.errors import InvalidInputError
from surrogate.physics.assembly import Assembly, static_equilibrium
from surrogate.physics.rig import BANDS_HZ, band_velocities_um_s, rig_from_document, rig_system
from surrogate.physics.system import RPM, System

RIG = {"standard": "ISO 15242-3", "axial_load_n": 100.0, "outer_ring_mass_kg": 0.12, "transducer_angle_deg": 30.0}


def closed_form_um_s(system, order, amplitude):
    """Outer-race order k = l Z +/- 1 on an axisymmetric bearing: the waviness force is the bearing's radial
    stiffness times the amplitude (the waviness enters each ball's approach as the ring's displacement does), so
    the outer ring whirls on a circle of radius A K / |K - m w^2 + i w c|; one transducer at any angle reads it
    as a sine of that amplitude, RMS velocity w r / sqrt(2)."""
    asm = Assembly.build(system)
    eq = static_equilibrium(asm)
    k, c, m = eq.stiffness[0, 0], eq.damping[0, 0], system.operation.shaft_mass
    z = system.bearing.ball_count
    l = round(order / z)
    w = 2 * math.pi * l * surrogate.physics.kinematics.frequencies(system.bearing, system.operation.speed).bpfo
    r = amplitude * k / abs(k - m * w * w + 1j * w * c)
    return w * r / math.sqrt(2) * 1e6, w / (2 * math.pi)


def test_band_velocities_match_the_closed_form_in_three_bands():
    rig = rig_from_document(RIG)
    system = rig_system(System(), rig)
    assert system.bearing.arrangement == "single" and system.operation.axial_load == 100.0
    amp = 0.01e-6
    orders = (7, 41, 145)  # lines at 102.8, 514.1 and 1850.9 Hz: low, medium, high
    sim = surrogate.simulate(system, [surrogate.Run(surrogate.Waviness((k,), (amp,), (0.4,)), 1800 * RPM)
                                      for k in orders])
    seen = set()
    for k, res in zip(orders, sim.results):
        assert res.converged and res.method == "periodic"
        bands = band_velocities_um_s(res.lines, rig.transducer_angle_deg)
        want, f = closed_form_um_s(system, k, amp)
        name = next(n for n, lo, hi in BANDS_HZ if lo <= f < hi)
        seen.add(name)
        assert bands[name] == pytest.approx(want, rel=0.02), (k, bands, want)
        assert sum(bands.values()) == pytest.approx(bands[name], rel=0.01)  # one line, one band
    assert seen == {"low", "medium", "high"}


def test_a_rig_without_its_load_or_mass_or_with_a_bad_key_is_refused():
    for body, field in (({"outer_ring_mass_kg": 0.1}, "test_rig.axial_load_n"),
                        ({"axial_load_n": 10.0}, "test_rig.outer_ring_mass_kg"),
                        ({**RIG, "speed": 1800}, "test_rig.speed"),
                        ({**RIG, "axial_load_n": -1.0}, "test_rig.axial_load_n"),
                        ({**RIG, "high_um_s": 0.0}, "test_rig.high_um_s")):
        with pytest.raises(InvalidInputError) as info:
            rig_from_document(body)
        assert info.value.field == field

