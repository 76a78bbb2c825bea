"""Fillet-foundation (gear body) compliance of Sainsot, Velex & Duverger (2004): seed Eq. (13).

    1/k_f = cos^2(alpha_m) / (B E) * [ L* (u_f/S_f)^2 + M* (u_f/S_f) + P* (1 + Q* tan^2 alpha_m) ]

with each of L*, M*, P*, Q* a polynomial fit in h_f = r_f / r_int and theta_f:

    X*(h_f, theta_f) = A / theta_f^2 + B h_f^2 + C h_f / theta_f + D / theta_f + E h_f + F

OCR correction: the seed prints ``P*(1 + Q* tan alpha_i)``; Sainsot et al. (2004) and every
implementation of it square the tangent, ``tan^2 alpha_m``, which is what is implemented.

Definitions (Sainsot 2004, Fig. 2): r_f root radius, r_int bore radius, theta_f the angle
between the tooth centre line and the point where the fillet meets the root circle,
S_f = 2 r_f theta_f the root-circle arc under the tooth, u_f the radial distance from the root
circle to the point where the line of action crosses the tooth centre line.
Validity of the fits (stated with the table): 1.4 <= h_f <= 7 and 0.01 <= theta_f <= 0.12 rad.
"""

from __future__ import annotations

import warnings

import numpy as np

from simulator.errors import ExtrapolationWarning

# Table 1 of Sainsot, Velex & Duverger, J. Mech. Design 126 (2004) 748-752: coefficients
# (A, B, C, D, E, F) of L*, M*, P*, Q*. Values as reproduced by two independent open
# implementations of the paper that agree digit for digit: petrobras/ross,
# ``ross/gear_mesh_TVMS.py`` (``_inv_kf``), and the PHM-BGU Laboratory (Ben-Gurion University)
# MATLAB gear model, ``calcInvFilletFoundationStiff.m`` (``coeffMtx``).
SAINSOT_TABLE: dict[str, tuple[float, float, float, float, float, float]] = {
    "L": (-5.574e-5, -1.9986e-3, -2.3015e-4, 4.7702e-3, 0.0271, 6.8045),
    "M": (60.111e-5, 28.100e-3, -83.431e-4, -9.9256e-3, 0.1624, 0.9086),
    "P": (-50.952e-5, 185.50e-3, 0.0538e-4, 53.300e-3, 0.2895, 0.9236),
    "Q": (-6.2042e-5, 9.0889e-3, -4.0964e-4, 7.8297e-3, -0.1472, 0.6904),
}

# Validity ranges of the fits (Sainsot 2004; restated by Chaari et al. 2009 and ross).
H_F_RANGE = (1.4, 7.0)
THETA_F_RANGE = (0.01, 0.12)   # rad


def body_ratio(root_radius_m: float, bore_radius_m: float) -> float:
    """h_f = r_f / r_int, clamped to the fit's range with an :class:`ExtrapolationWarning`.

    A bore of 0 (a pinion cut on its shaft, a wheel pressed on a solid axle) is a body stiffer
    than any the fit covers; it is represented by the fit's edge h_f = 7 (warned, not silent).
    """
    lo, hi = H_F_RANGE
    if bore_radius_m <= 0.0:
        warnings.warn(
            f"Sainsot fillet-foundation fit: solid body (bore 0) is outside h_f in [{lo}, {hi}];"
            f" using the fit's edge h_f = {hi}", ExtrapolationWarning, stacklevel=3)
        return hi
    h = root_radius_m / bore_radius_m
    if not lo <= h <= hi:
        warnings.warn(
            f"Sainsot fillet-foundation fit: h_f = {h:.3g} outside [{lo}, {hi}];"
            " clamped to the range", ExtrapolationWarning, stacklevel=3)
        h = min(max(h, lo), hi)
    return h


def coefficients(h_f: float, theta_f: float) -> dict[str, float]:
    """L*, M*, P*, Q* at (h_f, theta_f); warns when theta_f is outside its validity range.

    ``h_f`` is used as given (see :func:`body_ratio` for the clamped value).
    """
    lo, hi = THETA_F_RANGE
    if not lo <= theta_f <= hi:
        warnings.warn(
            f"Sainsot fillet-foundation fit: theta_f = {theta_f:.4g} rad outside [{lo}, {hi}]",
            ExtrapolationWarning, stacklevel=2)
    if not H_F_RANGE[0] <= h_f <= H_F_RANGE[1]:
        warnings.warn(
            f"Sainsot fillet-foundation fit: h_f = {h_f:.3g} outside {list(H_F_RANGE)}",
            ExtrapolationWarning, stacklevel=2)
    out = {}
    for name, (a, b, c, d, e, f) in SAINSOT_TABLE.items():
        out[name] = (a / theta_f**2 + b * h_f**2 + c * h_f / theta_f + d / theta_f
                     + e * h_f + f)
    return out


def fillet_compliance(u_f: np.ndarray, tau: np.ndarray, root_radius_m: float,
                      theta_f: float, coeffs: dict[str, float],
                      youngs_modulus_pa: float) -> np.ndarray:
    """Eq. (13) per unit face width: 1/k_f (m/N times metres of face), shape of ``u_f``.

    Parameters
    ----------
    u_f : ndarray  radial distance root circle -> crossing of the force line and the tooth
        centre line, m
    tau : ndarray  load angle alpha_m in the tooth frame, rad
    """
    s_f = 2.0 * root_radius_m * theta_f
    r = np.asarray(u_f) / s_f
    t = np.asarray(tau)
    return (np.cos(t) ** 2 / youngs_modulus_pa) * (
        coeffs["L"] * r**2 + coeffs["M"] * r + coeffs["P"] * (1.0 + coeffs["Q"] * np.tan(t) ** 2))


__all__ = ["SAINSOT_TABLE", "H_F_RANGE", "THETA_F_RANGE", "body_ratio", "coefficients",
           "fillet_compliance"]
