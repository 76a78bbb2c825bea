"""Backlash dead zone, seed Eq. (16)-(18) and (22)-(24), in its dimensional form.

The clearance lives along the tooth normal: with normal half-clearance b (plus the wear depth
h, Eq. 22-24, see :func:`simulator.wear.half_clearance_m`) and normal mesh deflection x,

    f(x) = x - b   (x > b),   0   (|x| <= b),   x + b   (x < -b)

OCR correction (model-notes): the printed lower branch reads ``Y < threshold``; it is
``Y < -threshold``. The printed thresholds ``sin beta``/``cos beta`` (+ h) of Eq. 17-18 and
23-24 are projections of the normal clearance; the dimensionless thresholds follow from the
dimensional one, :func:`projected_thresholds`.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit


@njit(cache=True)
def dead_zone(x: float, half_clearance: float) -> float:
    """Scalar dead zone f(x) of Eq. (16)/(22) (compiled; callable from numba code), m."""
    if x > half_clearance:
        return x - half_clearance
    if x < -half_clearance:
        return x + half_clearance
    return 0.0


def dead_zone_array(x: np.ndarray, half_clearance: float) -> np.ndarray:
    """Vectorised :func:`dead_zone` over an array of deflections (m), same shape as ``x``."""
    xa = np.asarray(x, dtype=float)
    b = float(half_clearance)
    if not (math.isfinite(b) and b >= 0):
        raise ValueError(f"`half_clearance` must be a non-negative finite number, got {b!r}")
    return np.where(xa > b, xa - b, np.where(xa < -b, xa + b, 0.0))


def projected_thresholds(half_clearance_m: float, helix_angle_rad: float,
                         length_scale_m: float = 1.0) -> tuple[float, float]:
    """Dead-zone thresholds on the transverse and the axial relative displacement.

    A normal deflection x_n = y cos(beta) (transverse part) or z sin(beta) (axial part) closes
    the normal clearance b when |y| > b / cos(beta) or |z| > b / sin(beta); divided by
    ``length_scale_m`` (the seed's gap length b of Eq. 4-5) for the dimensionless form.
    The axial threshold is infinite for a spur pair.
    """
    c, s = math.cos(helix_angle_rad), math.sin(helix_angle_rad)
    ty = half_clearance_m / c / length_scale_m
    tz = half_clearance_m / s / length_scale_m if s > 0 else math.inf
    return ty, tz
