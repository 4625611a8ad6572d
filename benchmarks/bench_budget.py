"""How tight the vibration budget is (issue 9), against the whirl-blind rule run side by side in this process.

Baseline: the rule before whirl directions were told apart (every order of a ball-pass line added coherently,
radially too). Printed for both: the allowed amplitude of orders 7 and 9, the uniform cap, the IPOPT time; then,
for the exact rule, the statistical mode at yield 0.99 and the verification (random and adversarial phases, by
full simulation) of the worst-case spec.

Run: ``python benchmarks/bench_budget.py [--samples 10]``.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace

import numpy as np

import allocator
from allocator.allocation.building import build_spec
from allocator.allocation.combination import CombinationRule, Kind
from allocator.allocation.problem import AllocationProblem
from allocator.allocation.solvers import solve
from surrogate.builtin import builtin_surrogate
from surrogate.physics.system import System


class WhirlBlindRule(CombinationRule):
    """The baseline: one coherent group per line, whatever the whirl (the rule of the first allocation)."""

    def rows(self, kind):
        return [(f, None) for f, _ in super().rows(kind)[::2]] if Kind(kind).direction == "radial" else \
            super().rows(kind)

    def _membership(self, terms, kind):
        rows = self.rows(kind)
        d = 0 if Kind(kind).direction == "radial" else 1
        m = np.zeros((len(rows), len(terms)))
        for j, t in enumerate(terms):
            m[rows.index((self.line_group(t.rms_hz_per_rpm[d]), None)), j] = 1.0
        return m

    def coupling_weights(self, direction, hz_per_rpm=None, output=None):
        w_o, w_e = super().coupling_weights(direction, hz_per_rpm, output)
        return (w_o > 0) * 1.0, (w_e > 0) * 1.0


def allocate_with(rule_cls, settings):
    problem = AllocationProblem(System(), builtin_surrogate(), settings)
    problem.rule = rule_cls(problem.rule.terms, problem.rule.equivalent_terms)
    result, check = solve(problem)
    times = []
    from allocator.allocation.solvers import solve_ipopt

    for _ in range(5):
        times.append(solve_ipopt(problem, warm_start=result.amplitudes_um).seconds)
    return build_spec(problem, result, check, settings), float(np.median(times))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=10)
    args = ap.parse_args()
    settings = allocator.Settings()
    base, t_base = allocate_with(WhirlBlindRule, settings)
    exact, t_exact = allocate_with(CombinationRule, settings)
    print(f"{'':>28} {'whirl-blind':>12} {'exact':>10} {'ratio':>7}")
    for k in (7, 9, 15, 17):
        a0, a1 = base.part("outer").tolerance(k).max_amplitude_um, exact.part("outer").tolerance(k).max_amplitude_um
        print(f"{'order ' + str(k) + ' allowed [um]':>28} {a0:>12.5f} {a1:>10.5f} {a1 / a0:>7.2f}")
    u0, u1 = base.uniform_equivalent_um, exact.uniform_equivalent_um
    print(f"{'uniform cap [um]':>28} {u0:>12.5f} {u1:>10.5f} {u1 / u0:>7.2f}")
    print(f"{'IPOPT solve [s]':>28} {t_base:>12.3f} {t_exact:>10.3f} {t_exact / t_base:>7.2f}")
    stat_settings = replace(settings, limits=replace(settings.limits, combination="statistical", yield_target=0.99))
    t0 = time.perf_counter()
    stat = allocator.allocate(settings=stat_settings)
    t_stat = time.perf_counter() - t0
    for k in (7, 9):
        r = stat.spec.part("outer").tolerance(k).max_amplitude_um / exact.part("outer").tolerance(k).max_amplitude_um
        print(f"statistical (yield 0.99) order {k}: {stat.spec.part('outer').tolerance(k).max_amplitude_um:.5f} um, "
              f"{r:.2f} x the worst case")
    print(f"statistical allocation: {t_stat:.1f} s, {stat.result.stats['calibration_rounds']} calibration rounds")
    t0 = time.perf_counter()
    res = allocator.verify(exact, samples=args.samples, seed=0)
    print(f"verify ({args.samples} samples x {res.speeds_checked} speeds + adversarial, {res.runs} runs, "
          f"{time.perf_counter() - t0:.0f} s): {'PASSED' if res.passed else 'FAILED'}")
    for kind in ("radial", "axial"):
        print(f"  {kind:>8}: random phases up to {res.ratio_to_limit[kind]['max']:.3f} of the limit, "
              f"adversarial {res.adversarial[kind]['ratio_to_limit']:.3f} at "
              f"{res.adversarial[kind]['speed_rpm']:.0f} rpm")
    c = res.adversarial.get("coupling")
    if c:
        print(f"  coupling: random up to {res.worst['coupling']['value_um'] / c['limit_um']:.3f}, adversarial "
              f"{c['ratio_to_limit']:.3f} (l = {c['line']} {c['direction']} at {c['speed_rpm']:.1f} rpm)")


if __name__ == "__main__":
    main()
