"""Bearing kinds: deep-groove bearings with clearance, single bearings, no preload (docs/model.md section 3.1).

Checked against closed forms and a published example, not against the code's own numbers: the ISO/TS 16281 worked
example, the load zone of a radially loaded bearing with clearance (Q_j = K (delta_r cos psi_j - P_d / 2)^1.5),
the free contact angle and the pure axial load of a bearing with clearance (Harris), the preloaded contact angle.
"""

import dataclasses
import math
from pathlib import Path

import numpy as np
import pytest
from scipy.optimize import brentq

import surrogate
from surrogate.errors import InvalidInputError
from surrogate.physics.assembly import Assembly, _refuse_unseated, static_equilibrium
from surrogate.physics.config import load_config, system_hash
from surrogate.physics.system import DEG, MM, Bearing, Operation, System

ISO_EXAMPLE = (Path(__file__).resolve().parents[1] / "data" / "kinds" / "iso_ts_16281_example.toml").read_text()


def deep_groove(clearance_um=15.0, radial_n=500.0, axial_n=0.0, arrangement="single", preload_n=None, **bearing):
    b = Bearing(kind="deep_groove", arrangement=arrangement, ball_count=9, ball_diameter=7.94 * MM,
                pitch_diameter=39.04 * MM, inner_groove_radius=0.52 * 7.94 * MM, outer_groove_radius=0.53 * 7.94 * MM,
                bore_diameter=25 * MM, inner_ring_diameter=31.1 * MM, outer_ring_diameter=46.98 * MM,
                radial_clearance=clearance_um * 1e-6, **bearing)
    return System(bearing=b, operation=Operation(radial_load=radial_n, axial_load=axial_n, speed=1800 * surrogate.RPM,
                                                 shaft_mass=10.0, preload_per_ball=preload_n))


def test_the_iso_ts_16281_example_single_deep_groove_bearing():
    """Z = 7, D = 11.5 mm, d_m = 43.5 mm, groove radii 0.52 D / 0.53 D, zero clearance, 1000 N radial: the
    standard's worked example states 1.0542e10 N/m^1.5 and 15.11 um."""
    st = surrogate.static_state(load_config(ISO_EXAMPLE))
    assert st.spring_constant_n_m1_5["series"] == pytest.approx(1.0542e10, rel=5e-3)
    assert st.radial_deflection_um == pytest.approx(15.11, rel=5e-3)
    # force balance on the loaded balls, and the exact elliptic integrals within 1 % of the example
    loads = np.array([b.inner_load_n for b in st.balls])
    psi = np.radians([b.angle_deg for b in st.balls])
    assert np.sum(loads * np.cos(psi)) == pytest.approx(1000.0, rel=1e-9)
    assert st.loaded_balls == 3 and len(st.balls) == 7
    exact = surrogate.static_state(dataclasses.replace(
        load_config(ISO_EXAMPLE), bearing=dataclasses.replace(load_config(ISO_EXAMPLE).bearing, contact_method="exact")))
    assert exact.radial_deflection_um == pytest.approx(15.11, rel=1e-2)
    assert exact.radial_deflection_um > st.radial_deflection_um  # the exact constant is 0.8 % softer


def test_the_load_zone_of_a_radially_loaded_bearing_with_clearance_is_the_closed_form():
    """With contact angle 0 the approach of ball j is delta_r cos psi_j - P_d / 2 exactly: Q_j = K (...)^1.5 inside
    the load zone |psi| < acos(P_d / (2 delta_r)), nothing outside."""
    system = deep_groove(clearance_um=15.0, radial_n=500.0)
    asm = Assembly.build(system)
    eq = static_equilibrium(asm)
    x = eq.displacement[0]
    psi = asm.ball_angles()
    expected = asm.hertz_constant * np.maximum(x * np.cos(psi) - 7.5e-6, 0.0) ** 1.5
    np.testing.assert_allclose(eq.ball_loads[0], expected, rtol=1e-9, atol=1e-9)
    assert eq.ball_loads.shape == (1, 9) and eq.displacement[1] == pytest.approx(0.0, abs=1e-15)
    zone = math.degrees(math.acos(7.5e-6 / x))
    loaded = np.degrees(np.abs(np.angle(np.exp(1j * psi))))[eq.ball_loads[0] > 0]
    assert loaded.max() < zone < 80.0  # balls at 0 and +/-40 deg carry, the zone ends before 80 deg
    assert np.sum(eq.ball_loads[0] * np.cos(psi)) == pytest.approx(500.0, rel=1e-9)


def test_clearance_sets_the_free_contact_angle_and_an_axial_load_the_harris_angle():
    """cos alpha_f = 1 - P_d / (2 A_0); under a pure axial load F_a every ball takes alpha with
    F_a / (Z K A_0^1.5) = sin alpha (cos alpha_f / cos alpha - 1)^1.5 (Harris, Rolling Bearing Analysis)."""
    system = deep_groove(clearance_um=15.0, radial_n=0.0, axial_n=500.0)
    b = system.bearing
    a0 = b.groove_centre_distance
    free = math.acos(1.0 - 15e-6 / (2 * a0))
    assert b.free_contact_angle == pytest.approx(free, rel=1e-12)
    asm = Assembly.build(system)
    eq = static_equilibrium(asm)
    k, z = asm.hertz_constant, b.ball_count
    alpha = brentq(lambda a: z * k * a0 ** 1.5 * math.sin(a) * (math.cos(free) / math.cos(a) - 1) ** 1.5 - 500.0,
                   free + 1e-9, 1.2)
    np.testing.assert_allclose(eq.contact_angles[0], alpha, rtol=1e-8)
    np.testing.assert_allclose(eq.ball_loads[0], 500.0 / (z * math.sin(alpha)), rtol=1e-8)
    st = surrogate.static_state(system)
    assert st.loaded_contact_angle_deg == pytest.approx(math.degrees(alpha), rel=1e-8)
    assert st.loaded_contact_angle_deg > 12.0  # 15 um of clearance opens 11.1 deg, the load some more


def test_a_preloaded_deep_groove_pair_takes_its_angle_from_clearance_and_preload():
    """A pair pushed together by Q_0 per ball: A_0 + delta_0 = (A_0 - P_d / 2) / cos alpha."""
    system = deep_groove(clearance_um=15.0, radial_n=0.0, arrangement="pair", preload_n=20.0)
    asm = Assembly.build(system)
    eq = static_equilibrium(asm)
    a0 = system.bearing.groove_centre_distance
    alpha = math.acos((a0 - 7.5e-6) / (a0 + asm.preload_deflection))
    np.testing.assert_allclose(eq.ball_loads, 20.0, rtol=1e-9)
    np.testing.assert_allclose(np.abs(eq.contact_angles), alpha, rtol=1e-9)
    assert not eq.load_zone and eq.reference(asm).load == 20.0 and eq.ball_loads.shape == (2, 9)


def test_a_single_angular_contact_bearing_seated_by_its_axial_load():
    """No preload, an axial load: every ball carries F_a / (Z sin alpha), alpha from the approach."""
    b = Bearing(arrangement="single")
    system = System(bearing=b, operation=Operation(axial_load=200.0))
    assert system.operation.preload_per_ball == 0.0
    asm = Assembly.build(system)
    eq = static_equilibrium(asm)
    alpha = eq.contact_angles[0]
    ref = eq.reference(asm)  # every ball loaded alike: the reference is that load, approach and angle
    assert not eq.load_zone and ref.load == pytest.approx(eq.ball_loads.min(), rel=1e-12)
    assert ref.contact_angle == pytest.approx(alpha.min(), rel=1e-9)
    np.testing.assert_allclose(eq.ball_loads[0] * np.sin(alpha) * 8, 200.0, rtol=1e-9)
    # the approach: A = A_0 cos alpha_0 / cos alpha (the in-plane distance kept), delta = A - A_0
    delta = asm.a0 * (math.cos(15 * DEG) / np.cos(alpha) - 1.0)
    np.testing.assert_allclose(eq.ball_loads[0], asm.hertz_constant * delta ** 1.5, rtol=1e-8)


def test_the_kinds_defaults_and_the_hash_of_systems_that_do_not_use_them():
    assert System().operation.preload_per_ball == 10.0 and System().bearing.contact_angle == pytest.approx(15 * DEG)
    dg = deep_groove()
    assert dg.bearing.contact_angle == 0.0 and dg.operation.preload_per_ball == 0.0
    # the built-in surrogate was cached before the keys existed: its hash is the Table 1 system's still
    assert surrogate.builtin_surrogate().system_hash_ == system_hash(System())
    assert system_hash(System(bearing=Bearing(contact_method="hamrock_brewe"))) != system_hash(System())
    assert load_config(ISO_EXAMPLE) == load_config(ISO_EXAMPLE)  # (round trip through the document)
    from surrogate.physics.config import system_from_document, system_to_document
    assert system_to_document(system_from_document(system_to_document(dg))) == system_to_document(dg)


@pytest.mark.parametrize("make, field, allowed", [
    (lambda: System(operation=Operation(preload_per_ball=0.0)), "operation.preload_per_ball_n", "no load seats"),
    (lambda: System(bearing=Bearing(arrangement="single")), "operation.axial_load_n", "only an axial load"),
    (lambda: System(bearing=Bearing(arrangement="single"), operation=Operation(axial_load=10.0, preload_per_ball=5.0)),
     "operation.preload_per_ball_n", "no opposed bearing"),
    (lambda: System(bearing=Bearing(arrangement="single"), operation=Operation(axial_load=10.0, wavy_bearings=(2,))),
     "operation.wavy_bearings", "must be [1]"),
    (lambda: Bearing(radial_clearance=5e-6), "bearing.radial_clearance_um", "must be 0 for angular-contact"),
    (lambda: Bearing(kind="deep_groove", contact_angle=10 * DEG), "bearing.contact_angle_deg", "must be 0 for a deep"),
    (lambda: Bearing(kind="deep_groove", radial_clearance=450e-6), "bearing.radial_clearance_um", "free contact angle"),
    (lambda: Bearing(kind="tapered"), "bearing.kind", '"angular_contact_pair", "deep_groove"'),
    (lambda: Bearing(arrangement=2), "bearing.arrangement", '"pair", "single"'),
    (lambda: Bearing(contact_method="hertz"), "bearing.contact_method", '"exact", "hamrock_brewe"'),
])
def test_a_bearing_no_load_seats_or_a_key_its_kind_does_not_take_is_refused(make, field, allowed):
    with pytest.raises(InvalidInputError) as info:
        make()
    assert info.value.field == field and allowed in str(info.value)


def test_an_equilibrium_the_loads_do_not_hold_in_every_direction_is_refused():
    """A deep-groove pair with clearance under an axial load only: bearing 1 carries it, and the radial
    directions are held by its loaded balls; a single angular-contact bearing under a radial load far above
    its axial one has no equilibrium (the radial load's axial reaction exceeds the axial load)."""
    ok = deep_groove(clearance_um=15.0, radial_n=0.0, axial_n=100.0, arrangement="pair")
    eq = static_equilibrium(Assembly.build(ok))
    assert np.all(np.linalg.eigvalsh(eq.stiffness) > 0)
    # a single angular-contact bearing with a radial load far above its axial one: the balls run down towards the
    # groove bottom (angle near 0), held still
    low = System(bearing=Bearing(arrangement="single"), operation=Operation(axial_load=1.0, radial_load=1000.0))
    eq = static_equilibrium(Assembly.build(low))
    assert 0.0 < eq.contact_angles.max() < 0.1 * DEG and eq.residual < 1e-6
    # a direction no ball holds (a stiffness with a null direction) is refused naming it
    with pytest.raises(InvalidInputError, match="free along z.*add a preload or a load along z"):
        _refuse_unseated(Assembly.build(ok), np.diag([1e8, 1e8, 0.0]))


def test_campaigns_and_allocations_refuse_a_load_zone_for_now(tmp_path):
    system = deep_groove()
    grid = surrogate.Grid(orders=(8, 10), amplitudes=(0.01e-6, 0.02e-6), speeds=(1800.0, 2000.0))
    with pytest.raises(InvalidInputError) as info:
        surrogate.run_campaign(system, grid, tmp_path / "c")
    assert info.value.field == "operation.radial_load_n"
    assert "leaves 6 of 9 balls unloaded at rest (a load zone): a campaign needs every ball loaded" in str(info.value)
    assert not (tmp_path / "c").exists()


def hill_lines(system, order, amplitude, harmonics=(1, 2), n_harmonics=30):
    """Ball-pass lines of outer-race waviness A sin(k psi) by Hill's method: the shaft's small motion about its
    perfect orbit x_p(t) obeys m x'' + C x' + K(t) x = F_w(t), K(t) the tangent stiffness on that orbit and F_w(t)
    the waviness force there, both periodic over a ball pass; solved by harmonic balance over n_harmonics
    harmonics of the ball-pass frequency. Returns the radial line sizes sqrt((|X|^2 + |Y|^2) / 2) [m]."""
    from surrogate.physics.assembly import contact_forces, stiffness_matrix
    from surrogate.physics.dynamics import Batch, periodic_steady_state, steps_per_period

    asm = Assembly.build(system)
    eq = static_equilibrium(asm)
    z, speed = asm.ball_count, system.operation.speed
    batch = Batch.from_runs([(None, speed)], z)
    n = steps_per_period(asm, eq, batch)
    perfect = periodic_steady_state(asm, eq, batch, n)
    assert perfect.converged.all()
    orbit, period = perfect.states[0, :, :3], float(perfect.period[0])
    psi = (2 * np.pi / period / z) * (np.arange(n) * period / n)[:, None] + 2 * np.pi * np.arange(z)[None, :] / z
    c, s = np.cos(psi), np.sin(psi)
    k_t = np.fft.fft(np.array([stiffness_matrix(asm, orbit[i], psi[i]) for i in range(n)]), axis=0) / n
    w = amplitude * np.sin(order * psi)[:, None, :] * asm.wavy_mask[None, :, None]
    f_h = np.fft.fft(contact_forces(asm, orbit, c, s, waviness=w) - contact_forces(asm, orbit, c, s), axis=0) / n
    omega = 2 * np.pi / period
    idx = range(-n_harmonics, n_harmonics + 1)
    size = 3 * len(idx)
    a, b = np.zeros((size, size), complex), np.zeros(size, complex)
    for i, p in enumerate(idx):
        b[3 * i:3 * i + 3] = f_h[p % n]
        for j, q in enumerate(idx):
            a[3 * i:3 * i + 3, 3 * j:3 * j + 3] = k_t[(p - q) % n]
        a[3 * i:3 * i + 3, 3 * i:3 * i + 3] += -(p * omega) ** 2 * asm.mass * np.eye(3) + 1j * p * omega * eq.damping
    x = np.linalg.solve(a, b).reshape(len(idx), 3)
    return [math.sqrt((abs(2 * x[n_harmonics + l][0]) ** 2 + abs(2 * x[n_harmonics + l][1]) ** 2) / 2)
            for l in harmonics]


def test_under_a_load_zone_every_order_drives_the_ball_pass_lines_as_hills_method_predicts():
    """The selection rule k = l Z +/- 1 holds where every ball carries the same load (docs/model.md 4.1); in a
    load zone the balls' stiffness and the waviness force vary around the circle with every harmonic, so every
    order drives every line (docs/model.md 3.1). The full model's lines agree with Hill's method on its perfect
    orbit (a linear time-periodic model, solved here independently of the simulator's response code)."""
    amp = 0.01e-6
    system = deep_groove(clearance_um=15.0, radial_n=500.0)
    orders = (6, 7, 8, 9, 10, 11, 17)
    sim = surrogate.simulate(system, [surrogate.Run(surrogate.Waviness((k,), (amp,), (0.0,)), system.operation.speed)
                                      for k in orders])
    for k, r in zip(orders, sim.results):
        assert r.converged and r.method == "periodic"
        got = [line.radial for line in r.ball_pass_lines[:2]]
        want = hill_lines(system, k, amp)
        strongest = max(want)
        for g, w in zip(got, want):
            assert g == pytest.approx(w, rel=2e-3, abs=2e-3 * strongest), (k, got, want)
    first = {k: r.ball_pass_lines[0].radial / amp for k, r in zip(orders, sim.results)}
    # orders Z - 3, Z - 2, Z (6, 7, 9) drive the first line about as much as Z +/- 1 (8, 10): 0.85 to 1.27 um/um
    assert min(first[6], first[7], first[9]) > 0.7 * max(first[8], first[10])
    # the preloaded pair with no radial load keeps the rule: order Z (8) drives no radial line
    t1 = surrogate.simulate(System(), [surrogate.Run(surrogate.Waviness((8,), (amp,), (0.0,)), 5000 * surrogate.RPM)])
    assert t1.results[0].ball_pass_lines[0].radial < 1e-6 * amp


def test_the_compiled_kernel_equals_the_numpy_path_on_a_single_bearing_with_clearance():
    from surrogate.physics.dynamics import TRANSIENT_CHUNK, Batch, transient
    from surrogate.physics.waviness import Waviness

    system = deep_groove(clearance_um=15.0, radial_n=500.0, axial_n=50.0)
    asm = Assembly.build(system)
    eq = static_equilibrium(asm)
    batch = Batch.from_runs([(None, 1800 * surrogate.RPM), (Waviness((7, 10), (5e-9, 7e-9), (0.3, 1.0)),
                                                            1800 * surrogate.RPM)], asm.ball_count)
    step = np.array([2.0e-5, 2.0e-5])
    fast = transient(asm, eq, batch, step, TRANSIENT_CHUNK + 7, 300)
    ref = transient(asm, eq, batch, step, TRANSIENT_CHUNK + 7, 300, compiled=False)
    for part in (slice(0, 3), slice(3, 6)):  # displacements about the equilibrium, velocities
        ref_part = ref.states[:, :, part] - (eq.displacement if part.start == 0 else 0.0)
        scale = np.abs(ref_part).max()
        assert scale > 0 and np.abs(fast.states[:, :, part] - ref.states[:, :, part]).max() < 1e-12 * scale
