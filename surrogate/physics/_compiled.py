"""The RK4 period integration of periodic shooting, compiled (numba).

The numpy right-hand side (:class:`surrogate.physics.dynamics._Rhs`) is about 35 array operations per call
whatever the batch size: at 120 runs a call takes 175 us, at 7 runs still 110 us, so the shooting's later
Newton iterations (a few runs left) cost as much as the first. This module does the same arithmetic, ball by
ball, in one compiled loop over runs, steps and RK4 stages: the same model and step, the
excitation read from the tables the shooting precomputes, results equal to round-off (tested against the numpy
path).

The first call compiles (a few seconds) and caches the machine code in ``$WAVETOL_CACHE/numba`` (numba
``cache=True``; ``NUMBA_CACHE_DIR``, when set, wins); later processes load it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit
from numba.core import config

from ..cache import cache_root

# the cache directory is fixed when a function is decorated: set for this module's kernels only, then restored
_numba_cache_dir = config.CACHE_DIR
if not _numba_cache_dir:
    config.CACHE_DIR = str(cache_root() / "numba")


@njit(cache=True, fastmath=False)
def _accel(x, y, z, vx, vy, vz, cos_t, sin_t, wav_t, ball_t, row, k):
    """Acceleration of one run's shaft at one half step (the contact forces of its bearings' balls)."""
    p0, q0, a0, off, hertz, inv_m = k[0], k[1], k[2], k[3], k[4], k[5]
    fx = k[9]
    fy = k[10]
    fz = k[11]
    c0 = k[12]
    n_bearings = int(k[13])
    n_ball = cos_t.shape[1]
    for b in range(n_bearings):
        sign = 1.0 if b == 0 else -1.0
        u_a = off + sign * z
        q = q0 + u_a
        na = u_a * (2.0 * q0 + u_a) + c0
        for j in range(n_ball):
            cp = cos_t[row, j]
            sp = sin_t[row, j]
            u_r = x * cp + y * sp + wav_t[row, b, j]
            p = p0 + u_r
            big_a = math.sqrt(p * p + q * q)
            delta = (u_r * (2.0 * p0 + u_r) + na) / (big_a + a0) + ball_t[row, b, j]
            if delta > 0.0:
                qa = hertz * delta * math.sqrt(delta) / big_a
                fx -= qa * p * cp
                fy -= qa * p * sp
                fz -= qa * q * sign
    return ((fx - k[6] * vx) * inv_m, (fy - k[7] * vy) * inv_m, (fz - k[8] * vz) * inv_m)


@njit(cache=True)
def rk4_tables(x0, h, n_steps, cos_all, sin_all, wav_all, ball_all, rows, k, out):
    """RK4 over ``n_steps`` steps for runs ``x0`` (M, 6) with steps ``h`` (M,); run m reads row ``rows[m]`` of the
    excitation tables (half step i: ``cos_all[i]``, ``sin_all[i]`` (R, Z), race waviness ``wav_all[i]`` and ball
    diameter change ``ball_all[i]`` (R, 2, Z)).
    ``k``: p0, q0, a0, preload offset, Hertz constant, 1 / mass, damping (3), external force (3), the approach
    constant p0^2 + q0^2 - a0^2, the number of bearings (1 or 2).
    Writes the state at the start of every step into ``out`` (M, n_steps, 6) when it has n_steps columns (else
    nothing); returns the final states (M, 6)."""
    m_runs = x0.shape[0]
    final = np.empty((m_runs, 6))
    record = out.shape[1] == n_steps
    for m in range(m_runs):
        row = rows[m]
        hm = h[m]
        s = np.empty(6)
        for c in range(6):
            s[c] = x0[m, c]
        for n in range(n_steps):
            if record:
                for c in range(6):
                    out[m, n, c] = s[c]
            i0 = 2 * n
            a1 = _accel(s[0], s[1], s[2], s[3], s[4], s[5], cos_all[i0], sin_all[i0], wav_all[i0], ball_all[i0],
                        row, k)
            k1 = (s[3], s[4], s[5], a1[0], a1[1], a1[2])
            t = np.empty(6)
            for c in range(6):
                t[c] = s[c] + 0.5 * hm * k1[c]
            a2 = _accel(t[0], t[1], t[2], t[3], t[4], t[5], cos_all[i0 + 1], sin_all[i0 + 1], wav_all[i0 + 1],
                        ball_all[i0 + 1], row, k)
            k2 = (t[3], t[4], t[5], a2[0], a2[1], a2[2])
            for c in range(6):
                t[c] = s[c] + 0.5 * hm * k2[c]
            a3 = _accel(t[0], t[1], t[2], t[3], t[4], t[5], cos_all[i0 + 1], sin_all[i0 + 1], wav_all[i0 + 1],
                        ball_all[i0 + 1], row, k)
            k3 = (t[3], t[4], t[5], a3[0], a3[1], a3[2])
            for c in range(6):
                t[c] = s[c] + hm * k3[c]
            a4 = _accel(t[0], t[1], t[2], t[3], t[4], t[5], cos_all[i0 + 2], sin_all[i0 + 2], wav_all[i0 + 2],
                        ball_all[i0 + 2], row, k)
            k4 = (t[3], t[4], t[5], a4[0], a4[1], a4[2])
            for c in range(6):
                s[c] = s[c] + (hm / 6.0) * (k1[c] + 2.0 * k2[c] + 2.0 * k3[c] + k4[c])
        for c in range(6):
            final[m, c] = s[c]
    return final


config.CACHE_DIR = _numba_cache_dir
