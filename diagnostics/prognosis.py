"""Prognosis: from a gearbox's series of wear estimates to the kilometre at which it reaches
its wear limit (model-based inference).

The model (Archard sliding wear)
--------------------------------
Archard's law, written for the depth at a point of a flank, is ``dh/ds = k p``: the depth
grows with the sliding distance ``s`` at contact pressure ``p``; ``k`` is the dimensional wear
coefficient, m^2/N (1 m^2/N = 1e9 mm^3/(N m)). The estimates' wear depth is the maximum depth
of the Archard profile of :mod:`simulator.wear` (at the end of the path of contact farthest
from the pitch point P, where the sliding is largest); the model follows the pinion flank
there:

* per mesh of a pinion tooth, that flank point passes the Hertzian contact band of half-width
  ``a`` and slides ``ds = 2 a zeta`` against the wheel, with ``zeta = |v1 - v2| / v1`` the
  pinion's specific sliding there (v = the flanks' rolling speeds along the line of action);
  the mean pressure over the band is ``p = w / (2 a)`` (Hertz line contact, ``w`` the normal
  load per unit length of contact line), so each mesh adds ``dh = k w zeta``;
* ``w`` from the recording's pinion torque T: ``w = T / (r_b1 eps_alpha b)`` (normal force
  ``T / (r_b1 cos beta_b)`` shared by the mean contact-line length ``eps_alpha b / cos
  beta_b``);
* meshes per km: the wheel sits on the axle, so a pinion tooth meshes ``1000 / (pi D) z2 / z1``
  times per km, D the train's wheel (tread) diameter, which the gearbox does not know: an
  assumption (:data:`DEFAULT_WHEEL_DIAMETER_M`, a setting of the service).

The load between two recordings is taken as the mean of the loads the two show (each
recording's torque stands for the duty around it), so the sliding exposure
``X(km) = sum meshes x w zeta`` is piecewise linear in km; beyond the last recording the
gearbox is assumed to run at the mean load of its recordings (the load spectrum they show).
Only the recordings whose estimates are used count here: a left-out recording changes
nothing. The depth is then ``h = h0 + k X``: a straight line in X, fitted by weighted least
squares, each estimate weighted by its interval (95 % interval -> sigma = width / 3.92), the
covariance scaled up by the reduced chi-square when it exceeds 1. A plain weighted straight
line in km is fitted alongside as the check.

The wheel's own wear (which also opens the profile gap) and the variation of ``zeta`` over
the flank are not modelled separately: ``k`` is an effective coefficient of the gap at the
reference point.

Without odometer readings the same model runs against time (days; ``k`` is then not
dimensional and is not reported, and there is no ``limit_at_km``).

Refusals (:class:`PrognosisRefused`, a ``ValueError``): fewer than 3 usable estimates, or a
wear rate whose 90 % interval includes zero (a flat series: nothing to extrapolate).
"""

from __future__ import annotations

import datetime as dt
import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from statistics import NormalDist
from typing import Any

import numpy as np

from diagnostics.matching import CONDITIONS, ConditionThresholds
from simulator.geometry import GearGeometry
from simulator.params import Gearbox

# Wheel tread diameter of a high-speed train when new: 920 mm (EN 13979-1 range 1000-760 mm;
# the 920 mm wheel of the CRH380 / ICE 3 families). Used to turn km into axle revolutions.
DEFAULT_WHEEL_DIAMETER_M = 0.92
# a 95 % normal interval spans 2 x 1.96 sigma
SIGMA_PER_95_WIDTH = 1.0 / (2 * 1.959964)
# the wear matcher's posterior grid step (0.0025 mm): no interval resolves less than this
MIN_SIGMA_MM = 0.0025 / 2
INTERVAL_LEVEL = 0.90  # of limit_at_km, limit_at_date and the rate
SAMPLES = 20000  # parameter draws propagated to the limit
MIN_ESTIMATES = 3
_EPOCH = dt.datetime(1970, 1, 1, tzinfo=dt.UTC)


class PrognosisRefused(ValueError):
    """The history does not support a prognosis (too few usable estimates, or no growth)."""


@dataclass(frozen=True)
class WearEstimate:
    """One diagnosis of the asset.

    ``wear_mm`` the estimate, ``interval_mm`` its 95 % interval (lo, hi), mm; ``recorded_at``
    timezone-aware; ``odometer_km`` the train's odometer, km (None = not given);
    ``torque_nm`` the recording's pinion torque, N m (None = unknown).
    """

    wear_mm: float | None
    interval_mm: tuple[float, float] | None
    condition: str
    recorded_at: dt.datetime
    odometer_km: float | None = None
    torque_nm: float | None = None
    recording_id: int | None = None

    @classmethod
    def from_mapping(cls, d: Mapping[str, Any]) -> WearEstimate:
        """From a mapping with ``wear_mm``, ``wear_interval_mm``, ``condition``,
        ``recorded_at`` (datetime or ISO 8601) and optionally ``odometer_km``, ``torque_nm``,
        ``recording_id``."""
        t = d.get("recorded_at")
        if isinstance(t, str):
            t = dt.datetime.fromisoformat(t.replace("Z", "+00:00"))
        if not isinstance(t, dt.datetime):
            raise ValueError(f"`recorded_at` must be a datetime or ISO 8601 text, got {t!r}")
        if t.tzinfo is None:
            t = t.replace(tzinfo=dt.UTC)
        iv = d.get("wear_interval_mm")
        return cls(wear_mm=_opt_float(d.get("wear_mm")),
                   interval_mm=(float(iv[0]), float(iv[1])) if iv else None,
                   condition=str(d.get("condition") or "unknown"), recorded_at=t,
                   odometer_km=_opt_float(d.get("odometer_km")),
                   torque_nm=_opt_float(d.get("torque_nm")),
                   recording_id=d.get("recording_id"))


def _opt_float(v: Any) -> float | None:
    if v is None:
        return None
    f = float(v)
    return f if math.isfinite(f) else None


@dataclass(frozen=True)
class SlidingModel:
    """Archard exposure of the pinion flank at the point of maximum profile depth.

    Attributes
    ----------
    meshes_per_km : float
        Meshes of one pinion tooth per km of the train.
    specific_sliding : float
        ``|v1 - v2| / v1`` of the pinion at the reference point (path end farthest from P).
    contact_length_m : float
        Mean total contact-line length ``eps_alpha b / cos beta_b``, m.
    base_radius_pinion_m, normal_radius_m, contact_modulus_pa : float
        ``r_b1``; relative radius of curvature at the reference point in the normal plane, m;
        Hertz ``E* = E / (2 (1 - nu^2))``, Pa.
    """

    meshes_per_km: float
    specific_sliding: float
    contact_length_m: float
    base_radius_pinion_m: float
    base_helix_angle_rad: float
    normal_radius_m: float
    contact_modulus_pa: float
    wheel_diameter_m: float

    @classmethod
    def from_gearbox(cls, gb: Gearbox, wheel_diameter_m: float = DEFAULT_WHEEL_DIAMETER_M
                     ) -> SlidingModel:
        """The model of ``gb`` on a train with wheels of ``wheel_diameter_m``.

        Examples
        --------
        >>> from simulator.params import reference_gearbox
        >>> m = SlidingModel.from_gearbox(reference_gearbox())
        >>> round(m.meshes_per_km)
        865
        """
        if not (isinstance(wheel_diameter_m, int | float) and math.isfinite(wheel_diameter_m)
                and 0.3 <= wheel_diameter_m <= 2.0):
            raise ValueError(f"`wheel_diameter_m` must lie in [0.3, 2] m, got "
                             f"{wheel_diameter_m!r}")
        g = GearGeometry.from_gearbox(gb)
        z1, z2 = g.teeth_pinion, g.teeth_wheel
        t1t2 = g.line_of_action_length_m
        s_p = g.base_radius_pinion_m * math.tan(g.transverse_pressure_angle_rad)
        a, e = g.path_start_m, g.path_end_m
        s = a if abs(a - s_p) >= abs(e - s_p) else e  # farthest from P: the maximum depth
        rho1, rho2 = s, t1t2 - s
        zeta = abs(rho1 - (z1 / z2) * rho2) / rho1  # |v1 - v2| / v1, v_i = omega_i rho_i
        cb = math.cos(g.base_helix_angle_rad)
        gp = gb.gear_pair
        return cls(meshes_per_km=1000.0 / (math.pi * wheel_diameter_m) * z2 / z1,
                   specific_sliding=zeta,
                   contact_length_m=g.contact_ratio_transverse * g.face_width_m / cb,
                   base_radius_pinion_m=g.base_radius_pinion_m,
                   base_helix_angle_rad=g.base_helix_angle_rad,
                   normal_radius_m=rho1 * rho2 / (rho1 + rho2) / cb,
                   contact_modulus_pa=gp.youngs_modulus_pa / (2 * (1 - gp.poisson_ratio**2)),
                   wheel_diameter_m=float(wheel_diameter_m))

    def line_load(self, torque_nm: float) -> float:
        """Normal load per unit length of contact line ``w``, N/m, at pinion torque N m."""
        f_n = torque_nm / (self.base_radius_pinion_m * math.cos(self.base_helix_angle_rad))
        return f_n / self.contact_length_m

    def contact(self, torque_nm: float) -> tuple[float, float, float]:
        """Hertz half-width ``a`` (m), mean pressure ``p`` (Pa) and sliding distance per mesh
        ``ds = 2 a zeta`` (m) at the reference point; ``p ds = w zeta``."""
        w = self.line_load(torque_nm)
        a = math.sqrt(4 * w * self.normal_radius_m / (math.pi * self.contact_modulus_pa))
        return a, w / (2 * a), 2 * a * self.specific_sliding

    def exposure_per_mesh(self, torque_nm: float) -> float:
        """``p ds`` of one mesh, N/m (the depth it adds is ``k`` times this)."""
        return self.line_load(torque_nm) * self.specific_sliding


@dataclass(frozen=True)
class _Line:
    """Weighted straight-line fit ``y = a + b x``: estimates, covariance, reduced chi-square."""

    theta: np.ndarray  # (a, b)
    cov: np.ndarray
    red_chi2: float

    def rate_interval(self, level: float) -> tuple[float, float]:
        """Normal ``level`` interval of the slope b."""
        z = NormalDist().inv_cdf((1 + level) / 2)
        sb = math.sqrt(self.cov[1, 1])
        return float(self.theta[1] - z * sb), float(self.theta[1] + z * sb)


def fit_line(x: np.ndarray, y: np.ndarray, sigma: np.ndarray) -> _Line:
    """Weighted least squares of ``y = a + b x`` with standard errors ``sigma``; the
    covariance is scaled by the reduced chi-square when that exceeds 1 (the errors were
    understated).

    Examples
    --------
    >>> f = fit_line(np.array([0., 1, 2]), np.array([1., 3, 5]), np.ones(3))
    >>> [round(float(v), 6) for v in f.theta]
    [1.0, 2.0]
    """
    x, y, sigma = (np.asarray(v, dtype=float) for v in (x, y, sigma))
    if not (x.shape == y.shape == sigma.shape and x.ndim == 1 and x.size >= 2):
        raise ValueError("`x`, `y`, `sigma` must be 1-D arrays of the same length >= 2")
    if not (np.all(np.isfinite(x)) and np.all(np.isfinite(y)) and np.all(sigma > 0)):
        raise ValueError("`x`, `y` must be finite and `sigma` positive")
    w = 1.0 / sigma**2
    a_mat = np.stack([np.ones_like(x), x], axis=1)
    normal = a_mat.T @ (a_mat * w[:, None])
    cov = np.linalg.inv(normal)
    theta = cov @ (a_mat.T @ (w * y))
    dof = max(x.size - 2, 1)
    red = float(np.sum(w * (y - a_mat @ theta) ** 2) / dof)
    return _Line(theta, cov * max(1.0, red), red)


def _quantiles(v: np.ndarray, level: float) -> list[float | None]:
    q = np.quantile(v, [(1 - level) / 2, 0.5, (1 + level) / 2], method="inverted_cdf")
    return [float(x) if math.isfinite(x) else None for x in q]


def _limit_positions(fit: _Line, limit: float, rng: np.random.Generator, n: int
                     ) -> np.ndarray:
    """``x`` at which ``a + b x`` reaches ``limit`` for ``n`` draws of (a, b) from the fit's
    normal; +inf for draws that never reach it (b <= 0)."""
    th = rng.multivariate_normal(fit.theta, fit.cov, size=n, method="cholesky")
    with np.errstate(divide="ignore", invalid="ignore"):
        x = (limit - th[:, 0]) / th[:, 1]
    return np.where(th[:, 1] > 0, x, np.inf)


def _piecewise_inverse(knots_x: np.ndarray, knots_y: np.ndarray, slope_after: float,
                       slope_before: float) -> Callable[[np.ndarray], np.ndarray]:
    """Inverse of the increasing piecewise-linear ``y(x)`` through the knots, extended with
    the given slopes (dy/dx) beyond them: ``x(y)``."""
    def inv(y: np.ndarray) -> np.ndarray:
        y = np.asarray(y, dtype=float)
        out = np.interp(y, knots_y, knots_x)
        after = y > knots_y[-1]
        before = y < knots_y[0]
        with np.errstate(invalid="ignore"):
            out = np.where(after, knots_x[-1] + (y - knots_y[-1]) / slope_after, out)
            out = np.where(before, knots_x[0] + (y - knots_y[0]) / slope_before, out)
        return np.where(np.isinf(y), np.inf, out)
    return inv


def cumulative_exposure(axis: np.ndarray, exposure_per_mesh: np.ndarray,
                        meshes_per_unit: float) -> np.ndarray:
    """Archard exposure ``X = sum p ds`` (N/m) accumulated from the first reading.

    Parameters
    ----------
    axis : ndarray, shape (n,)
        Odometer readings, km (or days), non-decreasing.
    exposure_per_mesh : ndarray, shape (n,)
        ``p ds`` of one mesh at each reading's load (:meth:`SlidingModel.exposure_per_mesh`),
        N/m; between two readings the mean of the two (trapezoid).
    meshes_per_unit : float
        Meshes of a pinion tooth per axis unit (:attr:`SlidingModel.meshes_per_km`).

    Returns
    -------
    ndarray, shape (n,)
        Exposure at each reading, N/m; the Archard depth there is ``h0 + k X``.

    Examples
    --------
    >>> cumulative_exposure(np.array([0., 10, 20]), np.array([1., 3, 3]), 2.0).tolist()
    [0.0, 40.0, 100.0]
    """
    x = np.asarray(axis, dtype=float)
    q = np.asarray(exposure_per_mesh, dtype=float)
    if x.shape != q.shape or x.ndim != 1 or x.size < 1 or np.any(np.diff(x) < 0):
        raise ValueError("`axis` must be non-decreasing and `exposure_per_mesh` of its shape")
    return np.concatenate([[0.0], np.cumsum(meshes_per_unit * 0.5 * (q[1:] + q[:-1])
                                            * np.diff(x))])


def _class_width(th: ConditionThresholds, wear_mm: float) -> float:
    """Width of the condition class of ``wear_mm`` (severe, unbounded above: the width of
    worn)."""
    edges = [0.0, th.healthy_below, th.early_wear_below, th.worn_below]
    i = min(CONDITIONS.index(th.classify(max(wear_mm, 0.0))), 2)
    return edges[i + 1] - edges[i]


def _iso_date(t: float | None) -> str | None:
    if t is None:
        return None
    return (_EPOCH + dt.timedelta(days=t)).date().isoformat()


def prognose(estimates: Sequence[WearEstimate | Mapping[str, Any]], gearbox: Gearbox, *,
             thresholds: ConditionThresholds | None = None, limit_mm: float | None = None,
             wheel_diameter_m: float = DEFAULT_WHEEL_DIAMETER_M,
             level: float = INTERVAL_LEVEL, samples: int = SAMPLES, seed: int = 0,
             leave_out_unknown: bool = True, max_interval_mm: float | None = None
             ) -> dict[str, Any]:
    """Kilometre and date at which the asset's wear reaches ``limit_mm``.

    Parameters
    ----------
    estimates : sequence of WearEstimate or mappings (:meth:`WearEstimate.from_mapping`)
        The asset's diagnoses, any order.
    gearbox : Gearbox
        The asset's model (geometry of the sliding and the Hertz contact).
    thresholds : ConditionThresholds, optional
        Condition classes; ``limit_mm`` defaults to the severe threshold ``worn_below``.
    wheel_diameter_m : float
        Train wheel diameter, m (km -> axle revolutions).
    level : float
        Probability of the reported intervals (0.9).
    samples, seed : int
        Draws of the fitted parameters propagated to the limit (fixed seed: the same history
        gives the same answer).
    leave_out_unknown : bool
        Leave out estimates of condition ``unknown`` (default). False: every estimate with
        an interval is used, weighted by it (the weights alone discount the vague ones).
    max_interval_mm : float, optional
        Leave out estimates whose interval is wider than this, mm; default the width of the
        estimate's condition class.

    Returns
    -------
    dict
        ``wear_rate_mm_per_1000km`` (median of the Archard fit at the future load),
        ``wear_coefficient`` (m^2/N), ``limit_mm``, ``limit_at_km`` and ``limit_at_date``
        ([lo, median, hi]; dates ``YYYY-MM-DD``), ``based_on``, ``left_out``,
        ``km_to_limit`` (median limit km minus the latest odometer reading) and the evidence
        (``left_out_reasons``, ``check`` = the plain weighted linear fit, ``assumptions``,
        ``band`` = the fitted depth with its interval out to the limit).

    Raises
    ------
    PrognosisRefused
        Fewer than 3 usable estimates, or the rate's ``level`` interval includes zero.
    """
    th = thresholds or ConditionThresholds()
    limit = float(th.worn_below if limit_mm is None else limit_mm)
    if not (math.isfinite(limit) and limit > 0):
        raise ValueError(f"`limit_mm` must be a positive number, got {limit_mm!r}")
    if not 0.5 <= level < 1:
        raise ValueError(f"`level` must lie in [0.5, 1), got {level!r}")
    est = [e if isinstance(e, WearEstimate) else WearEstimate.from_mapping(e)
           for e in estimates]
    model = SlidingModel.from_gearbox(gearbox, wheel_diameter_m)
    by_km = any(e.odometer_km is not None for e in est)
    reasons: dict[str, int] = {}

    def leave(why: str) -> None:
        reasons[why] = reasons.get(why, 0) + 1

    used: list[WearEstimate] = []
    for e in est:
        if e.wear_mm is None or e.interval_mm is None:
            leave("no wear estimate")
        elif leave_out_unknown and e.condition == "unknown":
            leave("condition unknown")
        elif e.interval_mm[1] - e.interval_mm[0] > (
                _class_width(th, e.wear_mm) if max_interval_mm is None else max_interval_mm
        ) + 1e-12:
            leave("interval wider than the condition class" if max_interval_mm is None
                  else f"interval wider than {max_interval_mm:g} mm")
        elif by_km and e.odometer_km is None:
            leave("no odometer_km")
        else:
            used.append(e)
    left_out = sum(reasons.values())
    if len(used) < MIN_ESTIMATES:
        raise PrognosisRefused(
            f"{len(used)} usable wear estimate(s), at least {MIN_ESTIMATES} are needed "
            f"({left_out} left out: " + (", ".join(f"{n} {r}" for r, n in reasons.items())
                                        or "none") + "); record the gearbox at a load and "
            "speed where wear is observable (gearwatch observability)")

    # the axis: km (odometer) or days
    def axis_of(e: WearEstimate) -> float | None:
        if by_km:
            return e.odometer_km
        return (e.recorded_at - _EPOCH).total_seconds() / 86400.0

    # the load history: the usable recordings' loads (a left-out recording changes nothing)
    hist = sorted(((a, e) for e in used if (a := axis_of(e)) is not None),
                  key=lambda p: p[0])
    torques = [e.torque_nm for _, e in hist if e.torque_nm is not None and e.torque_nm > 0]
    if torques:
        spectrum = [model.exposure_per_mesh(t) for t in torques]
        torque_source = "the recordings' torques"
    else:
        lo_t, hi_t = gearbox.operation.service_torque_range_nm
        spectrum = [model.exposure_per_mesh(math.sqrt(max(lo_t, 1.0) * hi_t))]
        torque_source = "no recording gives a torque: geometric mean of the service range"
    q_future = float(np.mean(spectrum))
    per_unit = model.meshes_per_km if by_km else 1.0  # exposure per axis unit and N/m
    kx = np.array([a for a, _ in hist])
    kq = np.array([model.exposure_per_mesh(e.torque_nm) if e.torque_nm and e.torque_nm > 0
                   else q_future for _, e in hist])
    kX = cumulative_exposure(kx, kq, per_unit)
    x_of = np.array([axis_of(e) for e in used], dtype=float)
    X = np.interp(x_of, kx, kX)
    h = np.array([e.wear_mm for e in used], dtype=float)
    sig = np.array([max((e.interval_mm[1] - e.interval_mm[0]) * SIGMA_PER_95_WIDTH,
                        MIN_SIGMA_MM) for e in used])
    scale = float(X.max()) if X.max() > 0 else 1.0
    if np.ptp(x_of) <= 0:
        raise PrognosisRefused("every usable estimate was taken at the same "
                               + ("odometer reading" if by_km else "time")
                               + ": a trend needs readings spread over the service")
    arch = fit_line(X / scale, h, sig)
    lo_r, _ = arch.rate_interval(level)
    if lo_r <= 0:
        raise PrognosisRefused(
            f"the wear rate's {level:.0%} interval includes zero or lies below it (rate "
            f"{arch.theta[1] / scale * q_future * per_unit * (1000 if by_km else 365.25):.3g}"
            f" mm per {'1000 km' if by_km else 'year'}, interval from "
            f"{lo_r / scale * q_future * per_unit * (1000 if by_km else 365.25):.3g}): the "
            "series is flat, no limit can be extrapolated")
    rng = np.random.default_rng(seed)
    x_lim = _limit_positions(arch, limit, rng, samples) * scale  # exposure at the limit
    inv = _piecewise_inverse(kx, kX, q_future * per_unit,
                             max(kq[0], 1e-300) * per_unit) if len(kx) > 1 else (
        lambda y: kx[0] + np.asarray(y) / (q_future * per_unit))
    axis_lim = inv(x_lim)
    k_draws = rng.normal(arch.theta[1], math.sqrt(arch.cov[1, 1]), samples) / scale
    rate = k_draws * q_future * per_unit  # mm per axis unit (k in mm per N/m here)
    lin = fit_line(x_of, h, sig)
    lin_lim = _limit_positions(lin, limit, np.random.default_rng(seed + 1), samples)

    out: dict[str, Any] = {"limit_mm": limit, "interval_level": level,
                           "based_on": len(used), "left_out": left_out,
                           "left_out_reasons": reasons, "model": "archard",
                           "axis": "km" if by_km else "time"}
    if by_km:
        km_q = _quantiles(axis_lim, level)
        out["wear_rate_mm_per_1000km"] = float(np.median(rate)) * 1000.0
        r_lo, _, r_hi = _quantiles(rate, level)
        out["wear_rate_interval_mm_per_1000km"] = [r_lo * 1000.0, r_hi * 1000.0]
        # h (mm) = h0 + k' X (N/m), k' in mm m/N: k in m^2/N is 1e-3 k'
        out["wear_coefficient"] = float(arch.theta[1] / scale) * 1e-3
        out["wear_coefficient_unit"] = "m^2/N"
        out["limit_at_km"] = km_q
        latest = max(e.odometer_km for e in est if e.odometer_km is not None)
        out["km_to_limit"] = None if km_q[1] is None else km_q[1] - latest
        days = _km_to_days(est, axis_lim, rng)
        out["limit_at_date"] = [_iso_date(v) for v in _quantiles(days, level)] \
            if days is not None else [None, None, None]
        out["check"] = {"fit": "weighted straight line in km",
                        "wear_rate_mm_per_1000km": float(lin.theta[1]) * 1000.0,
                        "limit_at_km": _quantiles(lin_lim, level),
                        "reduced_chi2": round(lin.red_chi2, 3)}
    else:
        out["wear_rate_mm_per_1000km"] = None
        out["wear_rate_mm_per_year"] = float(np.median(rate)) * 365.25
        out["wear_coefficient"] = None
        out["wear_coefficient_unit"] = "m^2/N (needs odometer readings)"
        out["limit_at_km"] = [None, None, None]
        out["km_to_limit"] = None
        out["limit_at_date"] = [_iso_date(v) for v in _quantiles(axis_lim, level)]
        out["check"] = {"fit": "weighted straight line in time",
                        "wear_rate_mm_per_year": float(lin.theta[1]) * 365.25,
                        "limit_at_date": [_iso_date(v) for v in _quantiles(lin_lim, level)],
                        "reduced_chi2": round(lin.red_chi2, 3)}
    out["fit_reduced_chi2"] = round(arch.red_chi2, 3)
    a_c, p_c, ds_c = model.contact(float(np.mean(torques)) if torques else 1000.0)
    out["assumptions"] = {
        "wheel_diameter_mm": model.wheel_diameter_m * 1e3,
        "meshes_per_km": model.meshes_per_km,
        "specific_sliding": model.specific_sliding,
        "load": torque_source + "; between recordings the mean of the two, after the last "
                "the mean of all",
        "future_pinion_torque_nm": float(np.mean(torques)) if torques else None,
        "mean_contact_pressure_mpa": p_c * 1e-6,
        "sliding_per_mesh_um": ds_c * 1e6,
    }
    band = _band(arch, scale, kx, kX, q_future * per_unit, x_of, axis_lim, level, rng)
    if by_km:
        band["km"] = band.pop("axis")
    else:
        band["date"] = [_iso_date(v) for v in band.pop("axis")]
    out["band"] = band
    return out


def _km_to_days(est: Sequence[WearEstimate], km: np.ndarray,
                rng: np.random.Generator) -> np.ndarray | None:
    """Days (since the epoch) at which the odometer shows ``km``, from a straight line of the
    asset's readings against time (its parameter uncertainty drawn when >= 3 readings)."""
    pts = [((e.recorded_at - _EPOCH).total_seconds() / 86400.0, e.odometer_km)
           for e in est if e.odometer_km is not None]
    if len(pts) < 2:
        return None
    t = np.array([p[0] for p in pts])
    k = np.array([p[1] for p in pts], dtype=float)
    if np.ptp(t) <= 0:
        return None
    t0 = float(t.mean())
    a_mat = np.stack([np.ones_like(t), t - t0], axis=1)
    coef, *_ = np.linalg.lstsq(a_mat, k, rcond=None)
    if coef[1] <= 0:
        return None
    if len(pts) >= 3:
        resid = k - a_mat @ coef
        s2 = float(resid @ resid) / (len(pts) - 2)
        cov = np.linalg.inv(a_mat.T @ a_mat) * s2
        draws = rng.multivariate_normal(coef, cov, size=km.size, method="cholesky")
        c0, c1 = draws[:, 0], np.where(draws[:, 1] > 0, draws[:, 1], coef[1])
    else:
        c0, c1 = coef[0], coef[1]
    return t0 + (km - c0) / c1


def _band(fit: _Line, scale: float, kx: np.ndarray, kX: np.ndarray, slope_after: float,
          x_of: np.ndarray, axis_lim: np.ndarray, level: float, rng: np.random.Generator,
          points: int = 40) -> dict[str, Any]:
    """The fitted depth and its ``level`` band along the axis, from the first estimate to the
    upper end of the limit's interval (for the trend plot)."""
    finite = axis_lim[np.isfinite(axis_lim)]
    end = float(np.quantile(finite, (1 + level) / 2)) if finite.size else float(x_of.max())
    end = max(end, float(x_of.max()))
    ax = np.linspace(float(x_of.min()), end, points)
    ex = np.interp(ax, kx, kX)
    after = ax > kx[-1]
    ex = np.where(after, kX[-1] + (ax - kx[-1]) * slope_after, ex) / scale
    th = rng.multivariate_normal(fit.theta, fit.cov, size=4000, method="cholesky")
    d = th[:, :1] + th[:, 1:] * ex[None, :]
    lo, med, hi = np.quantile(d, [(1 - level) / 2, 0.5, (1 + level) / 2], axis=0)
    return {"axis": [float(v) for v in ax], "lo_mm": [float(v) for v in lo],
            "median_mm": [float(v) for v in med], "hi_mm": [float(v) for v in hi]}
