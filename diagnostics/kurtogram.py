"""Spectral kurtosis and the band where a signal is most impulsive (Antoni 2006).

Bearing-defect impacts ring the housing's structural modes at a few kHz; the band around the
excited mode is where the impacts stand out of the gear mesh and the noise, and the envelope
of that band repeats at the defect rate (McFadden & Smith 1984; Randall & Antoni 2011). The
spectral kurtosis ``K(f) = <|X(t, f)|^4> / <|X(t, f)|^2>^2 - 2`` of the short-time Fourier
transform is 0 for stationary Gaussian noise (and -1 for a pure tone, such as a mesh line) and
positive where transients sit. Evaluated for several window lengths it is the STFT form of the
kurtogram (Antoni 2006, "The spectral kurtosis: a useful tool for characterising
non-stationary signals", MSSP 20); the best (window, frequency) cell gives the band.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.signal import stft

WINDOWS = (32, 64, 128, 256)  # STFT window lengths, samples (band widths fs/N .. fs/8N)
# a cell counts as impulsive when its kurtosis exceeds this many standard deviations of the
# estimate for Gaussian noise (sqrt(4 / frames), Antoni 2006 Sec. 4) and this absolute level
SK_SIGMAS = 6.0
SK_MIN = 0.3


@dataclass(frozen=True)
class ImpulsiveBand:
    """The most impulsive band: ``(lo_hz, hi_hz)``, its centre, its spectral kurtosis, the
    window that found it, and whether it is impulsive at all (``significant``)."""

    lo_hz: float
    hi_hz: float
    centre_hz: float
    kurtosis: float
    window: int
    significant: bool


def spectral_kurtosis(x: np.ndarray, fs_hz: float, window: int) -> tuple[np.ndarray, np.ndarray,
                                                                          int]:
    """Spectral kurtosis of ``x`` for one STFT window length.

    Parameters
    ----------
    x : ndarray, shape (n,)   signal (any unit)
    fs_hz : float   sampling rate, Hz
    window : int   Hann window length, samples (75 % overlap)

    Returns
    -------
    (f, sk, frames) : ndarray, ndarray, int   frequencies (Hz), kurtosis per frequency, and the
        number of STFT frames it was estimated from

    Examples
    --------
    >>> rng = np.random.default_rng(0)
    >>> f, sk, k = spectral_kurtosis(rng.normal(size=25600), 25600.0, 64)
    >>> bool(abs(np.median(sk)) < 0.1)
    True
    """
    f, _, z = stft(np.asarray(x, dtype=float), fs=fs_hz, window="hann", nperseg=window,
                   noverlap=3 * window // 4, boundary=None, padded=False)
    p = np.abs(z) ** 2
    m2 = p.mean(axis=1)
    m4 = (p**2).mean(axis=1)
    sk = m4 / np.maximum(m2, 1e-300) ** 2 - 2.0
    return f, sk, z.shape[1]


def impulsive_band(x: np.ndarray, fs_hz: float, lo_hz: float, hi_hz: float,
                   windows: tuple[int, ...] = WINDOWS) -> ImpulsiveBand:
    """The band of ``[lo_hz, hi_hz]`` where ``x`` is most impulsive (the kurtogram's maximum).

    Parameters
    ----------
    x : ndarray, shape (n,)   signal
    fs_hz : float   sampling rate, Hz
    lo_hz, hi_hz : float   where to search (e.g. above the mesh family, below Nyquist)
    windows : tuple of int   STFT window lengths tried

    Returns
    -------
    ImpulsiveBand   band edges: the best cell's centre +- one window bandwidth (``fs / N``),
        clipped to the search range
    """
    x = np.asarray(x, dtype=float)
    if x.ndim != 1 or x.size < 4 * max(windows):
        raise ValueError(f"`x` must be 1-D with at least {4 * max(windows)} samples")
    if not 0 < lo_hz < hi_hz <= fs_hz / 2:
        raise ValueError(f"need 0 < lo_hz < hi_hz <= fs/2, got {lo_hz!r}, {hi_hz!r}")
    best = None
    for w in windows:
        f, sk, frames = spectral_kurtosis(x, fs_hz, w)
        bw = fs_hz / w
        sel = (f - bw >= lo_hz) & (f + bw <= hi_hz)
        if not sel.any():
            continue
        i = np.nonzero(sel)[0][int(np.argmax(sk[sel]))]
        sigma = math.sqrt(4.0 / max(frames, 1))
        score = sk[i] / sigma  # cells of different windows compared in units of their noise
        if best is None or score > best[0]:
            best = (score, float(f[i]), float(sk[i]), w, bw, sigma)
    if best is None:
        return ImpulsiveBand(lo_hz, hi_hz, 0.5 * (lo_hz + hi_hz), 0.0, 0, False)
    score, fc, k, w, bw, sigma = best
    return ImpulsiveBand(lo_hz=max(lo_hz, fc - bw), hi_hz=min(hi_hz, fc + bw), centre_hz=fc,
                         kurtosis=k, window=w,
                         significant=bool(k > SK_MIN and k > SK_SIGMAS * sigma))
