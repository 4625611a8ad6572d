"""Bearing kinds (issue 30): the published and closed-form figures, and a new kind in seconds.

1. ISO/TS 16281's worked example (single deep-groove bearing, zero clearance, 1000 N radial): spring constant
   and radial deflection against the example's 1.0542e10 N/m^1.5 and 15.11 um (target within 0.5 %), with both
   Hertz methods.
2. CWRU 6205 (Z = 9, D = 7.94 mm, d_m = 39.04 mm, 0 deg): cage, BPFO, BPFI and 2 f_b per shaft frequency against
   0.39828, 3.5848, 5.4152, 4.7135 (target within 0.05 %).
3. The load zone of the 6205-like bearing with 15 um clearance under 500 N radial at 1800 rpm: balls loaded and
   every order's first-line gain (under a load zone every order drives the line).
4. For each new kind the allocation runs on (a single angular-contact bearing under its axial load, a deep-groove
   pair with 15 um clearance and a spring preload): one ``solve_ivp`` run of that bearing (RK45, rtol 1e-8; the
   baseline, in this process), then ``wavetol allocate --config`` with an empty cache in a fresh process (imports,
   campaign, training, allocation, plots): the ratio (the issue's target: at most 4 x).
5. The same for Table 1's pair on a shaft that tilts (its 5-DOF surrogate built, its conical modes avoided).
6. The same for the 6205-like single bearing under 500 N radial (a load zone, tests/data/kinds/
   deep_groove_load_zone.toml): its linear surrogate by Hill's method, the line-resolved allocation.

Run: ``python benchmarks/bench_bearing_kinds.py``.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path

from _baseline import baseline_rms
from bench_new_bearing import wavetol

import surrogate
from allocator.config import load_case
from surrogate.physics.assembly import Assembly, static_equilibrium
from surrogate.physics.kinematics import frequencies
from surrogate.physics.simulate import Run
from surrogate.physics.system import RPM, Bearing, Operation, System
from surrogate.physics.waviness import Waviness

KINDS = Path(__file__).resolve().parents[1] / "tests" / "data" / "kinds"
"""The kinds' configurations, shared with the tests."""
SIX_TWO_O_FIVE = dict(kind="deep_groove", ball_count=9, ball_diameter=7.94e-3, pitch_diameter=39.04e-3,
                      inner_groove_radius=0.52 * 7.94e-3, outer_groove_radius=0.53 * 7.94e-3, bore_diameter=25e-3,
                      inner_ring_diameter=31.1e-3, outer_ring_diameter=46.98e-3)


def iso_example() -> None:
    import dataclasses

    base = surrogate.load_config(KINDS / "iso_ts_16281_example.toml")
    for method in ("hamrock_brewe", "exact"):
        st = surrogate.static_state(dataclasses.replace(base, bearing=dataclasses.replace(base.bearing,
                                                                                            contact_method=method)))
        k = st.spring_constant_n_m1_5["series"]
        print(f"ISO/TS 16281 example, {method:>13}: K = {k:.5g} N/m^1.5 ({100 * (k / 1.0542e10 - 1):+.2f} %), "
              f"radial deflection {st.radial_deflection_um:.3f} um ({100 * (st.radial_deflection_um / 15.11 - 1):+.2f} %), "
              f"{st.loaded_balls} of 7 balls loaded")


def cwru() -> None:
    b = Bearing(**SIX_TWO_O_FIVE)
    f = frequencies(b, 2 * 3.141592653589793)  # 1 Hz shaft
    want = {"cage": 0.39828, "bpfo": 3.5848, "bpfi": 5.4152, "2 f_b": 4.7135}
    got = {"cage": f.cage, "bpfo": f.bpfo, "bpfi": f.bpfi, "2 f_b": 2 * f.ball_spin}
    print("CWRU 6205 per shaft frequency: " + ", ".join(f"{n} {got[n]:.5f} ({100 * (got[n] / want[n] - 1):+.3f} %)"
                                                     for n in want))


def load_zone() -> None:
    system = System(bearing=Bearing(**SIX_TWO_O_FIVE, arrangement="single", radial_clearance=15e-6),
                    operation=Operation(radial_load=500.0, speed=1800 * RPM, shaft_mass=10.0))
    eq = static_equilibrium(Assembly.build(system))
    orders = (6, 7, 8, 9, 10, 11)
    sim = surrogate.simulate(system, [Run(Waviness((k,), (0.01e-6,), (0.0,)), system.operation.speed) for k in orders])
    gains = ", ".join(f"{k}: {r.ball_pass_lines[0].radial / 0.01e-6:.3f}" for k, r in zip(orders, sim.results))
    print(f"6205-like, 15 um clearance, 500 N radial, 1800 rpm: {int((eq.ball_loads > 0).sum())} of 9 balls loaded at "
          f"rest; first-line radial gain [um/um] by order: {gains}")


def new_kinds() -> None:
    for name, file in (("single angular-contact bearing, 400 N axial", "single_angular_contact.toml"),
                       ("deep-groove pair, 15 um clearance, 20 N spring preload", "deep_groove_pair.toml"),
                       ("single deep-groove bearing, 15 um clearance, 500 N radial (a load zone)",
                        "deep_groove_load_zone.toml")):
        text = (KINDS / file).read_text()
        system, _ = load_case(text)
        asm = Assembly.build(system)
        eq = static_equilibrium(asm)
        z = system.bearing.ball_count
        t0 = time.perf_counter()
        baseline_rms(system, asm, eq, Run(Waviness((z + 1,), (0.01e-6,), (0.0,)), system.operation.speed))
        t_ivp = time.perf_counter() - t0
        with tempfile.TemporaryDirectory() as tmp:
            tmp = Path(tmp)
            (tmp / "case.toml").write_text(text)
            t_alloc = wavetol(["allocate", "--config", "case.toml", "--out", "out"], tmp / "cache", tmp)
        print(f"{name}: one solve_ivp run (order {z + 1}, 0.01 um) {t_ivp:.2f} s; wavetol allocate with an empty "
              f"cache {t_alloc:.2f} s = {t_alloc / t_ivp:.2f} x the baseline (target <= 4)")


def tilting_pair() -> None:
    """Table 1's pair on a shaft that tilts (tests/data/tilt/table1_tilt.toml): one solve_ivp run, then
    ``wavetol allocate`` with an empty cache (its 5-DOF line-resolved surrogate built, the conical modes
    avoided)."""
    path = Path(__file__).resolve().parents[1] / "tests" / "data" / "tilt" / "table1_tilt.toml"
    system, _ = load_case(path.read_text())
    asm = Assembly.build(system)
    eq = static_equilibrium(asm)
    t0 = time.perf_counter()
    baseline_rms(system, asm, eq, Run(Waviness((9,), (0.01e-6,), (0.0,)), system.operation.speed))
    t_ivp = time.perf_counter() - t0
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        (tmp / "case.toml").write_text(path.read_text())
        t_alloc = wavetol(["allocate", "--config", "case.toml", "--out", "out"], tmp / "cache", tmp)
    print(f"Table 1 pair on a tilting shaft: one solve_ivp run (order 9, 0.01 um) {t_ivp:.2f} s; wavetol allocate "
          f"with an empty cache {t_alloc:.2f} s = {t_alloc / t_ivp:.2f} x the baseline (target <= 4)")


def main() -> None:
    iso_example()
    cwru()
    load_zone()
    new_kinds()
    tilting_pair()


if __name__ == "__main__":
    main()
