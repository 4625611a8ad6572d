"""Waviness-induced response: RMS values and spectral lines of (run with waviness) - (run on perfect races).

Definitions (also in the README):
- vibration is the fluctuating part: the mean over the steady window is removed first and reported apart as
  the static offset (order 1 waviness shifts the shaft centre and does not vibrate it);
- radial RMS = sqrt(mean(dx^2 + dy^2)), axial RMS = sqrt(mean(dz^2)), likewise for the velocities;
- a line at frequency f has a radial amplitude sqrt((|X|^2 + |Y|^2) / 2), with X, Y the single-sided complex
  amplitudes of x and y at f. For a circular whirl this is its radius; for any motion the squares of the line
  amplitudes add up to the radial RMS squared. The axial amplitude is |Z| (peak), so axial RMS^2 = sum |Z|^2 / 2;
- a radial line is a forward whirl of radius a plus a backward one of radius b; its largest amplitude along any
  fixed direction (the semi-major axis of its ellipse) is a + b (:func:`whirl_radii`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class InducedResponse:
    """Waviness-induced response of R runs, SI units.

    Attributes
    ----------
    radial_rms, axial_rms : ndarray (R,)  [m]
    radial_velocity_rms, axial_velocity_rms : ndarray (R,)  [m/s]
    radial_offset, axial_offset : ndarray (R,)  [m]
        Static shift of the shaft centre caused by the waviness.
    line_frequencies : ndarray (R, L)  [Hz]
    line_radial, line_axial : ndarray (R, L)  [m]
        Line amplitudes (see module docstring), sorted by frequency; only lines above the threshold are kept by
        :func:`lines_above`.
    line_spectra : ndarray (R, L, 3) complex  [m]
        Single-sided complex amplitudes X, Y, Z of each line (x = Re(X e^{i 2 pi f t}), ...).
    """

    radial_rms: np.ndarray
    axial_rms: np.ndarray
    radial_velocity_rms: np.ndarray
    axial_velocity_rms: np.ndarray
    radial_offset: np.ndarray
    axial_offset: np.ndarray
    line_frequencies: np.ndarray
    line_radial: np.ndarray
    line_axial: np.ndarray
    line_spectra: np.ndarray


def induced_response(wavy: np.ndarray, perfect: np.ndarray, step: np.ndarray, periodic: bool,
                     turn: np.ndarray | None = None) -> InducedResponse:
    """Differences of two sampled trajectories on the same time grid.

    Parameters
    ----------
    wavy, perfect : ndarray (R, N, 6)
        States of the runs with and without waviness at the same times [m, m/s].
    step : ndarray (R,)
        Sample spacing [s].
    periodic : bool
        True when the N samples span exactly one period (lines are then the exact Fourier harmonics); else a
        Hann-windowed spectrum is searched for peaks.
    turn : ndarray (R,), optional
        Periodic runs whose orbit closes turned by this angle about the shaft axis [rad] (inner race, see
        :mod:`surrogate.physics.dynamics`): their response is evaluated over all time, see
        :func:`_turned_response`. Zero entries: plain periodic runs.
    """
    d = wavy - perfect
    if periodic and turn is not None and np.any(turn != 0):
        return _turned_response(d, step, turn)
    mean = d.mean(axis=1)
    f = d - mean[:, None, :]
    radial_rms = np.sqrt(np.mean(f[..., 0] ** 2 + f[..., 1] ** 2, axis=1))
    axial_rms = np.sqrt(np.mean(f[..., 2] ** 2, axis=1))
    rv = np.sqrt(np.mean(f[..., 3] ** 2 + f[..., 4] ** 2, axis=1))
    av = np.sqrt(np.mean(f[..., 5] ** 2, axis=1))
    n = d.shape[1]
    if periodic:
        spec = np.fft.rfft(f[..., :3], axis=1) * (2.0 / n)
        spec = spec[:, 1:(n - 1) // 2 + 1]  # drop DC and a Nyquist bin
        freqs = np.arange(1, spec.shape[1] + 1)[None, :] / (n * step[:, None])
    else:
        window = np.hanning(n)
        gain = window.sum()
        spec_all = np.fft.rfft(f[..., :3] * window[None, :, None], axis=1) * (2.0 / gain)
        spec, freqs = _peaks(spec_all, step, n)
    radial = np.sqrt((np.abs(spec[..., 0]) ** 2 + np.abs(spec[..., 1]) ** 2) / 2.0)
    axial = np.abs(spec[..., 2])
    return InducedResponse(radial_rms, axial_rms, rv, av, np.hypot(mean[:, 0], mean[:, 1]), np.abs(mean[:, 2]),
                           freqs, radial, axial, spec)


def _turned_response(d: np.ndarray, step: np.ndarray, turn: np.ndarray) -> InducedResponse:
    """The response of runs whose N samples span one period T after which the motion repeats turned by alpha
    (``turn``): u(t + T) = R(alpha) u(t).

    The radial motion xi = x + i y is e^{i alpha t / T} p(t) with p T-periodic, so its lines are the complex
    Fourier coefficients P_m of p, at frequencies nu_m = alpha / (2 pi T) + m / T: a forward whirl of radius |P_m|
    at nu_m > 0, a backward one at -nu_m otherwise. Over all time xi has no mean (no nu_m is zero but by
    coincidence) and RMS sqrt(sum |P_m|^2); the axial motion is T-periodic, as for the outer race. Lines come
    radial first (every m), then axial (every harmonic), each with its complex amplitudes X, Y, Z."""
    r, n, _ = d.shape
    phase = np.exp(-1j * turn[:, None] * np.arange(n)[None, :] / n)
    p = (d[..., 0] + 1j * d[..., 1]) * phase
    pv = (d[..., 3] + 1j * d[..., 4]) * phase
    z = d[..., 2] - d[..., 2].mean(axis=1, keepdims=True)
    vz = d[..., 5] - d[..., 5].mean(axis=1, keepdims=True)
    big = np.fft.fft(p, axis=1) / n  # P_m, m = 0 .. n-1 (m >= n/2 standing for m - n)
    m = np.fft.fftfreq(n, 1.0 / n)
    period = n * step
    nu = (turn[:, None] / (2 * np.pi) + m[None, :]) / period[:, None]
    keep = np.abs(m) < n / 2  # the Nyquist bin is not a line
    forward = nu >= 0
    # x = Re(X e^{i w t}), y = Re(Y e^{i w t}) at w = 2 pi |nu|: X = P, Y = -i P forward; X = P*, Y = i P* backward
    x_amp = np.where(forward, big, np.conj(big))
    y_amp = np.where(forward, -1j * big, 1j * np.conj(big))
    zs = np.fft.rfft(z, axis=1) * (2.0 / n)
    zs = zs[:, 1:(n - 1) // 2 + 1]
    fz = np.arange(1, zs.shape[1] + 1)[None, :] / period[:, None]
    n_rad = int(keep.sum())
    freqs = np.concatenate([np.abs(nu[:, keep]), fz], axis=1)
    spec = np.zeros((r, n_rad + zs.shape[1], 3), dtype=complex)
    spec[:, :n_rad, 0] = x_amp[:, keep]
    spec[:, :n_rad, 1] = y_amp[:, keep]
    spec[:, n_rad:, 2] = zs
    order = np.argsort(freqs, axis=1, kind="stable")
    freqs = np.take_along_axis(freqs, order, axis=1)
    spec = np.take_along_axis(spec, order[..., None], axis=1)
    radial = np.sqrt((np.abs(spec[..., 0]) ** 2 + np.abs(spec[..., 1]) ** 2) / 2.0)
    axial = np.abs(spec[..., 2])
    radial_rms = np.sqrt((np.abs(p) ** 2).mean(axis=1))
    rv = np.sqrt((np.abs(pv) ** 2).mean(axis=1))
    return InducedResponse(radial_rms, np.sqrt((z ** 2).mean(axis=1)), rv, np.sqrt((vz ** 2).mean(axis=1)),
                           np.zeros(r), np.abs(d[..., 2].mean(axis=1)), freqs, radial, axial, spec)


def whirl_radii(xy) -> tuple[np.ndarray, np.ndarray]:
    """Forward and backward whirl radii [m] of a radial line with complex amplitudes X, Y (last axis, 2 or 3):
    z = x + i y = ((X + iY)/2) e^{i w t} + ((X - iY)^*/2) e^{-i w t} (docs/model.md section 4.2).

    The whirl ellipse has semi-axes a + b and |a - b|; its RMS radius is sqrt((a^2 + b^2)) and the line amplitude
    of the module docstring, sqrt((|X|^2 + |Y|^2) / 2), equals it."""
    x, y = xy[..., 0], xy[..., 1]
    return np.abs(x + 1j * y) / 2.0, np.abs(x - 1j * y) / 2.0


def _peaks(spec_all: np.ndarray, step: np.ndarray, n: int):
    """Local maxima of a Hann spectrum, amplitude summed over the three bins of the main lobe peak.

    Returns spectra (R, P, 3) and frequencies (R, P), P the most peaks of any run, padded with zero amplitude.
    """
    power = (np.abs(spec_all) ** 2).sum(axis=2)
    r = power.shape[0]
    found = []
    for i in range(r):
        p = power[i]
        idx = np.flatnonzero((p[1:-1] > p[:-2]) & (p[1:-1] >= p[2:])) + 1
        found.append(idx)
    pmax = max((len(x) for x in found), default=0)
    out = np.zeros((r, max(pmax, 1), 3), dtype=complex)
    freqs = np.zeros((r, max(pmax, 1)))
    for i, idx in enumerate(found):
        if not len(idx):
            continue
        p = power[i]
        # parabolic interpolation of the peak position (in bins) on log power
        lp = np.log(np.maximum(p, 1e-300))
        a, b, c = lp[idx - 1], lp[idx], lp[idx + 1]
        den = a - 2 * b + c
        delta = np.where(den < 0, 0.5 * (a - c) / np.where(den < 0, den, -1.0), 0.0)
        # Hann amplitude correction for an off-bin tone: 1 / sinc-type scalloping of the Hann window
        corr = 1.0 / _hann_scallop(delta)
        out[i, :len(idx)] = spec_all[i, idx] * corr[:, None]
        freqs[i, :len(idx)] = (idx + delta) / (n * step[i])
    return out, freqs


def _hann_scallop(delta: np.ndarray) -> np.ndarray:
    """Amplitude response of a Hann window for a tone ``delta`` bins off centre (1 at delta = 0)."""
    x = np.asarray(delta, dtype=float)
    with np.errstate(invalid="ignore", divide="ignore"):
        val = np.sinc(x) / (1.0 - x * x)
    return np.where(np.abs(np.abs(x) - 1.0) < 1e-9, 0.5, val)


def lines_above(freqs: np.ndarray, radial: np.ndarray, axial: np.ndarray, relative: float, absolute: float):
    """Lines of one run whose radial or axial amplitude exceeds max(absolute, relative * strongest line).

    Parameters
    ----------
    freqs, radial, axial : ndarray (L,)  [Hz, m, m]
    relative : float  [-]
    absolute : float  [m]

    Returns
    -------
    list of (frequency [Hz], radial [m], axial [m], index into the arrays), by frequency.
    """
    strongest = float(max(radial.max(initial=0.0), axial.max(initial=0.0)))
    floor = max(absolute, relative * strongest)
    keep = np.flatnonzero((np.maximum(radial, axial) >= floor) & (np.maximum(radial, axial) > 0))
    keep = keep[np.argsort(freqs[keep], kind="stable")]
    return [(float(freqs[i]), float(radial[i]), float(axial[i]), int(i)) for i in keep]
