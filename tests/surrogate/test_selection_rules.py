"""The seed paper's conclusions (section 3) and docs/model.md section 4: which orders vibrate, and where.

Outer-race waviness of order k drives radial vibration only for k = lZ +/- 1 and axial vibration only for
k = lZ, at l Z f_c. Checked at 0.05 um on Table 1 (Z = 8) and on a 10-ball bearing, orders 1 to 2Z + 2
(l = 1, 2). Further out, the l >= 3 severe lines (far above both natural frequencies, mass-controlled) fall
towards the Hertz second-order line of k = Z/2, which the last test identifies by its quadratic growth.
"""

import numpy as np
import pytest

from surrogate.physics.kinematics import frequencies
from surrogate.physics.simulate import grid_runs, simulate
from surrogate.physics.system import RPM

AMP = 0.05e-6
SRC = "seed paper section 3 / docs/model.md section 4 (Yhland, Wardle)"


def _sweep(system, orders):
    sim = simulate(system, grid_runs(orders, [AMP], [system.operation.speed]))
    return {r.run.waviness.orders[0]: r for r in sim.results}


@pytest.fixture(scope="module", params=["table1", "ten_balls"])
def sweep(request):
    system = request.getfixturevalue(request.param)
    z = system.bearing.ball_count
    return system, z, _sweep(system, range(1, 2 * z + 3))


def test_radial_vibration_only_for_orders_lz_plus_minus_one(sweep):
    system, z, res = sweep
    severe = [k for k in res if k % z in (1, z - 1) and k > 1]
    first = [z - 1, z + 1]
    others = [k for k in res if k not in severe]
    weakest_severe = min(res[k].radial_rms for k in severe)
    weakest_first = min(res[k].radial_rms for k in first)
    for k in others:
        assert res[k].radial_rms * 20 < weakest_severe, f"order {k}: {SRC}"
        assert res[k].radial_rms * 100 < weakest_first, f"order {k}: {SRC}"


def test_axial_vibration_only_for_orders_lz(sweep):
    system, z, res = sweep
    severe = [k for k in res if k % z == 0]
    others = [k for k in res if k not in severe]
    weakest_severe = min(res[k].axial_rms for k in severe)
    for k in others:
        assert res[k].axial_rms * 20 < weakest_severe, f"order {k}: {SRC}"
        assert res[k].axial_rms * 100 < res[z].axial_rms, f"order {k}: {SRC}"


def test_strongest_line_at_l_z_cage_frequency(sweep):
    system, z, res = sweep
    f = frequencies(system.bearing, system.operation.speed)
    for k, r in res.items():
        if k % z in (0, 1, z - 1) and k > 1:
            l = round(k / z)
            comp = "axial" if k % z == 0 else "radial"
            top = max(r.lines, key=lambda ln: getattr(ln, comp))
            assert top.frequency == pytest.approx(l * z * f.cage, rel=1e-3), f"order {k}: lines at l Z f_c ({SRC})"


def test_low_orders_of_centreless_grinding_barely_vibrate(table1):
    """Seed paper section 4: elliptical, triangular and square forms give very small vibration in 6-8 ball
    bearings (orders 2, 3, 4 against the severe order 9)."""
    res = _sweep(table1, [2, 3, 4, 9])
    severe = max(res[9].radial_rms, res[9].axial_rms)
    for k in (2, 3, 4):
        assert max(res[k].radial_rms, res[k].axial_rms) < 0.01 * severe


def test_half_ball_count_axial_line_is_second_order_hertz(table1):
    """k = Z/2 excites the axial line at Z f_c through the curvature of the Hertz law: it grows with C_p^2,
    unlike the severe orders, which grow with C_p (docs/model.md section 4, weak lines)."""
    sim = simulate(table1, grid_runs([4, 8], [0.025e-6, 0.05e-6], [table1.operation.speed]))
    r = {(x.run.waviness.orders[0], x.run.waviness.amplitudes[0]): x.axial_rms for x in sim.results}
    assert r[(4, 0.05e-6)] / r[(4, 0.025e-6)] == pytest.approx(4.0, rel=0.02)
    assert r[(8, 0.05e-6)] / r[(8, 0.025e-6)] == pytest.approx(2.0, rel=0.01)
    # and its size follows from Q'' : ratio to the k = Z line = C_p cos(alpha) / (8 delta_0)
    from surrogate.physics.assembly import Assembly

    asm = Assembly.build(table1)
    expected = 0.05e-6 * np.cos(asm.preload_contact_angle) / (8 * asm.preload_deflection)
    assert r[(4, 0.05e-6)] / r[(8, 0.05e-6)] == pytest.approx(expected, rel=0.05)


def test_inner_race_lines_follow_the_inner_race_rule(table1):
    """docs/model.md section 4 table: inner race, radial k = lZ +/- 1 at l Z f_i +/- f_s, axial k = lZ at l Z f_i."""
    sim = simulate(table1, grid_runs([7, 8, 9], [AMP], [5000 * RPM], race="inner"))
    f = frequencies(table1.bearing, 5000 * RPM)
    fi = f.shaft - f.cage
    expect = {7: ("radial", 8 * fi - f.shaft), 8: ("axial", 8 * fi), 9: ("radial", 8 * fi + f.shaft)}
    for r in sim.results:
        k = r.run.waviness.orders[0]
        comp, freq = expect[k]
        top = max(r.lines, key=lambda ln: getattr(ln, comp))
        assert top.frequency == pytest.approx(freq, rel=1e-9), f"inner race order {k}"
        assert r.method == "periodic" and r.converged  # the relative-periodic orbit: exact line frequencies
