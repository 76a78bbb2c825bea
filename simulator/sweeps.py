"""Bifurcation sweeps over pinion shaft frequency or wear depth (seed paper Fig. 6, 9, 10).

Each point integrates the discarded transient (:func:`simulator.dynamics.transient_periods`),
then ``periods`` recorded mesh periods with fixed-step RK4; it keeps the Poincaré samples of
the normal mesh deflection, the motion class with its evidence, and the RMS, kurtosis and
peak-to-peak of the pinion-housing acceleration over the recorded internal steps (uniformly
spaced, ``steps_per_mesh`` per mesh period). Points run on all cores in threads: the compiled
kernels release the GIL (``nogil=True``).
"""

from __future__ import annotations

import math
import os
from collections.abc import Callable, Sequence
from concurrent.futures import ThreadPoolExecutor, as_completed
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from simulator import dynamics, excitation, motion
from simulator import integrators as ig
from simulator.excitation import GearPairModel

OVER = ("shaft_hz", "wear_mm")


@dataclass
class BifurcationResult:
    """A sweep: per value, the Poincaré samples, class and acceleration statistics.

    Attributes
    ----------
    over : str   "shaft_hz" (pinion shaft frequency, Hz) or "wear_mm"
    values : ndarray, shape (n,)
    poincare : ndarray, shape (n, periods)   normal mesh deflection once per mesh period, m
    poincare_velocity : ndarray, shape (n, periods)   its rate, m/s
    motion : list of str   class per value
    evidence : list of dict   classifier numbers per value
    rms, kurtosis, peak_to_peak : ndarray, shape (n,)   of the acceleration (m/s^2; -; m/s^2)
    mesh_hz : ndarray, shape (n,)
    transient_periods : ndarray, shape (n,)   mesh periods discarded per value
    """

    over: str
    values: np.ndarray
    poincare: np.ndarray
    poincare_velocity: np.ndarray
    motion: list[str]
    evidence: list[dict[str, Any]]
    rms: np.ndarray
    kurtosis: np.ndarray
    peak_to_peak: np.ndarray
    mesh_hz: np.ndarray
    transient_periods: np.ndarray
    extra: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        """Plain-Python dict (the CLI's ``--json`` object once ``diagnostics.jsonsafe.json_safe``
        has turned the evidence's numpy numbers and NaN into JSON)."""
        return {
            "over": self.over,
            "points": [
                {"value": float(v), "mesh_hz": float(f), "motion": c,
                 "poincare_m": [float(x) for x in p], "rms": float(r), "kurtosis": float(k),
                 "peak_to_peak": float(pp), "evidence": dict(ev)}
                for v, f, c, p, r, k, pp, ev in zip(self.values, self.mesh_hz, self.motion,
                                                    self.poincare, self.rms, self.kurtosis,
                                                    self.peak_to_peak, self.evidence,
                                                    strict=True)],
        }


def stats_features(stats: np.ndarray) -> tuple[float, float, float]:
    """RMS, kurtosis (non-excess, 3 for a Gaussian) and peak-to-peak from the kernel moments."""
    n, s1, s2, s3, s4, lo, hi = stats
    mu = s1 / n
    var = s2 / n - mu * mu
    m4 = s4 / n - 4 * mu * s3 / n + 6 * mu * mu * s2 / n - 3 * mu**4
    kurt = m4 / var**2 if var > 0 else math.nan
    return math.sqrt(s2 / n), kurt, hi - lo


def sweep_point(m: GearPairModel, periods: int, lyapunov: bool = True) -> dict[str, Any]:
    """One bifurcation point: transient, ``periods`` recorded mesh periods, class, features."""
    n_tr = dynamics.transient_periods(m)
    spp = dynamics.steps_per_mesh(m)
    raw = dynamics.integrate(m, n_transient=n_tr, n_periods=periods, t_out=np.zeros(0), spp=spp)
    px = raw.poinc[:, 12 + ig.C_DN]
    pv = raw.poinc[:, 12 + ig.C_VN]
    if lyapunov:
        cls, ev = motion.classify_model(m, px, pv, x_start=raw.x_end, t_start=raw.t_end,
                                        spp=spp)
    else:
        cls, ev = motion.classify(px, pv, *motion.period_scales(m), None)
    rms, kurt, p2p = stats_features(raw.stats)
    return {"px": px, "pv": pv, "motion": cls, "evidence": ev, "rms": rms, "kurtosis": kurt,
            "p2p": p2p, "mesh_hz": m.mesh_hz, "transient": n_tr}


def sweep_models(models: Sequence[GearPairModel], *, over: str, values: np.ndarray,
                 periods: int = 300, progress: Callable[[int, int], None] | None = None,
                 workers: int | None = None, lyapunov: bool = True) -> BifurcationResult:
    """Run :func:`sweep_point` for each model on ``workers`` threads (default: all cores)."""
    n = len(models)
    workers = (os.cpu_count() or 1) if workers is None else int(workers)
    if workers < 1:
        raise ValueError(f"`workers` must be >= 1, got {workers!r}")
    res: list[dict[str, Any] | None] = [None] * n
    done = 0
    with ThreadPoolExecutor(max_workers=workers) as pool:
        futs = {pool.submit(sweep_point, m, periods, lyapunov): i for i, m in enumerate(models)}
        for fut in as_completed(futs):
            res[futs[fut]] = fut.result()
            done += 1
            if progress is not None:
                progress(done, n)
    rr: list[dict[str, Any]] = [r for r in res if r is not None]
    return BifurcationResult(
        over=over, values=np.asarray(values, dtype=float),
        poincare=np.array([r["px"] for r in rr]), poincare_velocity=np.array([r["pv"] for r in rr]),
        motion=[r["motion"] for r in rr], evidence=[r["evidence"] for r in rr],
        rms=np.array([r["rms"] for r in rr]), kurtosis=np.array([r["kurtosis"] for r in rr]),
        peak_to_peak=np.array([r["p2p"] for r in rr]), mesh_hz=np.array([r["mesh_hz"] for r in rr]),
        transient_periods=np.array([r["transient"] for r in rr]))


def bifurcation(gb, *, over: str = "shaft_hz", values, torque_nm: float, rpm: float | None = None,
                wear_mm: float = 0.0, periods: int = 300,
                progress: Callable[[int, int], None] | None = None,
                workers: int | None = None) -> BifurcationResult:
    """Bifurcation diagram of gearbox ``gb`` over pinion shaft frequency or wear depth.

    Parameters
    ----------
    over : {"shaft_hz", "wear_mm"}
    values : array_like, shape (n,)   shaft frequencies (Hz) or wear depths (mm)
    torque_nm : float   pinion torque, N m
    rpm : float, optional   pinion speed for a wear sweep (required there)
    wear_mm : float   wear depth for a shaft-frequency sweep, mm
    periods : int   recorded mesh periods per value, after the transient
    progress : callable(done, total), optional   called as points finish
    workers : int, optional   threads (default: all cores)
    """
    if over not in OVER:
        raise ValueError(f"`over` must be one of {OVER}, got {over!r}")
    vals = np.asarray(values, dtype=float).ravel()
    if vals.size == 0 or not np.all(np.isfinite(vals)):
        raise ValueError("`values` must be a non-empty array of finite numbers")
    if not (isinstance(periods, int | np.integer) and periods >= 4):
        raise ValueError(f"`periods` must be a whole number >= 4, got {periods!r}")
    if over == "shaft_hz":
        if np.any(vals <= 0):
            raise ValueError("`values` (shaft frequencies, Hz) must be positive")
        base = excitation.build(gb, wear_mm=wear_mm, rpm=60.0 * float(vals[0]),
                                torque_nm=torque_nm)
        models = [base.with_speed(v) for v in vals]
    else:
        if rpm is None:
            raise ValueError("`rpm` is required for a sweep over `wear_mm`")
        if np.any(vals < 0):
            raise ValueError("`values` (wear depths, mm) must be non-negative")
        models = [excitation.build(gb, wear_mm=float(v), rpm=rpm, torque_nm=torque_nm)
                  for v in vals]
    return sweep_models(models, over=over, values=vals, periods=int(periods), progress=progress,
                        workers=workers)
