"""``GET /api/v1/recordings/{id}/analysis``: the dashboard's plots of one stored recording.

Computed once per recording and stored (``app.services.analysis_reads``), on the analysis
threads as uploads are, over at most ``GEARWATCH_ANALYSIS_MAX_SAMPLES`` samples. The stored
file is parsed by the diagnostics reader and every transform comes from ``diagnostics``, both
through the adapter (``app.services.analysis.recording_plots``): the spectrogram
(``diagnostics.spectrum.spectrogram``), the envelope spectrum, the tacho-less angle track and
time-synchronous averages, and the phase plane with its once-per-mesh Poincaré samples. Arrays
are thinned for plotting here.
"""

from __future__ import annotations

import json
from typing import Annotated

import numpy as np
from fastapi import APIRouter, HTTPException, Query
from fastapi.responses import JSONResponse
from pydantic import BaseModel, Field

from app.api.deps import ReadKey, RecordingId, SessionDep, SettingsDep, recording_or_404
from app.crud import recordings as rec_crud
from app.db.models import GearboxRow
from app.db.session import end_read, session_scope
from app.schemas import ErrorPublic
from app.services import analysis as svc
from app.services import analysis_reads

router = APIRouter(prefix="/api/v1/recordings", tags=["recordings"])
WAVEFORM_S = 0.1  # seconds of waveform shown at full rate (about 260 mesh periods at 2628 Hz)
FRAMES = 48  # spectrogram time frames
MAX_PHASE = 2000  # phase-plane points sent to the browser (about 200 mesh periods at 2628 Hz)
# the first once-per-mesh points: enough to show the motion's cloud; each is one SVG marker in
# the browser's plot, and more of them slow the recording page's first draw, not its reading
MAX_POINCARE = 600
LEVEL_DB_DECIMALS = 1  # spectrogram levels to 0.1 dB: finer than a colour scale shows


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


def _tsa_curve(signal: np.ndarray, revolutions: int) -> TsaCurve:
    angle = np.arange(signal.size) * 360.0 / signal.size
    return TsaCurve(angle_deg=_thin(angle, 2000), signal=_thin(signal, 2000),
                    revolutions=revolutions)


@router.get("/{recording_id}/analysis", response_model=AnalysisPublic,
            responses={401: {"model": ErrorPublic}, 403: {"model": ErrorPublic},
                       404: {"model": ErrorPublic}, 409: {"model": ErrorPublic}})
def get_analysis(recording_id: RecordingId, session: SessionDep, settings: SettingsDep,
                 _key: ReadKey, fmax_hz: Annotated[float | None, Query(gt=0, le=1e6)] = None,
                 ) -> JSONResponse:
    """Waveform, spectrogram, envelope spectrum, TSA and phase plane of a stored recording
    (its first ``GEARWATCH_ANALYSIS_MAX_SAMPLES`` samples; computed once, then stored)."""
    rec = recording_or_404(session, recording_id)
    diag = rec_crud.latest_diagnosis(rec)
    mesh_hz = (diag.result or {}).get("mesh_hz") if diag else None
    if not mesh_hz:
        raise HTTPException(409, f"recording {recording_id} has no mesh frequency in its "
                                 "diagnosis: upload it with `rpm` so the mesh line is known")
    gb_row = session.get(GearboxRow, rec.gearbox_id) if rec.gearbox_id else None
    gb = svc.gearbox_for(gb_row.geometry if gb_row else None)
    teeth = [gb.gear_pair.teeth_pinion, gb.gear_pair.teeth_wheel]
    max_samples = settings.ANALYSIS_MAX_SAMPLES
    url, blob_root, max_bytes = settings.database_url, settings.blob_root, \
        settings.max_upload_bytes
    reading = {"recording_id": rec.id, "filename": rec.filename, "channel": rec.channel,
               "units": rec.units, "fs_hz": (rec.meta or {}).get("fs_hz_given"),
               "motion": (diag.result or {}).get("motion")}
    key = analysis_reads.cache_key(mesh_hz=float(mesh_hz), teeth=teeth, fmax_hz=fmax_hz,
                                   max_samples=max_samples, reading=reading)
    end_read(session)  # no snapshot held while it waits for the gate and computes

    def compute() -> dict:
        with session_scope(url, write=False) as s:  # the bytes are loaded on the gated thread
            data = rec_crud.recording_bytes(session=s, recording_id=reading["recording_id"],
                                            blob_root=blob_root)
        result = _compute(data, reading=reading, mesh_hz=float(mesh_hz), gb=gb,
                          fmax_hz=fmax_hz, max_samples=max_samples, max_bytes=max_bytes)
        return json.loads(result.model_dump_json())  # as sent: NaN/inf already null

    # the stored JSON is the response as it was validated when computed: sent as it is
    return JSONResponse(analysis_reads.analysis_of(
        url=url, recording_id=rec.id, key=key, keep=fmax_hz is None, compute=compute))


def _compute(data: bytes, *, reading: dict, mesh_hz: float, gb: svc.GearboxRow,
             fmax_hz: float | None, max_samples: int, max_bytes: int) -> AnalysisPublic:
    parsed = svc.read_recording(data, filename=reading["filename"], fs_hz=reading["fs_hz"],
                                channel=reading["channel"], units=reading["units"],
                                max_bytes=max_bytes)
    del data
    n_total = int(np.asarray(parsed.signal).size)
    # the first max_samples: every transform is bounded by them
    p = svc.recording_plots(parsed, mesh_hz=mesh_hz, gearbox=gb, fmax_hz=fmax_hz,
                            frames=FRAMES, max_samples=max_samples)
    del parsed
    x, fs, sg = p.signal, p.fs_hz, p.spectrogram
    n_wave = min(x.size, int(WAVEFORM_S * fs))
    stride = max(1, int(np.ceil(sg.hz.size / 400)))
    n_ph = min(x.size, MAX_PHASE)
    return AnalysisPublic(
        recording_id=reading["recording_id"], fs_hz=fs, mesh_hz=float(mesh_hz),
        shaft_hz={"pinion": p.pinion_hz, "wheel": p.wheel_hz},
        motion=reading["motion"], samples_total=n_total, samples_analysed=int(x.size),
        waveform=Waveform(time_s=(np.arange(n_wave) / fs).tolist(), accel=x[:n_wave].tolist()),
        spectrogram=Spectrogram(time_s=sg.time_s.tolist(), freq_hz=sg.hz[::stride].tolist(),
                                level_db=np.round(sg.level_db[:, ::stride].T,
                                                  LEVEL_DB_DECIMALS).tolist()),
        envelope=Envelope(band_hz=list(p.envelope_band_hz), freq_hz=p.envelope.hz.tolist(),
                          amplitude=p.envelope.amplitude.tolist()),
        tsa=Tsa(pinion=_tsa_curve(p.tsa_pinion.signal, p.tsa_pinion.revolutions),
                wheel=_tsa_curve(p.tsa_wheel.signal, p.tsa_wheel.revolutions)),
        phase=Phase(velocity=p.velocity[:n_ph].tolist(), accel=x[:n_ph].tolist(),
                    poincare_velocity=p.poincare_velocity[:MAX_POINCARE].tolist(),
                    poincare_accel=p.poincare_accel[:MAX_POINCARE].tolist()))
