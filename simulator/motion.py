"""Phase plane, Poincaré section and the motion classifier (seed paper Section 3).

The Poincaré section samples the normal mesh deflection and its rate once per mesh period
(the period of the parametric stiffness excitation). Classification:

1. period-n: the smallest n <= :data:`MAX_PERIOD` for which every Poincaré point returns to
   within ``tol`` of the point n samples earlier (distances in the scales of
   :func:`period_scales`, which wear does not change) — clustering the section into n points;
2. otherwise the largest Lyapunov exponent, by two nearby trajectories renormalised once per
   mesh period (:func:`simulator.integrators.rk4_lyapunov`; a short estimate first, accepted
   when clearly positive, else the full LYAPUNOV_PERIODS average): chaotic if it exceeds
   :data:`LYAPUNOV_TOL` per mesh period, quasi-periodic if not; the 0-1 test for chaos
   (Gottwald & Melbourne 2009, correlation method) on the Poincaré series is reported beside it
   as corroborating evidence (K near 1: chaos, near 0: regular).
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from simulator import integrators, kernel
from simulator.excitation import GearPairModel
from simulator.kernel_params import natural_frequency, param_vector

PERIOD_TOL = 1e-3  # return distance, in units of period_scales, counting as "same"
NO_BACKLASH_SCALE_M = 1e-6  # length unit of a mesh without backlash (the kernel's b_s there)
MAX_PERIOD = 16  # longest period named period-n
LYAPUNOV_TOL = 0.01  # per mesh period; above it the motion is chaotic
LYAPUNOV_PERIODS = 200  # mesh periods over which the exponent is averaged
LYAPUNOV_BURN = 20  # periods to align the separation first
LYAPUNOV_SHORT_PERIODS = 80  # first, short estimate ...
LYAPUNOV_CLEAR = 5 * LYAPUNOV_TOL  # ... accepted when it is this clearly positive
LYAPUNOV_D0 = 1e-7  # initial separation, in units of the relative-motion scales


def period_scales(m: GearPairModel) -> tuple[float, float]:
    """Length (m) and velocity (m/s) units of the Poincaré return distance and the Lyapunov
    separation: the unworn normal half-clearance b and ``b 2 pi f_mesh``.

    The unit must not depend on the wear depth, or wear alone moves the class: with the worn
    clearance b + h (the dead-zone threshold of Eq. 22-24) the tolerance grows 16x from
    h = 0 to 0.4 mm, and a period-2 orbit whose two section points stay 67 nm apart at every
    wear depth (the paper-fit gearbox at 66.5 Hz) reads period-1 from h = 0.05 mm on. The
    unworn b is the length of the paper's dimensionless form (Eq. 4-10) at h = 0, so every
    unworn result keeps its class. The alternatives are unfit for a fixed tolerance: the static
    mesh deflection F / k_mean is 0.5 um at 100 N m and zero without load, below the residual
    of the start-up transient of orbits near the mesh resonance (9 nm after 300 mesh periods),
    so 1e-3 of it calls settling period-1 orbits aperiodic; the static transmission error
    (1-4 um) has the same fault at 1e-3, and under Archard wear the error grows with the wear
    itself.
    """
    b0 = m.half_clearance_m if m.nominal_half_clearance_m is None else m.nominal_half_clearance_m
    ls = b0 if b0 > 0 else NO_BACKLASH_SCALE_M
    return ls, ls * 2 * math.pi * m.mesh_hz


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
    j = np.arange(1, n_tot + 1)[:, None]
    ns = np.arange(1, ncut + 1)
    c = rng.uniform(math.pi / 5, 4 * math.pi / 5, n_c)[None, :]
    p = np.cumsum(phi[:, None] * np.cos(j * c), axis=0)  # (N, n_c)
    q = np.cumsum(phi[:, None] * np.sin(j * c), axis=0)
    msd = np.array([np.mean((p[n:] - p[:-n]) ** 2 + (q[n:] - q[:-n]) ** 2, axis=0)
                    for n in ns])  # (ncut, n_c)
    d = msd - (phi.mean() ** 2) * (1 - np.cos(ns[:, None] * c)) / (1 - np.cos(c))
    dn = d - d.mean(axis=0)
    nn = ns - ns.mean()
    den = np.sqrt(np.sum(dn**2, axis=0) * np.sum(nn**2))
    ks = np.where(den > 0, (nn @ dn) / np.where(den > 0, den, 1.0), 0.0)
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


def lyapunov(m: GearPairModel, x_start: np.ndarray, t_start: float, spp: int,
             n_periods: int = LYAPUNOV_PERIODS, seed: int = 0) -> tuple[float, np.ndarray]:
    """Largest Lyapunov exponent (1/s) of the dimensional model from a state on the attractor.

    Separations are measured with lengths in units of :func:`period_scales` and velocities in
    that length times w_n (Eq. 7). Returns the exponent and the ln-growth per mesh period.
    """
    p = param_vector(m)
    ls, _ = period_scales(m)
    vs = ls * natural_frequency(m)
    rng = np.random.default_rng(seed)
    d_dir = np.concatenate([rng.normal(size=6) * ls, rng.normal(size=6) * vs])
    d_dir[4] /= m.base_radius_pinion_m
    d_dir[5] /= m.base_radius_wheel_m
    d_dir[10] /= m.base_radius_pinion_m
    d_dir[11] /= m.base_radius_wheel_m
    if m.off_loa:  # the off-line-of-action translations x_p, x_g and their velocities
        d_dir = np.concatenate([d_dir, rng.normal(size=2) * ls, rng.normal(size=2) * vs])
    dt = 1.0 / m.mesh_hz / spp
    ext = None if m.ext is None else np.ascontiguousarray(m.ext, dtype=float)
    lam, logs = integrators.rk4_lyapunov(kernel.MODEL_DIM, np.asarray(x_start, dtype=float),
                                         t_start, dt, n_periods, spp, LYAPUNOV_BURN, p, m.table,
                                         ext, d_dir, LYAPUNOV_D0, ls, vs)
    return float(lam), logs


def classify_model(m: GearPairModel, px: np.ndarray, pv: np.ndarray, *, x_start: np.ndarray,
                   t_start: float, spp: int) -> tuple[str, dict[str, Any]]:
    """:func:`classify` for a run of model ``m`` (scales of :func:`period_scales`); computes
    the exponent only when needed."""
    ls, vs = period_scales(m)
    n, _ = detect_period(px, pv, ls, vs)
    lam_p = None
    extra: dict[str, Any] = {}
    if not n:
        # sequential: a short estimate settles clear chaos; otherwise the full average
        lam, _ = lyapunov(m, x_start, t_start, spp, n_periods=LYAPUNOV_SHORT_PERIODS)
        extra["lyapunov_periods"] = LYAPUNOV_SHORT_PERIODS
        if lam / m.mesh_hz < LYAPUNOV_CLEAR:
            lam, _ = lyapunov(m, x_start, t_start, spp)
            extra["lyapunov_periods"] = LYAPUNOV_PERIODS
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
