"""Storage of the fleet's alarm handling: per-asset thresholds and the audit trail."""

from __future__ import annotations

import datetime as dt
from collections.abc import Mapping
from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.core.alarms import THRESHOLDS
from app.db.models import AssetAudit, AssetThresholds, GearboxRow

THRESHOLD_KEYS = tuple(THRESHOLDS)


def check_thresholds(th: Mapping[str, float]) -> None:
    """Raise ValueError unless each level falls below where it rises (the hysteresis) and the
    warning comes before the alarm, all in mm and > 0."""
    missing = [k for k in THRESHOLD_KEYS if k not in th]
    if missing:
        raise ValueError(f"thresholds missing: {', '.join(missing)}")
    if not all(0 < th[k] < 10 for k in THRESHOLD_KEYS):
        raise ValueError("every threshold must be a wear depth between 0 and 10 mm")
    if not th["warning_fall_mm"] < th["warning_rise_mm"]:
        raise ValueError("the warning must clear below where it rises: set "
                         "warning_fall_mm below warning_rise_mm")
    if not th["alarm_fall_mm"] < th["alarm_rise_mm"]:
        raise ValueError("the alarm must clear below where it rises: set alarm_fall_mm "
                         "below alarm_rise_mm")
    if not (th["warning_rise_mm"] < th["alarm_rise_mm"]
            and th["warning_fall_mm"] <= th["alarm_fall_mm"]):
        raise ValueError("the warning must come before the alarm: warning_rise_mm below "
                         "alarm_rise_mm and warning_fall_mm at most alarm_fall_mm")


def _gearbox_id(session: Session, asset: str) -> int | None:
    return session.scalar(select(GearboxRow.id).where(GearboxRow.code == asset))


def thresholds_of(*, session: Session, asset: str) -> dict[str, float] | None:
    """The asset's own thresholds (mm), or None when it uses the defaults."""
    row = session.scalar(select(AssetThresholds).join(
        GearboxRow, GearboxRow.id == AssetThresholds.gearbox_id).where(GearboxRow.code == asset))
    return None if row is None else {k: float(getattr(row, k)) for k in THRESHOLD_KEYS}


def all_thresholds(*, session: Session) -> dict[str, dict[str, float]]:
    """Asset id -> its own thresholds, for every asset that has some."""
    rows = session.execute(select(GearboxRow.code, AssetThresholds).join(
        AssetThresholds, AssetThresholds.gearbox_id == GearboxRow.id)).all()
    return {code: {k: float(getattr(r, k)) for k in THRESHOLD_KEYS} for code, r in rows}


def set_thresholds(*, session: Session, asset: str, thresholds: Mapping[str, float] | None,
                   actor: str) -> None:
    """Store (or with None drop) the asset's thresholds and note it in the audit trail."""
    gid = _gearbox_id(session, asset)
    if gid is None:
        raise LookupError(f"no asset `{asset}`; list them with GET /api/v1/assets")
    before = thresholds_of(session=session, asset=asset)
    row = session.get(AssetThresholds, gid)
    if thresholds is None:
        if row is not None:
            session.delete(row)
    else:
        check_thresholds(thresholds)
        if row is None:
            row = AssetThresholds(gearbox_id=gid, updated_by=actor)
            session.add(row)
        for k in THRESHOLD_KEYS:
            setattr(row, k, float(thresholds[k]))
        row.updated_by, row.updated_at = actor, dt.datetime.now(dt.UTC)
    session.add(AssetAudit(asset_code=asset, action="thresholds", actor=actor,
                           detail={"before": before, "after": dict(thresholds or {}) or None}))
    session.flush()


def acknowledge(*, session: Session, asset: str, level: str, recording_id: int | None,
                actor: str, note: str | None) -> AssetAudit:
    """Record that ``actor`` acknowledged the asset's current alarm ``level``."""
    row = AssetAudit(asset_code=asset, action="acknowledge", level=level,
                     recording_id=recording_id, actor=actor, note=note or None, detail={})
    session.add(row)
    session.flush()
    return row


def record(*, session: Session, asset: str, action: str, actor: str,
           detail: Mapping[str, Any]) -> AssetAudit:
    """One audit entry (e.g. ``gearbox``: the geometry before and after)."""
    row = AssetAudit(asset_code=asset, action=action, actor=actor, detail=dict(detail))
    session.add(row)
    session.flush()
    return row


def audit_trail(*, session: Session, asset: str, limit: int = 100) -> list[AssetAudit]:
    """The asset's audit entries, newest first."""
    return list(session.scalars(select(AssetAudit).where(AssetAudit.asset_code == asset)
                                .order_by(AssetAudit.at.desc(), AssetAudit.id.desc())
                                .limit(limit)))


def last_acknowledgements(*, session: Session) -> dict[str, AssetAudit]:
    """Asset id -> its newest acknowledgement."""
    out: dict[str, AssetAudit] = {}
    for row in session.scalars(select(AssetAudit).where(AssetAudit.action == "acknowledge")
                               .order_by(AssetAudit.at, AssetAudit.id)):
        out[row.asset_code] = row
    return out


def as_dict(row: AssetAudit) -> dict[str, Any]:
    return {"id": row.id, "asset": row.asset_code, "action": row.action, "level": row.level,
            "recording_id": row.recording_id, "actor": row.actor, "note": row.note,
            "detail": row.detail or {}, "at": row.at}
