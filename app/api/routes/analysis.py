"""``GET /api/v1/recordings/{id}/analysis``: the dashboard's plots of one stored recording.

Computed once per recording on the analysis threads and stored
(``app.services.analysis_reads``), over at most ``GEARWATCH_ANALYSIS_MAX_SAMPLES`` samples. The
stored file is parsed by the diagnostics reader (through ``app.services.analysis``) and
every transform comes from ``diagnostics``: amplitude spectra (frames of the spectrogram),
the envelope spectrum (``diagnostics.envelope``), the tacho-less angle track and
time-synchronous averages (``diagnostics.tsa``), and the phase plane with its once-per-mesh
Poincaré samples (``diagnostics.phase``). Arrays are thinned for plotting.
"""

from __future__ import annotations

import json
from typing import Annotated

import numpy as np
from fastapi import APIRouter, HTTPException, Query
from fastapi.responses import JSONResponse
from pydantic import BaseModel, Field

from app.api.deps import ReadKey, SessionDep, SettingsDep
from app.api.routes.recordings import RecordingId, _get
from app.crud import recordings as rec_crud
from app.db.models import Gearbox
from app.db.session import end_read, session_scope
from app.schemas import ErrorPublic
from app.services import analysis as svc
from app.services import analysis_reads
from diagnostics.envelope import default_band, envelope_spectrum
from diagnostics.phase import poincare
from diagnostics.spectrum import amplitude_spectrum
from diagnostics.tsa import track_angle, tsa

router = APIRouter(prefix="/api/v1/recordings", tags=["recordings"])
WAVEFORM_S = 0.1  # seconds of waveform shown at full rate (about 260 mesh periods at 2628 Hz)
FRAMES = 48  # spectrogram time frames
MAX_PHASE = 6000  # phase-plane points sent to the browser


class Waveform(BaseModel):
    time_s: list[float]
    accel: list[float]


class Spectrogram(BaseModel):
    time_s: list[float]
    freq_hz: list[float]
    level_db: list[list[float]]


class Envelope(BaseModel):
    band_hz: list[float]
    freq_hz: list[float]
    amplitude: list[float]


class TsaCurve(BaseModel):
    angle_deg: list[float]
    signal: list[float]
    revolutions: int


class Tsa(BaseModel):
    pinion: TsaCurve
    wheel: TsaCurve


class Phase(BaseModel):
    velocity: list[float]
    accel: list[float]
    poincare_velocity: list[float]
    poincare_accel: list[float]


class AnalysisPublic(BaseModel):
    recording_id: int
    fs_hz: float
    mesh_hz: float
    shaft_hz: dict[str, float]
    motion: str | None
    samples_total: int = Field(description="samples in the stored recording")
    samples_analysed: int = Field(description="samples analysed: the first "
                                  "GEARWATCH_ANALYSIS_MAX_SAMPLES of them at most")
    waveform: Waveform
    spectrogram: Spectrogram
    envelope: Envelope
    tsa: Tsa
    phase: Phase


def _thin(a: np.ndarray, n: int) -> list[float]:
    step = max(1, int(np.ceil(a.size / n)))
    return a[::step].astype(float).tolist()


def _tsa_curve(avg) -> TsaCurve:
    angle = np.arange(avg.signal.size) * 360.0 / avg.signal.size
    return TsaCurve(angle_deg=_thin(angle, 2000), signal=_thin(avg.signal, 2000),
                    revolutions=avg.revolutions)


@router.get("/{recording_id}/analysis", response_model=AnalysisPublic,
            responses={401: {"model": ErrorPublic}, 403: {"model": ErrorPublic},
                       404: {"model": ErrorPublic}, 409: {"model": ErrorPublic}})
def get_analysis(recording_id: RecordingId, session: SessionDep, settings: SettingsDep,
                 _key: ReadKey, fmax_hz: Annotated[float | None, Query(gt=0, le=1e6)] = None,
                 ) -> JSONResponse:
    """Waveform, spectrogram, envelope spectrum, TSA and phase plane of a stored recording
    (its first ``GEARWATCH_ANALYSIS_MAX_SAMPLES`` samples; computed once, then stored)."""
    rec = _get(session, recording_id)
    diag = rec_crud.latest_diagnosis(rec)
    mesh_hz = (diag.result or {}).get("mesh_hz") if diag else None
    if not mesh_hz:
        raise HTTPException(409, f"recording {recording_id} has no mesh frequency in its "
                                 "diagnosis: upload it with `rpm` so the mesh line is known")
    gb_row = session.get(Gearbox, rec.gearbox_id) if rec.gearbox_id else None
    gb = svc.gearbox_for(gb_row.geometry if gb_row else None)
    z1, z2 = gb.gear_pair.teeth_pinion, gb.gear_pair.teeth_wheel
    max_samples = settings.ANALYSIS_MAX_SAMPLES
    url, blob_root, max_bytes = settings.database_url, settings.blob_root, \
        settings.max_upload_bytes
    reading = {"recording_id": rec.id, "filename": rec.filename, "channel": rec.channel,
               "units": rec.units, "fs_hz": (rec.meta or {}).get("fs_hz_given"),
               "motion": (diag.result or {}).get("motion")}
    key = analysis_reads.cache_key(mesh_hz=float(mesh_hz), teeth=[z1, z2], fmax_hz=fmax_hz,
                                   max_samples=max_samples, reading=reading)
    end_read(session)  # no snapshot held while it waits for the gate and computes

    def compute() -> dict:
        with session_scope(url, write=False) as s:  # the bytes are loaded on the gated thread
            data = rec_crud.recording_bytes(session=s, recording_id=reading["recording_id"],
                                            blob_root=blob_root)
        result = _compute(data, reading=reading, mesh_hz=float(mesh_hz), z1=z1, z2=z2,
                          fmax_hz=fmax_hz, max_samples=max_samples, max_bytes=max_bytes)
        return json.loads(result.model_dump_json())  # as sent: NaN/inf already null

    # the stored JSON is the response as it was validated when computed: sent as it is
    return JSONResponse(analysis_reads.analysis_of(
        url=url, recording_id=rec.id, key=key, keep=fmax_hz is None, compute=compute))


def _compute(data: bytes, *, reading: dict, mesh_hz: float, z1: int, z2: int,
             fmax_hz: float | None, max_samples: int, max_bytes: int) -> AnalysisPublic:
    parsed = svc.read_recording(data, filename=reading["filename"], fs_hz=reading["fs_hz"],
                                channel=reading["channel"], units=reading["units"],
                                max_bytes=max_bytes)
    del data
    x, fs = np.asarray(parsed.signal, dtype=float), float(parsed.fs_hz)
    n_total = int(x.size)
    x = x[:max_samples]  # the first max_samples: every transform below is bounded by them
    del parsed
    n_wave = min(x.size, int(WAVEFORM_S * fs))
    # spectrogram: amplitude spectra of consecutive frames, in dB re 1 m/s^2
    seg = max(256, x.size // FRAMES)
    fmax = min(fmax_hz or 3.4 * mesh_hz, fs / 2)
    frames, times = [], []
    for i in range(x.size // seg):
        s = amplitude_spectrum(x[i * seg:(i + 1) * seg], fs)
        keep = s.hz <= fmax
        frames.append(20 * np.log10(np.maximum(s.amplitude[keep], 1e-9)))
        times.append((i + 0.5) * seg / fs)
    f_frame = s.hz[keep]
    stride = max(1, int(np.ceil(f_frame.size / 400)))
    band = default_band(fs, mesh_hz)
    env = envelope_spectrum(x, fs, band)
    ekeep = env.hz <= min(env.hz[-1], 12 * mesh_hz / z1)  # up to 12 pinion orders
    track = track_angle(x, fs, mesh_hz, z1)
    tp, tw = tsa(x, fs, track), tsa(x, fs, track, ratio=z1 / z2)
    pv, pa, vel = poincare(x, fs, track, z1)
    n_ph = min(x.size, MAX_PHASE)
    return AnalysisPublic(
        recording_id=reading["recording_id"], fs_hz=fs, mesh_hz=float(mesh_hz),
        shaft_hz={"pinion": track.pinion_hz, "wheel": track.pinion_hz * z1 / z2},
        motion=reading["motion"], samples_total=n_total, samples_analysed=int(x.size),
        waveform=Waveform(time_s=(np.arange(n_wave) / fs).tolist(), accel=x[:n_wave].tolist()),
        spectrogram=Spectrogram(time_s=times, freq_hz=f_frame[::stride].tolist(),
                                level_db=np.array(frames)[:, ::stride].T.tolist()),
        envelope=Envelope(band_hz=list(band), freq_hz=env.hz[ekeep].tolist(),
                          amplitude=env.amplitude[ekeep].tolist()),
        tsa=Tsa(pinion=_tsa_curve(tp), wheel=_tsa_curve(tw)),
        phase=Phase(velocity=vel[:n_ph].tolist(), accel=x[:n_ph].tolist(),
                    poincare_velocity=pv.tolist(), poincare_accel=pa.tolist()))
