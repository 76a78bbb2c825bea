"""The ONE adapter between the service and the analysis layers (``diagnostics``, ``simulator``).

Every call the service makes into signal processing or physics goes through this module (with
the reference library's store, :mod:`app.services.library_store`, and an asset's model,
:mod:`app.core.asset_model`), so the routes, the batch runner and the job workers never
depend on those packages' internals. The service does no signal processing of its own.
"""

from __future__ import annotations

import functools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np

from app.core.asset_model import gearbox_for
from app.core.config import get_settings
from app.services.job_kinds import ProgressFn
from app.services.library_store import MatcherHook, diagnosis_matcher, library_state
from diagnostics import envelope, phase, sidebands, tsa
from diagnostics import spectrum as dspec
from diagnostics.calibration import calibrate_recording
from diagnostics.diagnose import diagnose as diagnose_recording
from diagnostics.features import FeatureSet, compute_features
from diagnostics.indicators import global_stats
from diagnostics.io import Recording
from diagnostics.io import read_recording as read_file
from diagnostics.jsonsafe import json_safe
from diagnostics.matching import Baseline, ConditionThresholds
from diagnostics.observability import interval_width_map
from diagnostics.prognosis import prognose
from diagnostics.refine import LocalSignatureCache, Refiner
from diagnostics.tacho import recording_track
from diagnostics.train import channels_of, tach_ratio
from diagnostics.tsa import AngleTrack
from diagnostics.twin import fit_twin
from simulator import dynamics as sim_dynamics
from simulator import effects as sim_effects
from simulator.backlash import dead_zone_array
from simulator.params import Gearbox, gearbox_toml
from simulator.stiffness import StiffnessCurve, mesh_stiffness
from simulator.sweeps import bifurcation as sweep_bifurcation
from simulator.wear import half_clearance_m


def read_recording(data: bytes, *, filename: str, fs_hz: float | None = None,
                   channel: str | None = None, units: str = "m/s2",
                   max_bytes: int | None = None, max_columns: int | None = None
                   ) -> Recording:
    """Parse an uploaded file with the diagnostics reader.

    Returns the reader's ``Recording(signal, fs_hz, channel, meta, warnings)``; a bad file
    raises its :class:`simulator.errors.InputError` (one-line reason, mapped to 422).
    ``max_columns`` defaults to the ``GEARWATCH_MAX_COLUMNS`` setting.
    """
    if max_columns is None:
        max_columns = get_settings().MAX_COLUMNS
    return read_file(data, filename=filename, fs_hz=fs_hz, channel=channel, units=units,
                     max_bytes=max_bytes, max_columns=max_columns)


def diagnose(recording: Recording, *, rpm: float | None, torque_nm: float | None,
             gearbox: Gearbox | None = None,
             baseline: Mapping[str, Any] | None = None,
             refine: bool | Literal["cached"] = False,
             tach: AngleTrack | None = None) -> dict[str, Any]:
    """The ``diagnose --json`` object of a parsed recording (keys of interfaces.md).

    ``baseline`` — the asset's healthy recording, ``{"recording_id", "features", "rpm",
    "torque_nm"}`` (its stored diagnosis): wear is then matched on features relative to it
    (``diagnostics.matching.Baseline``) and the result says so under ``baseline``.
    ``refine`` — also simulate signatures at the recording's operating point
    (``diagnostics.refine``, seconds: the ``refine`` job, not an upload) and report that
    estimate (``estimate: "local"``), with the observability advice of an ``unknown`` one;
    ``"cached"`` — refine only where signatures at the point are already cached (by any
    process of this data directory: :func:`local_signature_cache`), a millisecond match
    an upload can afford; elsewhere the grid estimate stands (``estimate: "grid"``).
    ``tach`` — the pinion angle from a tachometer channel (:func:`tach_track`): the speed and
    the order tracking then come from it (``speed_source: "tachometer"``)."""
    matcher = library_matcher(gearbox)
    used = None
    if matcher is not None and baseline is not None and baseline.get("rpm"):
        b = Baseline.from_features(baseline.get("features") or {},
                                   {"rpm": baseline["rpm"], "torque_nm": baseline.get("torque_nm")})
        matcher, used = matcher.with_baseline(b), int(baseline["recording_id"])
    teeth = (None, None) if gearbox is None else (gearbox.gear_pair.teeth_pinion,
                                                   gearbox.gear_pair.teeth_wheel)
    refiner, obs_map = None, None
    if refine and used is None:  # relative-to-baseline matching has no local counterpart
        gb = gearbox if gearbox is not None else gearbox_for(None)
        grid_lib = matcher.matcher.library if matcher is not None else None
        refiner = Refiner.for_library(gb, grid_lib, cache=local_signature_cache(),
                                      simulate=refine != "cached")
        if grid_lib is not None:  # computed once per process and library (cached)
            try:
                obs_map = interval_width_map(grid_lib)
            except ValueError:  # a library too small to predict interval widths: no advice
                obs_map = None
    out = dict(diagnose_recording(recording, rpm=rpm, torque_nm=torque_nm, gearbox=gearbox,
                                  teeth_pinion=teeth[0], teeth_wheel=teeth[1], matcher=matcher,
                                  refiner=refiner, observability_map=obs_map, tach=tach))
    if baseline is not None:
        out["baseline"] = {"recording_id": int(baseline["recording_id"]),
                           "used": used is not None}
    return out


_LOCAL_CACHES: dict[Path, LocalSignatureCache] = {}


def local_signature_cache() -> LocalSignatureCache:
    """The local-signature cache of the data directory (``DATA_DIR/local-signatures``): in
    this process and on disk, so that the signatures a ``refine`` job simulated serve the
    uploads of every API process at that operating point."""
    d = Path(get_settings().DATA_DIR) / "local-signatures"
    cache = _LOCAL_CACHES.get(d)
    if cache is None:
        cache = _LOCAL_CACHES.setdefault(d, LocalSignatureCache(directory=d))
    return cache


def library_matcher(gearbox: Gearbox | None) -> MatcherHook | None:
    """The wear matcher of the gearbox's reference library, or None when the library is not
    built yet (the diagnosis then says condition ``unknown``)."""
    return diagnosis_matcher(settings=get_settings(), gearbox=gearbox_for(None)
                             if gearbox is None else gearbox)


def observability(gearbox: Gearbox, wear_mm: float = 0.2) -> dict[str, Any] | None:
    """The observability map of the gearbox's grid library (``diagnostics.observability``):
    predicted interval width per operating point at ``wear_mm``, the narrowest point and the
    advice; None when the library is not built yet."""
    hook = library_matcher(gearbox)
    if hook is None:
        return None
    return json_safe(interval_width_map(hook.matcher.library, wear_mm).to_dict())


def diagnosis_model(gearbox: Gearbox) -> tuple[Gearbox, dict[str, Any] | None, list[str]]:
    """The model a diagnosis of this gearbox uses: ``(gearbox, model_info, warnings)``.

    An uncalibrated gearbox is used as it is (``model_info`` None). A calibrated one (with
    ``effects``) is used once its reference library is complete; while it is absent or still
    building, the uncalibrated gearbox (and its library) is used and a warning says so.
    """
    if not gearbox.effects:
        return gearbox, None, []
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


def _features(signal: np.ndarray, fs_hz: float, *, rpm: float,
              gearbox: Gearbox | None) -> FeatureSet:
    gb = gearbox if gearbox is not None else gearbox_for(None)
    return compute_features(signal, fs_hz, pinion_hz=rpm / 60.0,
                            teeth_pinion=gb.gear_pair.teeth_pinion,
                            teeth_wheel=gb.gear_pair.teeth_wheel)


def spectrum(recording: Recording, *, rpm: float | None, gearbox: Gearbox | None = None,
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
                "harmonics": json_safe(fs.harmonics), "sidebands": json_safe(fs.sidebands)}
    amp = dspec.amplitude_spectrum(recording.signal, recording.fs_hz)
    comp = dspec.compact(amp, recording.fs_hz / 2, points=max_points)
    return {"freq_hz": comp["hz"], "amplitude": comp["amplitude"], "df_hz": amp.df,
            "zoom": [], "mesh_hz": None}


ENVELOPE_ORDERS = 12  # the envelope spectrum is shown up to 12 pinion orders


@dataclass(frozen=True)
class RecordingPlots:
    """The dashboard's views of one recording, computed by ``diagnostics``.

    Attributes
    ----------
    signal : ndarray, shape (n,)   acceleration, m/s^2
    fs_hz : float   sampling rate, Hz
    pinion_hz, wheel_hz : float   shaft frequencies of the tacho-less angle track, Hz
    spectrogram : diagnostics.spectrum.Spectrogram   amplitude spectra of frames
    envelope_band_hz : (float, float)   band demodulated for the envelope, Hz
    envelope : diagnostics.spectrum.Spectrum   envelope spectrum up to 12 pinion orders
    tsa_pinion, tsa_wheel : diagnostics.tsa.TSA   time-synchronous averages per shaft
    velocity : ndarray, shape (n,)   band-limited velocity of the phase plane, m/s
    poincare_velocity, poincare_accel : ndarray, shape (k,)   once-per-mesh samples
    """

    signal: np.ndarray
    fs_hz: float
    pinion_hz: float
    wheel_hz: float
    spectrogram: dspec.Spectrogram
    envelope_band_hz: tuple[float, float]
    envelope: dspec.Spectrum
    tsa_pinion: tsa.TSA
    tsa_wheel: tsa.TSA
    velocity: np.ndarray
    poincare_velocity: np.ndarray
    poincare_accel: np.ndarray


def recording_plots(recording: Recording, *, mesh_hz: float, gearbox: Gearbox,
                    fmax_hz: float | None = None, frames: int = 48,
                    max_samples: int | None = None) -> RecordingPlots:
    """Spectrogram (``frames`` frames up to ``fmax_hz``, default 3.4x mesh), envelope
    spectrum, tacho-less angle track with the time-synchronous averages of pinion and wheel,
    and the phase plane with its once-per-mesh Poincaré samples of a recording whose mesh
    frequency ``mesh_hz`` is known (its diagnosis), over its first ``max_samples`` samples
    (all by default)."""
    x, fs = np.asarray(recording.signal, dtype=float)[:max_samples], float(recording.fs_hz)
    z1, z2 = gearbox.gear_pair.teeth_pinion, gearbox.gear_pair.teeth_wheel
    sg = dspec.spectrogram(x, fs, frames=frames, f_max_hz=fmax_hz or 3.4 * mesh_hz)
    band = envelope.default_band(fs, mesh_hz)
    env = envelope.envelope_spectrum(x, fs, band)
    keep = env.hz <= min(env.hz[-1], ENVELOPE_ORDERS * mesh_hz / z1)
    track = tsa.track_angle(x, fs, mesh_hz, z1)
    pv, pa, vel = phase.poincare(x, fs, track, z1)
    return RecordingPlots(
        signal=x, fs_hz=fs, pinion_hz=float(track.pinion_hz),
        wheel_hz=float(track.pinion_hz) * z1 / z2, spectrogram=sg,
        envelope_band_hz=(float(band[0]), float(band[1])),
        envelope=dspec.Spectrum(hz=env.hz[keep], amplitude=env.amplitude[keep], df=env.df),
        tsa_pinion=tsa.tsa(x, fs, track), tsa_wheel=tsa.tsa(x, fs, track, ratio=z1 / z2),
        velocity=vel, poincare_velocity=pv, poincare_accel=pa)


@dataclass(frozen=True)
class SimulatedRecording:
    """A simulated pinion-housing recording with its gearbox's calibrated effects.

    Attributes
    ----------
    t_s : ndarray, shape (n,)   sample times from the end of the start-up transient, s
    accel_m_s2 : ndarray, shape (n,)   pinion-housing acceleration, m/s^2
    fs_hz, pinion_hz, wheel_hz, mesh_hz : float   sampling rate and shaft/mesh frequencies, Hz
    motion : str   motion class of the mesh deflection (``simulator.motion.classify``)
    motion_evidence : dict   the classifier's numbers
    transient_periods : int   mesh periods discarded as the start-up transient
    effects : tuple of str   the effects simulated (names of ``simulator.effects``)
    """

    t_s: np.ndarray
    accel_m_s2: np.ndarray
    fs_hz: float
    pinion_hz: float
    wheel_hz: float
    mesh_hz: float
    motion: str
    motion_evidence: dict[str, Any]
    transient_periods: int
    effects: tuple[str, ...]


# effects applied to the bearing acceleration after the run, not inside the kernel
_SENSOR_EFFECTS = frozenset({"speed_fluctuation", "transfer_path_resonance"})


def simulate(gb: Gearbox, *, rpm: float, torque_nm: float, wear_mm: float = 0.0,
             seconds: float = 1.0, fs_hz: float | None = None, method: str = "rk4",
             progress: ProgressFn | None = None) -> SimulatedRecording:
    """Simulate the gearbox *with its calibrated effects* (``gb.effects``) at an operating point.

    The kernel-side effects enter the model (``simulator.effects.build_model``), the equations
    of motion (Eq. 1-3) are integrated by ``simulator.dynamics.run`` and the sensor-side
    effects are applied to its acceleration (``simulator.effects.sensor_chain``): the same
    signal as ``simulator.effects.simulate``, with the motion class. A gearbox without effects
    gives exactly ``simulator.dynamics.simulate``.

    Parameters
    ----------
    gb : simulator.params.Gearbox
    rpm, torque_nm, wear_mm : float   pinion speed (r/min), pinion torque (N m), uniform wear (mm)
    seconds : float   recorded duration after the start-up transient, s
    fs_hz : float, optional   sampling rate, Hz (default the gearbox's measurement rate)
    method : {"rk4", "dp45"}   integrator
    progress : callable, optional   ``progress(fraction)`` after the model and after the run
    """
    fs = float(gb.measurement.sampling_rate_hz if fs_hz is None else fs_hz)
    m, eff = sim_effects.build_model(gb, rpm=rpm, torque_nm=torque_nm, wear_mm=wear_mm,
                                     seconds=seconds)
    if progress is not None:
        progress(0.1)
    sensor = bool(_SENSOR_EFFECTS & set(eff))
    margin = sim_effects.RAW_MARGIN_S if sensor else 0.0  # the warp reads past the end
    r = sim_dynamics.run(m, seconds=seconds + margin, fs_hz=fs, method=method)
    a = (sim_effects.sensor_chain(r.accel_m_s2, fs, m.pinion_hz, eff, seconds) if sensor
         else r.accel_m_s2)
    if progress is not None:
        progress(0.8)
    return SimulatedRecording(t_s=np.arange(a.size) / fs, accel_m_s2=a, fs_hz=fs,
                              pinion_hz=float(m.pinion_hz), wheel_hz=float(m.wheel_hz),
                              mesh_hz=float(m.mesh_hz), motion=str(r.motion),
                              motion_evidence=dict(r.motion_evidence),
                              transient_periods=int(r.transient_periods),
                              effects=tuple(sorted(eff)))


def simulate_summary(*, geometry: Mapping[str, Any] | None, rpm: float, torque_nm: float,
                     wear_mm: float, seconds: float, fs_hz: float | None,
                     progress: ProgressFn | None = None) -> dict[str, Any]:
    """Simulate a recording of the asset's model (geometry and calibrated effects, see
    :func:`simulate`) and summarise it (the ``simulate --json`` keys: rms, kurtosis,
    peak_to_peak, mesh_hz, motion), features computed by the diagnostics package."""
    gb = gearbox_for(geometry)
    res = simulate(gb, rpm=rpm, torque_nm=torque_nm, wear_mm=wear_mm, seconds=seconds,
                   fs_hz=fs_hz, progress=progress)
    f = _features(res.accel_m_s2, res.fs_hz, rpm=rpm, gearbox=gb)
    if progress is not None:
        progress(0.95)
    return {"rms": float(f.rms), "kurtosis": float(f.kurtosis),
            "peak_to_peak": float(f.peak_to_peak), "mesh_hz": res.mesh_hz,
            "motion": res.motion, "n_samples": int(len(res.accel_m_s2)),
            "effects": list(res.effects), "features": f.features_block()}


def _downsample(a: np.ndarray, n_max: int) -> list[float]:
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
    gb = gearbox_for(geometry)
    fs = float(fs_hz or gb.measurement.sampling_rate_hz)
    if progress is not None:
        progress(0.05)
    m, _eff = sim_effects.build_model(gb, rpm=rpm, torque_nm=torque_nm, wear_mm=wear_mm,
                                      seconds=seconds)
    res = sim_dynamics.run(m, seconds=seconds, fs_hz=fs)
    if progress is not None:
        progress(0.8)
    summary, spec = _spectrum_summary(res.accel_m_s2, fs, pinion_hz=float(res.pinion_hz),
                                      wheel_hz=float(res.wheel_hz), mesh_hz=float(res.mesh_hz),
                                      max_points=max_points)
    return {
        "rpm": float(rpm), "torque_nm": float(torque_nm), "wear_mm": float(wear_mm),
        "seconds": float(seconds), "fs_hz": fs, "mesh_hz": float(res.mesh_hz),
        "motion": str(res.motion), "motion_evidence": json_safe(res.motion_evidence),
        "transient_periods": int(res.transient_periods),
        "phase": {"x": _downsample(res.mesh_deflection_m, max_points),
                  "v": _downsample(res.mesh_velocity_m_s, max_points),
                  "n_samples": int(len(res.mesh_deflection_m))},
        "poincare": {"x": _downsample(res.poincare, max_points),
                     "v": _downsample(res.poincare_velocity, max_points)},
        "summary": summary, "spectrum": spec,
        "effects": sorted(gb.effects),
    }


def _spectrum_summary(x: np.ndarray, fs: float, *, pinion_hz: float, wheel_hz: float,
                      mesh_hz: float, max_points: int) -> tuple[dict[str, Any], dict[str, Any]]:
    """Global statistics and the spectrum summary (compact spectrum up to 3.5x mesh, mesh
    harmonics, shaft sidebands) of a short simulated record, by the diagnostics package (no
    TSA: a response may be shorter than the TSA's 20 wheel revolutions)."""
    stats = global_stats(x)
    spec = dspec.amplitude_spectrum(x, fs)
    comp = dspec.compact(spec, min(3.5 * mesh_hz, fs / 2), points=max_points)
    harm = sidebands.mesh_harmonics(spec, mesh_hz, pinion_hz)
    centers = {hh["harmonic"]: hh["hz"] for hh in harm if hh["is_peak"]}
    sbs = sidebands.find_sidebands(spec, mesh_hz, {"pinion": pinion_hz, "wheel": wheel_hz},
                                   centers)
    summary = {k: json_safe(float(stats[k]))
               for k in ("rms", "kurtosis", "peak_to_peak", "crest_factor") if k in stats}
    return summary, {"freq_hz": json_safe(list(comp["hz"])),
                     "amplitude": json_safe(list(comp["amplitude"])),
                     "df_hz": float(spec.df), "harmonics": json_safe(harm),
                     "sidebands": json_safe(sbs)}


def bifurcation(*, geometry: Mapping[str, Any] | None, over: str, start: float, stop: float,
                points: int, torque_nm: float, rpm: float | None, wear_mm: float,
                periods: int, progress: ProgressFn | None = None) -> dict[str, Any]:
    """A bifurcation sweep (seed Fig. 6) over pinion shaft frequency or wear depth:
    per value the Poincaré samples of the mesh deflection and the motion class
    (``simulator.sweeps.bifurcation``, the paper's model with the gearbox's geometry)."""
    gb = gearbox_for(geometry)
    cb = None if progress is None else (lambda done, total: progress(0.99 * done / total))
    res = sweep_bifurcation(gb, over=over, values=np.linspace(start, stop, points),
                            torque_nm=torque_nm, rpm=rpm, wear_mm=wear_mm, periods=periods,
                            progress=cb, workers=min(2, points))
    d = json_safe(res.to_dict())
    d.update({"torque_nm": float(torque_nm), "rpm": rpm, "wear_mm": float(wear_mm),
              "periods": int(periods)})
    return d


def calibrate(recording: Recording, *, rpm: float | None, torque_nm: float | None,
              gearbox: Gearbox | None = None, progress: ProgressFn | None = None,
              baseline: Recording | None = None,
              baseline_rpm: float | None = None) -> dict[str, Any]:
    """The ``calibrate --json`` object of the closed-loop calibration
    (``diagnostics.calibration.calibrate_recording``). ``baseline``: the healthy recording
    of the twin ``gearbox`` (its input speed ``baseline_rpm``): effects are then judged on the
    change from it, resampled to the recording's speed."""
    return dict(calibrate_recording(recording, rpm=rpm, torque_nm=torque_nm, gearbox=gearbox,
                                    progress=progress, baseline=baseline,
                                    baseline_rpm=baseline_rpm))


def gearbox_file(gb: Gearbox, header: str = "") -> str:
    """The gearbox file (TOML text) of ``gb`` (``simulator.params.gearbox_toml``)."""
    return gearbox_toml(gb, header=header)


def speed_channels(gearbox: Gearbox, channel: str | None, tach_channel: str | None,
                   tach_ppr: int | None) -> tuple[str | None, str | None, int | None]:
    """(accelerometer channel, tachometer channel, pulses/rev) of a recording of ``gearbox``:
    the ones given, else the gearbox file's; ``ValueError`` for a tachometer channel without
    pulses per revolution (``diagnostics.train.channels_of``)."""
    return channels_of(gearbox, channel, tach_channel, tach_ppr)


def baseline_twin(data: bytes, *, filename: str, gearbox: Gearbox, fs_hz: float | None,
                  channel: str | None, units: str, rpm: float | None, torque_nm: float | None,
                  tach_channel: str | None = None, tach_ppr: int | None = None,
                  max_bytes: int | None = None,
                  progress: ProgressFn | None = None) -> dict[str, Any]:
    """The twin of ``gearbox`` fitted on a healthy recording (``gearwatch baseline``,
    ``diagnostics.twin.fit_twin``): its nominal parameters (damping, TE amplitude, stiffness
    scale, stage and sensor gains, transfer path, noise floor; the torque when not given).

    Speed: ``rpm``, else the tachometer (``tach_channel``/``tach_ppr``, else the gearbox
    file's ``[tachometer]``) when the file has that channel, else the recording's sidecar.
    Returns the ``baseline --json`` keys (``error_before``, ``error_after``, ``parameters``,
    ``operating_point``, ``simulations``) and ``gearbox_toml``, the twin's gearbox file; a
    recording the fit refuses raises ``ValueError`` / ``InputError``."""
    ch, tc, ppr = speed_channels(gearbox, channel, tach_channel, tach_ppr)
    if rpm is not None and tach_channel is None:
        tc = ppr = None  # a declared speed wins over the file's tachometer
    rec = read_recording(data, filename=filename, fs_hz=fs_hz, channel=ch, units=units,
                         max_bytes=max_bytes)
    track = None if tc is None else recording_track(
        data, channel=tc, pulses_per_rev=int(ppr), fs_hz=rec.fs_hz, ratio=tach_ratio(gearbox),
        filename=filename)
    if track is None and rpm is None:
        rpm = rec.meta.get("rpm")
    if track is None and rpm is None:
        raise ValueError("the twin needs the shaft speed: give `rpm`, or a tachometer channel "
                         "(`tach_channel`, `tach_ppr`, or the gearbox file's [tachometer])")
    cb = None if progress is None else (lambda f, _msg: progress(f))
    res = fit_twin(np.asarray(rec.signal, dtype=float), float(rec.fs_hz), gb=gearbox, rpm=rpm,
                   torque_nm=torque_nm, track=track, progress=cb,
                   source=f"{filename} channel {rec.channel}")
    header = (f"Twin of {gearbox.name}: nominal parameters fitted to {filename} (channel "
              f"{rec.channel}) by the service;\nerror {res['error_before']:.2f} -> "
              f"{res['error_after']:.2f} dB")
    out = {k: res[k] for k in ("error_before", "error_after", "parameters", "operating_point",
                               "simulations")}
    out["speed_from"] = "tachometer" if track is not None else "rpm"
    return json_safe(out) | {"gearbox_toml": gearbox_toml(res["gearbox"], header=header)}


def stiffness_curves(wear_mm: Sequence[float], *, points: int = 256,
                     gearbox: Gearbox | None = None) -> list[StiffnessCurve]:
    """The mesh stiffness over one mesh period (Eq. 11-14, wear Eq. 20-21) per wear depth, mm,
    of the gearbox (default the reference pair)."""
    if gearbox is None:  # the model page's curves: the same for every visitor
        return [_reference_stiffness(float(w), points) for w in wear_mm]
    return [mesh_stiffness(gearbox, wear_mm=w, points=points) for w in wear_mm]


@functools.lru_cache(maxsize=64)
def _reference_stiffness(wear_mm: float, points: int) -> StiffnessCurve:
    """One stiffness curve of the reference pair, computed once per process (read only)."""
    return mesh_stiffness(gearbox_for(None), wear_mm=wear_mm, points=points)


def half_clearances_m(wear_mm: Sequence[float], *, gearbox: Gearbox | None = None
                      ) -> list[float]:
    """The normal half clearance b + h (Eq. 22-24), m, per wear depth, mm."""
    gb = gearbox if gearbox is not None else gearbox_for(None)
    return [float(half_clearance_m(gb, w)) for w in wear_mm]


def backlash_function(x_m: np.ndarray, half_clearance: float) -> np.ndarray:
    """The backlash (dead-zone) function f(x) of Eq. 16-18 at displacements ``x_m``, m."""
    return dead_zone_array(np.asarray(x_m, dtype=float), half_clearance)


def prognosis(history: list[Mapping[str, Any]], *, gearbox: Gearbox,
              thresholds_mm: tuple[float, float, float], wheel_diameter_mm: float
              ) -> dict[str, Any]:
    """The asset's wear prognosis (``diagnostics.prognosis.prognose``, the object of
    ``GET /api/v1/assets/{id}/prognosis``) from its ``history`` (``recorded_at``,
    ``odometer_km``, ``torque_nm``, ``wear_mm``, ``wear_interval_mm``, ``condition`` per
    recording); ``thresholds_mm`` the condition thresholds (healthy, early_wear, worn below).
    A history that does not support one raises its ``PrognosisRefused`` (a ValueError)."""
    th = ConditionThresholds(*thresholds_mm)
    return json_safe(prognose(history, gearbox, thresholds=th,
                              wheel_diameter_m=wheel_diameter_mm * 1e-3))


def warm_up() -> bool:
    """Run the analysis once on a synthetic mesh tone so compiled kernels are loaded before
    the first real request (each worker process pays this once). False when the analysis
    refuses the tone (a broken build)."""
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
    except ValueError:
        return False
    return True


def gearbox_layout(gearbox: Gearbox) -> dict[str, Any]:
    """The gear train of ``gearbox`` as the gearbox page shows it: ``input_shaft``, ``stages``
    (shafts, teeth, speed ratio of each shaft to the input), ``bearings`` (geometry and the
    defect orders per revolution of their shaft, ``simulator.gearbox_file.Bearing``), ``sensor``
    (``direction_deg`` from the line of action, the model's ``measurement``) and ``tachometer``
    (None when there is none)."""
    train = gearbox.train()
    ratio = train.ratios
    return {
        "input_shaft": train.input_shaft,
        "shaft_ratios": {k: float(v) for k, v in ratio.items()},
        "stages": [{"name": st.name, "pinion_shaft": st.pinion_shaft,
                    "wheel_shaft": st.wheel_shaft, "teeth_pinion": st.teeth_pinion,
                    "teeth_wheel": st.teeth_wheel,
                    "mesh_order": float(ratio[st.pinion_shaft] * st.teeth_pinion)}
                   for st in train.stages],
        "bearings": [{"name": b.name, "shaft": b.shaft, "rolling_elements": b.rolling_elements,
                      "element_diameter_mm": b.element_diameter_mm,
                      "pitch_diameter_mm": b.pitch_diameter_mm,
                      "contact_angle_deg": b.contact_angle_deg,
                      "orders": {k: float(v) for k, v in b.defect_orders().items()}}
                     for b in train.bearings],
        "sensor": {"location": train.sensor.location, "shaft": train.sensor.shaft,
                   "direction_deg": float(gearbox.measurement.sensor_direction_deg),
                   "channel": train.sensor.channel},
        "tachometer": None if train.tachometer is None else {
            "shaft": train.tachometer.shaft, "pulses_per_rev": train.tachometer.pulses_per_rev,
            "channel": train.tachometer.channel},
    }


def tach_track(data: bytes, *, filename: str, channel: str, pulses_per_rev: int,
               fs_hz: float, gearbox: Gearbox) -> AngleTrack:
    """The pinion angle of stage 0 from the tachometer pulses in column ``channel`` of a
    recording file (``diagnostics.tacho.recording_track``, on the shaft of the gearbox's
    ``[tachometer]``, else its input shaft); ``ValueError`` in words for a bad channel."""
    return recording_track(data, channel=channel, pulses_per_rev=int(pulses_per_rev),
                           ratio=tach_ratio(gearbox), fs_hz=fs_hz, filename=filename)


def model_version(gearbox: Gearbox | None = None) -> str:
    """Version stored with a diagnosis when the analysis does not give one: the model hash of
    the gearbox (parameters and calibrated effects)."""
    return (gearbox if gearbox is not None else gearbox_for(None)).model_hash()
