"""Reports: a recording's diagnosis as PDF, an asset's wear trend as CSV."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, HTTPException, Path, Query
from fastapi.responses import Response

from app.api.deps import ReadKey, SessionDep, SettingsDep
from app.crud import assets as assets_crud
from app.crud import fleet as fleet_crud
from app.crud import recordings as rec_crud
from app.db.models import GearboxRow
from app.schemas import ASSET_PATTERN, DB_INT_MAX, ErrorPublic
from app.services import analysis, reports
from simulator.errors import InputError

router = APIRouter(prefix="/api/v1", tags=["reports"])
ERRORS = {401: {"model": ErrorPublic}, 403: {"model": ErrorPublic},
          404: {"model": ErrorPublic}}
REPORT_TREND_POINTS = 200  # newest points of the asset's trend drawn in a report
CSV_MAX_POINTS = 20000


@router.get("/recordings/{recording_id}/report.pdf", response_class=Response,
            responses={200: {"content": {"application/pdf": {}},
                             "description": "the diagnosis report (A4 PDF)"}, **ERRORS})
def recording_report(session: SessionDep, settings: SettingsDep, _key: ReadKey,
                     recording_id: Annotated[int, Path(ge=1, le=DB_INT_MAX)]) -> Response:
    """The recording's diagnosis card, its spectrum with the mesh harmonics and sidebands
    located on the asset's gearbox, and the asset's wear trend, as one PDF."""
    rec = rec_crud.get_recording(session=session, recording_id=recording_id)
    if rec is None:
        raise HTTPException(404, f"no recording with id {recording_id}")
    diag = rec_crud.latest_diagnosis(rec)
    if diag is None:
        raise HTTPException(404, f"recording {recording_id} has no diagnosis yet")
    spec = None
    if rec.rpm:
        data = rec_crud.recording_bytes(session=session, recording_id=rec.id,
                                        blob_root=settings.blob_root)
        gb = session.get(GearboxRow, rec.gearbox_id) if rec.gearbox_id else None
        try:
            parsed = analysis.read_recording(data, filename=rec.filename,
                                             fs_hz=(rec.meta or {}).get("fs_hz_given"),
                                             channel=rec.channel, units=rec.units,
                                             max_bytes=settings.max_upload_bytes)
            spec = analysis.spectrum(parsed, rpm=rec.rpm,
                                     gearbox=analysis.gearbox_for(gb.geometry if gb else None))
        except (InputError, ValueError):
            spec = None  # the report still carries the stored diagnosis
    asset = rec.asset_code or None
    thresholds = fleet_crud.thresholds_of(session=session, asset=asset) if asset else None
    trend = (reports.trend_points(session=session, asset=asset, limit=REPORT_TREND_POINTS,
                                  thresholds=thresholds) if asset else [])
    warnings = list(dict.fromkeys([*(rec.warnings or []), *(diag.result.get("warnings") or [])]))
    pdf = reports.report_pdf(reports.ReportInput(
        recording_id=rec.id, filename=rec.filename, asset=asset, recorded_at=rec.recorded_at,
        rpm=rec.rpm, torque_nm=rec.torque_nm, fs_hz=rec.fs_hz, diagnosis=diag.result,
        warnings=[str(w) for w in warnings], spectrum=spec, trend=trend,
        thresholds_mm=thresholds or reports.trends.THRESHOLDS))
    return Response(pdf, media_type="application/pdf", headers={
        "Content-Disposition": f'inline; filename="gearwatch-recording-{rec.id}.pdf"'})


@router.get("/assets/{asset}/trend.csv", response_class=Response,
            responses={200: {"content": {"text/csv": {}},
                             "description": "one row per recording, oldest first"}, **ERRORS})
def trend_csv(session: SessionDep, _key: ReadKey,
              asset: Annotated[str, Path(pattern=ASSET_PATTERN)],
              limit: Annotated[int, Query(ge=1, le=CSV_MAX_POINTS,
                                          description="newest rows exported")] = CSV_MAX_POINTS,
              ) -> Response:
    """The asset's wear trend as CSV: recording_id, recorded_at (UTC), wear_mm, wear_lo_mm,
    wear_hi_mm, condition, motion, alarm and the trend features."""
    if assets_crud.get_gearbox(session=session, asset=asset) is None:
        raise HTTPException(404, f"no asset `{asset}`; list them with GET /api/v1/assets")
    pts = reports.trend_points(session=session, asset=asset, limit=limit,
                               thresholds=fleet_crud.thresholds_of(session=session, asset=asset))
    return Response(reports.trend_csv(pts), media_type="text/csv; charset=utf-8", headers={
        "Content-Disposition": f'attachment; filename="gearwatch-trend-{asset}.csv"'})
