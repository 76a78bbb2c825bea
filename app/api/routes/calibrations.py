"""``POST /api/v1/calibrations``: the closed loop on an uploaded recording (issue 6's code)."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, File, Form, UploadFile

from app.api.deps import IngestKey, SessionDep, SettingsDep
from app.api.routes.recordings import _read_limited
from app.crud import assets as assets_crud
from app.db.models import Calibration
from app.schemas import ASSET_PATTERN, CalibrationPublic, ErrorPublic
from app.services import analysis
from app.services.ingest import content_hash

router = APIRouter(prefix="/api/v1/calibrations", tags=["calibrations"])


@router.post("", response_model=CalibrationPublic,
             responses={401: {"model": ErrorPublic}, 403: {"model": ErrorPublic},
                        422: {"model": ErrorPublic},
                        501: {"model": ErrorPublic, "description": "calibration not available"}})
def calibrate(
    session: SessionDep, settings: SettingsDep, _key: IngestKey,
    file: Annotated[UploadFile, File(description="the recording to calibrate against")],
    rpm: Annotated[float | None, Form(gt=0, le=30000)] = None,
    torque_nm: Annotated[float | None, Form(ge=0, le=1e5)] = None,
    fs_hz: Annotated[float | None, Form(gt=0, le=1e6)] = None,
    asset: Annotated[str | None, Form(pattern=ASSET_PATTERN)] = None,
    units: Annotated[str, Form(pattern=r"^(m/s2|g)$")] = "m/s2",
) -> CalibrationPublic:
    """Residual, traced effects and error before/after (the ``calibrate --json`` object)."""
    data = _read_limited(file, settings.max_upload_bytes, settings.MAX_UPLOAD_MB)
    gb = assets_crud.ensure_gearbox(session=session, asset=asset) if asset else None
    gearbox = analysis.gearbox_for(gb.geometry if gb else None)
    rec = analysis.read_recording(data, filename=file.filename or "upload", fs_hz=fs_hz,
                                  units=units, max_bytes=settings.max_upload_bytes)
    result = analysis.calibrate(rec, rpm=rpm, torque_nm=torque_nm, gearbox=gearbox)
    out = CalibrationPublic.model_validate(result)
    session.add(Calibration(gearbox_id=gb.id if gb else None, content_hash=content_hash(data),
                            result=out.model_dump(mode="json")))
    return out
