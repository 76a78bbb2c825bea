"""Storage of recordings, their raw bytes and their diagnoses."""

from __future__ import annotations

import datetime as dt
import zlib
from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session, selectinload

from app.db.models import Diagnosis, Recording, RecordingBlob

# zlib level 1: ~3x on CSV text for a few ms; the bytes come back identical (lossless).
BLOB_ZLIB_LEVEL = 1


def find_recording(*, session: Session, content_hash: str, asset: str | None) -> Recording | None:
    return session.scalar(select(Recording).where(Recording.content_hash == content_hash,
                                                  Recording.asset_code == (asset or ""))
                          .options(selectinload(Recording.diagnoses)))


def get_recording(*, session: Session, recording_id: int) -> Recording | None:
    return session.scalar(select(Recording).where(Recording.id == recording_id)
                          .options(selectinload(Recording.diagnoses)))


def list_recordings(*, session: Session, asset: str | None = None, limit: int = 100,
                    offset: int = 0) -> list[Recording]:
    q = select(Recording).options(selectinload(Recording.diagnoses))
    if asset is not None:
        q = q.where(Recording.asset_code == asset)
    return list(session.scalars(q.order_by(Recording.recorded_at.desc(), Recording.id.desc())
                                .limit(limit).offset(offset)))


def create_recording(*, session: Session, content_hash: str, data: bytes, asset: str | None,
                     gearbox_id: int | None, filename: str, fs_hz: float, n_samples: int,
                     channel: str | None, units: str, rpm: float | None,
                     torque_nm: float | None, recorded_at: dt.datetime | None,
                     source: str, warnings: list[str], meta: dict[str, Any],
                     diagnosis: dict[str, Any]) -> Recording:
    """Insert a recording, its raw bytes (zlib, lossless) and its diagnosis (flush, no commit:
    the caller's transaction makes the three one unit)."""
    rec = Recording(content_hash=content_hash, asset_code=asset or "", gearbox_id=gearbox_id,
                    filename=filename[:255], size_bytes=len(data), fs_hz=float(fs_hz),
                    n_samples=int(n_samples), channel=channel, units=units, rpm=rpm,
                    torque_nm=torque_nm, source=source, warnings=list(warnings), meta=meta)
    if recorded_at is not None:
        rec.recorded_at = recorded_at
    rec.blob = RecordingBlob(compression="zlib", data=zlib.compress(data, BLOB_ZLIB_LEVEL))
    wi = diagnosis.get("wear_mm")
    rec.diagnoses.append(Diagnosis(
        model_version=str(diagnosis.get("model_version", "unversioned")),
        wear_mm=float(wi) if wi is not None else None,
        condition=str(diagnosis.get("condition", "unknown")),
        motion=diagnosis.get("motion"), mesh_hz=diagnosis.get("mesh_hz"), result=diagnosis))
    session.add(rec)
    session.flush()
    return rec


def recording_bytes(*, session: Session, recording_id: int) -> bytes:
    """The uploaded file, byte for byte."""
    blob = session.get(RecordingBlob, recording_id)
    if blob is None:
        raise LookupError(f"recording {recording_id} has no stored samples")
    return zlib.decompress(blob.data) if blob.compression == "zlib" else bytes(blob.data)


def latest_diagnosis(rec: Recording) -> Diagnosis | None:
    return rec.diagnoses[-1] if rec.diagnoses else None


def trend_rows(*, session: Session, asset: str) -> list[tuple[Recording, Diagnosis]]:
    """(recording, latest diagnosis) of an asset, oldest first."""
    rows = session.execute(
        select(Recording, Diagnosis).join(Diagnosis, Diagnosis.recording_id == Recording.id)
        .where(Recording.asset_code == asset)
        .order_by(Recording.recorded_at, Recording.id, Diagnosis.id)).all()
    latest: dict[int, tuple[Recording, Diagnosis]] = {}
    for rec, diag in rows:
        latest[rec.id] = (rec, diag)
    return list(latest.values())
