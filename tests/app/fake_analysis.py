"""A stand-in for the diagnostics package, for service tests only.

The service's storage, auth, jobs and batch logic are tested without depending on the analysis
code (developed in parallel). The stand-in reads a two-column CSV ``time_s,accel_m_s2`` (or one
column with ``fs_hz``), refuses bad files with a one-line InputError like the real reader, and
"diagnoses" with ``wear_mm = rms / 100`` so a test sets the wear through the amplitude. It is
NOT signal processing for the product; the real adapter calls ``diagnostics``.
"""

from __future__ import annotations

import io
import os
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from simulator.errors import InputError

MODEL_VERSION = "fake-analysis-1"


@dataclass
class FakeRecording:
    signal: np.ndarray
    fs_hz: float
    channel: str | None = "accel_m_s2"
    meta: dict[str, Any] = field(default_factory=dict)
    warnings: list[str] = field(default_factory=list)


def read_recording(data: bytes, *, filename: str, fs_hz: float | None = None,
                   channel: str | None = None, units: str = "m/s2",
                   max_bytes: int | None = None) -> FakeRecording:
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError:
        raise InputError(f"`{filename}` is not UTF-8 text (not a CSV recording)") from None
    lines = [ln for ln in text.splitlines() if ln.strip()]
    if lines and not lines[0].replace(",", "").replace(".", "").replace("-", "").replace(
            "e", "").strip().isdigit():
        lines = lines[1:]  # header
    if len(lines) < 100:
        raise InputError(f"`{filename}` has {len(lines)} samples; at least 100 are needed")
    try:
        arr = np.loadtxt(io.StringIO("\n".join(lines)), delimiter=",", ndmin=2)
    except ValueError as exc:
        raise InputError(f"`{filename}` has a non-numeric cell: {exc}") from None
    if arr.shape[1] >= 2:
        t, x = arr[:, 0], arr[:, 1]
        fs = 1.0 / float(np.median(np.diff(t)))
    else:
        if fs_hz is None:
            raise InputError(f"`{filename}` has no time column: give `fs_hz`")
        x, fs = arr[:, 0], float(fs_hz)
    if units == "g":
        x = x * 9.80665
    return FakeRecording(signal=x, fs_hz=fs)


def diagnose(recording: FakeRecording, *, rpm: float | None = None,
             torque_nm: float | None = None, gearbox: Any = None,
             teeth_pinion: int | None = None, teeth_wheel: int | None = None,
             baseline: dict[str, Any] | None = None, refine: Any = False) -> dict[str, Any]:
    """Stand-in: wear = RMS / 100 (relative to the baseline's RMS when one is given); no local
    signatures, so ``refine`` changes nothing."""
    delay = float(os.environ.get("GEARWATCH_FAKE_DIAG_DELAY_S", "0"))
    if delay:
        time.sleep(delay)
    rms = float(np.sqrt(np.mean(recording.signal ** 2)))
    base_rms = float(baseline["features"]["rms"]) if baseline else 0.0
    wear = round(max(rms - base_rms, 0.0) / 100.0, 6)
    cond = ("healthy" if wear < 0.1 else "early_wear" if wear < 0.2 else
            "worn" if wear < 0.3 else "severe")
    return {"wear_mm": wear, "wear_interval_mm": [wear - 0.02, wear + 0.02], "condition": cond,
            "motion": "period-1", "mesh_hz": 2628.0,
            "features": {"rms": rms, "kurtosis": 1.5, "peak_to_peak": float(np.ptp(
                recording.signal)), "crest_factor": 1.414, "sidebands": []},
            "model_version": MODEL_VERSION,
            **({"baseline": {"recording_id": baseline["recording_id"], "used": True}}
               if baseline else {})}


def spectrum(recording: FakeRecording, *, rpm: float | None, gearbox: Any = None,
             max_points: int = 4096) -> dict[str, Any]:
    n = len(recording.signal)
    amp = np.abs(np.fft.rfft(recording.signal)) * 2 / n
    f = np.fft.rfftfreq(n, 1 / recording.fs_hz)
    return {"freq_hz": f[:max_points].tolist(), "amplitude": amp[:max_points].tolist()}


ECCENTRIC_RMS = 5.0  # the stand-in calibration "finds" eccentricity above this RMS


def calibrate(recording: FakeRecording, *, rpm: float | None = None,
              torque_nm: float | None = None, gearbox: Any = None,
              progress: Any = None, baseline: FakeRecording | None = None,
              baseline_rpm: float | None = None) -> dict[str, Any]:
    """A stand-in closed loop: ``eccentricity`` (``pinion_um`` = RMS) is "added" when the RMS
    exceeds :data:`ECCENTRIC_RMS` and the model lacks it; ``GEARWATCH_FAKE_CAL_FAIL`` makes it
    raise. It reports progress like the real one and returns the interfaces.md keys."""
    if os.environ.get("GEARWATCH_FAKE_CAL_FAIL"):
        raise ValueError("`rpm`: the stand-in calibration was told to fail")
    rms = float(np.sqrt(np.mean(recording.signal ** 2)))
    current = {k: dict(v) for k, v in (getattr(gearbox, "effects", None) or {}).items()}
    for f in (0.25, 0.5, 0.75):
        if progress is not None:
            progress(f)
    added = []
    if rms > ECCENTRIC_RMS and "eccentricity" not in current:
        added = [{"name": "eccentricity", "parameters": {"pinion_um": round(rms, 6)},
                  "error_reduction": 0.6, "evidence": "stand-in: RMS above the threshold"}]
    effects = current | {e["name"]: e["parameters"] for e in added}
    return {"metric": "stand-in error", "error_before": 1.0,
            "error_after": 0.4 if added else 1.0, "effects_added": added,
            "candidates": [{"name": "eccentricity", "error_after": 0.4 if added else 1.0,
                            "accepted": bool(added)}],
            "model": {"effects": effects}, "operating_point": {"rpm": rpm},
            "baseline": baseline is not None}


def baseline_twin(data: bytes, *, filename: str, gearbox: Any, fs_hz: float | None,
                  channel: str | None, units: str, rpm: float | None, torque_nm: float | None,
                  tach_channel: str | None = None, tach_ppr: int | None = None,
                  max_bytes: int | None = None, progress: Any = None) -> dict[str, Any]:
    """A stand-in twin fit: the gearbox's ``[twin] sensor_gain`` becomes the recording's RMS
    (a real gearbox file, written by the simulator's writer); ``GEARWATCH_FAKE_TWIN_FAIL``
    makes it raise. It reports progress like the real one."""
    from simulator.params import Twin, gearbox_toml

    if os.environ.get("GEARWATCH_FAKE_TWIN_FAIL"):
        raise ValueError("the stand-in twin fit was told to fail")
    if rpm is None:
        raise ValueError("the twin needs the shaft speed: give `rpm`")
    rec = read_recording(data, filename=filename, fs_hz=fs_hz, units=units)
    rms = round(float(np.sqrt(np.mean(rec.signal ** 2))), 6)
    for f in (0.25, 0.5, 0.75):
        if progress is not None:
            progress(f)
    twin = gearbox.replace(twin=Twin(sensor_gain=rms, fitted_from=filename))
    return {"error_before": 20.0, "error_after": 8.0,
            "parameters": {"sensor_gain": rms, "torque_nm": torque_nm or 100.0},
            "operating_point": {"rpm": rpm}, "simulations": 1, "speed_from": "rpm",
            "gearbox_toml": gearbox_toml(twin, header="stand-in twin")}


def install(monkeypatch: Any = None) -> None:
    """Route the service's analysis adapter to this stand-in."""
    from app.services import analysis

    for name, fn in (("read_recording", read_recording), ("diagnose", diagnose),
                     ("spectrum", spectrum), ("calibrate", calibrate),
                     ("baseline_twin", baseline_twin),
                     ("model_version", lambda gearbox=None: MODEL_VERSION)):
        if monkeypatch is not None:
            monkeypatch.setattr(analysis, name, fn)
        else:
            setattr(analysis, name, fn)


def sine_csv(amplitude: float, *, seconds: float = 0.05, fs_hz: float = 25600.0,
             freq_hz: float = 2628.0, phase: float = 0.0) -> bytes:
    """A ``time_s,accel_m_s2`` CSV of a sine (RMS = amplitude / sqrt 2)."""
    t = np.arange(int(seconds * fs_hz)) / fs_hz
    x = amplitude * np.sin(2 * np.pi * freq_hz * t + phase)
    body = "\n".join(f"{a:.9f},{b:.9f}" for a, b in zip(t, x, strict=True))
    return ("time_s,accel_m_s2\n" + body + "\n").encode()


def amplitude_for_wear(wear_mm: float) -> float:
    """Sine amplitude whose fake diagnosis is ``wear_mm``."""
    return wear_mm * 100.0 * np.sqrt(2.0)
