"""The ``diagnose --json`` object of docs/interfaces.md for one recording.

The wear match is delegated to an optional ``matcher`` (the grid library's,
:class:`diagnostics.matching.LibraryMatcher`) and refined by an optional ``refiner``
(signatures simulated at the recording's operating point, :class:`diagnostics.refine.Refiner`);
without either, ``wear_mm`` and ``wear_interval_mm`` are None and ``condition`` is
``"unknown"``. ``estimate`` says which answered (``"grid"`` or ``"local"``), ``wear_shape``
the gearbox's ``[wear] shape``; the answer's posterior probability of every condition class
(``condition_probabilities``) and, with the torque not given, its posterior over torque
(``torque_posterior``) are passed on.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from diagnostics.features import compute_features
from diagnostics.io import Recording
from diagnostics.observability import ObservabilityMap, advice
from diagnostics.train import train_lines
from diagnostics.tsa import AngleTrack
from diagnostics.validate import RecordingError
from simulator.params import Gearbox, reference_gearbox

Matcher = Callable[[Any, dict[str, Any]], dict[str, Any]]
Refine = Callable[[Any, dict[str, Any]], dict[str, Any] | None]  # None: no local answer
CONDITIONS = ("healthy", "early_wear", "worn", "severe", "unknown")


def _number(name: str, v: Any) -> float | None:
    if v is None:
        return None
    try:
        f = float(v)
    except (TypeError, ValueError):
        raise RecordingError(f"`{name}` must be a number, got {v!r}") from None
    if not math.isfinite(f):
        raise RecordingError(f"`{name}` must be finite, got {v!r}")
    return f


def diagnose(recording: Recording, *, rpm: float | None = None, torque_nm: float | None = None,
             gearbox: Gearbox | None = None, teeth_pinion: int | None = None,
             teeth_wheel: int | None = None, matcher: Matcher | None = None,
             refiner: Refine | None = None,
             observability_map: ObservabilityMap | None = None,
             tach: AngleTrack | None = None) -> dict[str, Any]:
    """Features and (when a matcher is given) the wear state of one recording.

    Parameters
    ----------
    recording : Recording
        From :func:`diagnostics.io.read_recording`.
    rpm : float, optional
        Pinion shaft speed, r/min; default the sidecar's ``rpm``.
    torque_nm : float, optional
        Torque, N m; default the sidecar's ``torque_nm`` (passed to the matcher).
    gearbox : Gearbox, optional
        Default :func:`simulator.params.reference_gearbox`; gives tooth counts and model hash.
    teeth_pinion, teeth_wheel : int, optional
        Override the gearbox tooth counts. ``teeth_wheel=0`` means unknown.
    matcher : callable, optional
        ``matcher(features, operating_point) -> {"wear_mm", "wear_interval_mm", "condition"}``:
        the grid estimate.
    refiner : callable, optional
        The same call against signatures at the recording's operating point; its answer
        replaces the grid estimate (kept under ``grid_estimate``), unless it is None (a
        refiner that only reads cached signatures, at a point not cached).
    observability_map : ObservabilityMap, optional
        Of the gearbox's grid library (:func:`diagnostics.observability.interval_width_map`):
        a diagnosis that comes out ``unknown`` then names the nearest operating point with a
        narrow interval in its ``advice``.
    tach : AngleTrack, optional
        Stage 0's pinion angle from a tachometer (:func:`diagnostics.tacho.tach_track`); gives
        the speed when ``rpm`` is not declared. With a multi-stage gearbox ``rpm`` is the
        input shaft's.
    """
    gb = gearbox or reference_gearbox()
    meta = recording.meta or {}
    lines = train_lines(gb)
    rpm_in = rpm if rpm is not None else meta.get("rpm")
    if rpm_in is None and tach is not None:
        rpm_in = tach.pinion_hz * 60.0 / lines.input_ratio
    rpm_v = _number("rpm", rpm_in)
    if rpm_v is None:
        raise RecordingError(
            "no operating point: pass --rpm (pinion r/min) or add `rpm` to the sidecar FILE.json")
    if rpm_v <= 0:
        raise RecordingError(f"`rpm` must be positive, got {rpm_v:g}")
    torque = _number("torque_nm", torque_nm if torque_nm is not None else meta.get("torque_nm"))
    z1 = int(teeth_pinion) if teeth_pinion else gb.gear_pair.teeth_pinion
    z2 = gb.gear_pair.teeth_wheel if teeth_wheel is None else (int(teeth_wheel) or None)
    fs = compute_features(recording.signal, recording.fs_hz,
                          pinion_hz=rpm_v / 60.0 * lines.input_ratio,
                          teeth_pinion=z1, teeth_wheel=z2, angle_track=tach, train=lines)
    op = {"rpm": fs.refined_pinion_hz * 60.0, "rpm_declared": rpm_v, "torque_nm": torque,
          "pinion_hz": fs.refined_pinion_hz, "mesh_hz": fs.mesh_hz}
    match: dict[str, Any] = {"wear_mm": None, "wear_interval_mm": None, "condition": "unknown"}
    estimate = None
    grid: dict[str, Any] | None = None
    if matcher is not None:
        match |= matcher(fs, op)
        estimate = "grid"
    local = refiner(fs, op) if refiner is not None else None
    if local is not None:  # None: a refiner that only reads its cache, at a point not in it
        if estimate == "grid":
            grid = {k: match.get(k) for k in ("wear_mm", "wear_interval_mm", "condition")}
        match |= local
        estimate = "local"
    if match["condition"] not in CONDITIONS:
        raise ValueError(f"`matcher` returned unknown condition {match['condition']!r}")
    if match["condition"] == "unknown" and match.get("wear_interval_mm"):
        match["advice"] = advice(match, op, observability_map)
    extra: dict[str, Any] = {}
    if grid is not None:
        extra["grid_estimate"] = grid
    for k in ("condition_probabilities", "torque_posterior", "advice", "local_signatures"):
        if match.get(k) is not None:
            extra[k] = match[k]
    return {
        "wear_mm": match["wear_mm"], "wear_interval_mm": match["wear_interval_mm"],
        "condition": match["condition"], "estimate": estimate, "wear_shape": gb.wear.shape,
        **extra, "motion": fs.motion, "mesh_hz": fs.mesh_hz,
        "features": fs.features_block(), "model_version": gb.model_hash(),
        "rpm": op["rpm"], "rpm_declared": rpm_v, "torque_nm": torque,
        "teeth_pinion": z1, "teeth_wheel": z2, "fs_hz": recording.fs_hz,
        "channel": recording.channel, "n_samples": fs.n_samples,
        "asset": meta.get("asset"), "warnings": [*recording.warnings, *fs.warnings],
        "stages": fs.stages, "speed_source": "tachometer" if tach is not None else "mesh phase",
    }
