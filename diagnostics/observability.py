"""Observability map: the predicted width of the wear interval over the operating range.

How precisely a recording can locate the wear depends on where it was taken: in some
regimes of the gear model (period-1 at heavy load, chaos at light load and high speed...) the
features move with wear by many realisation spreads, in others by a fraction of one
(docs/wear-observability.md). The map answers "where should I record?" from the grid
library itself, with the method a diagnosis uses there: at each (speed, torque) node the
node's own signatures play the part of the local signatures of :mod:`diagnostics.refine`
(same settings, same matcher, the temperature the refinement uses:
:func:`diagnostics.refine.node_temperature`); a realisation at the wear level nearest the
asked depth is matched against that node with its own level left out, and the width of its
``interval_level`` interval, averaged over the realisations, is the predicted width at that
point. No new simulation: the map costs matcher evaluations only.

:func:`advice` puts into words what dominates the uncertainty of a diagnosis that came out
``unknown`` and names the nearest operating point where the predicted interval is narrower
than a limit.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from diagnostics.library import Library
from diagnostics.matching import (
    ConditionThresholds,
    LibraryMatcher,
    MatchSettings,
    OperatingPoint,
)
from diagnostics.refine import node_library, node_temperature

# Width under which an interval decides the condition class in practice, mm (half a class).
NARROW_INTERVAL_MM = 0.1
# Reduced chi-square above which the model is said not to explain a recording.
POOR_FIT_CHI2 = 3.0

_MAPS: dict[tuple, ObservabilityMap] = {}


@dataclass(frozen=True)
class ObservabilityMap:
    """Predicted interval width over the library's operating points.

    Attributes
    ----------
    rpm : tuple of float, shape (n_speed,)
        Pinion speeds, r/min.
    torque_nm : tuple of float, shape (n_torque,)
        Torques, N m.
    interval_width_mm : tuple of tuple of float, shape (n_torque, n_speed)
        Predicted width of the 95 % interval at ``wear_mm``, mm; row = torque, column = speed.
    wear_mm : float
        Wear depth the prediction is for (the library level nearest the asked one), mm.
    library_key : str
    """

    rpm: tuple[float, ...]
    torque_nm: tuple[float, ...]
    interval_width_mm: tuple[tuple[float, ...], ...]
    wear_mm: float
    library_key: str

    def to_dict(self) -> dict[str, Any]:
        """The JSON object of ``gearwatch observability --json``."""
        best = self.narrowest()
        return {"rpm": list(self.rpm), "torque_nm": list(self.torque_nm),
                "interval_width_mm": [list(r) for r in self.interval_width_mm],
                "wear_mm": self.wear_mm, "library_key": self.library_key,
                "narrowest": {"rpm": best[0], "torque_nm": best[1], "interval_width_mm": best[2]},
                "advice": f"record at {best[0]:.0f} r/min and {best[1]:.0f} N m for the "
                          f"narrowest interval (predicted {best[2]:.3f} mm at "
                          f"{self.wear_mm:g} mm wear)"}

    def narrowest(self) -> tuple[float, float, float]:
        """``(rpm, torque_nm, width_mm)`` of the narrowest predicted interval."""
        w = np.asarray(self.interval_width_mm)
        k, j = np.unravel_index(int(np.nanargmin(w)), w.shape)
        return self.rpm[j], self.torque_nm[k], float(w[k, j])

    def nearest_below(self, rpm: float, torque_nm: float | None, limit_mm: float
                      ) -> tuple[float, float, float] | None:
        """The operating point nearest ``(rpm, torque_nm)`` whose predicted width is below
        ``limit_mm``: distance in speed relative to the speed range and in log torque
        relative to the log-torque range (unknown torque: speed alone); None if none is."""
        w = np.asarray(self.interval_width_mm)
        r = np.asarray(self.rpm)
        t = np.log(np.asarray(self.torque_nm))
        dr = (r - rpm) / max(float(np.ptp(r)), 1e-9)
        dt = (t - math.log(torque_nm)) / max(float(np.ptp(t)), 1e-9) if torque_nm else 0 * t
        d = np.hypot(dr[None, :], np.asarray(dt)[:, None])
        d = np.where(w < limit_mm, d, np.inf)
        if not np.isfinite(d).any():
            return None
        k, j = np.unravel_index(int(np.argmin(d)), d.shape)
        return self.rpm[j], self.torque_nm[k], float(w[k, j])


def interval_width_map(library: Library, wear_mm: float = 0.2, *,
                       settings: MatchSettings | None = None,
                       thresholds: ConditionThresholds | None = None) -> ObservabilityMap:
    """The predicted interval width at every (speed, torque) node of ``library``.

    Parameters
    ----------
    library : Library
        The grid library of the gearbox (at least 4 wear levels).
    wear_mm : float
        Wear depth to predict for, mm; the nearest interior library level is used.
    settings, thresholds :
        Of the matcher (default those of :class:`~diagnostics.matching.LibraryMatcher`).
    """
    if not isinstance(library, Library):
        raise ValueError(f"`library` must be a diagnostics.library.Library, got "
                         f"{type(library).__name__}")
    if not (isinstance(wear_mm, int | float) and math.isfinite(wear_mm) and wear_mm >= 0):
        raise ValueError(f"`wear_mm` must be a non-negative number, got {wear_mm!r}")
    g = library.grid
    wear = np.asarray(g.wear_mm)
    if wear.size < 4:
        raise ValueError(f"`library` needs at least 4 wear levels for a held-out prediction, "
                         f"has {wear.size}")
    i = int(np.clip(np.argmin(np.abs(wear - wear_mm)), 1, wear.size - 2))
    st = settings or MatchSettings()
    ck = (library.key, float(wear[i]), repr(st), repr(thresholds))
    hit = _MAPS.get(ck)
    if hit is not None:
        return hit
    keep = np.arange(wear.size) != i
    temp = node_temperature(library, st, thresholds)["temperature"]  # as the refinement's
    widths = np.full((len(g.torque_nm), len(g.shaft_hz)), np.nan)
    for j in range(len(g.shaft_hz)):
        for k in range(len(g.torque_nm)):
            m = LibraryMatcher(node_library(library, j, k, keep),
                               settings=replace(st, calibrate=False), thresholds=thresholds)
            op = OperatingPoint(g.shaft_hz[j], g.torque_nm[k])
            ws = []
            for vec in library.samples[i, j, k]:
                feats = {n: float(v) for n, v in zip(library.feature_names, vec, strict=True)
                         if np.isfinite(v)}
                x, use = m._observed(feats)
                if use.sum() == 0:
                    continue
                parts, red, _ = m._evidence(x, use, op)
                lo, hi = m._hpd(m._log_posterior(parts, red, temp))
                ws.append(hi - lo)
            if ws:
                widths[k, j] = float(np.mean(ws))
    out = ObservabilityMap(rpm=g.rpm, torque_nm=g.torque_nm,
                           interval_width_mm=tuple(tuple(round(float(v), 4) for v in row)
                                                   for row in widths),
                           wear_mm=float(wear[i]), library_key=library.key)
    _MAPS[ck] = out
    while len(_MAPS) > 16:
        _MAPS.pop(next(iter(_MAPS)))
    return out


def advice(result: Mapping[str, Any], operating_point: Mapping[str, Any],
           obs_map: ObservabilityMap | None = None,
           limit_mm: float = NARROW_INTERVAL_MM) -> str:
    """What dominates the uncertainty of a diagnosis, in words, and where to record instead.

    ``result`` is the matcher's answer (``wear_interval_mm``, ``fit_reduced_chi2``,
    ``extrapolated``), ``operating_point`` holds ``rpm`` and ``torque_nm`` (None: unknown).
    """
    iv = result.get("wear_interval_mm") or [math.nan, math.nan]
    width = float(iv[1] - iv[0])
    rpm = float(operating_point.get("rpm") or math.nan)
    tq = operating_point.get("torque_nm")
    chi2 = result.get("fit_reduced_chi2")
    if result.get("extrapolated"):
        cause = ("the operating point lies outside the speed/torque range the model was "
                 "simulated over")
    elif chi2 is not None and chi2 > POOR_FIT_CHI2:
        cause = (f"the model does not explain this recording (reduced chi-square {chi2:.1f}): "
                 "an effect the model lacks, or a wrong operating point")
    elif tq is None:
        cause = ("the torque is not given, so the wear is matched over the whole service "
                 "torque range: pass --torque-nm (or `torque_nm` in the sidecar)")
    else:
        cause = ("at this speed and torque the features change little with wear compared "
                 "with the model's own uncertainty (damping, static transmission error, "
                 "bearing stiffness, sensor noise)")
    text = f"interval {width:.2f} mm wide: {cause}."
    if obs_map is not None:
        near = obs_map.nearest_below(rpm, tq, limit_mm)
        if near is None:
            best = obs_map.narrowest()
            text += (f" No operating point of the range is predicted below {limit_mm:g} mm; "
                     f"the narrowest is {best[2]:.2f} mm at {best[0]:.0f} r/min, "
                     f"{best[1]:.0f} N m.")
        else:
            text += (f" Nearest operating point with an interval below {limit_mm:g} mm: "
                     f"{near[0]:.0f} r/min at {near[1]:.0f} N m (predicted {near[2]:.2f} mm).")
    return text
