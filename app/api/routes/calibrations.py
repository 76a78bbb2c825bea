"""Calibrations (the closed loop) as jobs: submit a recording, follow the job, read the
stored result; list them per asset."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, File, Form, Header, HTTPException, Path, Query, Response, UploadFile

from app.api.deps import IngestKey, ReadKey, SessionDep, SettingsDep
from app.api.routes.jobs import to_public as job_public
from app.api.uploads import check_upload_filename, read_upload
from app.crud import assets as assets_crud
from app.crud import calibrations as cal_crud
from app.db.models import Calibration
from app.db.session import begin_write
from app.schemas import (
    ASSET_PATTERN,
    DB_INT_MAX,
    CalibrationList,
    CalibrationPublic,
    CalibrationRecord,
    ErrorPublic,
    JobPublic,
)
from app.services import calibration as cal_service
from app.services import worker
from simulator.errors import InputError

router = APIRouter(prefix="/api/v1/calibrations", tags=["calibrations"])
ERRORS = {401: {"model": ErrorPublic}, 403: {"model": ErrorPublic}}


def to_record(session: SessionDep, row: Calibration) -> CalibrationRecord:
    status, error, progress = cal_crud.status_of(session, row)
    return CalibrationRecord(
        id=row.id, asset=cal_crud.gearbox_code(session, row), status=status,
        progress=progress, error=error, job_id=row.job_id, filename=row.filename,
        content_hash=row.content_hash, params=dict(row.params or {}), applied=row.applied,
        created_at=row.created_at, finished_at=row.finished_at,
        result=CalibrationPublic.model_validate(row.result) if row.result else None)


@router.post("", response_model=CalibrationPublic | JobPublic, status_code=200,
             responses={200: {"model": CalibrationPublic,
                              "description": "the `calibrate --json` object (interfaces.md)"},
                        202: {"model": JobPublic, "description": "queued (with `Prefer: "
                              "respond-async`, or when it outlasts the wait): follow the job"},
                        413: {"model": ErrorPublic}, 422: {"model": ErrorPublic}, **ERRORS})
def calibrate(
    response: Response, session: SessionDep, settings: SettingsDep, _key: IngestKey,
    file: Annotated[UploadFile, File(description="the recording to calibrate against")],
    rpm: Annotated[float | None, Form(gt=0, le=30000)] = None,
    torque_nm: Annotated[float | None, Form(ge=0, le=1e5)] = None,
    fs_hz: Annotated[float | None, Form(gt=0, le=1e6)] = None,
    asset: Annotated[str | None, Form(pattern=ASSET_PATTERN)] = None,
    units: Annotated[str, Form(pattern=r"^(m/s2|g)$")] = "m/s2",
    prefer: Annotated[str | None, Header(description="`respond-async`: answer 202 with the job "
                                         "at once (RFC 7240)")] = None,
) -> CalibrationPublic | JobPublic:
    """The closed loop on a recording: residual, traced effects, error before and after.

    By default the request waits for the result and answers 200 with the ``calibrate --json``
    object of interfaces.md. With ``Prefer: respond-async`` (the dashboard), or when the
    calibration outlasts ``GEARWATCH_CALIBRATION_WAIT_S``, it answers 202 with the
    ``calibration`` job (progress 0..1 at ``GET /api/v1/jobs/{id}``; ``params.calibration_id``
    and the ``Location`` header name the record, ``GET /api/v1/calibrations/{id}``). Either
    way the recording and the result are stored, and effects accepted for an asset become its
    calibrated model (its library is rebuilt).

    A file the reader refuses (or too short / long for a calibration) is 422, nothing stored;
    a calibration that fails on an accepted file is 422 with its reason.
    """
    filename = check_upload_filename(file.filename)
    data = read_upload(file, settings.max_upload_bytes, settings.MAX_UPLOAD_MB)
    begin_write(session)
    sub = cal_service.submit(session=session, data=data, filename=filename, asset=asset,
                             rpm=rpm, torque_nm=torque_nm, fs_hz=fs_hz, units=units,
                             max_bytes=settings.max_upload_bytes)
    session.commit()  # the job is durable before any work starts
    response.headers["Location"] = f"/api/v1/calibrations/{sub.calibration.id}"
    if prefer is not None and "respond-async" in prefer.lower():
        response.status_code = 202 if sub.created else 200
        return job_public(sub.job)
    job = worker.run_or_wait(settings=settings, job_id=sub.job.id,
                             timeout_s=settings.CALIBRATION_WAIT_S)
    if job.status == "done" and job.result:
        return CalibrationPublic.model_validate(job.result)
    if job.status == "failed":
        raise InputError(f"the calibration failed: {job.error or 'no reason given'}")
    response.status_code = 202  # still running elsewhere: follow the job
    return job_public(job)


@router.get("", response_model=CalibrationList, responses={404: {"model": ErrorPublic},
                                                           **ERRORS})
def list_calibrations(
    session: SessionDep, _key: ReadKey,
    asset: Annotated[str | None, Query(pattern=ASSET_PATTERN)] = None,
    limit: Annotated[int, Query(ge=1, le=1000)] = 100,
    offset: Annotated[int, Query(ge=0, le=DB_INT_MAX)] = 0,
) -> CalibrationList:
    """Calibrations, newest first; ``asset`` keeps those of one gearbox."""
    gid = None
    if asset is not None:
        gb = assets_crud.get_gearbox(session=session, asset=asset)
        if gb is None:
            raise HTTPException(404, f"no asset `{asset}`; list them with GET /api/v1/assets")
        gid = gb.id
    rows = cal_crud.list_calibrations(session=session, gearbox_id=gid, limit=limit,
                                      offset=offset)
    return CalibrationList(items=[to_record(session, r) for r in rows])


@router.get("/{calibration_id}", response_model=CalibrationRecord,
            responses={404: {"model": ErrorPublic}, **ERRORS})
def get_calibration(session: SessionDep, _key: ReadKey,
                    calibration_id: Annotated[int, Path(ge=1, le=DB_INT_MAX)]
                    ) -> CalibrationRecord:
    row = cal_crud.get_calibration(session=session, calibration_id=calibration_id)
    if row is None:
        raise HTTPException(404, f"no calibration with id {calibration_id}")
    return to_record(session, row)
