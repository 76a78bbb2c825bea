"""The fleet overview: every asset's alarm level (with its own thresholds), severity, latest
wear with its interval, a short wear history for a sparkline, and its acknowledgement."""

from __future__ import annotations

from typing import Any

from sqlalchemy.orm import Session

from app.crud import assets as assets_crud
from app.crud import fleet as fleet_crud
from app.crud import recordings as rec_crud
from app.services import trends

SEVERITY_ORDER = ("alarm", "warning", "ok", "unknown")  # the fleet table's order
SPARK_POINTS = 30  # newest wear estimates drawn in an asset's sparkline


def severity(level: str, wear_mm: float | None, n_recordings: int) -> str:
    """``alarm`` / ``warning`` from the hysteresis level; ``ok`` with a wear estimate under
    the warning; ``unknown`` without recordings or without a wear estimate."""
    if level in ("alarm", "warning"):
        return level
    return "ok" if n_recordings and wear_mm is not None else "unknown"


def overview(*, session: Session) -> list[dict[str, Any]]:
    """One dict per asset, most severe first (then the most worn first, then by id)."""
    own = fleet_crud.all_thresholds(session=session)
    acks = fleet_crud.last_acknowledgements(session=session)
    out = []
    for a in assets_crud.list_assets(session=session):
        asset = a["asset"]
        th = {**trends.THRESHOLDS, **own.get(asset, {})}
        history = rec_crud.wear_history(session=session, asset=asset)
        levels = trends.alarm_levels([w for _, w in history], thresholds=th)
        level = levels[-1] if levels else "normal"
        last = rec_crud.trend_rows(session=session, asset=asset, features=(), limit=1)
        last_row = last[-1] if last else {}
        wear = last_row.get("wear_mm")
        ack = acks.get(asset)
        acknowledged = (fleet_crud.as_dict(ack) if ack is not None and level != "normal"
                        and ack.level == level else None)
        out.append({
            "asset": asset, "train": a["train"], "car": a["car"],
            "severity": severity(level, wear, len(history)), "alarm": level,
            "condition": last_row.get("condition") or "unknown", "wear_mm": wear,
            "wear_interval_mm": last_row.get("wear_interval_mm"),
            "last_recording_id": last_row.get("recording_id"),
            "last_recorded_at": last_row.get("recorded_at"), "n_recordings": len(history),
            "spark_wear_mm": [w for _, w in history[-SPARK_POINTS:]],
            "thresholds_mm": th, "own_thresholds": asset in own,
            "acknowledged": acknowledged,
        })
    rank = {s: i for i, s in enumerate(SEVERITY_ORDER)}
    out.sort(key=lambda r: (rank[r["severity"]], -(r["wear_mm"] or 0.0), r["asset"]))
    return out
