"""The statistical combination mode: limits that hold for a yield fraction of parts, calibrated by Monte Carlo.

Parts whose orders sit at their allowed amplitudes with independent uniform random phases: each order's line
response is a phasor y_k e^{i phi_k}, each intermodulation product a phasor of phase phi_a +/- phi_b. A
requirement's value (RMS: the 2-norm over lines and whirls of the phasor sums; coupling: the line's
worst-direction amplitude |forward| + |backward|) is then a random variable whose mean square is the plain sum of
the squares (the cross terms average out). The chance constraint P(value <= limit) >= p is written

    kappa_c^2 * (mean square of requirement c) <= limit^2,

with kappa_c^2 the p-quantile of value^2 over its mean square, drawn by Monte Carlo at the current amplitudes.
Solve, recalibrate at the solution, solve again, until the factors settle (a fixed point; a few rounds). Both
solvers see the same convex form (a second-order cone in the linear responses). Each limit (radial, axial,
each coupled line, each velocity limit) holds for the yield fraction of parts on its own: the verification
reports the exceedance fraction of every limit over the whole speed range (speeds of one limit are strongly
correlated, the same phases drive them) and of any limit at all.
"""

from __future__ import annotations

import numpy as np

from .combination import RMS_OUTPUT, WHIRLS, Kind, line_of, line_output, whirl_of

MONTE_CARLO_SAMPLES = 4000
MAX_ROUNDS = 8
RTOL = 1e-3


def _group(order: int, ball_count: int, radial: bool) -> tuple:
    """The phasor sum an order joins: (line, whirl) radially (an order without a first-order whirl joins the
    forward sum: its weak line is one phasor either way), (line, None) axially."""
    l = line_of(order, ball_count)
    return (l, whirl_of(order, ball_count) or WHIRLS[0]) if radial else (l, None)


def calibrate(problem, a: np.ndarray, samples: int = MONTE_CARLO_SAMPLES, seed: int = 0) -> np.ndarray:
    """kappa^2 per constraint (1 for roundness and contact) at amplitudes ``a`` [um]."""
    lim = problem.settings.limits
    p = lim.yield_target
    rng = np.random.default_rng(seed)
    orders = problem.orders
    z = problem.ball_count
    n = len(orders)
    e = np.exp(1j * rng.uniform(0.0, 2.0 * np.pi, (samples, n)))
    lin = problem._linear
    # intermodulation phasors: pair (i, j), i < j (orders ascending): difference phi_j - phi_i, sum phi_i + phi_j
    pair_terms = []  # (index of the equivalent order, its order, equivalent amplitude [um], phasor samples)
    if problem.pairs:
        i_idx, j_idx, eq_orders, emat = problem._pair_matrix()
        for r, m_order in enumerate(eq_orders):
            for m in np.flatnonzero(emat[r]):
                i, j = i_idx[m], j_idx[m]
                ph = e[:, j] * np.conj(e[:, i]) if orders[j] - orders[i] == m_order else e[:, i] * e[:, j]
                pair_terms.append((r, m_order, emat[r, m] * a[i] * a[j], ph))
    kappa2 = np.ones(len(problem.constraints))
    # each requirement's mean square over phases, normalised by its limit (the factors set to 1)
    mean_squares = problem.linear_constraint_values(a, kappa2=kappa2)
    for c_i, c in enumerate(problem.constraints):
        if not (c.kind.is_rms or c.kind == Kind.COUPLING):
            continue
        if c.kind.is_rms:
            output = RMS_OUTPUT[c.kind.direction]
        else:
            output = line_output(c.detail["line"], c.detail["direction"])
        radial = (c.kind.direction or c.detail.get("direction")) == "radial"
        s_o, s_e = problem.rule.order_scales(c.kind, c.speed_rpm)  # 1 unless a velocity

        sums: dict = {}
        y = np.array([lin.gain(k, c.speed_rpm, output) for k in orders]) * a * s_o
        for k, yk, col in zip(orders, y, range(n)):
            if yk:
                g = _group(k, z, radial)
                sums[g] = sums.get(g, 0) + yk * e[:, col]
        g_eq = problem.equivalent_gains(c.speed_rpm, output) if pair_terms else None
        for r, m_order, amp, ph in pair_terms:
            yk = g_eq[r] * amp * s_e[r]
            if yk:
                g = _group(m_order, z, radial)
                sums[g] = sums.get(g, 0) + yk * ph
        mean_square = mean_squares[c_i] * c.limit ** 2
        if not sums or not mean_square:
            continue
        if c.kind.is_rms:
            value2 = sum(np.abs(v) ** 2 for v in sums.values())
        else:
            value2 = sum(np.abs(v) for v in sums.values()) ** 2
        kappa2[c_i] = float(np.quantile(value2, p)) / mean_square
    return kappa2


def solve_statistical(problem, solve_once):
    """Solve, recalibrate the quantile factors at the solution, and solve again until they settle.

    ``solve_once(warm_start)`` solves with the problem's current ``kappa2``. Returns (result, rounds, change):
    the last result, the rounds taken and the last relative change of the factors.
    """
    problem.kappa2 = np.ones(len(problem.constraints))
    warm, change, rounds = None, np.inf, 0
    while rounds < MAX_ROUNDS and change >= RTOL:
        rounds += 1
        warm = solve_once(warm).amplitudes_um
        new = calibrate(problem, warm)
        change = float(np.max(np.abs(new - problem.kappa2) / problem.kappa2))
        problem.kappa2 = new
    return solve_once(warm), rounds, change
