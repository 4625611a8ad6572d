"""The lines two parts make together through the Hertz curvature (allocator.allocation.mixing): their frequencies
and sizes against closed forms, their worst inside a band, the allocation's reserve for them
(allocator.allocation.product_reserve), and acceptance by function seeing them (allocator.shopfloor.product_lines).
"""

import math
from dataclasses import replace

import numpy as np
import pytest

from allocator.allocation.building import build_spec
from allocator.allocation.intermodulation import intermodulation_coefficient
from allocator.allocation.mixing import Mixing, ProductLines
from allocator.allocation.problem import AllocationProblem
from allocator.allocation.product_reserve import ProductReserve
from allocator.allocation.responses import builtin_part_surrogates
from allocator.allocation.solvers import solve
from allocator.settings import Settings, with_overrides
from allocator.shopfloor.check import checker
from allocator.shopfloor.function import FunctionChecker, intermodulation_coefficients
from allocator.spec import Spec
from surrogate.physics.assembly import Assembly, static_equilibrium
from surrogate.physics.system import System

PARTS = ("outer", "inner", "ball")


@pytest.fixture(scope="module")
def mixing():
    return Mixing(System())


@pytest.fixture(scope="module")
def solved():
    """The whole bearing on orders 2-12 at 4900-5100 rpm (as tests/allocator/test_whole_function.py)."""
    settings = with_overrides(Settings(), parts=PARTS, order_max=12, speed_range_rpm=(4900.0, 5100.0))
    problem = AllocationProblem(System(), builtin_part_surrogates(PARTS), settings)
    result, check = solve(problem, cross_check=False)
    return problem, result, build_spec(problem, result, check)


@pytest.fixture(scope="module")
def inner_function(solved):
    return FunctionChecker(solved[2], "inner")


def still(carriers):
    """The carriers without the shaft's motion at their own lines (their waves alone: the geometry)."""
    return replace(carriers, follow=np.ones_like(carriers.follow))


def ring(spec, extra: dict, scale=0.5, length=30):
    """An inner ring's harmonics c_k [um] (index k - 1): its table at ``scale``, phases 0.3 k, and ``extra``."""
    c = np.zeros(length, complex)
    for o in spec.part("inner").orders:
        c[o.order - 1] = scale * o.max_amplitude_um * np.exp(0.3j * o.order)
    for k, a in extra.items():
        c[k - 1] = a * np.exp(0.3j * k)
    return c


def test_a_ring_order_and_a_ball_order_make_the_lines_of_their_sum_and_difference(mixing):
    """Inner order 15 (C_i) with ball order 2 (C_b): a ball's index is free, so each of the sum and the
    difference 2 f_b -/+ 15 (f_s - f_c) drives an axial line and both whirls (+/- f_c), each of normal amplitude
    C_i cos(alpha) 2 C_b / (4 delta_0); a ball's odd order changes no diameter and makes nothing."""
    fb, fi, fc = mixing.spin, mixing.inner, mixing.cage
    lines = mixing.products(still(mixing.carriers("inner", [15], [0.1])),
                            still(mixing.carriers("ball", [2, 3], [0.01, 0.05])))
    sums = (2 * fb - 15 * fi, 2 * fb + 15 * fi)
    radial = sorted(abs(s + d) for s in (2 * fb - 15 * fi, -(2 * fb + 15 * fi)) for d in (fc, -fc))
    assert np.allclose(np.sort(lines.hz_per_rpm[lines.radial]), radial, rtol=1e-12)
    assert np.allclose(np.sort(lines.hz_per_rpm[~lines.radial]), sorted(abs(s) for s in sums), rtol=1e-12)
    assert np.allclose(lines.normal_um, 0.1 * math.cos(mixing.alpha) * 0.02 / (4 * mixing.delta0_um), rtol=1e-12)
    assert set(lines.source[:, 3]) == {2}


def test_two_races_meet_only_the_lines_their_ball_sum_selects(mixing):
    """Outer order 3 with inner order 6 on Z = 8 balls: the sum (index 9 = Z + 1) is a backward-selected whirl at
    |3 f_c - 6 (f_s - f_c) - f_c|, the difference (index -3) meets no line. Outer 3 with inner 5 (index 8 = Z): an
    axial line at |8 f_c - 5 f_s|, the races' pair the allocation's rule holds itself: left out on request."""
    z, fc, fi = mixing.z, mixing.cage, mixing.inner
    assert z == 8
    o3 = still(mixing.carriers("outer", [3], [0.02]))
    lines = mixing.products(o3, still(mixing.carriers("inner", [6], [0.02])))
    assert len(lines.hz_per_rpm) == 1 and lines.radial[0]
    assert lines.hz_per_rpm[0] == pytest.approx(abs(3 * fc - 6 * fi - fc), rel=1e-12)
    assert lines.normal_um[0] == pytest.approx((0.02 * math.cos(mixing.alpha)) ** 2 / (4 * mixing.delta0_um))
    i5 = still(mixing.carriers("inner", [5], [0.02]))
    pair = mixing.products(o3, i5)
    f_s = fi + fc
    assert len(pair.hz_per_rpm) == 1 and not pair.radial[0]
    assert pair.hz_per_rpm[0] == pytest.approx(abs(8 * fc - 5 * f_s), rel=1e-12)
    assert len(mixing.products(o3, i5, axial_sums=False).hz_per_rpm) == 0


def test_a_parts_own_product_is_the_equivalent_waviness_of_the_phasor_path(mixing):
    """Outer order 4 with itself: an axial line at 8 f_c (2 x 4 = Z) of normal amplitude (C cos(alpha))^2 / (8
    delta_0), the same as the equivalent harmonic d_8 the phasor path writes for it (docs/model.md section 4.2:
    |d_8| = g C^2 / 2, g = cos(alpha) / (4 delta_0)), through its cos(alpha)."""
    lines = mixing.products(*(2 * (still(mixing.carriers("outer", [4], [0.03])),)), same=True)
    assert len(lines.hz_per_rpm) == 1 and not lines.radial[0]
    assert lines.hz_per_rpm[0] == pytest.approx(8 * mixing.cage, rel=1e-12)
    asm = Assembly.build(System())
    g = intermodulation_coefficient(static_equilibrium(asm).reference(asm))
    c = np.zeros(8, complex)
    c[3] = 0.03
    d8 = abs(intermodulation_coefficients(c, g)[7])
    assert lines.normal_um[0] == pytest.approx(d8 * math.cos(mixing.alpha), rel=1e-9)


def test_a_carrier_with_a_line_of_its_own_carries_the_shafts_motion_at_it(mixing):
    """The approach a carrier makes is its wave and the shaft's motion at its own line, x |1 - c H(f) F|:
    quasi-statically the shaft (on two bearings, one of them wavy) follows the wave halfway, (Z / 2) k_n
    cos^2(alpha) over the radial stiffness; far above the mode it moves against it, by F c / (m w^2); an order
    whose index selects no line keeps its wave; a ball's index is chosen by its orientation: every option."""
    frf, z, a, kn = mixing.frf, mixing.z, mixing.alpha, mixing.k_n
    half = 1.0 - 0.5 * z * kn * math.cos(a) ** 2 / frf.k_radial
    assert 0.45 < half < 0.55 and abs(1.0 - mixing._response(True, 1e-3)[()]) == pytest.approx(half, rel=1e-6)
    w = 2 * math.pi * 5000.0
    above = 1.0 + 0.5 * z * kn * math.cos(a) ** 2 / (frf.mass * w * w - frf.k_radial)
    assert abs(1.0 - mixing._response(True, 5000.0)[()]) == pytest.approx(above, rel=2e-3)
    inner = mixing.carriers("inner", [15, 13, 16], [0.1, 0.1, 0.1])  # 15 = 2Z - 1, 13: no line, 16 = 2Z
    fc, fi, s = mixing.cage, mixing.inner, System().operation.speed_rpm
    assert np.all(inner.follow[0] == pytest.approx(abs(1 - mixing._response(True, abs(-15 * fi + fc) * s))))
    assert np.all(inner.follow[1] == 1.0)
    assert np.all(inner.follow[2] == pytest.approx(abs(1 - mixing._response(False, 16 * fi * s))))
    ball = mixing.carriers("ball", [2], [0.01])
    assert ball.follow[0, 0] == 1.0 and np.all(ball.follow[0, 1:] != 1.0)


def test_a_product_line_against_full_simulation():
    """Inner order 15 (0.1 um) and ball order 2 (0.0047 um, each ball's phase turned by 2 x 2 pi j / Z: the
    orientation that makes the line) on Table 1 at 5100 rpm, simulated with every part wavy at once: the whirl
    at 2 f_b - 15 (f_s - f_c) - f_c (203 Hz, inside the radial mode's band) is the model's within 2 % (its
    wave alone: 5 % low); the orientation one index away makes none (below 2 % of it)."""
    from surrogate.physics.simulate import Run, simulate
    from surrogate.physics.system import RPM
    from surrogate.physics.waviness import Waviness

    system, speed = System(), 5100.0
    mixing = Mixing(system, (speed, speed))
    z = mixing.z
    inner = Waviness((15,), (0.1e-6,), (0.0,), "inner")
    runs = [Run(inner, speed * RPM, also=(Waviness((2,), (0.0047e-6,), None, "ball",
                                                   ball_phases=tuple((m * 2 * np.pi * j / z,) for j in range(z))),))
            for m in (2, 3)]
    sims = simulate(system, runs).results
    lines = mixing.products(mixing.carriers("inner", [15], [0.1]), mixing.carriers("ball", [2], [0.0047]))
    f = lines.hz_per_rpm * speed
    pick = lines.radial & (np.abs(f - 203.1) < 1.0)
    assert pick.sum() == 1
    predicted = float(mixing.values_um(lines, speed)[pick][0])
    geometric = float(mixing.values_um(mixing.products(still(mixing.carriers("inner", [15], [0.1])),
                                                       still(mixing.carriers("ball", [2], [0.0047]))), speed)[pick][0])

    def line(result):
        got = [ln.radial_major * 1e6 for ln in result.lines if abs(ln.frequency - f[pick][0]) < 0.05]
        return max(got, default=0.0)

    assert line(sims[0]) == pytest.approx(predicted, rel=0.02)
    assert geometric < 0.96 * line(sims[0])
    assert line(sims[1]) < 0.02 * predicted


def test_a_lines_worst_inside_a_band_is_the_worst_of_a_dense_speed_sweep(mixing):
    """Every frequency is proportional to the speed and the compliance has one peak: the worst of each line in
    the band over the speed range, found without a grid, bounds and meets the worst of 20,001 speeds."""
    lines = mixing.products(mixing.carriers("inner", np.arange(2, 31), np.full(29, 0.02)),
                            mixing.carriers("ball", np.arange(2, 13, 2), np.full(6, 0.01)))
    lo, hi, speeds = 190.0, 230.0, np.linspace(4000.0, 6000.0, 20001)
    value, speed = mixing.worst_in_band(lines, lo, hi, (4000.0, 6000.0), True)
    grid = np.zeros(len(lines.hz_per_rpm))
    for s in speeds:
        f = lines.hz_per_rpm * s
        inside = lines.radial & (f >= lo) & (f <= hi)
        grid = np.maximum(grid, np.where(inside, mixing.values_um(lines, s), 0.0))
    reach = value > 0
    assert reach.sum() >= 3 and np.array_equal(reach, grid > 0)
    assert np.all(value[reach] >= grid[reach] * (1 - 1e-12))
    assert np.allclose(value[reach], grid[reach], rtol=2e-4)
    f = lines.hz_per_rpm[reach] * speed[reach]
    assert np.all((f >= lo * (1 - 1e-12)) & (f <= hi * (1 + 1e-12)))


def test_the_allocation_reserves_the_products_share_of_every_rms_and_states_it(solved):
    """The rule holds the outer race's own products and the races' axial pairs; every other product takes its
    mean square out of each RMS limit at the solution (solved until the reserve used covers the solution's), its
    band lines are within their limits, and the spec states both with the function guard."""
    problem, result, spec = solved
    reserve = ProductReserve.of(problem)
    needed = reserve.mean_squares(result.amplitudes_um)
    used = np.array([problem.reserve[i] for i, _ in reserve.rms])
    limits = np.array([c.limit for _, c in reserve.rms])
    assert np.all(used > 0) and np.all(needed <= used + 1e-6 * limits ** 2)
    ubg = problem.upper_bounds()
    for (i, c), r in zip(reserve.rms, used):
        assert ubg[i] == pytest.approx(1.0 - r / c.limit ** 2, rel=1e-12)  # squared: (limit^2 - r) / limit^2
    assert all(b.ratio <= 1.0 for b in result.products)
    doc = spec.to_document()
    assert doc["acceptance"]["function_guard"] == spec.function_guard > 0
    assert doc["acceptance"]["product_guard"] == spec.product_guard > spec.function_guard
    kinds = {c.name.split("@")[0] for _, c in reserve.rms}
    assert set(doc["products"]["rms_reserve"]) == kinds
    assert doc["products"]["rms_reserve"]["axial"] == pytest.approx(
        max(math.sqrt(v) for (_, c), v in zip(reserve.rms, needed) if c.kind.direction == "axial"), rel=1e-9)
    again = Spec.from_document(doc)
    assert again.function_guard == spec.function_guard and again.products == spec.products
    assert again.product_guard == spec.product_guard


def test_a_ring_whose_order_mixes_with_the_balls_into_the_radial_mode_is_rejected_by_that_line(solved,
                                                                                           inner_function):
    """Inner order 15 (no ball-pass order of Z = 8: its own lines are nil) at 0.1 um, five times the largest
    order's limit: contact and RMS hold, but with the balls' order 2 it makes the line 2 f_b - 15 (f_s - f_c) -
    f_c, which crosses the radial mode's band (203 Hz at 5100 rpm): rejected by that line. At 0.05 um the line
    is half as high and the ring works: accepted by function, rejected by its table."""
    spec = solved[2]
    e = inner_function.evaluate(ring(spec, {15: 0.1}))
    assert e["radial"]["passed"] and e["axial"]["passed"] and e["contact"]["passed"]
    failed = [c for c in e["coupling"] if not c["passed"]]
    assert failed and {c["label"] for c in failed} == {"inner 15 x ball 2"}
    line = failed[0]
    assert line["band"] == "natural radial mode" and line["direction"] == "radial" and not line["mates_alone"]
    assert line["ratio"] == pytest.approx(line["value_um"] * (1 + spec.product_guard) / line["limit_um"])
    mix = inner_function.products.mixing
    s = line["speed_rpm"]
    assert line["frequency_hz"] == pytest.approx(abs(2 * mix.spin - 15 * mix.inner - mix.cage) * s, rel=1e-9)
    half = inner_function.evaluate(ring(spec, {15: 0.05}))
    line_half = next(c for c in half["coupling"] if c["label"] == "inner 15 x ball 2")
    assert line_half["value_um"] == pytest.approx(line["value_um"] / 2, rel=1e-9)
    from allocator.shopfloor.profiles import Profile

    theta = np.linspace(0.0, 360.0, 1024, endpoint=False)
    c = ring(spec, {15: 0.05})
    heights = sum(abs(c[k - 1]) * np.sin(np.radians(k * theta) + np.angle(c[k - 1])) for k in range(2, 31))
    profile = Profile("order 15 at 0.05 um", theta, heights)
    assert checker(spec, "function", part="inner").check(profile).accepted
    assert not checker(spec, "spec", part="inner").check(profile).accepted


def test_the_guard_is_on_every_line_the_part_takes_part_in_and_not_on_the_mates_alone(solved, inner_function):
    """Each RMS and each coupled line the ring takes part in is counted (1 + guard) times as a whole; a line the
    mates make by themselves (the balls' order-2 line in the 571 Hz band, at its limit by allocation) is their
    allocated budget: reported unguarded, or no ring could pass."""
    spec = solved[2]
    g, gp = spec.function_guard, spec.product_guard
    e = inner_function.evaluate(ring(spec, {}))
    for key in ("radial", "axial"):  # the products' small share of the mean square at their own guard
        ratio, plain = e[key]["ratio"], e[key]["value_um"] / e[key]["limit_um"]
        assert plain * (1 + g) < ratio < plain * (1 + gp)
    alone = [c for c in e["coupling"] if c["mates_alone"]]
    assert alone and all(c["ratio"] == pytest.approx(c["value_um"] / c["limit_um"], rel=1e-12) for c in alone)
    assert max(c["ratio"] for c in alone) == pytest.approx(1.0, abs=1e-6)  # the balls' line sits on its limit
    assert all(c["passed"] for c in e["coupling"]) and e["guard"] == g and e["product_guard"] == gp


def test_products_add_to_the_rms_in_mean_square(solved, inner_function):
    """Without the products the ring's radial RMS (unguarded) is the rule's and its own; with them their mean
    square at the worst speed is added."""
    spec = solved[2]
    c = ring(spec, {15: 0.1})
    with_products = inner_function.evaluate(c)["radial"]["value_um"]
    budget = inner_function.products
    inner_function.products = None
    try:
        without = inner_function.evaluate(c)["radial"]["value_um"]
    finally:
        inner_function.products = budget
    amps = np.abs(c)
    normals = budget.normals_um(amps[budget.orders - 1])
    ms = budget.mean_square(normals, True, False, False)
    assert without < with_products <= math.sqrt(without ** 2 + ms.max()) * (1 + 1e-12)


def test_the_lines_of_the_balls_are_random_in_the_statistical_mode(mixing):
    """In the statistical mode a line a ball takes part in counts 1 / Z of its lined-up mean square (the balls'
    orientations are random, as for a ball's own lines), a race pair's its whole; a band's product line is its
    yield-quantile sqrt(-ln(1 - p)) times its RMS, at most its lined-up sum."""
    from allocator.allocation.mixing import statistical_quantile

    settings = with_overrides(Settings(), parts=PARTS, order_max=12, speed_range_rpm=(4900.0, 5100.0),
                              combination="statistical")
    problem = AllocationProblem(System(), builtin_part_surrogates(PARTS), settings)
    reserve = ProductReserve.of(problem)
    lines = ProductLines.join([mixing.products(mixing.carriers("inner", [15], [0.1]),
                                               mixing.carriers("ball", [2], [0.01])),
                               mixing.products(mixing.carriers("outer", [3], [0.02]),
                                               mixing.carriers("inner", [6], [0.02]))])
    assert lines.free.sum() == 6 and (~lines.free).sum() == 1
    w = reserve.weights(lines)
    assert np.all(w[lines.free] == 1.0 / mixing.z) and np.all(w[~lines.free] == 1.0)
    assert reserve.quantile == pytest.approx(math.sqrt(-math.log(1 - settings.limits.yield_target)))
    assert statistical_quantile(0.9973) == pytest.approx(2.431, abs=1e-3)


@pytest.mark.slow  # full simulations of the whole bearing, a few minutes: `pytest -m slow`
def test_rings_near_and_away_from_their_table_are_judged_as_the_whole_bearing_behaves(solved):
    """Eight inner rings (process-like near the limits, and large orders away from the table: order 15 whose
    products with the balls cross the radial mode's band, a ball-pass order 7 = Z - 1, order 16 = 2 Z) against the
    truth: each superposed with its mates at every speed (random and adversarial phases), each product line the
    checker puts above half its limit simulated with every part wavy at once in the orientation that makes it,
    each RMS near its limit simulated all at once. No ring is accepted that does not work; at most one that works
    is rejected; every product line simulated is within the product guard of its prediction."""
    from allocator.shopfloor.check import FunctionModeChecker
    from allocator.shopfloor.profiles import Profile
    from allocator.verification.phases import mate_adversarial_phases
    from allocator.verification.products import simulated_all_at_once_rms, simulated_product_line
    from allocator.verification.superposition import simulated_part_function
    from surrogate.physics.waviness import Waviness

    spec = solved[2]
    tab = {o.order: o.max_amplitude_um for o in spec.part("inner").orders}
    top = tab[max(tab)]
    rng = np.random.default_rng(11)

    def ring(scale, extra):
        orders = sorted(set(tab) | set(extra))
        amps = [extra.get(k, scale * tab.get(k, 0.0)) for k in orders]
        return Waviness(tuple(orders), tuple(a * 1e-6 for a in amps), tuple(rng.uniform(0, 2 * np.pi, len(orders))),
                        "inner")

    rings = [ring(0.95, {}), ring(1.05, {}), ring(1.15, {}), ring(0.5, {15: 0.1}), ring(0.5, {15: 0.05}),
             ring(0.5, {7: 2.0 * tab[7]}), ring(0.5, {16: 5.0 * top}), ring(0.8, {15: 0.07})]
    theta = np.arange(2048) * 360.0 / 2048
    profiles = [Profile(f"ring {i}", theta, Waviness(w.orders, w.amplitudes, w.phases).height(np.radians(theta)) * 1e6)
                for i, w in enumerate(rings)]
    judge = FunctionModeChecker(spec, part="inner")
    results = [judge.check(p) for p in profiles]
    speeds = (4900.0, 5100.0)
    adversarial = mate_adversarial_phases(spec, "inner", speeds, seed=0, sweeps=2)
    truth = simulated_part_function(spec, "inner", rings, seed=0, race_phases=adversarial)
    mix = judge.function.products.mixing
    false_rejects = 0
    for i, (w, res, t) in enumerate(zip(rings, results, truth)):
        f = res.function
        ratios = [v["ratio"] for v in t.values() if isinstance(v, dict) and "ratio" in v]
        for e in f["coupling"]:
            if " x " in e["label"] and not e["mates_alone"] and e["value_um"] > 0.5 * e["limit_um"]:
                line = simulated_product_line(spec, "inner", w, e, mix, seed=i)
                assert line is not None and line["value_um"] == pytest.approx(e["value_um"], rel=spec.product_guard)
                ratios += [line["ratio"], line["radial_ratio"], line["axial_ratio"]]
        for key in ("radial", "axial"):
            if 0.95 <= f[key]["value_um"] / f[key]["limit_um"] <= 1.05:
                outer = [a["outer"] for a in adversarial][:1]
                whole = simulated_all_at_once_rms(spec, "inner", w, f[key]["speed_rpm"], outer, seed=i)
                ratios += [whole["radial"], whole["axial"]]
        works = t["converged"] and max(ratios) <= 1.0
        accepted = all(r["status"] == "PASS" for r in res.rows if r["order"] not in ("contact", "roundness"))
        assert works or not accepted, (i, max(ratios), [r for r in res.rows if r["status"] == "FAIL"])
        false_rejects += works and not accepted
    assert false_rejects <= 1
    assert not results[3].accepted and results[4].accepted  # order 15: its product line decides
