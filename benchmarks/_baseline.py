"""The solve_ivp baseline shared by the benchmarks (see bench_simulate.py for its settings)."""

from __future__ import annotations

import math

import numpy as np
from scipy.integrate import solve_ivp

from surrogate.physics.assembly import contact_forces
from surrogate.physics.dynamics import Batch, ball_pass_period, excitation, settle_time
from surrogate.physics.system import System


def baseline_rms(system: System, asm, eq, run, settle_decay=3e-5, periods=10):
    """Radial and axial RMS of one run's induced response by solve_ivp (the perfect run is static here)."""
    batch = Batch.from_runs([(run.waviness, run.speed)])
    m = asm.mass
    c = np.diag(eq.damping)
    f_ext = asm.external_force

    def rhs(t, x):
        cp, sp, w = excitation(asm, batch, np.array([t]))
        f = contact_forces(asm, x[None, :3], cp, sp, w)[0]
        return np.concatenate([x[3:], (f + f_ext - c * x[3:]) / m])

    t_s = settle_time(eq, system.operation.damping_ratio, settle_decay)
    period = float(ball_pass_period(asm, run.speed))
    n_settle = math.ceil(t_s / period)
    t_eval = (n_settle + np.arange(periods * 64) / 64.0) * period
    amp = run.waviness.total_amplitude
    w_top = 2 * math.pi * 10 / period
    atol = 1e-8 * np.array([amp] * 3 + [amp * w_top] * 3)
    x0 = np.concatenate([eq.displacement, np.zeros(3)])
    sol = solve_ivp(rhs, (0.0, t_eval[-1] + period / 64), x0, method="RK45", rtol=1e-8, atol=atol,
                    t_eval=t_eval)
    d = sol.y[:3].T - eq.displacement
    d = d - d.mean(axis=0)
    return math.sqrt(np.mean(d[:, 0] ** 2 + d[:, 1] ** 2)), math.sqrt(np.mean(d[:, 2] ** 2)), sol.nfev
