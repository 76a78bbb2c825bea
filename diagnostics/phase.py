"""Once-per-mesh Poincaré samples, the phase plane and a motion class from a measured signal.

The seed paper (Section 3, Figs. 7-10) reads the motion from the phase plane (displacement
against velocity) and from the Poincaré section sampled once per mesh period: one point is
period-1, two points period-2, n clustered points period-n, a closed curve quasi-periodic and
a scattered cloud chaotic. A housing accelerometer measures acceleration, so the plane here is
(integrated velocity, acceleration), sampled at every whole mesh cycle of the tracked angle
(:func:`diagnostics.tsa.track_angle`).
"""

from __future__ import annotations

import numpy as np
import scipy.fft as sfft

from diagnostics.tsa import AngleTrack, cubic_at

MAX_PERIOD = 8  # period-n orbits searched up to n = 8 (and at the shaft periods Z1, Z2)
# A period-n orbit: points n mesh cycles apart scatter less than this fraction of the
# acceleration's standard deviation.
PERIODIC_SPREAD = 0.1
# A closed curve: in each of the angular sectors around the centroid the radius varies by
# less than this fraction of its mean.
CURVE_SPREAD = 0.15
SECTORS = 16
MOTIONS = ("period-1", "period-2", "period-n", "quasi-periodic", "chaotic")


def integrate_velocity(x: np.ndarray, fs_hz: float, hp_hz: float,
                       xf: np.ndarray | None = None) -> np.ndarray:
    """Velocity (m/s) from acceleration by division by i 2 pi f, lines below ``hp_hz`` dropped
    (``xf``: ``rfft(x - x.mean())`` when the caller has it already)."""
    n = x.size
    if xf is None:
        xf = sfft.rfft(x - x.mean())
    f = np.arange(xf.size) * (fs_hz / n)
    with np.errstate(divide="ignore", invalid="ignore"):
        vf = np.where(f >= hp_hz, xf / (2j * np.pi * np.where(f > 0, f, 1.0)), 0.0)
    return sfft.irfft(vf, n=n)


def poincare(x: np.ndarray, fs_hz: float, track: AngleTrack, teeth_pinion: int,
             max_points: int = 4000, xf: np.ndarray | None = None
             ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Velocity and acceleration at every whole mesh cycle.

    Returns
    -------
    v, a : ndarray, shape (k,)
        Poincaré samples: velocity, m/s, and acceleration, m/s^2.
    vel : ndarray, shape (n,)
        The integrated velocity, m/s.
    """
    vel = integrate_velocity(x, fs_hz, 0.5 * track.pinion_hz, xf)
    mesh = track.rev * teeth_pinion
    k = np.arange(np.ceil(mesh[0]), np.floor(mesh[-1]) + 1)[:max_points]
    pos = np.interp(k, mesh, track.t_s) * fs_hz
    return cubic_at(vel, pos), cubic_at(x, pos), vel


def _spread(a: np.ndarray, v: np.ndarray, n: int) -> float:
    m = (a.size // n) * n
    if m < 2 * n:
        return float("inf")
    aa = a[:m].reshape(-1, n)
    vv = v[:m].reshape(-1, n)
    return float(np.sqrt(np.mean(aa.var(axis=0) + vv.var(axis=0))))


def motion_class(v: np.ndarray, a: np.ndarray, a_std: float, v_std: float,
                 periods: tuple[int, ...] = ()) -> tuple[str, int | None]:
    """Motion class of Poincaré samples (seed paper Section 3 criteria).

    Parameters
    ----------
    v, a : ndarray, shape (k,)
        Poincaré samples of velocity and acceleration.
    a_std, v_std : float
        Standard deviations of the full acceleration and velocity signals (the scale).
    periods : tuple of int
        Extra periods to test (the shaft periods in mesh cycles, Z1 and Z2).

    Returns
    -------
    motion : str
        One of ``MOTIONS``.
    period : int or None
        The period in mesh cycles when periodic.
    """
    if a.size < 16 or a_std <= 0 or v_std <= 0:
        return "chaotic", None
    an, vn = a / a_std, v / v_std
    for n in (*range(1, MAX_PERIOD + 1), *sorted(set(periods))):
        if _spread(an, vn, n) < PERIODIC_SPREAD:
            return ("period-1" if n == 1 else "period-2" if n == 2 else "period-n"), n
    ca, cv = an - an.mean(), vn - vn.mean()
    rho = np.hypot(ca, cv)
    phi = np.arctan2(cv, ca)
    sector = np.minimum(((phi + np.pi) / (2 * np.pi) * SECTORS).astype(int), SECTORS - 1)
    cvs = []
    for s in range(SECTORS):
        r = rho[sector == s]
        if r.size >= 3 and r.mean() > 0:
            cvs.append(r.std() / r.mean())
    if len(cvs) >= SECTORS - 2 and float(np.median(cvs)) < CURVE_SPREAD:
        return "quasi-periodic", None
    return "chaotic", None
