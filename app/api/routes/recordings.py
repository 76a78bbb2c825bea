"""Recordings: upload (diagnosed on arrival), read back, spectrum."""

from __future__ import annotations

import datetime as dt
import json
from typing import Annotated

from fastapi import APIRouter, File, Form, Query, Response, UploadFile, status
from fastapi.responses import JSONResponse
from sqlalchemy.orm import object_session

from app.api.deps import (
    IngestKey,
    ReadKey,
    RecordingId,
    SessionDep,
    SettingsDep,
    recording_or_404,
)
from app.api.uploads import check_upload_filename, read_upload
from app.crud import recordings as rec_crud
from app.db.models import GearboxRow, RecordingRow
from app.db.session import end_read, session_scope
from app.schemas import (
    ASSET_PATTERN,
    DB_INT_MAX,
    DiagnosisPublic,
    ErrorPublic,
    RecordingList,
    RecordingPublic,
    SpectrumPublic,
)
from app.services import analysis, analysis_reads, refine_job
from app.services.ingest import IngestParams, analysis_backlog, ingest_recording

router = APIRouter(prefix="/api/v1/recordings", tags=["recordings"])
SPECTRUM_POINTS = 4096  # the default (and the only stored) size of the compact spectrum
BUSY_BACKLOG = 2  # other uploads of this process waiting for analysis: ask to reconnect
ERRORS = {401: {"model": ErrorPublic}, 403: {"model": ErrorPublic}}


def _model_of(desc: dict | None) -> str:
    return (f"twin version {desc['version']}" if desc else
            "the gearbox file model (before any twin)")


def with_model_status(rec: RecordingRow, result: dict) -> dict:
    """The stored diagnosis ``result``, and, for an asset that has a twin or a diagnosis
    made with one, whether it used the asset's current model (``model_current``) and, when
    not, a ``model_note`` saying which model it used and which one the asset has now."""
    session = object_session(rec)
    gb = session.get(GearboxRow, rec.gearbox_id) if session and rec.gearbox_id else None
    used = result.get("twin")
    now = ({"id": gb.twin.id, "version": gb.twin.version}
           if gb is not None and gb.twin_id is not None and gb.twin is not None else None)
    if used is None and now is None:
        return result
    out = dict(result)
    out["model_current"] = (used or {}).get("id") == (now or {}).get("id")
    if not out["model_current"]:
        out["model_note"] = (f"diagnosed with {_model_of(used)} (model "
                             f"{result.get('model_version', '-')}); the asset's model is now "
                             f"{_model_of(now)}: later diagnoses use it")
    return out


def to_public(rec: RecordingRow) -> RecordingPublic:
    diag = rec_crud.latest_diagnosis(rec)
    return RecordingPublic(
        id=rec.id, asset=rec.asset_code or None, filename=rec.filename,
        content_hash=rec.content_hash, size_bytes=rec.size_bytes, fs_hz=rec.fs_hz,
        n_samples=rec.n_samples, channel=rec.channel, units=rec.units, rpm=rec.rpm,
        torque_nm=rec.torque_nm, recorded_at=rec.recorded_at, odometer_km=rec.odometer_km,
        created_at=rec.created_at,
        source=rec.source, warnings=list(rec.warnings or []),
        diagnosis=DiagnosisPublic.model_validate(with_model_status(rec, diag.result))
        if diag else None)


@router.post("", response_model=RecordingPublic, status_code=201,
             responses={200: {"model": RecordingPublic,
                              "description": "this file was already stored for this asset"},
                        409: {"model": ErrorPublic, "description": "this file is stored "
                              "for this asset already, with other parameters"},
                        413: {"model": ErrorPublic}, 422: {"model": ErrorPublic}, **ERRORS})
def upload_recording(
    response: Response, session: SessionDep, settings: SettingsDep, _key: IngestKey,
    file: Annotated[UploadFile, File(description="CSV (.csv, .csv.gz), WAV or .npy")],
    rpm: Annotated[float | None, Form(gt=0, le=30000)] = None,
    torque_nm: Annotated[float | None, Form(ge=0, le=1e5)] = None,
    fs_hz: Annotated[float | None, Form(gt=0, le=1e6)] = None,
    asset: Annotated[str | None, Form(pattern=ASSET_PATTERN)] = None,
    units: Annotated[str, Form(pattern=r"^(m/s2|g)$")] = "m/s2",
    channel: Annotated[str | None, Form(max_length=100)] = None,
    recorded_at: Annotated[dt.datetime | None, Form()] = None,
    odometer_km: Annotated[float | None, Form(ge=0, le=1e8,
                                              description="odometer reading, km")] = None,
    tach_channel: Annotated[str | None, Form(max_length=100, description=(
        "the file's tachometer pulse column (name or 0-based index): speed and order "
        "tracking from it"))] = None,
    tach_ppr: Annotated[int | None, Form(ge=1, le=10000, description=(
        "tachometer pulses per revolution (default: the asset's gearbox's tachometer)"))] = None,
) -> RecordingPublic:
    """Upload a recording; it is diagnosed and stored in one transaction.

    The same file for the same asset returns the stored recording with 200 instead of 201.
    A file the reader refuses gives 422 with the reader's reason, and nothing is stored; so
    does an ``odometer_km`` that would make the asset's odometer run backwards.
    """
    filename = check_upload_filename(file.filename)
    data = read_upload(file, settings.max_upload_bytes, settings.MAX_UPLOAD_MB)
    if recorded_at is not None and recorded_at.tzinfo is None:
        recorded_at = recorded_at.replace(tzinfo=dt.UTC)
    params = IngestParams(rpm=rpm, torque_nm=torque_nm, fs_hz=fs_hz, asset=asset or None,
                          units=units, channel=channel or None, recorded_at=recorded_at,
                          odometer_km=odometer_km, tach_channel=tach_channel or None,
                          tach_ppr=tach_ppr)
    res = ingest_recording(session=session, data=data, filename=filename, params=params,
                           max_bytes=settings.max_upload_bytes,
                           compression=settings.BLOB_COMPRESSION, blob_dir=settings.blob_dir)
    if res.created and settings.REFINE_AFTER_UPLOAD and refine_job.needed(
            res.recording.diagnoses[-1].result if res.recording.diagnoses else None):
        # the grid estimate now, the local later (unless signatures cached at the point gave it)
        response.headers["X-Refine-Job"] = refine_job.enqueue(session=session,
                                                              recording_id=res.recording.id)
    # commit here, in this worker thread: a commit in the dependency's teardown runs in another
    # threadpool thread, which under load may never come while every thread waits for the lock
    session.commit()
    if settings.WORKERS > 1 and analysis_backlog() >= BUSY_BACKLOG:
        # a keep-alive connection ties its client to the process that accepted it: 8 clients
        # on 2 processes split unevenly in some runs (docs/reliability.md);
        # a busy process lets the client reconnect, to whichever process accepts first
        response.headers["Connection"] = "close"
    if not res.created:
        response.status_code = status.HTTP_200_OK
    return to_public(res.recording)


@router.get("", response_model=RecordingList, responses=ERRORS)
def list_recordings(session: SessionDep, _key: ReadKey,
                    asset: Annotated[str | None, Query(pattern=ASSET_PATTERN)] = None,
                    limit: Annotated[int, Query(ge=1, le=1000)] = 100,
                    offset: Annotated[int, Query(ge=0, le=DB_INT_MAX)] = 0) -> RecordingList:
    """Recordings, newest first (optionally of one asset)."""
    rows = rec_crud.list_recordings(session=session, asset=asset, limit=limit, offset=offset)
    return RecordingList(items=[to_public(r) for r in rows])


@router.get("/{recording_id}", response_model=RecordingPublic,
            responses={404: {"model": ErrorPublic}, **ERRORS})
def get_recording(recording_id: RecordingId, session: SessionDep, _key: ReadKey) -> RecordingPublic:
    """One recording with its latest diagnosis."""
    return to_public(recording_or_404(session, recording_id))


@router.get("/{recording_id}/spectrum", response_model=SpectrumPublic,
            responses={404: {"model": ErrorPublic}, **ERRORS})
def get_spectrum(recording_id: RecordingId, session: SessionDep, settings: SettingsDep,
                 _key: ReadKey,
                 max_points: Annotated[int, Query(ge=16, le=65536)] = SPECTRUM_POINTS,
                 ) -> JSONResponse:
    """Amplitude spectrum of the stored samples (computed by the diagnostics package).

    Computed once, like the dashboard analysis (``app.services.analysis_reads``: on the
    analysis threads, then stored under a key of everything it depends on), so a page load no
    longer parses the whole file and runs the features again; only the default ``max_points``
    is stored (a read key cannot fill the database with variants)."""
    rec = recording_or_404(session, recording_id)
    gb = session.get(GearboxRow, rec.gearbox_id) if rec.gearbox_id else None
    geometry = gb.geometry if gb else None
    url, blob_root, max_bytes = settings.database_url, settings.blob_root, \
        settings.max_upload_bytes
    reading = {"recording_id": rec.id, "filename": rec.filename, "channel": rec.channel,
               "units": rec.units, "fs_hz": (rec.meta or {}).get("fs_hz_given"),
               "rpm": rec.rpm}
    key = analysis_reads.cache_key(view="spectrum", max_points=max_points, geometry=geometry,
                                   reading=reading)
    end_read(session)  # no snapshot held while it waits for the gate and computes

    def compute() -> dict:
        with session_scope(url, write=False) as s:  # the bytes are loaded on the gated thread
            data = rec_crud.recording_bytes(session=s, recording_id=reading["recording_id"],
                                            blob_root=blob_root)
        parsed = analysis.read_recording(data, filename=reading["filename"],
                                         fs_hz=reading["fs_hz"], channel=reading["channel"],
                                         units=reading["units"], max_bytes=max_bytes)
        del data
        spec = analysis.spectrum(parsed, rpm=reading["rpm"],
                                 gearbox=analysis.gearbox_for(geometry), max_points=max_points)
        out = SpectrumPublic(recording_id=reading["recording_id"], **spec)
        return json.loads(out.model_dump_json())  # as sent: NaN/inf already null

    return JSONResponse(analysis_reads.analysis_of(
        url=url, recording_id=rec.id, key=key, keep=max_points == SPECTRUM_POINTS,
        compute=compute))
