"""Storage of calibrations: the uploaded recording (by content hash), the record, its result."""

from __future__ import annotations

import zlib
from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.db.models import Calibration, CalibrationInput, GearboxRow, Job, utcnow

ZLIB_LEVEL = 1


def store_input(*, session: Session, content_hash: str, data: bytes) -> None:
    """Keep the recording's bytes (zlib, lossless) under its hash; already stored: no-op."""
    if session.get(CalibrationInput, content_hash) is None:
        session.add(CalibrationInput(content_hash=content_hash, compression="zlib",
                                     size_bytes=len(data),
                                     data=zlib.compress(data, ZLIB_LEVEL)))
        session.flush()


def load_input(*, session: Session, content_hash: str) -> bytes:
    """The stored bytes of a calibration's recording; ``LookupError`` when missing."""
    row = session.get(CalibrationInput, content_hash)
    if row is None:
        raise LookupError(f"the recording {content_hash[:12]}... of this calibration is not "
                          "stored; upload it again")
    return zlib.decompress(row.data) if row.compression == "zlib" else bytes(row.data)


def create_calibration(*, session: Session, gearbox_id: int | None, content_hash: str,
                       filename: str, params: dict[str, Any]) -> Calibration:
    row = Calibration(gearbox_id=gearbox_id, content_hash=content_hash,
                      filename=filename[:255], params=dict(params))
    session.add(row)
    session.flush()
    return row


def get_calibration(*, session: Session, calibration_id: int) -> Calibration | None:
    return session.get(Calibration, calibration_id)


def list_calibrations(*, session: Session, gearbox_id: int | None = None, limit: int = 100,
                      offset: int = 0) -> list[Calibration]:
    q = select(Calibration)
    if gearbox_id is not None:
        q = q.where(Calibration.gearbox_id == gearbox_id)
    return list(session.scalars(q.order_by(Calibration.id.desc()).limit(limit).offset(offset)))


def finish_calibration(*, session: Session, calibration_id: int, result: dict[str, Any],
                       applied: bool) -> None:
    row = session.get(Calibration, calibration_id)
    if row is None:
        raise LookupError(f"no calibration {calibration_id}")
    row.result, row.applied, row.finished_at = result, applied, utcnow()
    session.flush()


def status_of(session: Session, row: Calibration) -> tuple[str, str | None, float]:
    """(status, error, progress) of a calibration: ``done`` once its result is stored, else its
    job's state (``queued`` / ``running`` / ``failed``)."""
    if row.result is not None:
        return "done", None, 1.0
    job = session.get(Job, row.job_id) if row.job_id else None
    if job is None:
        return "failed", "its job is gone; submit the calibration again", 0.0
    status = job.status if job.status != "done" else "running"  # result being written
    return status, job.error, float(job.progress)


def gearbox_code(session: Session, row: Calibration) -> str | None:
    if row.gearbox_id is None:
        return None
    gb = session.get(GearboxRow, row.gearbox_id)
    return gb.code if gb else None
