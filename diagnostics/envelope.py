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


# Oversampling of the decimated envelope against the band width: |z| is not band-limited,
# but its content beyond a few band widths is far below the lines read from it.
ENVELOPE_OVERSAMPLING = 4


def envelope_spectrum(x: np.ndarray, fs_hz: float, band_hz: tuple[float, float],
                      xf: np.ndarray | None = None, f_max_hz: float | None = None) -> Spectrum:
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
    f_max_hz : float, optional
        Highest envelope frequency the caller reads. When given, the envelope is formed at a
        reduced rate: the band's lines, shifted to base band (which leaves ``|z|`` as it is),
        go through an inverse DFT of ``ENVELOPE_OVERSAMPLING`` x the band's line count (at
        least 2 ``f_max_hz`` / df lines), which samples the same ``|z(t)|`` over the same
        duration at fewer instants; the spectrum has the same df and reaches at least
        ``f_max_hz``. Default: the full rate.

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
    df = fs_hz / n
    k0 = max(int(np.ceil(lo / df)), 1)
    k1 = min(int(np.floor(hi / df)), xf.size - 1)
    m = n
    if f_max_hz is not None:
        want = max(ENVELOPE_OVERSAMPLING * (k1 - k0 + 1), 2 * int(np.ceil(f_max_hz / df)) + 2)
        m = min(n, sfft.next_fast_len(want))
    if m < n:  # base band: line k0 at index 0
        full = np.zeros(m, dtype=complex)
        full[:k1 - k0 + 1] = 2.0 * xf[k0:k1 + 1]
        env = np.abs(sfft.ifft(full)) * (m / n)
        return amplitude_spectrum(env, m / (n / fs_hz))
    f = np.arange(xf.size) * df
    full = np.zeros(n, dtype=complex)
    full[:xf.size] = np.where((f < lo) | (f > hi), 0.0, xf)
    full[1:xf.size] *= 2.0  # analytic signal
    env = np.abs(sfft.ifft(full))
    return amplitude_spectrum(env, fs_hz)
