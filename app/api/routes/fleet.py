"""The fleet overview, per-asset alarm thresholds, acknowledged alarms and the audit trail."""

from __future__ import annotations

import datetime as dt
from typing import Annotated, Any

from fastapi import APIRouter, HTTPException, Query
from pydantic import BaseModel, Field

from app.api.deps import ASSET_ERRORS, AdminKey, AssetId, IngestKey, Principal, ReadKey, SessionDep
from app.crud import assets as assets_crud
from app.crud import fleet as fleet_crud
from app.db.session import begin_write
from app.schemas import ErrorPublic
from app.services import fleet as fleet_service
from app.services import trends

router = APIRouter(prefix="/api/v1", tags=["fleet"])
ERRORS = ASSET_ERRORS


class AuditPublic(BaseModel):
    id: int
    asset: str
    action: str = Field(description="`acknowledge` or `thresholds`")
    level: str | None = Field(description="the alarm level acknowledged")
    recording_id: int | None = Field(description="the asset's newest recording then")
    actor: str = Field(description="the name given, and the API key's public prefix")
    note: str | None
    detail: dict[str, Any]
    at: dt.datetime


class FleetItem(BaseModel):
    asset: str
    train: str | None
    car: str | None
    severity: str = Field(description="`alarm`, `warning`, `ok` or `unknown`")
    alarm: str = Field(description="hysteresis level: `normal`, `warning` or `alarm`")
    condition: str
    wear_mm: float | None
    wear_interval_mm: list[float] | None
    last_recording_id: int | None
    last_recorded_at: dt.datetime | None
    n_recordings: int
    spark_wear_mm: list[float | None] = Field(description="newest wear estimates, oldest first")
    thresholds_mm: dict[str, float]
    own_thresholds: bool = Field(description="the asset has its own thresholds")
    acknowledged: AuditPublic | None = Field(
        description="the acknowledgement of the current alarm level, if any")


class FleetPublic(BaseModel):
    items: list[FleetItem] = Field(description="most severe first")
    default_thresholds_mm: dict[str, float]


class ThresholdsSet(BaseModel):
    warning_rise_mm: float = Field(gt=0, lt=10)
    warning_fall_mm: float = Field(gt=0, lt=10)
    alarm_rise_mm: float = Field(gt=0, lt=10)
    alarm_fall_mm: float = Field(gt=0, lt=10)
    by: str | None = Field(default=None, max_length=60, description="who changes them")


class AcknowledgeIn(BaseModel):
    by: str = Field(min_length=1, max_length=60, description="who acknowledges")
    note: str | None = Field(default=None, max_length=500)


class AuditList(BaseModel):
    items: list[AuditPublic]


def actor_of(by: str | None, key: Principal) -> str:
    return f"{by.strip()} (key {key.key_prefix})" if by and by.strip() else f"key {key.key_prefix}"


def _require_asset(session: SessionDep, asset: str) -> None:
    if assets_crud.get_gearbox(session=session, asset=asset) is None:
        raise HTTPException(404, f"no asset `{asset}`; list them with GET /api/v1/assets")


def _item(session: SessionDep, asset: str) -> FleetItem:
    for it in fleet_service.overview(session=session):
        if it["asset"] == asset:
            return FleetItem(**it)
    raise HTTPException(404, f"no asset `{asset}`; list them with GET /api/v1/assets")


@router.get("/fleet", response_model=FleetPublic, responses=ERRORS)
def fleet(session: SessionDep, _key: ReadKey) -> FleetPublic:
    """Every asset, most severe first (alarm, warning, ok, unknown), with its latest wear and
    interval, alarm level under its own thresholds, sparkline and acknowledgement."""
    return FleetPublic(items=[FleetItem(**it) for it in fleet_service.overview(session=session)],
                       default_thresholds_mm=trends.THRESHOLDS)


@router.put("/assets/{asset}/thresholds", response_model=FleetItem,
            responses={422: {"model": ErrorPublic}, **ERRORS})
def set_thresholds(body: ThresholdsSet, session: SessionDep, key: AdminKey,
                   asset: AssetId) -> FleetItem:
    """Give the asset its own alarm thresholds (mm): each level rises at `*_rise_mm` and clears
    only below `*_fall_mm` (hysteresis). Noted in the audit trail."""
    begin_write(session)
    th = body.model_dump(exclude={"by"})
    try:
        fleet_crud.set_thresholds(session=session, asset=asset, thresholds=th,
                                  actor=actor_of(body.by, key))
    except LookupError as exc:
        raise HTTPException(404, str(exc)) from exc
    except ValueError as exc:
        raise HTTPException(422, str(exc)) from exc
    return _item(session, asset)


@router.delete("/assets/{asset}/thresholds", response_model=FleetItem, responses=ERRORS)
def reset_thresholds(session: SessionDep, key: AdminKey, asset: AssetId,
                     by: Annotated[str | None, Query(max_length=60)] = None) -> FleetItem:
    """Back to the default thresholds (noted in the audit trail)."""
    begin_write(session)
    try:
        fleet_crud.set_thresholds(session=session, asset=asset, thresholds=None,
                                  actor=actor_of(by, key))
    except LookupError as exc:
        raise HTTPException(404, str(exc)) from exc
    return _item(session, asset)


@router.post("/assets/{asset}/acknowledge", response_model=AuditPublic, status_code=201,
             responses={409: {"model": ErrorPublic}, **ERRORS})
def acknowledge(body: AcknowledgeIn, session: SessionDep, key: IngestKey,
                asset: AssetId) -> AuditPublic:
    """Acknowledge the asset's current warning or alarm (who, when, an optional note). It
    stays acknowledged while the level stays the same."""
    begin_write(session)
    _require_asset(session, asset)
    it = _item(session, asset)
    if it.alarm == "normal":
        raise HTTPException(409, f"asset `{asset}` has no warning or alarm to acknowledge")
    row = fleet_crud.acknowledge(session=session, asset=asset, level=it.alarm,
                                 recording_id=it.last_recording_id,
                                 actor=actor_of(body.by, key), note=body.note)
    return AuditPublic(**fleet_crud.as_dict(row))


@router.get("/assets/{asset}/audit", response_model=AuditList, responses=ERRORS)
def audit(session: SessionDep, _key: ReadKey, asset: AssetId,
          limit: Annotated[int, Query(ge=1, le=1000)] = 100) -> AuditList:
    """The asset's audit trail, newest first: acknowledgements and threshold changes."""
    _require_asset(session, asset)
    return AuditList(items=[AuditPublic(**fleet_crud.as_dict(r)) for r in
                            fleet_crud.audit_trail(session=session, asset=asset, limit=limit)])



