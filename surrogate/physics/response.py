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


def induced_response(wavy: np.ndarray, perfect: np.ndarray, step: np.ndarray, periodic: bool) -> InducedResponse:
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
    """
    d = wavy - perfect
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
    list of (frequency [Hz], radial [m], axial [m]), by frequency.
    """
    strongest = float(max(radial.max(initial=0.0), axial.max(initial=0.0)))
    floor = max(absolute, relative * strongest)
    keep = (np.maximum(radial, axial) >= floor) & (np.maximum(radial, axial) > 0)
    order = np.argsort(freqs[keep])
    return [(float(f), float(a), float(b)) for f, a, b in
            zip(freqs[keep][order], radial[keep][order], axial[keep][order])]
