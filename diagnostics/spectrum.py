"""Amplitude spectra with correct scaling, Hann-window line interpolation and zoom windows.

A Hann window of length N has coherent gain sum(w)/N = 1/2; dividing the one-sided FFT by
sum(w)/2 returns the peak amplitude of a tone that falls on a bin. A tone between bins is
recovered exactly (in the absence of other lines) by the Hann interpolation below: for a tone
at bin k + delta the ratio of the two largest bins is alpha = (1 + delta) / (2 - delta), and the
window's response at delta is W(delta) = sinc(delta) / (1 - delta^2).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache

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


@lru_cache(maxsize=8)
def _hann(n: int) -> np.ndarray:
    """Periodic Hann window (exact DFT sidelobes), cached by length; read-only."""
    w = np.hanning(n + 1)[:-1] if n > 1 else np.ones(1)
    w.setflags(write=False)
    return w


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
    w = _hann(n)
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


@dataclass(frozen=True)
class Spectrogram:
    """Amplitude spectra of consecutive frames of a signal.

    Attributes
    ----------
    time_s : ndarray, shape (k,)
        Frame centres, s.
    hz : ndarray, shape (m,)
        Bin frequencies up to the requested maximum, Hz.
    level_db : ndarray, shape (k, m)
        Amplitude of each frame's :func:`amplitude_spectrum`, dB re 1 signal unit (floored at
        -180 dB).
    """

    time_s: np.ndarray
    hz: np.ndarray
    level_db: np.ndarray


def spectrogram(x: np.ndarray, fs_hz: float, *, frames: int = 48, f_max_hz: float | None = None,
                min_frame: int = 256) -> Spectrogram:
    """Spectrogram of ``x``: ``frames`` consecutive non-overlapping frames (each at least
    ``min_frame`` samples long, so a short signal gives fewer frames), spectra up to
    ``f_max_hz`` (default Nyquist).

    Examples
    --------
    >>> fs = 1000.0
    >>> t = np.arange(4000) / fs
    >>> sg = spectrogram(np.sin(2 * np.pi * 100 * t), fs, frames=4)
    >>> sg.level_db.shape, float(sg.hz[sg.level_db[0].argmax()])
    ((4, 501), 100.0)
    """
    x = np.asarray(x, dtype=float)
    if x.ndim != 1 or x.size < min_frame:
        raise ValueError(f"`x` must be a 1-D signal of at least {min_frame} samples, got shape "
                         f"{x.shape}")
    if frames < 1:
        raise ValueError(f"`frames` must be >= 1, got {frames}")
    seg = max(min_frame, x.size // frames)
    f_max = fs_hz / 2 if f_max_hz is None else min(f_max_hz, fs_hz / 2)
    hz = np.arange(seg // 2 + 1) * (fs_hz / seg)
    keep = hz <= f_max
    levels = [20 * np.log10(np.maximum(amplitude_spectrum(x[i * seg:(i + 1) * seg],
                                                          fs_hz).amplitude[keep], 1e-9))
              for i in range(x.size // seg)]
    return Spectrogram(time_s=(np.arange(len(levels)) + 0.5) * seg / fs_hz, hz=hz[keep],
                       level_db=np.array(levels))
