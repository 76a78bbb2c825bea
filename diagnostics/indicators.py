"""Condition indicators: global statistics, velocity RMS with its ISO 20816 zone, and the
TSA-based gear metrics FM0, FM4, NA4, M6A, M8A, ER, NB4.

Definitions follow Lebold, McClintic, Campbell, Byington & Maynard, "Review of vibration
analysis methods for gearbox diagnostics and prognostics" (MFPT 54, 2000), as implemented in
MATLAB's ``gearConditionMetrics``:

- FM0 = PPA(TSA) / sum_k A(k Z): peak-to-peak of the TSA over the mesh-harmonic amplitudes.
- FM4 = N sum (d - dbar)^4 / (sum (d - dbar)^2)^2, d the difference signal (normalised kurtosis).
- M6A = N^2 sum (d - dbar)^6 / (sum (d - dbar)^2)^3, M8A = N^3 sum (d - dbar)^8 / (...)^4.
- NA4 = mean (r - rbar)^4 / (baseline variance of r)^2, r the residual signal; without a
  baseline the current record's variance is used (NA4 then equals the residual's kurtosis).
- NB4 = the same with the envelope of the TSA band-passed around the mesh order.
- ER = RMS(d) / RMS(regular).
"""

from __future__ import annotations

import numpy as np
import scipy.fft as sfft

# ISO 20816-3 evaluation-zone boundaries, r.m.s. velocity in mm/s, 10-1000 Hz, for group 2
# machines (15-300 kW) on rigid foundations: A/B 1.4, B/C 2.8, C/D 4.5 (Table A.2).
ISO20816_ZONES_MM_S = (1.4, 2.8, 4.5)
VELOCITY_BAND_HZ = (10.0, 1000.0)


def global_stats(x: np.ndarray) -> dict[str, float]:
    """RMS (of the mean-removed signal), kurtosis (non-excess: 3 for a Gaussian, 1.5 for a sine),
    peak-to-peak and crest factor (max |x - mean| / RMS)."""
    xc = x - x.mean()
    x2 = xc * xc  # not np.dot: a threaded BLAS call costs milliseconds on a busy machine
    m2 = float(x2.mean())
    rms = float(np.sqrt(m2))
    m4 = float(np.mean(x2 * x2))
    return {"rms": rms, "kurtosis": m4 / (m2 * m2) if m2 > 0 else float("nan"),
            "peak_to_peak": float(x.max() - x.min()),
            "crest_factor": float(np.abs(xc).max() / rms) if rms > 0 else float("nan")}


def band_rms(x: np.ndarray, fs_hz: float, lo_hz: float, hi_hz: float,
             integrate: bool = False, xf: np.ndarray | None = None) -> float:
    """RMS of ``x`` restricted to [lo_hz, hi_hz] by Parseval over the (unwindowed) DFT.

    With ``integrate`` each line is divided by 2 pi f (acceleration -> velocity, m/s^2 -> m/s).
    Over the whole band (0, fs/2) without integration it equals ``std(x)`` exactly.
    ``xf``: ``rfft(x - x.mean())`` when the caller has it already.
    """
    n = x.size
    if xf is None:
        xf = sfft.rfft(x - x.mean())
    f = np.arange(xf.size) * (fs_hz / n)
    p = np.abs(xf) ** 2
    p[1:] *= 2.0
    if n % 2 == 0:
        p[-1] *= 0.5
    sel = (f >= lo_hz) & (f <= hi_hz)
    if integrate:
        sel &= f > 0
        p = np.where(sel, p / np.where(f > 0, (2 * np.pi * f) ** 2, 1.0), 0.0)
    return float(np.sqrt(p[sel].sum()) / n)


def velocity_rms_mm_s(x: np.ndarray, fs_hz: float, xf: np.ndarray | None = None
                      ) -> float | None:
    """Velocity RMS over 10-1000 Hz, mm/s (ISO 20816 band); None if fs does not cover it."""
    if fs_hz <= 2 * VELOCITY_BAND_HZ[1]:
        return None
    return 1e3 * band_rms(x, fs_hz, *VELOCITY_BAND_HZ, integrate=True, xf=xf)


def iso_zone(v_mm_s: float | None) -> str | None:
    """ISO 20816-3 zone letter A-D of a velocity RMS (group 2, rigid foundation)."""
    if v_mm_s is None:
        return None
    for letter, limit in zip("ABC", ISO20816_ZONES_MM_S, strict=True):
        if v_mm_s <= limit:
            return letter
    return "D"


def _moment_ratio(d: np.ndarray, k: int) -> float:
    dc = d - d.mean()
    m2 = float(np.mean(dc * dc))
    if m2 <= 0:
        return float("nan")
    return float(np.mean(dc ** k) / m2 ** (k // 2))


def envelope(y: np.ndarray, lo_order: int, hi_order: int) -> np.ndarray:
    """Envelope |analytic signal| of periodic ``y`` band-passed to orders [lo, hi]."""
    n = y.size
    spec = sfft.fft(y)
    keep = np.zeros(n)
    keep[lo_order:hi_order + 1] = 2.0  # positive frequencies only: analytic signal
    return np.abs(sfft.ifft(spec * keep))


def tsa_metrics(tsa_signal: np.ndarray, order_amplitude: np.ndarray, teeth: int,
                sig: dict[str, np.ndarray], baseline: dict | None = None) -> dict[str, float]:
    """FM0, FM4, NA4, M6A, M8A, ER, NB4 of one shaft's TSA (see the module docstring).

    Parameters
    ----------
    tsa_signal : ndarray, shape (N,)
    order_amplitude : ndarray, shape (N // 2 + 1,)
    teeth : int
        Tooth count of the gear on that shaft.
    sig : dict
        ``regular``, ``residual``, ``difference`` from :func:`diagnostics.tsa.gear_signals`.
    baseline : dict, optional
        ``residual_variance`` and ``envelope_variance`` of a healthy reference (the
        ``*_variance`` entries this function returns for that reference).
    """
    d, r, reg = sig["difference"], sig["residual"], sig["regular"]
    mesh_orders = np.arange(teeth, order_amplitude.size, teeth)
    mesh_sum = float(order_amplitude[mesh_orders].sum())
    ppa = float(tsa_signal.max() - tsa_signal.min())
    rc = r - r.mean()
    var_r = float(np.mean(rc * rc))
    half = max(teeth // 2, 1)
    e = envelope(tsa_signal, max(teeth - half, 1), min(teeth + half, tsa_signal.size // 2 - 1))
    ec = e - e.mean()
    var_e = float(np.mean(ec * ec))
    b = baseline or {}
    var_r_ref = float(b.get("residual_variance") or var_r)
    var_e_ref = float(b.get("envelope_variance") or var_e)
    rms_reg = float(np.sqrt(np.mean(reg * reg)))
    return {
        "fm0": ppa / mesh_sum if mesh_sum > 0 else float("nan"),
        "fm4": _moment_ratio(d, 4),
        "m6a": _moment_ratio(d, 6),
        "m8a": _moment_ratio(d, 8),
        "na4": float(np.mean(rc ** 4) / var_r_ref ** 2) if var_r_ref > 0 else float("nan"),
        "nb4": float(np.mean(ec ** 4) / var_e_ref ** 2) if var_e_ref > 0 else float("nan"),
        "er": float(np.sqrt(np.mean(d * d)) / rms_reg) if rms_reg > 0 else float("nan"),
        "residual_variance": var_r,
        "envelope_variance": var_e,
    }
