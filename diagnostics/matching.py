"""Wear matching: a recording's features against the reference library at its operating point.

The method
----------
1. Every matching feature is put on a scale where its scatter is roughly Gaussian: the log of a
   feature that is positive everywhere in the library (RMS, peak-to-peak, kurtosis, FM4, ...),
   the value itself otherwise.
2. Per (speed, torque) node of the library the mean of each feature is a wear model fitted
   to all realisations of all wear levels (:func:`_trend_and_spread`), chosen per node and
   feature by leave-one-level-out cross-validation among polynomials of degree 1-5 and the
   level means themselves: in a chaotic response the level means scatter from level to level
   (they would make the likelihood spiky where the features carry no wear information) and a
   smooth polynomial predicts a held-out level better; in a period-1 response (moderate and
   heavy load) the level means are precise and a cubic misses them by many times their
   scatter, which biased the estimate (up to +0.05 mm at 1278 N m, docs/matching.md). Its
   spread is the node's residual variance about it, shrunk towards the residual variance
   pooled over the wear levels, and at least the model's cross-validated error. The
   correlation of the residuals is pooled over the whole library and shrunk towards the
   identity.
3. Mean and spread are interpolated in (shaft speed, log torque) to the recording's operating
   point, for each wear level (PCHIP), then in wear onto a fine grid. The interpolation error
   (distance of the cubic from the linear interpolant, plus a cell-range term because the
   response bifurcates inside a grid cell) is added to the variance, as is a model floor.
4. Log-likelihood ``-1/2 r^T S^-1 r - 1/2 log det S`` of the residual ``r = x - mu(h)`` for every
   wear depth ``h``; when the best fit's reduced chi-square exceeds 1 the covariance is scaled
   up by it (the PDG scale factor), and the log-likelihood is divided by ``T^2``, a temperature
   calibrated on the library's own held-out realisations (:meth:`LibraryMatcher.calibration`),
   never on test recordings. A flat prior over the library's wear range gives the posterior;
   the point estimate is its median (the Bayes estimate under absolute error: it does not jump
   to a narrow spike the way the posterior's maximum does, and on the library's own held-out
   realisations it errs less than the maximum), the interval the hull of the
   highest-posterior-density region of ``interval_level`` mass (which always contains the
   median).
5. Condition class of the point estimate (:class:`ConditionThresholds`), with the posterior
   probability of every class reported beside it. The condition is ``unknown`` when the
   interval is wide relative to the classes: wider than ``max_classes`` class widths (the
   narrowest bounded class), or reaching from healthy to severe. The rule is on the interval's
   width, not on where it happens to fall: a 0.12 mm interval that straddles two thresholds
   is as informative as one that straddles one, and its estimate's class is the most likely
   reading (its probability says how sure). Healthy is then never called severe nor the
   reverse unless the interval excludes the truth. Where wear barely changes the features the
   likelihood is flat, the interval wide and the condition ``unknown`` - by construction, not
   by a rule on torque.

Per-asset baseline: with a healthy recording of the asset (:class:`Baseline`), the amplitude
features (which carry the unknown transfer-path gain) are matched as differences of logs against
the same differences in the library, ``mu(h, op) - mu(0, op_baseline)``; NA4, whose definition
changes when the baseline's variance is used, is then left out of the likelihood.
"""

from __future__ import annotations

import copy
import hashlib
import math
import warnings
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from dataclasses import replace as dataclass_replace
from typing import Any

import numpy as np
from scipy.interpolate import PchipInterpolator

from diagnostics.library import AMPLITUDE_FEATURES, Library, LibraryGrid, scalar_features
from simulator.errors import ExtrapolationWarning

CONDITIONS: tuple[str, ...] = ("healthy", "early_wear", "worn", "severe")
_CALIBRATION_CACHE: dict[tuple, dict[str, Any]] = {}


@dataclass(frozen=True)
class ConditionThresholds:
    """Wear-depth bounds of the condition classes, mm: healthy < ``healthy_below`` <= early_wear
    < ``early_wear_below`` <= worn < ``worn_below`` <= severe."""

    healthy_below: float = 0.1
    early_wear_below: float = 0.2
    worn_below: float = 0.3

    def __post_init__(self) -> None:
        vals = (self.healthy_below, self.early_wear_below, self.worn_below)
        if not all(math.isfinite(v) and v > 0 for v in vals) or not vals[0] < vals[1] < vals[2]:
            raise ValueError(f"`thresholds` must be positive and increasing "
                             f"(healthy < early_wear < worn), got {vals!r}")

    def classify(self, wear_mm: float) -> str:
        """Condition class of a wear depth, mm."""
        if wear_mm < self.healthy_below:
            return "healthy"
        if wear_mm < self.early_wear_below:
            return "early_wear"
        if wear_mm < self.worn_below:
            return "worn"
        return "severe"

    def class_width(self) -> float:
        """Width of the narrowest bounded condition class (healthy from 0, early_wear,
        worn), mm."""
        return min(self.healthy_below, self.early_wear_below - self.healthy_below,
                   self.worn_below - self.early_wear_below)

    def edges(self, lo: float, hi: float) -> list[float]:
        return [lo, self.healthy_below, self.early_wear_below, self.worn_below, hi]


@dataclass(frozen=True)
class MatchSettings:
    """Tuning of the matcher.

    Attributes
    ----------
    interval_level : float
        Posterior mass of the reported interval.
    model_floor : float
        Standard deviation added to every feature on its matching scale (log units for log
        features): what no realisation spread captures (model error).
    correlation_shrinkage : float
        Weight of the identity in the pooled feature correlation, in [0, 1].
    wear_step_mm : float
        Resolution of the posterior's wear grid, mm.
    max_classes : int
        An interval wider than this many condition-class widths (of the narrowest bounded
        class, :meth:`ConditionThresholds.class_width`) gives condition ``unknown``.
    trend : str
        ``"cv"`` (default): the wear model of each feature at each (speed, torque) node is
        chosen by leave-one-level-out cross-validation among polynomials of degree
        1..``trend_degree_max`` and the level means (:func:`_trend_and_spread`);
        ``"polynomial"``: the polynomial of degree ``trend_degree`` everywhere.
    trend_degree : int
        Degree of the polynomial in wear with ``trend = "polynomial"``.
    trend_degree_max : int
        Highest polynomial degree tried with ``trend = "cv"``.
    cv_spread_scale : float
        With ``trend = "cv"``: the weight of the model's cross-validated squared error in the
        spread (:func:`_node_trend`). The cross-validation holds one level out, so it measures
        the error over twice the levels' spacing; a recording lies within one spacing of a
        level, and the error of an interpolant through smooth level means scales as the
        spacing squared: 1/4.
    cell_range_weight : float
        Weight of the cell-range term of the interpolation error (``LibraryMatcher._at``).
    spread_prior : float
        Pseudo-samples of the pooled (over wear) residual variance in each node's spread.
    calibrate : bool
        Calibrate the likelihood temperature on the library's own held-out realisations
        (:meth:`LibraryMatcher.calibration`); False: temperature 1.
    calibration_levels : tuple of float
        Temperatures tried, increasing; the first whose held-out coverage reaches
        ``interval_level`` is taken (the last if none does).
    temperature : float or None
        A fixed likelihood temperature (calibrated elsewhere, e.g. pooled over a grid
        library's nodes for local signatures: ``diagnostics.refine``); None: calibrate.
    unknown_torque_temperature : float or None
        The temperature of a match with the torque not given, when it is calibrated apart
        (:meth:`LibraryMatcher.unknown_torque_calibration`); the larger of it and the
        temperature above is used. None: the temperature above.
    unknown_torque_rule : str
        How :meth:`LibraryMatcher.unknown_torque_calibration` picks its temperature:
        ``"every_level"`` (default): covering at every held-out torque level; ``"pooled"``:
        covering pooled over them.
    point_estimate : str
        ``"median"`` (default): the posterior median; ``"mode"``: the posterior's maximum.
    """

    interval_level: float = 0.95
    model_floor: float = 0.03
    correlation_shrinkage: float = 0.3
    wear_step_mm: float = 0.0025
    max_classes: int = 2
    trend: str = "cv"
    trend_degree: int = 3
    trend_degree_max: int = 5
    cv_spread_scale: float = 0.25
    cell_range_weight: float = 0.5
    spread_prior: float = 6.0
    calibrate: bool = True
    calibration_levels: tuple[float, ...] = (1.0, 1.25, 1.5, 1.75, 2.0, 2.5, 3.0, 4.0, 5.0,
                                             6.0, 8.0)
    temperature: float | None = None
    unknown_torque_temperature: float | None = None
    unknown_torque_rule: str = "every_level"
    point_estimate: str = "median"

    def __post_init__(self) -> None:
        if self.point_estimate not in ("median", "mode"):
            raise ValueError(f"`point_estimate` must be 'median' or 'mode', got "
                             f"{self.point_estimate!r}")
        if not 0.5 <= self.interval_level < 1:
            raise ValueError(f"`interval_level` must lie in [0.5, 1), got {self.interval_level!r}")
        if not self.model_floor > 0:
            raise ValueError(f"`model_floor` must be positive, got {self.model_floor!r}")
        if not 0 <= self.correlation_shrinkage <= 1:
            raise ValueError("`correlation_shrinkage` must lie in [0, 1], got "
                             f"{self.correlation_shrinkage!r}")
        if not self.wear_step_mm > 0:
            raise ValueError(f"`wear_step_mm` must be positive, got {self.wear_step_mm!r}")
        if self.max_classes not in (1, 2, 3, 4):
            raise ValueError(f"`max_classes` must be 1..4, got {self.max_classes!r}")
        if self.unknown_torque_rule not in ("every_level", "pooled"):
            raise ValueError(f"`unknown_torque_rule` must be 'every_level' or 'pooled', got "
                             f"{self.unknown_torque_rule!r}")
        if self.trend not in ("cv", "polynomial"):
            raise ValueError(f"`trend` must be 'cv' or 'polynomial', got {self.trend!r}")
        if not (math.isfinite(self.cv_spread_scale) and self.cv_spread_scale >= 0):
            raise ValueError(f"`cv_spread_scale` must be >= 0, got {self.cv_spread_scale!r}")
        if not isinstance(self.trend_degree_max, int) or not 1 <= self.trend_degree_max <= 6:
            raise ValueError(f"`trend_degree_max` must be an integer in [1, 6], got "
                             f"{self.trend_degree_max!r}")
        if not isinstance(self.trend_degree, int) or not 0 <= self.trend_degree <= 5:
            raise ValueError(f"`trend_degree` must be an integer in [0, 5], got "
                             f"{self.trend_degree!r}")
        if not (math.isfinite(self.cell_range_weight) and self.cell_range_weight >= 0):
            raise ValueError(f"`cell_range_weight` must be >= 0, got {self.cell_range_weight!r}")
        if not self.spread_prior >= 0:
            raise ValueError(f"`spread_prior` must be >= 0, got {self.spread_prior!r}")
        lv = tuple(self.calibration_levels)
        if not lv or any(not (math.isfinite(t) and t >= 1) for t in lv) \
                or any(b <= a for a, b in zip(lv, lv[1:], strict=False)):
            raise ValueError(f"`calibration_levels` must be increasing numbers >= 1, got {lv!r}")
        if self.temperature is not None and not (math.isfinite(self.temperature)
                                                 and self.temperature > 0):
            raise ValueError(f"`temperature` must be positive, got {self.temperature!r}")
        ut = self.unknown_torque_temperature
        if ut is not None and not (math.isfinite(ut) and ut > 0):
            raise ValueError(f"`unknown_torque_temperature` must be positive, got {ut!r}")


@dataclass(frozen=True)
class OperatingPoint:
    """Pinion shaft speed and torque of a recording (torque may be unknown)."""

    shaft_hz: float
    torque_nm: float | None = None

    @classmethod
    def parse(cls, op: Any) -> OperatingPoint:
        """From an :class:`OperatingPoint` or a mapping with ``pinion_hz``/``shaft_hz`` or
        ``rpm``, and optionally ``torque_nm``."""
        if isinstance(op, OperatingPoint):
            return op
        if not isinstance(op, Mapping):
            raise ValueError(f"`operating_point` must be a mapping with `rpm` or `pinion_hz`, "
                             f"got {type(op).__name__}")
        hz = None
        for key in ("pinion_hz", "shaft_hz"):
            if op.get(key) is not None:
                hz = float(op[key])
                break
        if hz is None and op.get("rpm") is not None:
            hz = float(op["rpm"]) / 60.0
        if hz is None or not (math.isfinite(hz) and hz > 0):
            raise ValueError("`operating_point` needs a positive `rpm` or `pinion_hz`, got "
                             f"{dict(op)!r}")
        tq = op.get("torque_nm")
        if tq is not None:
            tq = float(tq)
            if not (math.isfinite(tq) and tq > 0):
                raise ValueError(f"`torque_nm` must be positive, got {tq!r}")
        return cls(hz, tq)


@dataclass(frozen=True)
class Baseline:
    """A healthy recording of the asset: its matching features and operating point."""

    features: Mapping[str, float]
    operating_point: OperatingPoint

    @classmethod
    def from_features(cls, features: Mapping[str, Any], operating_point: Any) -> Baseline:
        return cls(scalar_features(features), OperatingPoint.parse(operating_point))


# -- interpolation helpers ------------------------------------------------------------------


def _cell(levels: np.ndarray, x: float) -> tuple[int, float, bool]:
    """Cell index ``j`` with ``levels[j] <= x <= levels[j+1]`` and fraction ``t``; clamps."""
    n = len(levels)
    if n == 1:
        return 0, 0.0, not np.isclose(x, levels[0])
    out = x < levels[0] - 1e-9 or x > levels[-1] + 1e-9
    xc = min(max(x, levels[0]), levels[-1])
    j = int(np.clip(np.searchsorted(levels, xc, side="right") - 1, 0, n - 2))
    t = (xc - levels[j]) / (levels[j + 1] - levels[j])
    return j, float(t), out


def _interp_axis(levels: np.ndarray, values: np.ndarray, x: float, axis: int
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Monotone piecewise-cubic (PCHIP, Fritsch-Carlson) and linear interpolation of
    ``values`` along ``axis`` at ``x`` (clamped to the levels); both drop that axis."""
    if len(levels) == 1:
        v = np.take(values, 0, axis=axis)
        return v, v
    j, t, _ = _cell(levels, x)
    lin = (1 - t) * np.take(values, j, axis=axis) + t * np.take(values, j + 1, axis=axis)
    xc = min(max(x, levels[0]), levels[-1])
    cub = PchipInterpolator(levels, values, axis=axis)(xc)
    return np.asarray(cub), lin


def _trend_candidates(wear: np.ndarray, st: MatchSettings) -> list[int]:
    """The wear models a node's trend is chosen from: polynomial degrees (>= 0) and, -1, the
    level means themselves (interpolated in wear by PCHIP, as :meth:`LibraryMatcher._factor`
    does)."""
    nw = len(wear)
    if st.trend != "cv" or nw < 4:
        return [max(0, min(st.trend_degree, nw - 2))]
    # a degree must stay below the levels left when one is held out (nw - 1 points)
    return [*range(1, min(st.trend_degree_max, nw - 3) + 1), -1]


def _fit(wear: np.ndarray, y: np.ndarray, deg: int, at: np.ndarray) -> np.ndarray:
    """The wear model ``deg`` (a polynomial degree, or -1: PCHIP through the level means)
    fitted to ``y`` (n_wear, realisations, n_feat; every value finite), evaluated at wear
    ``at``: shape (len(at), n_feat)."""
    nw, nr, nf = y.shape
    if deg < 0:
        return PchipInterpolator(wear, y.mean(axis=1), axis=0)(np.clip(at, wear[0], wear[-1]))
    basis = np.vander(wear, deg + 1)
    coef, *_ = np.linalg.lstsq(np.repeat(basis, nr, axis=0), y.reshape(nw * nr, nf),
                               rcond=None)
    return np.vander(np.asarray(at, float), deg + 1) @ coef


def _cv_errors(wear: np.ndarray, y: np.ndarray, deg: int) -> np.ndarray:
    """Leave-one-level-out cross-validation of the wear model ``deg`` on ``y`` (n_wear,
    realisations, n_feat; finite): every interior wear level in turn left out, the model
    fitted to the others, the mean squared distance of its prediction from the left-out
    level's mean, per feature."""
    nw = len(wear)
    err = np.zeros(y.shape[2])
    for i in range(1, nw - 1):
        keep = np.arange(nw) != i
        err += (y[i].mean(axis=0) - _fit(wear[keep], y[keep], deg, wear[i:i + 1])[0]) ** 2
    return err / max(nw - 2, 1)


def _node_trend(wear: np.ndarray, y: np.ndarray, st: MatchSettings
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Mean (n_wear, n_feat), spread (n_wear, n_feat) and residuals (shape of ``y``) of one
    (speed, torque) node's matching-scale samples ``y`` (n_wear, realisations, n_feat)."""
    nw, nr, nf = y.shape
    cands = _trend_candidates(wear, st)
    mu = np.empty((nw, nf))
    sd = np.empty((nw, nf))
    resid = np.full(y.shape, np.nan)
    finite = np.all(np.isfinite(y), axis=(0, 1))
    cv = None
    if len(cands) > 1 and finite.any():  # every candidate on every finite feature at once
        cv = np.full((len(cands), nf), np.nan)
        for c, d in enumerate(cands):
            cv[c, finite] = _cv_errors(wear, y[:, :, finite], d)
    for f in range(nf):
        yf = y[:, :, f:f + 1]
        if cv is not None and finite[f]:
            deg = cands[int(np.argmin(cv[:, f]))]
            cv_best = float(cv[:, f].min())
        else:
            deg, cv_best = max(0, min(st.trend_degree, nw - 2)), None
        ok = np.isfinite(yf[:, :, 0])
        p = nw if deg < 0 else deg + 1
        if deg < 0:
            trend = yf.mean(axis=1)[:, 0]
        elif nw > 1:
            basis = np.vander(wear, deg + 1)
            rows = np.repeat(basis, nr, axis=0)[ok.ravel()]
            coef, *_ = np.linalg.lstsq(rows, yf[:, :, 0].ravel()[ok.ravel()], rcond=None)
            trend = basis @ coef
        else:
            trend = np.full(1, float(np.nanmean(yf)))
        r = yf[:, :, 0] - trend[:, None]
        n = int(ok.sum())
        dof = max(n - p, 1)
        pooled = float(np.nansum(r**2)) / dof
        n_i = ok.sum(axis=1) * (dof / max(n, 1) if deg < 0 else 1.0)
        var = (np.nansum(r**2, axis=1) + st.spread_prior * pooled) / (n_i + st.spread_prior)
        var = var * (1 + p / max(n, 1))
        if cv_best is not None:
            # the model's cross-validated error at an unseen wear (scaled from twice the
            # levels' spacing to the spacing), plus the scatter of one realisation about its
            # level's mean (the within-level variance)
            within = float(np.sum((yf[:, :, 0] - yf.mean(axis=1)) ** 2)) / max(nw * (nr - 1), 1)
            var = np.maximum(var, st.cv_spread_scale * cv_best + within * (1 - 1 / nr))
        mu[:, f] = trend
        sd[:, f] = np.sqrt(var)
        resid[:, :, f] = r
    return mu, sd, resid


def _trend_and_spread(tv: np.ndarray, wear: np.ndarray, st: MatchSettings
                      ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Wear trend and spread of every feature at every (speed, torque) node.

    ``tv``: matching-scale samples, shape (n_wear, n_speed, n_torque, realisations, n_feat).
    The mean of a feature at a node is a wear model fitted to all realisations of all its wear
    levels. With ``st.trend = "cv"`` (default) the model is chosen per node and feature among
    least-squares polynomials in wear of degree 1..``st.trend_degree_max`` and the level means
    themselves (PCHIP in wear) by leave-one-level-out cross-validation (:func:`_cv_errors`):
    where the response is deterministic in wear (period-1, at moderate and heavy load) the
    level means are precise and a cubic misses them by many times the realisation scatter - a
    bias at the recording's wear, disguised as spread; where it is chaotic the level means
    scatter from level to level and a smooth polynomial predicts a held-out level better.
    ``st.trend = "polynomial"``: the polynomial of degree ``st.trend_degree`` everywhere
    (the matcher before the cross-validation).

    The spread of a node is its own residual variance about the model shrunk towards the
    residual variance pooled over the wear levels (weight ``st.spread_prior`` pseudo-samples;
    each level's residuals counted with the model's residual degrees of freedom), inflated for
    one new draw against an estimated mean (``1 + p / n``, ``p`` the model's parameters); with
    the cross-validation it is at least the model's cross-validated error plus the
    within-level scatter of one realisation (a wear model that follows the level means leaves
    no residual between them, so its spread comes from how well it predicted held-out
    levels - over twice the levels' spacing, conservative). Returns mean and spread, shape
    (n_wear, n_speed, n_torque, n_feat), and the standardised residuals (for the pooled
    correlation), the shape of ``tv``.
    """
    nw, ns, nt, nr, nf = tv.shape
    mu = np.empty((nw, ns, nt, nf))
    sd = np.empty((nw, ns, nt, nf))
    resid = np.full(tv.shape, np.nan)
    for j in range(ns):
        for k in range(nt):
            mu[:, j, k], sd[:, j, k], resid[:, j, k] = _node_trend(wear, tv[:, j, k], st)
    z = resid / np.where(sd > 0, sd, np.inf)[..., None, :]
    return mu, sd, z


def _cell_range(levels: np.ndarray, values: np.ndarray, x: float, axis: int, weight: float
                ) -> np.ndarray:
    """Cell-range interpolation error along ``axis`` at ``x`` (see ``LibraryMatcher._at``);
    drops that axis."""
    if len(levels) == 1 or weight == 0:
        return np.zeros_like(np.take(values, 0, axis=axis))
    j, t, _ = _cell(levels, x)
    d = np.take(values, j + 1, axis=axis) - np.take(values, j, axis=axis)
    # the RMS over the wear levels (axis 0): the same at every wear depth, so that the
    # log-determinant does not pull the estimate towards the levels where it happens to be small
    d = np.broadcast_to(np.sqrt(np.mean(d**2, axis=0, keepdims=True)), d.shape)
    return weight * 4 * t * (1 - t) * d / math.sqrt(12.0)


def _usable_features(lib: Library, only: Sequence[str] | None) -> tuple[list[int], list[bool]]:
    """Indices of the library features to match on (in ``only``, interpolable everywhere, not
    constant) and whether each is matched in log."""
    s = lib.samples
    keep, logs = [], []
    for f, name in enumerate(lib.feature_names):
        if only is not None and name not in only:
            continue
        v = s[..., f]
        if not np.all(np.isfinite(v).sum(axis=3) >= 2):
            continue  # undefined somewhere: cannot be interpolated
        is_log = bool(np.all(v[np.isfinite(v)] > 0))
        tv = np.log(v) if is_log else v
        if np.nanstd(tv) < 1e-12:
            continue  # constant over the whole library: no information
        keep.append(f)
        logs.append(is_log)
    if not keep:
        raise ValueError("`library` has no feature defined at every grid point")
    return keep, logs


def _shrunk_correlation(z: np.ndarray, n_feat: int, lam: float) -> np.ndarray:
    """Feature correlation of the standardised realisations ``z``, shrunk by ``lam`` toward
    the identity."""
    z = z.reshape(-1, n_feat)
    z = z[np.all(np.isfinite(z), axis=1)]
    corr = np.corrcoef(z, rowvar=False) if len(z) > n_feat else np.eye(n_feat)
    corr = np.nan_to_num(np.atleast_2d(corr))
    np.fill_diagonal(corr, 1.0)
    return (1 - lam) * corr + lam * np.eye(n_feat)


def _condition_probabilities(p: np.ndarray, wf: np.ndarray,
                             th: ConditionThresholds) -> dict[str, float]:
    """Posterior mass ``p`` on the wear grid ``wf`` (mm) in each condition class."""
    edges = th.edges(float(wf[0]), float(wf[-1]) + 1e-12)
    probs = {}
    for c, (a, b) in zip(CONDITIONS, zip(edges[:-1], edges[1:], strict=False), strict=False):
        probs[c] = float(p[(wf >= a) & (wf < b)].sum())
    return probs


def _temperature_pick(levels: np.ndarray, hits: np.ndarray, n: int, interval_level: float
                      ) -> dict[str, Any]:
    """The calibration's answer from ``hits`` (held-out truths covered at each of ``levels``,
    out of ``n``): the smallest temperature covering at least ``interval_level`` of them (the
    last if none does), the count and the coverage at every level."""
    cover = hits / max(n, 1)
    ok = np.nonzero(cover >= interval_level)[0]
    return {"temperature": float(levels[ok[0]] if ok.size else levels[-1]), "held_out": n,
            "coverage": {f"{t:g}": round(float(c), 4)
                         for t, c in zip(levels, cover, strict=True)}}

class LibraryMatcher:
    """Wear estimation against one :class:`~diagnostics.library.Library`.

    Call it as ``matcher(features, operating_point)`` (the ``matcher=`` hook of
    ``diagnostics.diagnose.diagnose``): ``features`` is a ``FeatureSet.to_dict()`` (or the
    ``features`` object of ``diagnose --json``), ``operating_point`` a mapping with ``rpm`` or
    ``pinion_hz`` and optionally ``torque_nm`` (unknown torque: the likelihood is averaged over
    the library's torque levels). Returns ``wear_mm``, ``wear_interval_mm``, ``condition`` and
    the evidence behind them.
    """

    def __init__(self, library: Library, *, thresholds: ConditionThresholds | None = None,
                 settings: MatchSettings | None = None, baseline: Baseline | None = None,
                 features: Sequence[str] | None = None) -> None:
        if not isinstance(library, Library):
            raise ValueError(f"`library` must be a diagnostics.library.Library, got "
                             f"{type(library).__name__}")
        self.library = library
        self.thresholds = thresholds or ConditionThresholds()
        self.settings = settings or MatchSettings()
        self.baseline = baseline
        g = library.grid
        self._wear = np.asarray(g.wear_mm)
        self._speed = np.asarray(g.shaft_hz)
        self._logtq = np.log(np.asarray(g.torque_nm))
        lo, hi = float(self._wear[0]), float(self._wear[-1])
        n_fine = max(2, int(round((hi - lo) / self.settings.wear_step_mm)) + 1)
        self._fine = np.linspace(lo, hi, n_fine)
        self._calibration: dict[str, Any] | None = None
        self._factors: dict[tuple, tuple] = {}
        self._prepare(features)

    # ---- library statistics (once per matcher) -------------------------------------------

    def _prepare(self, only: Sequence[str] | None) -> None:
        lib = self.library
        s = lib.samples  # (nw, ns, nt, nr, nf)
        keep, logs = _usable_features(lib, only)
        self.feature_names = tuple(lib.feature_names[f] for f in keep)
        self._is_log = np.array(logs)
        tv = s[..., keep].copy()
        tv[..., self._is_log] = np.log(tv[..., self._is_log])
        self._mu, self._sd, z = _trend_and_spread(tv, self._wear, self.settings)
        self._corr = _shrunk_correlation(z, len(keep), self.settings.correlation_shrinkage)

    # ---- interpolation to an operating point ---------------------------------------------

    def _at(self, shaft_hz: float, log_torque: float
            ) -> tuple[np.ndarray, np.ndarray, np.ndarray, bool]:
        """Mean, spread and interpolation error per library wear level at an operating point,
        each shape (n_wear, n_feat).

        The mean is interpolated by PCHIP along speed, then along log torque. The error of
        that interpolation has two parts per axis: the distance of the cubic from the linear
        interpolant (what a smooth response would err by), and - since the response of the
        gear model bifurcates (period-1, period-n, chaos) within a grid cell - the cell-range
        term ``w 4 t (1 - t) |f_{j+1} - f_j| / sqrt(12)``: the standard deviation of a value
        anywhere between the cell's two nodes, vanishing at the nodes (RMS over the wear
        levels, ``w`` =
        ``settings.cell_range_weight``). The spread is interpolated linearly.
        """
        out = (_cell(self._speed, shaft_hz)[2] or _cell(self._logtq, log_torque)[2])
        cub_s, lin_s = _interp_axis(self._speed, self._mu, shaft_hz, axis=1)
        mu, lin_t = _interp_axis(self._logtq, cub_s, log_torque, axis=1)
        err_s = np.abs(_interp_axis(self._logtq, cub_s - lin_s, log_torque, axis=1)[1])
        w = self.settings.cell_range_weight
        range_s = _interp_axis(self._logtq, _cell_range(self._speed, self._mu, shaft_hz, 1, w),
                               log_torque, axis=1)[1]
        range_t = _cell_range(self._logtq, cub_s, log_torque, 1, w)
        err = np.sqrt(err_s**2 + (mu - lin_t) ** 2 + range_s**2 + range_t**2)
        sd = _interp_axis(self._logtq, _interp_axis(self._speed, self._sd, shaft_hz, 1)[1],
                          log_torque, 1)[1]
        return mu, sd, err, out

    def with_baseline(self, baseline: Baseline | None) -> LibraryMatcher:
        """This matcher relative to ``baseline`` (a healthy recording of the asset), sharing the
        library, its preparation and its temperature calibration; the per-operating-point
        factor cache is its own (the baseline changes the factors)."""
        if baseline is not None and not isinstance(baseline, Baseline):
            raise ValueError(f"`baseline` must be a Baseline, got {type(baseline).__name__}")
        m = copy.copy(self)
        m.baseline = baseline
        m._factors = {}
        return m

    def _observed(self, features: Mapping[str, Any]) -> tuple[np.ndarray, np.ndarray]:
        vals = scalar_features(features)
        x = np.full(len(self.feature_names), np.nan)
        for f, name in enumerate(self.feature_names):
            v = vals.get(name)
            if v is None:
                continue
            if self._is_log[f]:
                x[f] = math.log(v) if v > 0 else np.nan
            else:
                x[f] = v
        if self.baseline is not None:
            base = self.baseline.features
            for f, name in enumerate(self.feature_names):
                if name == "na4":
                    x[f] = np.nan  # defined with the baseline's variance: not the library's
                elif name in AMPLITUDE_FEATURES:
                    bv = base.get(name)
                    x[f] = x[f] - math.log(bv) if bv is not None and bv > 0 else np.nan
        return x, np.isfinite(x)

    # ---- likelihood ------------------------------------------------------------------------

    def _factor(self, use: np.ndarray, mu: np.ndarray, sd: np.ndarray, err: np.ndarray
                ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Mean on the fine wear grid, Cholesky factor of the covariance and half
        log-determinant for one operating point, from the arrays per library wear level
        (shape (n_wear, n_feat)); PCHIP in wear, its distance from the linear interpolant
        added to the interpolation error."""
        wf = self._fine
        if len(self._wear) > 1:
            m = PchipInterpolator(self._wear, mu, axis=0)(wf)
            m_lin = np.stack([np.interp(wf, self._wear, mu[:, f]) for f in range(mu.shape[1])],
                             axis=1)
            s = np.stack([np.interp(wf, self._wear, sd[:, f]) for f in range(sd.shape[1])], 1)
            e = np.stack([np.interp(wf, self._wear, err[:, f]) for f in range(err.shape[1])], 1)
            e = np.hypot(e, m - m_lin)
        else:
            m, s, e = (np.repeat(a[:1], len(wf), axis=0) for a in (mu, sd, err))
        m, s, e = m[:, use], s[:, use], e[:, use]
        corr = self._corr[np.ix_(use, use)]
        cov = corr[None] * s[:, :, None] * s[:, None, :]
        idx = np.arange(len(corr))
        cov[:, idx, idx] += e**2 + self.settings.model_floor ** 2
        c = np.linalg.cholesky(cov)
        return m, c, np.log(np.diagonal(c, axis1=1, axis2=2)).sum(1)

    def _evidence(self, x: np.ndarray, use: np.ndarray, op: OperatingPoint
                  ) -> tuple[list[tuple[np.ndarray, np.ndarray]], float, bool]:
        """Chi-square and half log-determinant on the fine wear grid (one pair per torque
        sub-step when the torque is unknown), the best reduced chi-square, and whether the
        operating point lies outside the library."""
        extrapolated = False
        if op.torque_nm is None:
            # unknown torque: average the likelihood over log torque (flat prior), on three
            # sub-steps per library torque cell
            n_tq = max(1, 3 * (len(self._logtq) - 1) + 1)
            parts = []
            for lt in np.linspace(self._logtq[0], self._logtq[-1], n_tq):
                chi2_k, hld_k, out = self._loglik_at(x, use, op.shaft_hz, float(lt))
                parts.append((chi2_k, hld_k))
                extrapolated |= out
        else:
            chi2, hld, extrapolated = self._loglik_at(x, use, op.shaft_hz,
                                                      math.log(op.torque_nm))
            parts = [(chi2, hld)]
        dof = max(int(use.sum()) - 1, 1)
        red_chi2 = min(float(c.min()) for c, _ in parts) / dof
        return parts, red_chi2, extrapolated

    @staticmethod
    def _log_posterior(parts: list[tuple[np.ndarray, np.ndarray]], red_chi2: float,
                       temperature: float) -> np.ndarray:
        """Log-likelihood on the fine wear grid: the covariance scaled by the PDG scale
        factor (when even the best wear depth leaves a reduced chi-square above 1 the errors
        were understated: inflate them by it, so a recording the library does not explain
        gets a wide interval), the whole log-likelihood divided by the calibrated temperature
        squared (a power likelihood: chi-square and log-determinant tempered alike, so
        neither the fit nor the wear levels where the library is surer dominate)."""
        scale2 = max(1.0, red_chi2)
        t2 = temperature**2
        lls_arr = np.array([(-0.5 * c / scale2 - h) / t2 for c, h in parts])
        return np.logaddexp.reduce(lls_arr, axis=0) - math.log(len(parts))

    def __call__(self, features: Mapping[str, Any], operating_point: Any = None,
                 **kwargs: Any) -> dict[str, Any]:
        """Match one recording; see the class docstring. Extra keyword arguments ``rpm``,
        ``pinion_hz``, ``torque_nm`` may stand in for ``operating_point``."""
        if operating_point is None:
            operating_point = kwargs
        op = OperatingPoint.parse(operating_point)
        x, use = self._observed(features)
        if use.sum() == 0:
            raise ValueError("`features` contains none of the library's matching features "
                             f"{list(self.feature_names)}")
        parts, red_chi2, extrapolated = self._evidence(x, use, op)
        temperature = self.calibration()["temperature"]
        if op.torque_nm is None and self.settings.unknown_torque_temperature is not None:
            temperature = max(temperature, self.settings.unknown_torque_temperature)
        ll = self._log_posterior(parts, red_chi2, temperature)
        if extrapolated:
            g = self.library.grid
            warnings.warn(
                f"operating point {op.shaft_hz:.1f} Hz / {op.torque_nm} N m lies outside the "
                f"library ({g.shaft_hz[0]}-{g.shaft_hz[-1]} Hz, {g.torque_nm[0]}-"
                f"{g.torque_nm[-1]} N m); matched at the nearest edge", ExtrapolationWarning,
                stacklevel=2)
        result = self._summarise(ll, op, use, extrapolated)
        result["fit_reduced_chi2"] = round(red_chi2, 3)
        result["temperature"] = temperature
        if op.torque_nm is None:
            result["torque_posterior"] = self._torque_posterior(parts, red_chi2, temperature)
        return result

    def _torque_posterior(self, parts: list[tuple[np.ndarray, np.ndarray]], red_chi2: float,
                          temperature: float) -> dict[str, Any]:
        """Posterior over the torque sub-steps of a torque-unknown match (flat in log torque,
        the wear marginalised): the torques, their probabilities and the most probable one."""
        tq = np.exp(np.linspace(self._logtq[0], self._logtq[-1], len(parts)))
        lml = np.array([np.logaddexp.reduce(self._log_posterior([pt], red_chi2, temperature))
                        for pt in parts])
        p = np.exp(lml - lml.max())
        p /= p.sum()
        return {"torque_nm": [round(float(t), 1) for t in tq],
                "probability": [round(float(v), 4) for v in p],
                "most_probable_nm": round(float(tq[int(np.argmax(p))]), 1)}

    # ---- calibration on held-out realisations ------------------------------------------

    def calibration(self) -> dict[str, Any]:
        """Likelihood temperature calibrated on the library's own realisations, held out.

        Two held-out sets, neither touching any test recording: (a) every realisation of an
        interior wear level, matched against the library without that level (the wear
        interpolation and the realisation scatter); (b) every realisation at an interior
        speed, matched against the library without that speed (the speed interpolation, over
        twice the library's spacing: conservative). The log-likelihood is divided by T^2
        (:meth:`_log_posterior`); the smallest of ``settings.calibration_levels`` whose
        ``interval_level`` HPD interval covers the held-out truth at least at that rate is
        taken. Computed once per library content and matcher settings (module cache).
        """
        if self._calibration is not None:
            return self._calibration
        st = self.settings
        if st.temperature is not None:
            self._calibration = {"temperature": st.temperature, "held_out": 0, "coverage": {},
                                 "fixed": True}
            return self._calibration
        if not st.calibrate:
            self._calibration = {"temperature": 1.0, "held_out": 0, "coverage": {}}
            return self._calibration
        ck = (self.library.key, hashlib.sha256(np.ascontiguousarray(
            self.library.samples).tobytes()).hexdigest(), repr(st), self.feature_names)
        hit = _CALIBRATION_CACHE.get(ck)
        if hit is None:
            hit = self._calibrate()
            _CALIBRATION_CACHE[ck] = hit
            while len(_CALIBRATION_CACHE) > 32:
                _CALIBRATION_CACHE.pop(next(iter(_CALIBRATION_CACHE)))
        self._calibration = hit
        return hit

    def _held_out(self) -> list[tuple[LibraryMatcher, float, float, float, np.ndarray]]:
        """(reduced matcher, true wear, speed, torque, raw feature vector) of every held-out
        realisation."""
        lib, g = self.library, self.library.grid
        nw, ns, _ = g.shape
        sub = dataclass_replace(self.settings, calibrate=False)
        out = []
        for axis, n in ((0, nw), (1, ns)):
            for i in range(1, n - 1):
                keep = np.arange(n) != i
                red = _sub_library(lib, axis, keep)
                m = LibraryMatcher(red, thresholds=self.thresholds, settings=sub,
                                   features=self.feature_names)
                sl = np.take(lib.samples, i, axis=axis)  # drops that axis
                for idx in np.ndindex(*sl.shape[:-1]):
                    if axis == 0:
                        w, j, k = g.wear_mm[i], idx[0], idx[1]
                    else:
                        w, j, k = g.wear_mm[idx[0]], i, idx[1]
                    out.append((m, float(w), float(g.shaft_hz[j]), float(g.torque_nm[k]),
                                sl[idx]))
        return out

    def _calibrate(self) -> dict[str, Any]:
        st = self.settings
        names = self.library.feature_names
        lv = np.asarray(st.calibration_levels, dtype=float)
        hits = np.zeros(lv.size)
        n = 0
        for m, w, hz, tq, vec in self._held_out():
            feats = {nm: float(v) for nm, v in zip(names, vec, strict=True) if np.isfinite(v)}
            covered = m._covers(feats, w, OperatingPoint(hz, tq), lv)
            if covered is None:
                continue
            hits += covered
            n += 1
        return _temperature_pick(lv, hits, n, st.interval_level)

    def _covers(self, feats: Mapping[str, float], wear_mm: float, op: OperatingPoint,
                temperatures: np.ndarray) -> np.ndarray | None:
        """Whether the HPD interval at each of ``temperatures`` covers ``wear_mm`` (the truth
        of a held-out realisation ``feats``), or None when none of its features is observed."""
        x, use = self._observed(feats)
        if use.sum() == 0:
            return None
        parts, red, _ = self._evidence(x, use, op)
        out = np.zeros(len(temperatures))
        for t_i, temp in enumerate(temperatures):
            lo, hi = self._hpd(self._log_posterior(parts, red, float(temp)))
            out[t_i] = lo - 1e-9 <= wear_mm <= hi + 1e-9
        return out

    def unknown_torque_calibration(self) -> dict[str, Any]:
        """Likelihood temperature for matching with the torque not given, calibrated on the
        library's own realisations at held-out torque levels.

        Every realisation of every wear level at an interior torque level is matched *with
        the torque not given* against the library without that torque level (the likelihood
        averaged over log torque, :meth:`_evidence`): what the marginalisation over torque
        errs by, over twice the library's torque spacing (conservative). With
        ``settings.unknown_torque_rule = "every_level"`` (default) the temperature is the
        largest over the held-out torque levels of the smallest of
        ``settings.calibration_levels`` whose ``interval_level`` HPD interval covers that
        level's held-out truths at least at that rate: the torque is unknown but fixed, so the
        interval must cover whatever it is (pooled over the levels, ``"pooled"``, the light
        levels' over-coverage hid the heavy ones' under-coverage: on local signatures at
        54-61 Hz the levels asked for 1.5-2.5 at 176-311 N m and 4-8 at 1702 N m, the pooled
        pick 2.5-4). The last level is taken if none suffices. Needs at least three torque
        levels; cached like :meth:`calibration`.
        """
        g, st = self.library.grid, self.settings
        nt = len(g.torque_nm)
        if nt < 3:
            raise ValueError(f"a torque-unknown calibration needs >= 3 torque levels, got {nt}")
        ck = ("unknown-torque", self.library.key, hashlib.sha256(np.ascontiguousarray(
            self.library.samples).tobytes()).hexdigest(), repr(st), self.feature_names)
        hit = _CALIBRATION_CACHE.get(ck)
        if hit is not None:
            return hit
        names = self.library.feature_names
        sub = dataclass_replace(st, calibrate=False)
        lv = np.asarray(st.calibration_levels, dtype=float)
        hits = np.zeros(lv.size)
        n = 0
        per_level = []
        for k in range(1, nt - 1):
            hits_k, n_k = hits.copy(), n
            red = _sub_library(self.library, 2, np.arange(nt) != k)
            m = LibraryMatcher(red, thresholds=self.thresholds, settings=sub,
                               features=self.feature_names)
            for i, w in enumerate(g.wear_mm):
                for j, hz in enumerate(g.shaft_hz):
                    for vec in self.library.samples[i, j, k]:
                        feats = {nm: float(v) for nm, v in zip(names, vec, strict=True)
                                 if np.isfinite(v)}
                        covered = m._covers(feats, w, OperatingPoint(float(hz)), lv)
                        if covered is None:
                            continue
                        hits += covered
                        n += 1
            per_level.append(_temperature_pick(lv, hits - hits_k, n - n_k, st.interval_level))
        hit = _temperature_pick(lv, hits, n, st.interval_level)
        hit["per_level"] = {f"{g.torque_nm[k]:g}": p["temperature"]
                            for k, p in zip(range(1, nt - 1), per_level, strict=True)}
        hit["pooled_temperature"] = hit["temperature"]
        if st.unknown_torque_rule == "every_level":
            hit["temperature"] = max([hit["temperature"], *(p["temperature"] for p in per_level
                                                            if p["held_out"])])
        _CALIBRATION_CACHE[ck] = hit
        while len(_CALIBRATION_CACHE) > 32:
            _CALIBRATION_CACHE.pop(next(iter(_CALIBRATION_CACHE)))
        return hit

    def _hpd(self, ll: np.ndarray) -> tuple[float, float]:
        """Hull of the highest-posterior-density region of ``interval_level`` mass, mm."""
        wf = self._fine
        p = np.exp(ll - ll.max())
        p /= p.sum()
        order = np.argsort(p)[::-1]
        n_in = int(np.searchsorted(np.cumsum(p[order]), self.settings.interval_level) + 1)
        region = np.sort(order[:n_in])
        step = wf[1] - wf[0] if wf.size > 1 else 0.0
        lo = max(float(wf[region[0]] - step / 2), float(wf[0]))
        hi = min(float(wf[region[-1]] + step / 2), float(wf[-1]))
        return lo, hi

    def _loglik_at(self, x: np.ndarray, use: np.ndarray, shaft_hz: float,
                   log_torque: float) -> tuple[np.ndarray, np.ndarray, bool]:
        """Chi-square and half log-determinant on the fine wear grid at one operating point
        (the factorisation is cached per operating point and feature set)."""
        key = (round(shaft_hz, 9), round(log_torque, 9), use.tobytes())
        hit = self._factors.get(key)
        if hit is None:
            mu, sd, err, out = self._at(shaft_hz, log_torque)
            if self.baseline is not None:
                mu, sd, err = self._relative(mu, sd, err)
            hit = (*self._factor(use, mu, sd, err), out)
            self._factors[key] = hit
            while len(self._factors) > 256:  # shared by request threads: tolerate races
                try:
                    self._factors.pop(next(iter(self._factors)), None)
                except (RuntimeError, StopIteration):
                    break
        m, c, half_logdet, out = hit
        r = x[None, use] - m
        y = np.linalg.solve(c, r[..., None])[..., 0]
        return np.sum(y * y, axis=1), half_logdet, out

    def _relative(self, mu: np.ndarray, sd: np.ndarray, err: np.ndarray
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Amplitude features relative to the healthy baseline: library ``mu(h, op) -
        mu(0, op_b)``; the baseline's own spread and interpolation error add in quadrature."""
        b = self.baseline
        assert b is not None
        bop = b.operating_point
        ltq = (math.log(bop.torque_nm) if bop.torque_nm is not None
               else float(np.mean(self._logtq)))
        mu_b, sd_b, err_b, _ = self._at(bop.shaft_hz, ltq)
        amp = np.array([n in AMPLITUDE_FEATURES for n in self.feature_names])
        mu, sd, err = mu.copy(), sd.copy(), err.copy()
        mu[:, amp] -= mu_b[0, amp]
        sd[:, amp] = np.hypot(sd[:, amp], sd_b[0, amp])
        err[:, amp] = np.hypot(err[:, amp], err_b[0, amp])
        return mu, sd, err

    def _summarise(self, ll: np.ndarray, op: OperatingPoint, use: np.ndarray,
                   extrapolated: bool) -> dict[str, Any]:
        st, th = self.settings, self.thresholds
        wf = self._fine
        p = np.exp(ll - ll.max())
        p /= p.sum()
        if st.point_estimate == "median":
            i_est = int(min(np.searchsorted(np.cumsum(p), 0.5), wf.size - 1))
        else:
            i_est = int(np.argmax(p))
        step = wf[1] - wf[0]
        lo, hi = self._hpd(ll)
        wear = float(wf[i_est])
        probs = _condition_probabilities(p, wf, th)
        n_span = CONDITIONS.index(th.classify(max(lo, hi - 1e-9))) - CONDITIONS.index(
            th.classify(lo)) + 1
        too_wide = hi - lo > st.max_classes * th.class_width() + 1e-9
        condition = "unknown" if too_wide or n_span >= len(CONDITIONS) else th.classify(wear)
        return {
            "wear_mm": round(wear, 4),
            "wear_interval_mm": [round(lo, 4), round(hi, 4)],
            "condition": condition,
            "condition_probabilities": _round_summing_to_one(probs),
            "interval_level": st.interval_level,
            "motion_library": self._motion_near(wear, op),
            "features_used": [n for n, u in zip(self.feature_names, use, strict=True) if u],
            "relative_to_baseline": self.baseline is not None,
            "extrapolated": bool(extrapolated),
            "library_key": self.library.key,
            "posterior": {"wear_mm": [round(float(w), 5) for w in wf[::4]],
                          "density": [float(v) for v in (p / step)[::4]]},
        }

    def _motion_near(self, wear: float, op: OperatingPoint) -> str:
        """Motion class of the library point nearest the estimate ``wear`` (mm) and ``op``."""
        i_w = int(np.argmin(np.abs(self._wear - wear)))
        j_s = int(np.argmin(np.abs(self._speed - op.shaft_hz)))
        k_t = (int(np.argmin(np.abs(self._logtq - math.log(op.torque_nm))))
               if op.torque_nm is not None else 0)
        return str(self.library.motion[i_w, j_s, k_t])


def _round_summing_to_one(probs: Mapping[str, float], digits: int = 4) -> dict[str, float]:
    """Probabilities rounded to ``digits``, the rounding residual put on the largest."""
    out = {k: round(v, digits) for k, v in probs.items()}
    top = max(out, key=lambda k: out[k])
    out[top] = round(out[top] + 1.0 - sum(out.values()), digits + 6)
    return out


def _sub_library(lib: Library, axis: int, keep: np.ndarray) -> Library:
    """The library without some wear (axis 0) or speed (axis 1) levels."""
    g = lib.grid
    levels = [list(g.wear_mm), list(g.shaft_hz), list(g.torque_nm)]
    levels[axis] = [v for v, k in zip(levels[axis], keep, strict=True) if k]
    grid = LibraryGrid(tuple(levels[0]), tuple(levels[1]), tuple(levels[2]))
    return Library(key=f"{lib.key}|held-out", grid=grid, feature_names=lib.feature_names,
                   samples=np.compress(keep, lib.samples, axis=axis),
                   motion=np.compress(keep, lib.motion, axis=axis), features=[], meta={})


def condition_of(wear_mm: float, thresholds: ConditionThresholds | None = None) -> str:
    """Condition class of a wear depth in mm (healthy/early_wear/worn/severe)."""
    if not math.isfinite(wear_mm) or wear_mm < 0:
        raise ValueError(f"`wear_mm` must be a non-negative number, got {wear_mm!r}")
    return (thresholds or ConditionThresholds()).classify(wear_mm)
