"""Amplitude spectra with correct scaling, Hann-window line interpolation and zoom windows.

A Hann window of length N has coherent gain sum(w)/N = 1/2; dividing the one-sided FFT by
sum(w)/2 returns the peak amplitude of a tone that falls on a bin. A tone between bins is
recovered exactly (in the absence of other lines) by the Hann interpolation below: for a tone
at bin k + delta the ratio of the two largest bins is alpha = (1 + delta) / (2 - delta), and the
window's response at delta is W(delta) = sinc(delta) / (1 - delta^2).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import scipy.fft as sfft


@dataclass(frozen=True)
class Spectrum:
    """One-sided amplitude spectrum.

    Attributes
    ----------
    hz : ndarray, shape (m,)
        Bin frequencies, Hz (cycles/sample when fs = 1).
    amplitude : ndarray, shape (m,)
        Peak amplitude of a tone at each bin, signal units (m/s^2).
    df : float
        Bin spacing, Hz.
    """

    hz: np.ndarray
    amplitude: np.ndarray
    df: float


def amplitude_spectrum(x: np.ndarray, fs_hz: float) -> Spectrum:
    """Hann-windowed one-sided amplitude spectrum of ``x`` (mean removed).

    Parameters
    ----------
    x : ndarray, shape (n,)
        Signal, m/s^2.
    fs_hz : float
        Sampling rate, Hz.
    """
    n = x.size
    w = np.hanning(n + 1)[:-1] if n > 1 else np.ones(1)  # periodic Hann (exact DFT sidelobes)
    xf = sfft.rfft((x - x.mean()) * w)
    amp = np.abs(xf) * (2.0 / w.sum())
    amp[0] *= 0.5
    if n % 2 == 0:
        amp[-1] *= 0.5
    return Spectrum(hz=np.arange(amp.size) * (fs_hz / n), amplitude=amp, df=fs_hz / n)


def _hann_response(delta: float) -> float:
    if abs(delta) < 1e-12:
        return 1.0
    return float(np.sinc(delta) / (1.0 - delta * delta))


def peak_near(spec: Spectrum, f0: float, tol_hz: float) -> tuple[float, float, bool]:
    """Largest line within ``tol_hz`` of ``f0``, Hann-interpolated.

    Returns
    -------
    hz, amplitude : float
        Interpolated frequency (Hz) and peak amplitude.
    is_peak : bool
        True when the chosen bin is a local maximum (a line, not a window edge).
    """
    a = spec.amplitude
    lo = max(int(np.floor((f0 - tol_hz) / spec.df)), 1)
    hi = min(int(np.ceil((f0 + tol_hz) / spec.df)), a.size - 2)
    if hi < lo:
        k = int(np.clip(round(f0 / spec.df), 1, a.size - 2))
    else:
        k = lo + int(np.argmax(a[lo:hi + 1]))
    is_peak = bool(a[k] >= a[k - 1] and a[k] >= a[k + 1])
    if not is_peak or a[k] == 0.0:
        return float(k * spec.df), float(a[k]), is_peak
    if a[k + 1] >= a[k - 1]:
        alpha = a[k + 1] / a[k]
        delta = (2.0 * alpha - 1.0) / (1.0 + alpha)
    else:
        alpha = a[k - 1] / a[k]
        delta = -(2.0 * alpha - 1.0) / (1.0 + alpha)
    delta = float(np.clip(delta, -0.5, 0.5))
    return float((k + delta) * spec.df), float(a[k] / _hann_response(delta)), True


def zoom(spec: Spectrum, center_hz: float, half_width_hz: float) -> dict[str, list[float]]:
    """The spectrum between ``center_hz -+ half_width_hz`` (seed paper Fig. 14 style zoom)."""
    lo = max(int(np.floor((center_hz - half_width_hz) / spec.df)), 0)
    hi = min(int(np.ceil((center_hz + half_width_hz) / spec.df)) + 1, spec.amplitude.size)
    return {"hz": spec.hz[lo:hi].tolist(), "amplitude": spec.amplitude[lo:hi].tolist()}


def compact(spec: Spectrum, f_max: float, points: int = 1500) -> dict[str, list[float]]:
    """Max-hold decimation of the spectrum up to ``f_max`` for plots (keeps every line)."""
    m = min(int(np.ceil(f_max / spec.df)) + 1, spec.amplitude.size)
    step = max(1, int(np.ceil(m / points)))
    m_even = (m // step) * step
    a = spec.amplitude[:m_even].reshape(-1, step)
    k = a.argmax(axis=1) + np.arange(a.shape[0]) * step
    return {"hz": spec.hz[k].tolist(), "amplitude": spec.amplitude[k].tolist()}
