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

from dataclasses import replace

import numpy as np

from .combination import WHIRLS, Kind

MONTE_CARLO_SAMPLES = 4000
MAX_ROUNDS = 8
RTOL = 1e-3


def _phasors(problem, rng, samples: int) -> tuple[np.ndarray, np.ndarray]:
    """Random phasors of every column (samples, n) and of every response (samples, terms): a race order's response
    turns with its order's phase; a ball pattern's (its worst case, Z balls lined up) becomes S_n / Z of the
    balls' own random phases phi_b, S_n = sum_b e^{i (phi_b + n 2 pi b / Z)}, n = 0 in phase (axial), +1 forward,
    -1 backward (docs/model.md section 4.5): mean square 1 / Z of the pattern's."""
    n = len(problem.orders)
    e = np.exp(1j * rng.uniform(0.0, 2.0 * np.pi, (samples, n)))
    terms = problem.terms
    out = e[:, [t.column for t in terms]]
    conj = [m for m, t in enumerate(terms) if t.conjugate]  # a standing wave's e^{-i phi} halves
    out[:, conj] = np.conj(out[:, conj])
    z = problem.ball_count
    balls = {t.column for t in terms if t.key[0].startswith("ball:")}
    if balls:
        turn = 2.0 * np.pi * np.arange(z) / z
        each = {j: rng.uniform(0.0, 2.0 * np.pi, (samples, z)) for j in sorted(balls)}
        for m, t in enumerate(terms):
            if t.column in balls:
                shift = BALL_SHIFT[t.key[0].split(":")[1]]
                out[:, m] = np.exp(1j * (each[t.column] + shift * turn)).sum(axis=1) / z
    return e, out


BALL_SHIFT = {"in_phase": 0, "forward": 1, "backward": -1}
"""The DFT index n of each ball phase pattern's phase sum S_n."""


def _equivalent_phasors(problem, a: np.ndarray, e: np.ndarray) -> np.ndarray:
    """Complex equivalent amplitudes (samples, products) [um] of the intermodulation products: each pair (i, j)
    with its phase, phi_j - phi_i for an outer-race difference order, phi_i + phi_j otherwise."""
    i_idx, j_idx, keys, emat = problem.pair_matrix()
    orders = problem.orders
    out = np.zeros((e.shape[0], len(keys)), dtype=complex)
    for r, key in enumerate(keys):
        for m in np.flatnonzero(emat[r]):
            i, j = i_idx[m], j_idx[m]
            diff = key[0] == "outer" and orders[j] - orders[i] == key[1]
            ph = e[:, j] * np.conj(e[:, i]) if diff else e[:, i] * e[:, j]
            out[:, r] += emat[r, m] * a[i] * a[j] * ph
    return out


def _groups(problem, c, terms) -> list:
    """The phasor sum each response (or product) joins in constraint ``c``: its line (and, radially, its whirl;
    a response of unknown whirl joins the forward sum: a weak line, one phasor either way)."""
    radial = (c.kind.direction or c.detail.get("direction")) == "radial"
    line = problem.rule.line_group
    if c.kind.is_rms:
        return [(line(t.rms_hz_per_rpm[0 if radial else 1]), (t.whirl or WHIRLS[0]) if radial else None)
                for t in terms]
    return [(t.whirl or WHIRLS[0]) if radial else None for t in terms]  # a coupled line: one frequency


def calibrate(problem, a: np.ndarray, samples: int = MONTE_CARLO_SAMPLES, seed: int = 0) -> np.ndarray:
    """kappa^2 per constraint (1 for roundness and contact) at amplitudes ``a`` [um]: the p-quantile of each
    requirement's value^2 over independent uniform phases (per ball for the balls), over its mean square."""
    p = problem.settings.limits.yield_target
    rng = np.random.default_rng(seed)
    a = np.asarray(a, dtype=float)
    e, ph = _phasors(problem, rng, samples)
    eq = _equivalent_phasors(problem, a, e) if problem.pairs else None
    lin = problem.linear
    a_terms = a[[t.column for t in problem.terms]]
    kappa2 = np.ones(len(problem.constraints))
    mean_squares = problem.linear_constraint_values(a, kappa2=kappa2)  # normalised: the factors set to 1
    for c_i, c in enumerate(problem.constraints):
        if not (c.kind.is_rms or c.kind == Kind.COUPLING):
            continue
        blocks, _ = problem.rule.blocks(c.kind, c.speed_rpm, False, c.detail.get("direction"),
                                        c.detail.get("hz_per_rpm"), c.detail.get("line"))
        s_o, s_e = problem.rule.order_scales(c.kind, c.speed_rpm)
        s_o = s_o / np.sqrt([t.mean_square_share for t in problem.terms])  # the velocity factor alone
        sums: dict = {}
        g_terms = _groups(problem, c, problem.terms)
        g_eq = _groups(problem, c, problem.rule.equivalent_terms) if eq is not None else []
        for output, m_o, m_e in blocks:
            y = problem.weighed_gains(lin, c, output, m_o) * a_terms * s_o
            for m in np.flatnonzero(y):
                sums[g_terms[m]] = sums.get(g_terms[m], 0) + y[m] * ph[:, m]
            if eq is not None and m_e.size:
                on = np.any(m_e != 0, axis=0)
                y_e = problem.equivalent_gains(c.speed_rpm, output) * s_e * on
                for r in np.flatnonzero(y_e):
                    sums[g_eq[r]] = sums.get(g_eq[r], 0) + y_e[r] * eq[:, r]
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

    ``solve_once(warm_start, kappa2)`` solves with the factors ``kappa2``. Returns the last result (its
    ``kappa2`` the factors it was solved with) with the calibration in its stats: ``calibration_rounds`` (the
    rounds taken) and ``calibration_change`` (the last relative change of the factors). The problem is not
    changed.
    """
    kappa2 = problem.unit_factors()
    warm, solved_with, change, rounds = None, None, np.inf, 0
    while rounds < MAX_ROUNDS and change >= RTOL:
        rounds += 1
        result, solved_with = _damped(solve_once, warm, kappa2, solved_with)
        warm = result.amplitudes_um
        new = calibrate(problem, warm)
        change = float(np.max(np.abs(new - solved_with) / solved_with))
        kappa2 = new
    result, solved_with = _damped(solve_once, warm, kappa2, solved_with)
    change = max(change, float(np.max(np.abs(kappa2 - solved_with) / kappa2)))
    result = replace(result, kappa2=solved_with)
    return replace(result, stats={**result.stats, "calibration_rounds": rounds, "calibration_change": change})


DAMPING_STEPS = 6
"""Times a round's factors are pulled half-way (in log) back towards the last ones that solved, when they make the
problem infeasible."""


def _damped(solve_once, warm, kappa2, solved_with):
    """(the result, the factors it was solved with) of one solve with ``kappa2``. Factors calibrated at one
    solution can make the problem infeasible (a wide first solution, where one line dominates a requirement,
    calibrates a factor the floors' own mix of lines cannot meet): they are then pulled half-way back (in log)
    towards ``solved_with``, the last factors that solved, until it solves; the fixed point, where the factors are
    the solution's own, is unchanged."""
    from surrogate.errors import SolverError

    trial = kappa2
    for step in range(DAMPING_STEPS + 1):
        try:
            return solve_once(warm, trial), trial
        except SolverError:
            if solved_with is None or step == DAMPING_STEPS:
                raise
            trial = np.sqrt(trial * solved_with)
