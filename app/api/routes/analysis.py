"""``GET /api/v1/recordings/{id}/analysis``: the dashboard's plots of one stored recording.

Read-only and thin: the stored file is parsed by the diagnostics reader and every transform
comes from ``diagnostics``, both through the adapter (``app.services.analysis.recording_plots``):
the spectrogram (``diagnostics.spectrum.spectrogram``), the envelope spectrum, the tacho-less
angle track and time-synchronous averages, and the phase plane with its once-per-mesh Poincaré
samples. Arrays are thinned for plotting here.
"""

from __future__ import annotations

from typing import Annotated

import numpy as np
from fastapi import APIRouter, HTTPException, Query
from pydantic import BaseModel

from app.api.deps import ReadKey, RecordingId, SessionDep, SettingsDep, recording_or_404
from app.crud import recordings as rec_crud
from app.db.models import Gearbox
from app.schemas import ErrorPublic
from app.services import analysis as svc
from app.services.ingest import analysis_pool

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
                 ) -> AnalysisPublic:
    """Waveform, spectrogram, envelope spectrum, TSA and phase plane of a stored recording."""
    rec = recording_or_404(session, recording_id)
    diag = rec_crud.latest_diagnosis(rec)
    mesh_hz = (diag.result or {}).get("mesh_hz") if diag else None
    if not mesh_hz:
        raise HTTPException(409, f"recording {recording_id} has no mesh frequency in its "
                                 "diagnosis: upload it with `rpm` so the mesh line is known")
    gb_row = session.get(Gearbox, rec.gearbox_id) if rec.gearbox_id else None
    gb = svc.gearbox_for(gb_row.geometry if gb_row else None)
    parsed = svc.read_recording(rec_crud.recording_bytes(session=session, recording_id=rec.id,
                                                         blob_root=settings.blob_root),
                                filename=rec.filename, fs_hz=(rec.meta or {}).get("fs_hz_given"),
                                channel=rec.channel, units=rec.units,
                                max_bytes=settings.max_upload_bytes)
    # on the analysis threads, as uploads are (see app.services.ingest.analysis_pool)
    p = analysis_pool().submit(svc.recording_plots, parsed, mesh_hz=float(mesh_hz), gearbox=gb,
                               fmax_hz=fmax_hz, frames=FRAMES).result()
    x, fs, sg = p.signal, p.fs_hz, p.spectrogram
    n_wave = min(x.size, int(WAVEFORM_S * fs))
    stride = max(1, int(np.ceil(sg.hz.size / 400)))
    n_ph = min(x.size, MAX_PHASE)
    return AnalysisPublic(
        recording_id=rec.id, fs_hz=fs, mesh_hz=float(mesh_hz),
        shaft_hz={"pinion": p.pinion_hz, "wheel": p.wheel_hz},
        motion=(diag.result or {}).get("motion"),
        waveform=Waveform(time_s=(np.arange(n_wave) / fs).tolist(), accel=x[:n_wave].tolist()),
        spectrogram=Spectrogram(time_s=sg.time_s.tolist(), freq_hz=sg.hz[::stride].tolist(),
                                level_db=sg.level_db[:, ::stride].T.tolist()),
        envelope=Envelope(band_hz=list(p.envelope_band_hz), freq_hz=p.envelope.hz.tolist(),
                          amplitude=p.envelope.amplitude.tolist()),
        tsa=Tsa(pinion=_tsa_curve(p.tsa_pinion.signal, p.tsa_pinion.revolutions),
                wheel=_tsa_curve(p.tsa_wheel.signal, p.tsa_wheel.revolutions)),
        phase=Phase(velocity=p.velocity[:n_ph].tolist(), accel=x[:n_ph].tolist(),
                    poincare_velocity=p.poincare_velocity.tolist(),
                    poincare_accel=p.poincare_accel.tolist()))
