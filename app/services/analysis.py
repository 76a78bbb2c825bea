"""The ONE adapter between the service and the analysis layers (``diagnostics``, ``simulator``).

Every call the service makes into signal processing or physics goes through this module, so the
routes, the batch runner and the job workers never depend on those packages' internals. The
service does no signal processing of its own. Imports are lazy: when a layer is not installed
(or not built yet) the call raises :class:`AnalysisUnavailable` with the reason, which the API
maps to 503 and the CLI to exit 1.
"""

from __future__ import annotations

import importlib
import inspect
from collections.abc import Callable, Mapping
from typing import Any

from app.core.config import get_settings
from simulator.errors import GearWatchError

ProgressFn = Callable[[float], None]


class AnalysisUnavailable(GearWatchError):
    """The analysis code needed for this call is not available in this installation."""


class CalibrationUnavailable(AnalysisUnavailable):
    """The closed-loop calibration (issue 6) is not part of this installation yet."""


def _attr(module: str, name: str) -> Any:
    try:
        mod = importlib.import_module(module)
    except ImportError as exc:
        raise AnalysisUnavailable(f"`{module}` is not installed: {exc}") from exc
    try:
        return getattr(mod, name)
    except AttributeError as exc:
        raise AnalysisUnavailable(f"`{module}.{name}` does not exist in this build") from exc


def gearbox_for(geometry: Mapping[str, Any] | None) -> Any:
    """The :class:`simulator.params.Gearbox` of an asset: the reference gearbox with the asset's
    dotted overrides (``{"gear_pair.teeth_pinion": 23}``) and, under ``"effects"``, its
    calibrated effects (see ``app.crud.assets.model_overrides``); ``ValueError`` names a bad
    key."""
    from simulator.params import reference_gearbox

    gb = reference_gearbox()
    return gb.replace(**dict(geometry)) if geometry else gb


def read_recording(data: bytes, *, filename: str, fs_hz: float | None = None,
                   channel: str | None = None, units: str = "m/s2",
                   max_bytes: int | None = None, max_columns: int | None = None) -> Any:
    """Parse an uploaded file with the diagnostics reader.

    Returns the reader's ``Recording(signal, fs_hz, channel, meta, warnings)``; a bad file
    raises its :class:`simulator.errors.InputError` (one-line reason, mapped to 422).
    ``max_columns`` defaults to the ``GEARWATCH_MAX_COLUMNS`` setting.
    """
    fn = _attr("diagnostics.io", "read_recording")
    if max_columns is None:
        max_columns = get_settings().MAX_COLUMNS
    return fn(data, filename=filename, fs_hz=fs_hz, channel=channel, units=units,
              max_bytes=max_bytes, max_columns=max_columns)


def diagnose(recording: Any, *, rpm: float | None, torque_nm: float | None,
             gearbox: Any | None = None,
             baseline: Mapping[str, Any] | None = None) -> dict[str, Any]:
    """The ``diagnose --json`` object of a parsed recording (keys of interfaces.md).

    ``baseline`` — the asset's healthy recording, ``{"recording_id", "features", "rpm",
    "torque_nm"}`` (its stored diagnosis): wear is then matched on features relative to it
    (``diagnostics.matching.Baseline``) and the result says so under ``baseline``."""
    fn = _attr("diagnostics.diagnose", "diagnose")
    kwargs: dict[str, Any] = {"rpm": rpm, "torque_nm": torque_nm}
    if gearbox is not None:
        kwargs.update(gearbox=gearbox, teeth_pinion=gearbox.gear_pair.teeth_pinion,
                      teeth_wheel=gearbox.gear_pair.teeth_wheel)
    matcher = library_matcher(gearbox)
    used = None
    if matcher is not None and baseline is not None and baseline.get("rpm"):
        from diagnostics.matching import Baseline

        b = Baseline.from_features(baseline.get("features") or {},
                                   {"rpm": baseline["rpm"], "torque_nm": baseline.get("torque_nm")})
        matcher, used = matcher.with_baseline(b), int(baseline["recording_id"])
    if matcher is not None:
        kwargs["matcher"] = matcher
    out = dict(fn(recording, **_accepted(fn, kwargs)))
    if baseline is not None:
        out["baseline"] = {"recording_id": int(baseline["recording_id"]),
                           "used": used is not None}
    return out


def library_matcher(gearbox: Any | None) -> Any | None:
    """The wear matcher of the gearbox's reference library (issue 5), or None when the
    library is not built yet (the diagnosis then says condition ``unknown``). A broken
    installation raises (an ImportError is not taken for "no library")."""
    from app.core.config import get_settings
    from app.services.library_store import diagnosis_matcher

    return diagnosis_matcher(settings=get_settings(), gearbox=gearbox_for(None)
                             if gearbox is None else gearbox)


def diagnosis_model(gearbox: Any) -> tuple[Any, dict[str, Any] | None, list[str]]:
    """The model a diagnosis of this gearbox uses: ``(gearbox, model_info, warnings)``.

    An uncalibrated gearbox is used as it is (``model_info`` None). A calibrated one (with
    ``effects``) is used once its reference library is complete; while it is absent or still
    building, the uncalibrated gearbox (and its library) is used and a warning says so.
    """
    if not getattr(gearbox, "effects", None):
        return gearbox, None, []
    from app.core.config import get_settings
    from app.services.library_store import library_state

    state = library_state(settings=get_settings(), gearbox=gearbox)
    info = {"calibrated": True, "effects": sorted(gearbox.effects),
            "calibrated_model_hash": gearbox.model_hash(), "library": state}
    if state["status"] == "complete":
        return gearbox, info | {"used": "calibrated"}, []
    base = gearbox.replace(effects={})
    warn = (f"the calibrated model's reference library is {state['status']}: wear was matched "
            "against the uncalibrated library (calibrated effects: "
            f"{', '.join(sorted(gearbox.effects))})")
    return base, info | {"used": "uncalibrated"}, [warn]


def _features(signal: Any, fs_hz: float, *, rpm: float, gearbox: Any) -> Any:
    fn = _attr("diagnostics.features", "compute_features")
    gb = gearbox if gearbox is not None else gearbox_for(None)
    return fn(signal, fs_hz, pinion_hz=rpm / 60.0, teeth_pinion=gb.gear_pair.teeth_pinion,
              teeth_wheel=gb.gear_pair.teeth_wheel)


def spectrum(recording: Any, *, rpm: float | None, gearbox: Any | None = None,
             max_points: int = 4096) -> dict[str, Any]:
    """Amplitude spectrum of a recording for plots, as the diagnostics package computes it.

    With a speed: the compact (max-hold) spectrum up to 3.5x mesh, zoom spectra around 1x and
    2x mesh, mesh harmonics and sidebands. Without: the compact spectrum up to Nyquist.
    Returns ``{"freq_hz": [...], "amplitude": [...], ...}``.
    """
    if rpm:
        fs = _features(recording.signal, recording.fs_hz, rpm=rpm, gearbox=gearbox)
        spec = fs.spectrum
        return {"freq_hz": spec["compact"]["hz"], "amplitude": spec["compact"]["amplitude"],
                "df_hz": spec["df_hz"], "zoom": spec["zoom"], "mesh_hz": fs.mesh_hz,
                "harmonics": _clean(fs.harmonics), "sidebands": _clean(fs.sidebands)}
    amp = _attr("diagnostics.spectrum", "amplitude_spectrum")(recording.signal, recording.fs_hz)
    comp = _attr("diagnostics.spectrum", "compact")(amp, recording.fs_hz / 2, points=max_points)
    return {"freq_hz": comp["hz"], "amplitude": comp["amplitude"], "df_hz": amp.df,
            "zoom": [], "mesh_hz": None}


def simulate_summary(*, geometry: Mapping[str, Any] | None, rpm: float, torque_nm: float,
                     wear_mm: float, seconds: float, fs_hz: float | None,
                     progress: ProgressFn | None = None) -> dict[str, Any]:
    """Simulate a recording and summarise it (the ``simulate --json`` keys: rms, kurtosis,
    peak_to_peak, mesh_hz, motion), features computed by the diagnostics package."""
    sim = _attr("simulator.dynamics", "simulate")
    gb = gearbox_for(geometry)
    kwargs: dict[str, Any] = {"rpm": rpm, "torque_nm": torque_nm, "wear_mm": wear_mm,
                              "seconds": seconds, "fs_hz": fs_hz, "progress": progress}
    res = sim(gb, **_accepted(sim, kwargs))
    if progress is not None:
        progress(0.9)
    fs = fs_hz or gb.measurement.sampling_rate_hz
    f = _features(res.accel_m_s2, fs, rpm=rpm, gearbox=gb)
    return {"rms": float(f.rms), "kurtosis": float(f.kurtosis),
            "peak_to_peak": float(f.peak_to_peak), "mesh_hz": float(res.mesh_hz),
            "motion": str(res.motion), "n_samples": int(len(res.accel_m_s2)),
            "features": f.features_block()}


def _downsample(a: Any, n_max: int) -> list[float]:
    import numpy as np

    a = np.asarray(a, dtype=float)
    step = max(1, int(np.ceil(a.size / max(1, n_max))))
    return [float(v) for v in a[::step]]


def response(*, geometry: Mapping[str, Any] | None, rpm: float, torque_nm: float,
             wear_mm: float, seconds: float, fs_hz: float | None, max_points: int,
             progress: ProgressFn | None = None) -> dict[str, Any]:
    """The dynamic response at one operating point (seed Fig. 7, 8): the phase plane of the
    normal mesh deflection (Eq. 1-3, with the gearbox's kernel-side calibrated effects), its
    Poincaré section once per mesh period, the motion class with its evidence, and a summary
    of the acceleration spectrum (mesh harmonics, sidebands, compact spectrum).

    ``max_points`` bounds the phase-plane and spectrum lengths (decimated)."""
    build_model = _attr("simulator.effects", "build_model")
    run = _attr("simulator.dynamics", "run")
    gb = gearbox_for(geometry)
    fs = float(fs_hz or gb.measurement.sampling_rate_hz)
    if progress is not None:
        progress(0.05)
    m, _eff = build_model(gb, rpm=rpm, torque_nm=torque_nm, wear_mm=wear_mm, seconds=seconds)
    res = run(m, seconds=seconds, fs_hz=fs)
    if progress is not None:
        progress(0.8)
    summary, spec = _spectrum_summary(res.accel_m_s2, fs, pinion_hz=float(res.pinion_hz),
                                      wheel_hz=float(res.wheel_hz), mesh_hz=float(res.mesh_hz),
                                      max_points=max_points)
    return {
        "rpm": float(rpm), "torque_nm": float(torque_nm), "wear_mm": float(wear_mm),
        "seconds": float(seconds), "fs_hz": fs, "mesh_hz": float(res.mesh_hz),
        "motion": str(res.motion), "motion_evidence": _clean(res.motion_evidence),
        "transient_periods": int(res.transient_periods),
        "phase": {"x": _downsample(res.mesh_deflection_m, max_points),
                  "v": _downsample(res.mesh_velocity_m_s, max_points),
                  "n_samples": int(len(res.mesh_deflection_m))},
        "poincare": {"x": _downsample(res.poincare, max_points),
                     "v": _downsample(res.poincare_velocity, max_points)},
        "summary": summary, "spectrum": spec,
        "effects": sorted(gb.effects),
    }


def _spectrum_summary(x: Any, fs: float, *, pinion_hz: float, wheel_hz: float,
                      mesh_hz: float, max_points: int) -> tuple[dict[str, Any], dict[str, Any]]:
    """Global statistics and the spectrum summary (compact spectrum up to 3.5x mesh, mesh
    harmonics, shaft sidebands) of a short simulated record, by the diagnostics package (no
    TSA: a response may be shorter than the TSA's 20 wheel revolutions)."""
    stats = _attr("diagnostics.indicators", "global_stats")(x)
    spec = _attr("diagnostics.spectrum", "amplitude_spectrum")(x, fs)
    comp = _attr("diagnostics.spectrum", "compact")(spec, min(3.5 * mesh_hz, fs / 2),
                                                    points=max_points)
    harm = _attr("diagnostics.sidebands", "mesh_harmonics")(spec, mesh_hz, pinion_hz)
    centers = {hh["harmonic"]: hh["hz"] for hh in harm if hh["is_peak"]}
    sbs = _attr("diagnostics.sidebands", "find_sidebands")(
        spec, mesh_hz, {"pinion": pinion_hz, "wheel": wheel_hz}, centers)
    summary = {k: _clean(float(stats[k])) for k in ("rms", "kurtosis", "peak_to_peak",
                                                    "crest_factor")
               if k in stats}
    return summary, {"freq_hz": _clean(list(comp["hz"])),
                     "amplitude": _clean(list(comp["amplitude"])),
                     "df_hz": float(spec.df), "harmonics": _clean(harm),
                     "sidebands": _clean(sbs)}


def bifurcation(*, geometry: Mapping[str, Any] | None, over: str, start: float, stop: float,
                points: int, torque_nm: float, rpm: float | None, wear_mm: float,
                periods: int, progress: ProgressFn | None = None) -> dict[str, Any]:
    """A bifurcation sweep (seed Fig. 6) over pinion shaft frequency or wear depth:
    per value the Poincaré samples of the mesh deflection and the motion class
    (``simulator.sweeps.bifurcation``, the paper's model with the gearbox's geometry)."""
    import numpy as np

    sweep = _attr("simulator.sweeps", "bifurcation")
    gb = gearbox_for(geometry)
    cb = None if progress is None else (lambda done, total: progress(0.99 * done / total))
    res = sweep(gb, over=over, values=np.linspace(start, stop, points), torque_nm=torque_nm,
                rpm=rpm, wear_mm=wear_mm, periods=periods, progress=cb,
                workers=min(2, points))
    d = _clean(res.to_dict())
    d.update({"torque_nm": float(torque_nm), "rpm": rpm, "wear_mm": float(wear_mm),
              "periods": int(periods)})
    return d


def calibrate(recording: Any, *, rpm: float | None, torque_nm: float | None,
              gearbox: Any | None = None, progress: ProgressFn | None = None) -> dict[str, Any]:
    """The ``calibrate --json`` object (closed loop, issue 6).

    Raises :class:`CalibrationUnavailable` when ``diagnostics.calibrate.calibrate`` does not
    exist in this build.
    """
    try:
        fn = _attr("diagnostics.calibration", "calibrate_recording")
    except AnalysisUnavailable as exc:
        raise CalibrationUnavailable(f"calibration not available yet: {exc}") from exc
    kwargs = {"rpm": rpm, "torque_nm": torque_nm, "gearbox": gearbox, "progress": progress}
    return dict(fn(recording, **_accepted(fn, kwargs)))


def warm_up() -> bool:
    """Run the analysis once on a synthetic mesh tone so compiled kernels are loaded before
    the first real request (each worker process pays this once). False when unavailable."""
    import numpy as np

    gb = gearbox_for(None)
    fs, rpm = gb.measurement.sampling_rate_hz, gb.operation.test_bench_speed_rpm
    t = np.arange(int(fs)) / fs  # 1 s: more than 20 revolutions of the wheel
    mesh = rpm / 60.0 * gb.gear_pair.teeth_pinion
    x = np.sin(2 * np.pi * mesh * t) + 0.3 * np.sin(2 * np.pi * (mesh + rpm / 60.0) * t)
    x += 0.05 * np.random.default_rng(0).standard_normal(t.size)
    csv = "time_s,accel_m_s2\n" + "\n".join(f"{a:.8f},{b:.6f}" for a, b in zip(t, x, strict=True))
    try:
        rec = read_recording(csv.encode(), filename="warm-up.csv")
        diagnose(rec, rpm=rpm, torque_nm=gb.operation.test_bench_torque_nm, gearbox=gb)
    except (AnalysisUnavailable, ValueError):
        return False
    return True


def model_version(gearbox: Any | None = None) -> str:
    """Version stored with a diagnosis when the analysis does not give one: the model hash of
    the gearbox (parameters and calibrated effects)."""
    return (gearbox if gearbox is not None else gearbox_for(None)).model_hash()


def _clean(obj: Any) -> Any:
    """JSON-ready copy (numpy scalars to floats, NaN to None)."""
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_clean(v) for v in obj]
    if hasattr(obj, "item"):
        obj = obj.item()
    if isinstance(obj, float) and obj != obj:
        return None
    return obj


def _accepted(fn: Callable[..., Any], kwargs: dict[str, Any]) -> dict[str, Any]:
    """The keyword arguments ``fn`` accepts (so optional extras degrade gracefully)."""
    try:
        params = inspect.signature(fn).parameters
    except (TypeError, ValueError):
        return kwargs
    if any(p.kind is inspect.Parameter.VAR_KEYWORD for p in params.values()):
        return kwargs
    return {k: v for k, v in kwargs.items() if k in params and v is not None}
