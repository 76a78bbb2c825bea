"""Phase plane, Poincaré section and the motion classifier (seed paper Section 3).

The Poincaré section samples the normal mesh deflection and its rate once per mesh period
(the period of the parametric stiffness excitation). Classification:

1. period-n: the smallest n <= :data:`MAX_PERIOD` for which every Poincaré point returns to
   within ``tol`` of the point n samples earlier (distances in the relative-motion scales
   b_s and b_s w_mesh) — clustering the section into n points;
2. otherwise the largest Lyapunov exponent, by two nearby trajectories renormalised once per
   mesh period (:func:`simulator.integrators.rk4_lyapunov`): chaotic if it exceeds
   :data:`LYAPUNOV_TOL` per mesh period, quasi-periodic if not; the 0-1 test for chaos
   (Gottwald & Melbourne 2009, correlation method) on the Poincaré series is reported beside it
   as corroborating evidence (K near 1: chaos, near 0: regular).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

PERIOD_TOL = 1e-3  # return distance, in units of the relative-motion scales, counting as "same"
MAX_PERIOD = 16  # longest period named period-n
LYAPUNOV_TOL = 0.01  # per mesh period; above it the motion is chaotic
LYAPUNOV_PERIODS = 200  # mesh periods over which the exponent is averaged
LYAPUNOV_BURN = 20  # periods to align the separation first
LYAPUNOV_D0 = 1e-7  # initial separation, in units of the relative-motion scales


def detect_period(px: np.ndarray, pv: np.ndarray, ls: float, vs: float, *,
                  tol: float = PERIOD_TOL, max_period: int = MAX_PERIOD) -> tuple[int, float]:
    """Smallest period n (in mesh periods) of a Poincaré series, 0 if none up to max_period.

    Returns
    -------
    n : int   the period, or 0
    d1 : float   the largest one-period return distance (relative), for the evidence
    """
    z = np.column_stack([np.asarray(px) / ls, np.asarray(pv) / vs])
    dists = []
    for n in range(1, max_period + 1):
        if z.shape[0] < 2 * n + 2:
            break
        d = float(np.max(np.hypot(*(z[n:] - z[:-n]).T)))
        dists.append(d)
        if d < tol:
            return n, dists[0]
    return 0, (dists[0] if dists else math.nan)


def zero_one_test(phi: np.ndarray, n_c: int = 64, seed: int = 0) -> float:
    """Median K of the 0-1 test for chaos (correlation method) of a scalar series."""
    phi = np.asarray(phi, dtype=float)
    n_tot = phi.size
    if n_tot < 40 or np.ptp(phi) == 0:
        return 0.0
    phi = phi - phi.mean()
    rng = np.random.default_rng(seed)
    ncut = n_tot // 10
    j = np.arange(1, n_tot + 1)
    ns = np.arange(1, ncut + 1)
    ks = []
    for c in rng.uniform(math.pi / 5, 4 * math.pi / 5, n_c):
        p = np.cumsum(phi * np.cos(j * c))
        q = np.cumsum(phi * np.sin(j * c))
        msd = np.array([np.mean((p[n:] - p[:-n]) ** 2 + (q[n:] - q[:-n]) ** 2) for n in ns])
        d = msd - (phi.mean() ** 2) * (1 - np.cos(ns * c)) / (1 - math.cos(c))
        if np.std(d) == 0:
            ks.append(0.0)
            continue
        ks.append(float(np.corrcoef(ns, d)[0, 1]))
    return float(np.median(ks))


def classify(px: np.ndarray, pv: np.ndarray, ls: float, vs: float,
             lyapunov_per_period: float | None) -> tuple[str, dict[str, Any]]:
    """Class and evidence from Poincaré samples and (when not periodic) the Lyapunov exponent."""
    n, d1 = detect_period(px, pv, ls, vs)
    ev: dict[str, Any] = {"n_poincare": int(len(px)), "return_distance_1": d1,
                          "period_tol": PERIOD_TOL,
                          "poincare_spread_m": float(np.ptp(px)) if len(px) else 0.0}
    if n:
        ev["period"] = n
        return ("period-1" if n == 1 else "period-2" if n == 2 else "period-n"), ev
    ev["period"] = None
    ev["k01"] = zero_one_test(px)
    if lyapunov_per_period is None:
        return "quasi-periodic", ev
    ev["lyapunov_per_mesh_period"] = lyapunov_per_period
    ev["lyapunov_tol"] = LYAPUNOV_TOL
    return ("chaotic" if lyapunov_per_period > LYAPUNOV_TOL else "quasi-periodic"), ev


def lyapunov(m, x_start: np.ndarray, t_start: float, spp: int,
             n_periods: int = LYAPUNOV_PERIODS, seed: int = 0) -> tuple[float, np.ndarray]:
    """Largest Lyapunov exponent (1/s) of the dimensional model from a state on the attractor.

    Returns the exponent and the ln-growth per mesh period.
    """
    from simulator import dynamics, integrators, kernel

    p = dynamics.param_vector(m)
    ls, vs = dynamics.scales(m)
    rng = np.random.default_rng(seed)
    d_dir = np.concatenate([rng.normal(size=6) * ls, rng.normal(size=6) * vs])
    d_dir[4] /= m.base_radius_pinion_m
    d_dir[5] /= m.base_radius_wheel_m
    d_dir[10] /= m.base_radius_pinion_m
    d_dir[11] /= m.base_radius_wheel_m
    dt = 1.0 / m.mesh_hz / spp
    lam, logs = integrators.rk4_lyapunov(kernel.MODEL_DIM, np.asarray(x_start, dtype=float),
                                         t_start, dt, n_periods, spp, LYAPUNOV_BURN, p, m.table,
                                         None if m.ext is None else np.ascontiguousarray(m.ext, dtype=float), d_dir,
                                         LYAPUNOV_D0, ls, vs)
    return float(lam), logs


def classify_model(m, px: np.ndarray, pv: np.ndarray, *, x_start: np.ndarray, t_start: float,
                   spp: int) -> tuple[str, dict[str, Any]]:
    """:func:`classify` for a run of model ``m``; computes the exponent only when needed."""
    from simulator import dynamics

    ls, _ = dynamics.scales(m)
    vs = ls * 2 * math.pi * m.mesh_hz
    n, _ = detect_period(px, pv, ls, vs)
    lam_p = None
    extra: dict[str, Any] = {}
    if not n:
        lam, _ = lyapunov(m, x_start, t_start, spp)
        lam_p = lam / m.mesh_hz
        extra["lyapunov_per_s"] = lam
    cls, ev = classify(px, pv, ls, vs, lam_p)
    ev.update(extra)
    return cls, ev


def phase_plane(result) -> tuple[np.ndarray, np.ndarray]:
    """(mesh deflection m, its rate m/s) of a :class:`~simulator.dynamics.SimulationResult`."""
    return result.mesh_deflection_m, result.mesh_velocity_m_s


def spectrum(accel: np.ndarray, fs_hz: float) -> tuple[np.ndarray, np.ndarray]:
    """One-sided amplitude spectrum (Hann window, amplitude-corrected) of the acceleration."""
    a = np.asarray(accel, dtype=float)
    w = np.hanning(a.size)
    amp = np.abs(np.fft.rfft((a - a.mean()) * w)) * 2 / w.sum()
    return np.fft.rfftfreq(a.size, 1 / fs_hz), amp
