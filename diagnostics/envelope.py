"""Envelope spectrum of a band of the raw signal (demodulation around a resonance).

Bearing and local-tooth impacts excite structural resonances; the envelope of the band around
one resonance repeats at the fault rate, which the envelope spectrum shows as a line family.
"""

from __future__ import annotations

import numpy as np
import scipy.fft as sfft

from diagnostics.spectrum import Spectrum, amplitude_spectrum


def default_band(fs_hz: float, mesh_hz: float) -> tuple[float, float]:
    """A band above the analysed mesh family: from 3.5 x mesh to 0.45 fs (Hz)."""
    lo = 3.5 * mesh_hz
    hi = 0.45 * fs_hz
    if hi <= lo * 1.1:
        lo, hi = 0.25 * fs_hz, 0.45 * fs_hz
    return lo, hi


def envelope_spectrum(x: np.ndarray, fs_hz: float, band_hz: tuple[float, float],
                      xf: np.ndarray | None = None) -> Spectrum:
    """Amplitude spectrum of the envelope of ``x`` band-passed to ``band_hz``.

    Parameters
    ----------
    x : ndarray, shape (n,)
        Signal, m/s^2.
    fs_hz : float
    band_hz : (float, float)
        Pass band, Hz, 0 < lo < hi < fs/2.
    xf : ndarray, optional
        ``rfft(x - x.mean())`` when the caller has it already (it is not modified).

    Returns
    -------
    Spectrum
        Of the envelope (mean removed), m/s^2.
    """
    lo, hi = band_hz
    if not 0 < lo < hi <= fs_hz / 2:
        raise ValueError(f"`band_hz` must satisfy 0 < lo < hi <= fs/2, got {band_hz!r}")
    n = x.size
    if xf is None:
        xf = sfft.rfft(x - x.mean())
    f = np.arange(xf.size) * (fs_hz / n)
    full = np.zeros(n, dtype=complex)
    full[:xf.size] = np.where((f < lo) | (f > hi), 0.0, xf)
    full[1:xf.size] *= 2.0  # analytic signal
    env = np.abs(sfft.ifft(full))
    return amplitude_spectrum(env, fs_hz)
