"""Storage of recordings, their raw bytes and their diagnoses."""

from __future__ import annotations

import datetime as dt
import zlib
from collections.abc import Collection
from pathlib import Path
from typing import Any

from sqlalchemy import func, select
from sqlalchemy.orm import Session, selectinload

from app.crud import blobfiles
from app.db.models import Diagnosis, RecordingBlob, RecordingRow, as_utc

# zlib level 1: ~3x on CSV text for a few ms; the bytes come back identical (lossless).
BLOB_ZLIB_LEVEL = 1


def find_recording(*, session: Session, content_hash: str, asset: str | None
                   ) -> RecordingRow | None:
    return session.scalar(select(RecordingRow).where(RecordingRow.content_hash == content_hash,
                                                  RecordingRow.asset_code == (asset or ""))
                          .options(selectinload(RecordingRow.diagnoses)))


def get_recording(*, session: Session, recording_id: int) -> RecordingRow | None:
    return session.scalar(select(RecordingRow).where(RecordingRow.id == recording_id)
                          .options(selectinload(RecordingRow.diagnoses)))


def list_recordings(*, session: Session, asset: str | None = None, limit: int = 100,
                    offset: int = 0) -> list[RecordingRow]:
    q = select(RecordingRow).options(selectinload(RecordingRow.diagnoses))
    if asset is not None:
        q = q.where(RecordingRow.asset_code == asset)
    return list(session.scalars(q.order_by(RecordingRow.recorded_at.desc(), RecordingRow.id.desc())
                                .limit(limit).offset(offset)))


def create_recording(*, session: Session, content_hash: str, data: bytes, asset: str | None,
                     gearbox_id: int | None, filename: str, fs_hz: float, n_samples: int,
                     channel: str | None, units: str, rpm: float | None,
                     torque_nm: float | None, recorded_at: dt.datetime | None,
                     source: str, warnings: list[str], meta: dict[str, Any],
                     diagnosis: dict[str, Any], compression: str = "none",
                     blob_file: str | None = None,
                     odometer_km: float | None = None) -> RecordingRow:
    """Insert a recording, its raw bytes (as sent, or zlib: lossless either way) and its
    diagnosis (flush, no commit: the caller's transaction makes the three one unit).

    ``blob_file`` names the file :func:`app.crud.blobfiles.put` stored the bytes in
    (compressed as ``compression`` says); then the row holds the name, not the bytes.
    """
    rec = RecordingRow(content_hash=content_hash, asset_code=asset or "", gearbox_id=gearbox_id,
                    filename=filename[:255], size_bytes=len(data), fs_hz=float(fs_hz),
                    n_samples=int(n_samples), channel=channel, units=units, rpm=rpm,
                    torque_nm=torque_nm, source=source, warnings=list(warnings), meta=meta,
                    odometer_km=odometer_km)
    if recorded_at is not None:
        rec.recorded_at = as_utc(recorded_at)  # the instant as it will be read back
    if blob_file is not None:
        rec.blob = RecordingBlob(compression=compression, data=None, file_name=blob_file)
    elif compression == "zlib":
        rec.blob = RecordingBlob(compression="zlib", data=zlib.compress(data, BLOB_ZLIB_LEVEL))
    elif compression == "none":
        rec.blob = RecordingBlob(compression="none", data=data)
    else:
        raise ValueError(f"`compression` must be none or zlib, got {compression!r}")
    wi = diagnosis.get("wear_mm")
    rec.diagnoses.append(Diagnosis(
        model_version=str(diagnosis.get("model_version", "unversioned")),
        wear_mm=float(wi) if wi is not None else None,
        condition=str(diagnosis.get("condition", "unknown")),
        motion=diagnosis.get("motion"), mesh_hz=diagnosis.get("mesh_hz"), result=diagnosis))
    session.add(rec)
    session.flush()
    return rec


def store_blob_file(*, blob_dir: Path, digest: str, data: bytes, compression: str) -> str:
    """Write an upload to the file store under ``blob_dir`` (before the write transaction);
    the name to give :func:`create_recording` as ``blob_file``."""
    return blobfiles.put(blob_dir, digest, data, compression=compression,
                         zlib_level=BLOB_ZLIB_LEVEL)


def stage_blob_file(*, blob_dir: Path, digest: str, data: bytes,
                    compression: str) -> blobfiles.Staged:
    """:func:`store_blob_file` in two steps: the bytes written and fsynced under a temporary
    name now (``blobfiles.finish`` names them, ``blobfiles.discard`` removes them)."""
    return blobfiles.stage(blob_dir, digest, data, compression=compression,
                           zlib_level=BLOB_ZLIB_LEVEL)


def recording_bytes(*, session: Session, recording_id: int, blob_root: Path) -> bytes:
    """The uploaded file, byte for byte (``blob_root``: where file-stored uploads are)."""
    blob = session.get(RecordingBlob, recording_id)
    if blob is None:
        raise LookupError(f"recording {recording_id} has no stored samples")
    if blob.file_name is not None:
        return blobfiles.get(blob_root, blob.file_name)
    assert blob.data is not None
    return zlib.decompress(blob.data) if blob.compression == "zlib" else bytes(blob.data)


def latest_diagnosis(rec: RecordingRow) -> Diagnosis | None:
    return rec.diagnoses[-1] if rec.diagnoses else None


def _latest_diagnoses(asset: str):  # noqa: ANN202 - a SQLAlchemy subquery
    """The newest diagnosis id of each of the asset's recordings."""
    return (select(func.max(Diagnosis.id).label("id"))
            .join(RecordingRow, Diagnosis.recording_id == RecordingRow.id)
            .where(RecordingRow.asset_code == asset)
            .group_by(Diagnosis.recording_id).subquery())


def wear_history(*, session: Session, asset: str) -> list[tuple[int, float | None]]:
    """``(recording id, wear estimate of its latest diagnosis)`` of every recording of an
    asset, oldest first: two numbers per recording, for the alarm hysteresis over the whole
    history."""
    last = _latest_diagnoses(asset)
    return [tuple(r) for r in session.execute(
        select(RecordingRow.id, Diagnosis.wear_mm).join(last, last.c.id == Diagnosis.id)
        .join(RecordingRow, Diagnosis.recording_id == RecordingRow.id)
        .order_by(RecordingRow.recorded_at, RecordingRow.id))]


def trend_rows(*, session: Session, asset: str, features: tuple[str, ...],
               limit: int) -> list[dict[str, Any]]:
    """The newest ``limit`` recordings of an asset with their latest diagnosis, oldest first.

    Only the trend's columns are read (the wear interval and ``features`` values are taken out
    of the stored diagnosis by the database), so a trend costs the same memory however long
    the asset's history is: loading whole rows made the server's memory and latency grow with
    every stored recording under load (``bench/bench_load.py``, docs/reliability.md).
    """
    last = _latest_diagnoses(asset)
    cols = [RecordingRow.id, RecordingRow.recorded_at, Diagnosis.wear_mm, Diagnosis.condition,
            Diagnosis.motion, Diagnosis.result["wear_interval_mm"]]
    cols += [Diagnosis.result[("features", k)].as_float() for k in features]
    rows = session.execute(
        select(*cols).join(last, last.c.id == Diagnosis.id)
        .join(RecordingRow, Diagnosis.recording_id == RecordingRow.id)
        .order_by(RecordingRow.recorded_at.desc(), RecordingRow.id.desc()).limit(limit)).all()
    out = []
    for r in reversed(rows):
        rid, t, wear, cond, motion, interval, *vals = r
        out.append({"recording_id": rid, "recorded_at": t, "wear_mm": wear, "condition": cond,
                    "motion": motion, "wear_interval_mm": interval,
                    "features": dict(zip(features, vals, strict=True))})
    return out


def odometer_conflict(*, session: Session, asset: str, recorded_at: dt.datetime,
                      odometer_km: float) -> RecordingRow | None:
    """A recording of ``asset`` whose odometer reading contradicts ``odometer_km`` at
    ``recorded_at``: recorded earlier with more km, or later with fewer; None when the
    readings agree (the odometer never runs backwards)."""
    return session.scalar(
        select(RecordingRow).where(
            RecordingRow.asset_code == asset, RecordingRow.odometer_km.is_not(None),
            ((RecordingRow.recorded_at < recorded_at) & (RecordingRow.odometer_km > odometer_km))
            | ((RecordingRow.recorded_at > recorded_at) & (RecordingRow.odometer_km < odometer_km)))
        .order_by(RecordingRow.recorded_at).limit(1))


def assets_with_odometer(*, session: Session) -> set[str]:
    """The assets with at least one odometer reading."""
    return set(session.scalars(select(RecordingRow.asset_code).where(
        RecordingRow.odometer_km.is_not(None), RecordingRow.asset_code != "").distinct()))


def prognosis_histories(*, session: Session, assets: Collection[str]
                        ) -> dict[str, list[dict[str, Any]]]:
    """Every recording of the ``assets`` (one query) with its latest diagnosis' wear
    estimate, oldest first, by asset: what the prognosis fits (``recording_id, recorded_at,
    odometer_km, rpm, torque_nm, wear_mm, wear_interval_mm, condition``)."""
    if not assets:
        return {}
    last = (select(func.max(Diagnosis.id).label("id"))
            .join(RecordingRow, Diagnosis.recording_id == RecordingRow.id)
            .where(RecordingRow.asset_code.in_(sorted(assets)))
            .group_by(Diagnosis.recording_id).subquery())
    rows = session.execute(
        select(RecordingRow.asset_code, RecordingRow.id, RecordingRow.recorded_at,
               RecordingRow.odometer_km, RecordingRow.rpm, RecordingRow.torque_nm,
               Diagnosis.wear_mm,
               Diagnosis.condition, Diagnosis.result["wear_interval_mm"],
               Diagnosis.result["torque_nm"].as_float())
        .join(last, last.c.id == Diagnosis.id)
        .join(RecordingRow, Diagnosis.recording_id == RecordingRow.id)
        .order_by(RecordingRow.recorded_at, RecordingRow.id)).all()
    out: dict[str, list[dict[str, Any]]] = {}
    for code, rid, t, km, rpm, tq, wear, cond, interval, diag_tq in rows:
        out.setdefault(code, []).append(
            {"recording_id": rid, "recorded_at": t, "odometer_km": km, "rpm": rpm,
             "torque_nm": tq if tq is not None else diag_tq, "wear_mm": wear,
             "wear_interval_mm": interval, "condition": cond})
    return out
