"""One entry point from a raw acceleration signal and a speed to the gear condition features.

:func:`compute_features` is used on measured recordings (CLI, API, batch) and on simulated
signals (the reference library) alike, so both go through the same refusals and numbers.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
import scipy.fft as sfft

from diagnostics import envelope as env
from diagnostics import indicators as ind
from diagnostics import phase as ph
from diagnostics import tsa as ts
from diagnostics.jsonsafe import json_safe
from diagnostics.sidebands import find_sidebands, mesh_harmonics, sideband_index
from diagnostics.spectrum import Spectrum, amplitude_spectrum, compact, peak_near, zoom
from diagnostics.train import TrainLines, stage_report
from diagnostics.validate import check_operating_point, check_signal, speed_warning

FEATURE_KEYS = ("rms", "kurtosis", "peak_to_peak", "crest_factor", "sideband_index",
                "sideband_level_factor", "fm0", "fm4", "na4", "m6a", "m8a", "er", "nb4",
                "velocity_rms_mm_s")
ENVELOPE_ORDERS = 35.0  # the envelope spectrum is shown up to 35 pinion orders
ZOOM_HALF_WIDTH_ORDERS = 4.5  # zoom spectra span mesh -+ 4.5 pinion orders (seed paper Fig. 14)


@dataclass
class FeatureSet:
    """Every feature of one signal; ``to_dict()`` is JSON-ready (NaN -> None)."""

    rms: float
    kurtosis: float
    peak_to_peak: float
    crest_factor: float
    velocity_rms_mm_s: float | None
    iso_zone: str | None
    sideband_index: float
    sideband_level_factor: float
    fm0: float
    fm4: float
    na4: float
    m6a: float
    m8a: float
    er: float
    nb4: float
    declared_pinion_hz: float
    refined_pinion_hz: float
    mesh_hz: float
    wheel_hz: float | None
    fs_hz: float
    n_samples: int
    speed_tracked: bool
    motion: str
    motion_period: int | None
    harmonics: list[dict] = field(default_factory=list)
    sidebands: list[dict] = field(default_factory=list)
    tsa: dict[str, dict] = field(default_factory=dict)
    envelope: dict[str, Any] = field(default_factory=dict)
    poincare: dict[str, list[float]] = field(default_factory=dict)
    spectrum: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)
    stages: list[dict] = field(default_factory=list)  # every stage of a multi-stage gearbox

    def features_block(self) -> dict[str, Any]:
        """The ``features`` object of ``diagnose --json`` (docs/interfaces.md)."""
        d = {k: json_safe(getattr(self, k)) for k in FEATURE_KEYS}
        d["iso_zone"] = self.iso_zone
        d["sidebands"] = [{k: json_safe(s[k]) for k in ("harmonic", "order", "shaft", "hz",
                                                         "amplitude")} for s in self.sidebands]
        return d

    def to_dict(self) -> dict[str, Any]:
        return json_safe(asdict(self))


def _phase_plane(v: np.ndarray, a: np.ndarray, fs_hz: float, mesh_hz: float,
                 periods: int = 20, points: int = 1000) -> dict[str, list[float]]:
    """(velocity, acceleration) over the first ``periods`` mesh periods, at most ``points``."""
    m = min(a.size, int(np.ceil(periods * fs_hz / mesh_hz)) + 1)
    step = max(1, int(np.ceil(m / points)))
    return {"velocity_m_s": v[:m:step].tolist(), "accel_m_s2": a[:m:step].tolist()}


def _check_args(signal: Any, fs_hz: Any, pinion_hz: Any, teeth_pinion: Any,
                teeth_wheel: Any) -> np.ndarray:
    x = np.asarray(signal, dtype=np.float64)
    if x.ndim != 1:
        raise ValueError(f"`signal` must be one-dimensional, got shape {x.shape}")
    for name, v in (("fs_hz", fs_hz), ("pinion_hz", pinion_hz)):
        if not (isinstance(v, int | float | np.floating) and math.isfinite(v) and v > 0):
            raise ValueError(f"`{name}` must be a positive finite number, got {v!r}")
    for name, z in (("teeth_pinion", teeth_pinion), ("teeth_wheel", teeth_wheel)):
        if z is None and name == "teeth_wheel":
            continue
        if not (isinstance(z, int | np.integer) and not isinstance(z, bool) and z >= 3):
            raise ValueError(f"`{name}` must be a whole number of teeth >= 3, got {z!r}")
    return x


def compute_features(signal: np.ndarray, fs_hz: float, *, pinion_hz: float, teeth_pinion: int,
                     teeth_wheel: int | None, baseline: dict | None = None,
                     refine_speed: bool = True,
                     envelope_band_hz: tuple[float, float] | None = None,
                     angle_track: ts.AngleTrack | None = None,
                     train: TrainLines | None = None) -> FeatureSet:
    """All condition features of one acceleration signal.

    Parameters
    ----------
    signal : array_like, shape (n,)
        Acceleration, m/s^2.
    fs_hz : float
        Sampling rate, Hz (1 to work in cycles/sample; velocity RMS is then None).
    pinion_hz : float
        Declared pinion shaft speed, Hz (rpm / 60); mesh = pinion_hz * teeth_pinion.
    teeth_pinion : int
    teeth_wheel : int or None
        None when unknown: only pinion-order sidebands and the pinion TSA are computed.
    baseline : dict, optional
        Healthy reference variances for NA4/NB4: ``{"residual_variance", "envelope_variance"}``
        (applied to the pinion TSA) or ``{"pinion": {...}, "wheel": {...}}``.
    refine_speed : bool
        Locate the mesh line and track the shaft angle from it (tacho-less); when False the
        declared speed is taken as exact and constant.
    envelope_band_hz : (float, float), optional
        Demodulation band of the envelope spectrum (around a chosen resonance), Hz; default
        :func:`diagnostics.envelope.default_band`.
    angle_track : AngleTrack, optional
        The pinion angle from a tachometer (:func:`diagnostics.tacho.tach_track`): used for
        the speed and the TSA instead of the tacho-less mesh-phase estimate.
    train : TrainLines, optional
        A multi-stage gearbox's lines (:func:`diagnostics.train.train_lines`): every stage's
        mesh harmonics and shaft sidebands (``stages``), the bearings' envelope lines.

    Raises
    ------
    diagnostics.validate.RecordingError
        Empty, non-finite, constant, clipped, too short, or sampled too low for 3x mesh.
    """
    x = _check_args(signal, fs_hz, pinion_hz, teeth_pinion, teeth_wheel)
    fs_hz, pinion_hz = float(fs_hz), float(pinion_hz)
    check_signal(x)
    check_operating_point(x.size, fs_hz, pinion_hz, teeth_pinion, teeth_wheel)
    warnings: list[str] = []
    spec = amplitude_spectrum(x, fs_hz)
    xf = sfft.rfft(x - x.mean())  # the unwindowed DFT, shared by five of the steps below
    track, pin = _track_speed(x, fs_hz, pinion_hz, teeth_pinion, teeth_wheel, spec, xf,
                              refine_speed, angle_track, warnings)
    mesh = pin * teeth_pinion
    wheel = mesh / teeth_wheel if teeth_wheel else None
    shafts = {"pinion": pin} | ({"wheel": wheel} if wheel else {})

    g = ind.global_stats(x)
    vel = ind.velocity_rms_mm_s(x, fs_hz, xf=xf)
    if vel is None:
        warnings.append("sampling rate does not cover 10-1000 Hz: no velocity RMS / ISO zone")
    harm = mesh_harmonics(spec, mesh, pin)
    centers = {hh["harmonic"]: hh["hz"] for hh in harm if hh["is_peak"]}
    sbs = find_sidebands(spec, mesh, shafts, centers)

    tsas = _tsa_block(x, fs_hz, track, teeth_pinion, teeth_wheel, baseline, warnings)
    top = tsas.get("pinion", {})
    nan = float("nan")

    band, es, env_f_max = _envelope_spectrum(x, fs_hz, mesh, pin, envelope_band_hz, xf)
    env_lines = _envelope_lines(es, shafts, pin, env_f_max, train)
    stages = stage_report(spec, train, pin) if train is not None and train.multi else []

    sec = ph.section(x, fs_hz, track, teeth_pinion, spec=spec, xf=xf)
    pv, pa, velsig = sec.v, sec.a, sec.velocity
    motion, period = ph.motion_class(pv, pa, sec.a_std, sec.v_std,
                                     periods=tuple(z for z in (teeth_pinion, teeth_wheel) if z),
                                     noise_var=sec.noise_var)
    return FeatureSet(
        rms=g["rms"], kurtosis=g["kurtosis"], peak_to_peak=g["peak_to_peak"],
        crest_factor=g["crest_factor"], velocity_rms_mm_s=vel, iso_zone=ind.iso_zone(vel),
        sideband_index=top.get("sideband_index", nan),
        sideband_level_factor=top.get("sideband_level_factor", nan),
        fm0=top.get("fm0", nan), fm4=top.get("fm4", nan), na4=top.get("na4", nan),
        m6a=top.get("m6a", nan), m8a=top.get("m8a", nan), er=top.get("er", nan),
        nb4=top.get("nb4", nan), declared_pinion_hz=pinion_hz, refined_pinion_hz=pin,
        mesh_hz=mesh, wheel_hz=wheel, fs_hz=fs_hz, n_samples=int(x.size),
        speed_tracked=track.tracked, motion=motion, motion_period=period, harmonics=harm,
        sidebands=sbs, tsa=tsas,
        envelope={"band_hz": list(band), "lines": env_lines,
                  "compact": compact(es, env_f_max, 600)},
        poincare={"velocity_m_s": pv[:1000].tolist(), "accel_m_s2": pa[:1000].tolist(),
                  "phase_plane": _phase_plane(velsig, x, fs_hz, mesh)},
        spectrum=_spectrum_views(spec, mesh, pin, fs_hz), warnings=warnings, stages=stages)


def _track_speed(x: np.ndarray, fs_hz: float, pinion_hz: float, teeth_pinion: int,
                 teeth_wheel: int | None, spec: Spectrum, xf: np.ndarray, refine_speed: bool,
                 angle_track: ts.AngleTrack | None,
                 warnings: list[str]) -> tuple[ts.AngleTrack, float]:
    """The pinion angle track and speed (Hz): tachometer, mesh-phase or declared constant."""
    if angle_track is not None:
        track = angle_track
        pin = track.pinion_hz
        w = speed_warning(pinion_hz, pin)
        if w:
            warnings.append(w.replace("mesh line", "tachometer"))
            check_operating_point(x.size, fs_hz, pin, teeth_pinion, teeth_wheel)
    elif refine_speed:
        mesh0 = ts.refine_mesh_hz(spec, pinion_hz * teeth_pinion)
        if abs(mesh0 / (pinion_hz * teeth_pinion) - 1) > 0.9 * ts.SEARCH_FRACTION:
            warnings.append(f"mesh line found at the edge of the +-{ts.SEARCH_FRACTION:.0%}"
                            " search window: the declared speed may be further off; check it")
        track = ts.track_angle(x, fs_hz, mesh0, teeth_pinion, xf=xf)
        if not track.tracked:
            warnings.append("mesh line too weak or unsteady for phase tracking: constant speed"
                            " from the spectrum assumed")
        pin = track.pinion_hz
        w = speed_warning(pinion_hz, pin)
        if w:
            warnings.append(w)
            check_operating_point(x.size, fs_hz, pin, teeth_pinion, teeth_wheel)
    else:
        track = ts._constant_speed(x.size, fs_hz, pinion_hz)
        pin = pinion_hz
    return track, pin


def _tsa_block(x: np.ndarray, fs_hz: float, track: ts.AngleTrack, teeth_pinion: int,
               teeth_wheel: int | None, baseline: dict | None,
               warnings: list[str]) -> dict[str, dict]:
    """The TSA metrics of the pinion (and the wheel when its teeth are known), by gear name."""
    tsas: dict[str, dict] = {}
    for name, ratio, z in (("pinion", 1.0, teeth_pinion),
                           ("wheel", teeth_pinion / teeth_wheel if teeth_wheel else None,
                            teeth_wheel)):
        if ratio is None or z is None:
            continue
        avg = ts.tsa(x, fs_hz, track, ratio)
        if avg.signal.size // 2 <= z + 1:
            warnings.append(f"{name} TSA too coarse for its mesh order {z}: skipped")
            continue
        sig = ts.gear_signals(avg, z)
        b = (baseline or {}).get(name) if baseline and name in baseline else (
            baseline if name == "pinion" else None)
        m = ind.tsa_metrics(avg.signal, avg.order_amplitude, z, sig, b)
        si, slf = sideband_index(avg.order_amplitude, z, float(avg.signal.std()))
        m |= {"sideband_index": si, "sideband_level_factor": slf,
              "revolutions": avg.revolutions, "samples_per_rev": avg.signal.size}
        tsas[name] = m
    return tsas


def _envelope_spectrum(x: np.ndarray, fs_hz: float, mesh: float, pin: float,
                       envelope_band_hz: tuple[float, float] | None,
                       xf: np.ndarray) -> tuple[tuple[float, float], Spectrum, float]:
    """The demodulation band (Hz), the envelope spectrum and its upper frequency (Hz)."""
    band = env.default_band(fs_hz, mesh) if envelope_band_hz is None else tuple(envelope_band_hz)
    env_f_max = min(fs_hz / 2, ENVELOPE_ORDERS * pin)  # what env_lines and the compact read
    es = env.envelope_spectrum(x, fs_hz, band, xf=xf, f_max_hz=env_f_max)
    return band, es, env_f_max


def _envelope_lines(es: Spectrum, shafts: dict[str, float], pin: float, env_f_max: float,
                    train: TrainLines | None) -> list[dict]:
    """The envelope lines at 1-3x every shaft speed and at a multi-stage train's bearings."""
    env_lines = []
    for name, f in shafts.items():
        for k in (1, 2, 3):
            fk, ak, ok = peak_near(es, k * f, max(1.5 * es.df, 0.02 * f))
            env_lines.append({"shaft": name, "order": k, "hz": fk, "amplitude": ak,
                              "is_peak": ok})
    if train is not None and train.multi:
        for name, o in train.bearings.items():
            if o * pin < env_f_max:
                fk, ak, ok = peak_near(es, o * pin, max(1.5 * es.df, 0.02 * o * pin))
                env_lines.append({"shaft": name, "order": 1, "hz": fk, "amplitude": ak,
                                  "is_peak": ok})
    return env_lines


def _spectrum_views(spec: Spectrum, mesh: float, pin: float, fs_hz: float) -> dict[str, Any]:
    """The compact spectrum up to 3.5x mesh and the zooms around the 1st and 2nd mesh lines."""
    nyq = fs_hz / 2
    half = ZOOM_HALF_WIDTH_ORDERS * pin
    return {"compact": compact(spec, min(nyq, 3.5 * mesh)), "df_hz": spec.df,
            "zoom": [{"harmonic": h, **zoom(spec, h * mesh, half)} for h in (1, 2)
                     if h * mesh + half < nyq]}
