"""Mesh harmonics and their shaft-order sidebands in the amplitude spectrum.

Around each mesh harmonic h * f_m (h = 1..3) the lines h * f_m + o * f_s (o = +-1..+-3) of each
shaft s (pinion, and wheel when its tooth count is known) are searched within a tolerance of the
predicted frequency and Hann-interpolated (:func:`diagnostics.spectrum.peak_near`). The seed
paper's Section 4 reads exactly these lines (2555 and 2701 Hz around 2628 Hz, Fig. 14).
"""

from __future__ import annotations

import numpy as np

from diagnostics.spectrum import Spectrum, peak_near

HARMONICS = (1, 2, 3)
ORDERS = (-3, -2, -1, 1, 2, 3)
# Search half-width around a predicted line: a fraction of the shaft frequency (so neighbouring
# sidebands never overlap), but at least 1.5 bins (the Hann main lobe is +-2 bins wide).
TOL_SHAFT_FRACTION = 0.25
TOL_MIN_BINS = 1.5


def tolerance_hz(spec: Spectrum, shaft_hz: float) -> float:
    """Half-width of the search window around a predicted sideband, Hz."""
    return max(TOL_MIN_BINS * spec.df, min(TOL_SHAFT_FRACTION * shaft_hz, 4 * spec.df))


def mesh_harmonics(spec: Spectrum, mesh_hz: float, pinion_hz: float) -> list[dict]:
    """Mesh harmonics 1-3x: ``[{"harmonic": h, "hz": f, "amplitude": a}, ...]`` below Nyquist."""
    out = []
    nyq = spec.hz[-1]
    tol = tolerance_hz(spec, pinion_hz)
    for h in HARMONICS:
        if h * mesh_hz + tol >= nyq:
            continue
        f, a, _ = peak_near(spec, h * mesh_hz, tol)
        out.append({"harmonic": h, "hz": f, "amplitude": a})
    return out


def find_sidebands(spec: Spectrum, mesh_hz: float, shafts: dict[str, float]) -> list[dict]:
    """Sidebands of every shaft around every mesh harmonic.

    Parameters
    ----------
    spec : Spectrum
    mesh_hz : float
        Mesh frequency, Hz.
    shafts : dict
        Shaft name -> shaft frequency, Hz (e.g. ``{"pinion": 33.3}``; wheel omitted if unknown).

    Returns
    -------
    list of dict
        ``{"harmonic", "order", "shaft", "hz", "predicted_hz", "amplitude", "is_peak"}``.
    """
    out = []
    nyq = spec.hz[-1]
    for h in HARMONICS:
        for name, fs_ in shafts.items():
            tol = tolerance_hz(spec, fs_)
            for o in ORDERS:
                f0 = h * mesh_hz + o * fs_
                if f0 - tol <= 0 or f0 + tol >= nyq:
                    continue
                f, a, is_peak = peak_near(spec, f0, tol)
                out.append({"harmonic": h, "order": o, "shaft": name, "hz": f,
                            "predicted_hz": f0, "amplitude": a, "is_peak": is_peak})
    return out


def sideband_index(order_amplitude: np.ndarray, teeth: int, tsa_std: float) -> tuple[float, float]:
    """Sideband index and sideband level factor from a shaft's TSA order spectrum.

    SI = (A(Z - 1) + A(Z + 1)) / 2 and SLF = (A(Z - 1) + A(Z + 1)) / std(TSA) (Lebold et al.
    2000; MATLAB ``gearConditionMetrics``), A the amplitude of order k of the TSA over one
    revolution of the shaft whose gear has Z = ``teeth`` teeth (the mesh is order Z).

    Parameters
    ----------
    order_amplitude : ndarray, shape (m,)
        Amplitude of orders 0..m-1 of the TSA, m/s^2.
    teeth : int
        Tooth count Z.
    tsa_std : float
        Standard deviation of the TSA, m/s^2.
    """
    if teeth + 1 >= order_amplitude.size:
        return float("nan"), float("nan")
    pair = float(order_amplitude[teeth - 1] + order_amplitude[teeth + 1])
    return pair / 2.0, (pair / tsa_std if tsa_std > 0 else float("nan"))
