"""SQLAlchemy 2 ORM models of GearWatch (the same schema on sqlite and PostgreSQL).

The schema is created and evolved only by the Alembic migrations in ``app/db/migrations``;
these classes describe it for the ORM. Times are UTC, timezone-aware.
"""

from __future__ import annotations

import datetime as dt
from typing import Any

from sqlalchemy import (
    JSON,
    BigInteger,
    Boolean,
    DateTime,
    Float,
    ForeignKey,
    Index,
    Integer,
    LargeBinary,
    String,
    Text,
    TypeDecorator,
    UniqueConstraint,
)
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column, relationship


def utcnow() -> dt.datetime:
    return dt.datetime.now(dt.UTC)


class UTCDateTime(TypeDecorator[dt.datetime]):
    """A point in time, stored in UTC and read back as an aware UTC datetime.

    sqlite has no time zone type: SQLAlchemy wrote an aware value's wall time and dropped its
    offset (12:00+02:00 was stored as 12:00, read back naive), so instants given with
    different offsets were misordered and came back without ``Z``. Every value is converted to
    UTC before it is bound (a naive one is taken as UTC) and every value read is aware UTC, on
    sqlite and PostgreSQL alike (``timestamptz`` there, read in the session's zone).
    """

    impl = DateTime(timezone=True)
    cache_ok = True

    def process_bind_param(self, value: dt.datetime | None, dialect: Any) -> dt.datetime | None:
        return None if value is None else as_utc(value)

    def process_result_value(self, value: dt.datetime | None,
                             dialect: Any) -> dt.datetime | None:
        return None if value is None else as_utc(value)


def as_utc(t: dt.datetime) -> dt.datetime:
    """``t`` as an aware UTC datetime (a naive ``t`` is taken to be UTC already)."""
    return t.replace(tzinfo=dt.UTC) if t.tzinfo is None else t.astimezone(dt.UTC)


class Base(DeclarativeBase):
    type_annotation_map = {dict[str, Any]: JSON, list[Any]: JSON, dt.datetime: UTCDateTime()}


class Train(Base):
    __tablename__ = "trains"
    id: Mapped[int] = mapped_column(primary_key=True)
    code: Mapped[str] = mapped_column(String(100), unique=True)
    cars: Mapped[list[Car]] = relationship(back_populates="train")


class Car(Base):
    __tablename__ = "cars"
    __table_args__ = (UniqueConstraint("train_id", "code", name="uq_car_train_code"),)
    id: Mapped[int] = mapped_column(primary_key=True)
    train_id: Mapped[int] = mapped_column(ForeignKey("trains.id", ondelete="CASCADE"))
    code: Mapped[str] = mapped_column(String(100))
    train: Mapped[Train] = relationship(back_populates="cars")
    gearboxes: Mapped[list[GearboxRow]] = relationship(back_populates="car")


class GearboxRow(Base):
    """A monitored gearbox: the asset id of the API, with its gear geometry."""

    __tablename__ = "gearboxes"
    id: Mapped[int] = mapped_column(primary_key=True)
    code: Mapped[str] = mapped_column(String(100), unique=True)  # the public asset id
    car_id: Mapped[int | None] = mapped_column(ForeignKey("cars.id", ondelete="SET NULL"))
    # dotted overrides of simulator.params.GearboxRow, e.g. {"gear_pair.teeth_pinion": 36}
    geometry: Mapped[dict[str, Any]] = mapped_column(default=dict)
    model_hash: Mapped[str] = mapped_column(String(64))  # of geometry and calibrated effects
    # the calibrated model (closed loop): effect name -> parameters, and the
    # calibration that set them; {} / None = the uncalibrated (paper) model
    effects: Mapped[dict[str, Any]] = mapped_column(default=dict)
    calibration_id: Mapped[int | None] = mapped_column(Integer)
    # the recording marked healthy: diagnoses match features relative to it
    baseline_recording_id: Mapped[int | None] = mapped_column(Integer)
    # the asset's current twin (the newest :class:`AssetTwin`); None = the file model above
    twin_id: Mapped[int | None] = mapped_column(Integer)
    created_at: Mapped[dt.datetime] = mapped_column(default=utcnow)
    car: Mapped[Car | None] = relationship(back_populates="gearboxes")
    twin: Mapped[AssetTwin | None] = relationship(
        primaryjoin="foreign(GearboxRow.twin_id) == AssetTwin.id", viewonly=True,
        lazy="select")


class AssetTwin(Base):
    """One version of an asset's twin (``POST /api/v1/assets/{id}/baseline``): the gearbox
    file (TOML) fitted on a healthy recording, and the file it was fitted from. Versions
    count 1, 2, ... per asset; the asset's ``twin_id`` names the one its analyses use."""

    __tablename__ = "asset_twins"
    __table_args__ = (UniqueConstraint("gearbox_id", "version", name="uq_twin_version"),)
    id: Mapped[int] = mapped_column(primary_key=True)
    gearbox_id: Mapped[int] = mapped_column(ForeignKey("gearboxes.id", ondelete="CASCADE"),
                                            index=True)
    version: Mapped[int] = mapped_column(Integer)
    recording_id: Mapped[int] = mapped_column(Integer)  # the healthy recording fitted
    job_id: Mapped[str | None] = mapped_column(String(36))
    gearbox_toml: Mapped[str] = mapped_column(Text)  # the twin's gearbox file
    design_toml: Mapped[str] = mapped_column(Text)  # the gearbox file it was fitted from
    model_hash: Mapped[str] = mapped_column(String(64))  # of the twin (no calibrated effects)
    # error before/after, fitted parameters, operating point (the `baseline --json` keys)
    result: Mapped[dict[str, Any]] = mapped_column(default=dict)
    created_at: Mapped[dt.datetime] = mapped_column(default=utcnow)


class RecordingRow(Base):
    """Metadata of one ingested recording; the raw bytes live in :class:`RecordingBlob`."""

    __tablename__ = "recordings"
    __table_args__ = (UniqueConstraint("content_hash", "asset_code",
                                       name="uq_recording_hash_asset"),
                      Index("ix_recordings_asset_time", "asset_code", "recorded_at"))
    id: Mapped[int] = mapped_column(primary_key=True)
    content_hash: Mapped[str] = mapped_column(String(64), index=True)  # sha256 of the file
    asset_code: Mapped[str] = mapped_column(String(100), default="")  # "" = no asset
    gearbox_id: Mapped[int | None] = mapped_column(ForeignKey("gearboxes.id"), index=True)
    filename: Mapped[str] = mapped_column(String(255))
    size_bytes: Mapped[int] = mapped_column(Integer)
    fs_hz: Mapped[float] = mapped_column(Float)
    n_samples: Mapped[int] = mapped_column(Integer)
    channel: Mapped[str | None] = mapped_column(String(100))
    units: Mapped[str] = mapped_column(String(10))
    rpm: Mapped[float | None] = mapped_column(Float)
    torque_nm: Mapped[float | None] = mapped_column(Float)
    recorded_at: Mapped[dt.datetime] = mapped_column(default=utcnow, index=True)
    odometer_km: Mapped[float | None] = mapped_column(Float)  # the train's reading, km
    created_at: Mapped[dt.datetime] = mapped_column(default=utcnow)
    source: Mapped[str] = mapped_column(String(20), default="api")  # api | batch
    warnings: Mapped[list[Any]] = mapped_column(default=list)
    meta: Mapped[dict[str, Any]] = mapped_column(default=dict)
    blob: Mapped[RecordingBlob] = relationship(cascade="all, delete-orphan", lazy="raise")
    diagnoses: Mapped[list[Diagnosis]] = relationship(back_populates="recording",
                                                      order_by="Diagnosis.id")


class RecordingBlob(Base):
    """The uploaded file itself, byte for byte (lossless), optionally zlib-compressed: in
    ``data``, or in the file ``file_name`` under ``DATA_DIR/blobs`` (app.crud.blobfiles)."""

    __tablename__ = "recording_blobs"
    recording_id: Mapped[int] = mapped_column(
        ForeignKey("recordings.id", ondelete="CASCADE"), primary_key=True)
    compression: Mapped[str] = mapped_column(String(10), default="none")  # none | zlib
    data: Mapped[bytes | None] = mapped_column(LargeBinary, nullable=True)
    file_name: Mapped[str | None] = mapped_column(String(80), nullable=True)


class Diagnosis(Base):
    __tablename__ = "diagnoses"
    id: Mapped[int] = mapped_column(primary_key=True)
    recording_id: Mapped[int] = mapped_column(
        ForeignKey("recordings.id", ondelete="CASCADE"), index=True)
    model_version: Mapped[str] = mapped_column(String(100))
    wear_mm: Mapped[float | None] = mapped_column(Float)
    condition: Mapped[str] = mapped_column(String(20))
    motion: Mapped[str | None] = mapped_column(String(20))
    mesh_hz: Mapped[float | None] = mapped_column(Float)
    result: Mapped[dict[str, Any]] = mapped_column()  # the full `diagnose --json` object
    created_at: Mapped[dt.datetime] = mapped_column(default=utcnow)
    recording: Mapped[RecordingRow] = relationship(back_populates="diagnoses")


class Calibration(Base):
    """One closed-loop calibration, run as a ``calibration`` job; its recording is the
    :class:`CalibrationInput` with the same ``content_hash``."""

    __tablename__ = "calibrations"
    id: Mapped[int] = mapped_column(primary_key=True)
    gearbox_id: Mapped[int | None] = mapped_column(ForeignKey("gearboxes.id"), index=True)
    content_hash: Mapped[str] = mapped_column(String(64))
    job_id: Mapped[str | None] = mapped_column(String(36), index=True)
    filename: Mapped[str] = mapped_column(String(255), default="")
    # operating point and reader options given with the file (rpm, torque_nm, fs_hz, units)
    params: Mapped[dict[str, Any]] = mapped_column(default=dict)
    # None until the job has run; then the `calibrate --json` object
    result: Mapped[dict[str, Any] | None] = mapped_column(JSON(none_as_null=True),
                                                          nullable=True)
    applied: Mapped[bool] = mapped_column(Boolean, default=False)  # became the asset's model
    created_at: Mapped[dt.datetime] = mapped_column(default=utcnow)
    finished_at: Mapped[dt.datetime | None] = mapped_column()


class CalibrationInput(Base):
    """The recording a calibration runs on, byte for byte (zlib, lossless), by content hash:
    a queued calibration survives a restart of the service."""

    __tablename__ = "calibration_inputs"
    content_hash: Mapped[str] = mapped_column(String(64), primary_key=True)
    compression: Mapped[str] = mapped_column(String(10), default="zlib")  # none | zlib
    size_bytes: Mapped[int] = mapped_column(Integer)
    data: Mapped[bytes] = mapped_column(LargeBinary)
    created_at: Mapped[dt.datetime] = mapped_column(default=utcnow)


class LibrarySignature(Base):
    """One reference signature of the wear library (filled by the library builder)."""

    __tablename__ = "library_signatures"
    __table_args__ = (UniqueConstraint("model_hash", "wear_mm", "rpm", "torque_nm",
                                       name="uq_signature_point"),)
    id: Mapped[int] = mapped_column(primary_key=True)
    model_hash: Mapped[str] = mapped_column(String(64), index=True)
    wear_mm: Mapped[float] = mapped_column(Float)
    rpm: Mapped[float] = mapped_column(Float)
    torque_nm: Mapped[float] = mapped_column(Float)
    features: Mapped[dict[str, Any]] = mapped_column()
    spread: Mapped[dict[str, Any]] = mapped_column(default=dict)
    spectrum: Mapped[dict[str, Any]] = mapped_column(default=dict)
    created_at: Mapped[dt.datetime] = mapped_column(default=utcnow)


class Job(Base):
    """A background job (simulation, library build ...) with persisted progress 0..1."""

    __tablename__ = "jobs"
    id: Mapped[str] = mapped_column(String(36), primary_key=True)
    kind: Mapped[str] = mapped_column(String(30))
    status: Mapped[str] = mapped_column(String(12), index=True)  # queued|running|done|failed
    progress: Mapped[float] = mapped_column(Float, default=0.0)
    params: Mapped[dict[str, Any]] = mapped_column(default=dict)
    result: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)
    error: Mapped[str | None] = mapped_column(Text)
    attempts: Mapped[int] = mapped_column(Integer, default=0)
    lease_owner: Mapped[str | None] = mapped_column(String(100))
    heartbeat_at: Mapped[dt.datetime | None] = mapped_column()
    created_at: Mapped[dt.datetime] = mapped_column(default=utcnow)
    updated_at: Mapped[dt.datetime] = mapped_column(default=utcnow)


class ApiKey(Base):
    """An API key: only a SHA-256 of the secret is stored, never the key itself."""

    __tablename__ = "api_keys"
    id: Mapped[int] = mapped_column(primary_key=True)
    prefix: Mapped[str] = mapped_column(String(16), unique=True)  # public lookup part
    key_hash: Mapped[str] = mapped_column(String(64))
    role: Mapped[str] = mapped_column(String(10))  # read | ingest | admin
    name: Mapped[str] = mapped_column(String(100), default="")
    created_at: Mapped[dt.datetime] = mapped_column(default=utcnow)
    revoked_at: Mapped[dt.datetime | None] = mapped_column()


class BatchRun(Base):
    __tablename__ = "batch_runs"
    id: Mapped[int] = mapped_column(primary_key=True)
    directory: Mapped[str] = mapped_column(Text)
    started_at: Mapped[dt.datetime] = mapped_column(default=utcnow)
    finished_at: Mapped[dt.datetime | None] = mapped_column()
    report: Mapped[dict[str, Any]] = mapped_column(default=dict)
    # "host:pid:start" of the process running it: a later run closes it once that is gone
    owner: Mapped[str | None] = mapped_column(String(300))


class BatchLedger(Base):
    """Exactly-once ledger of the batch runner: one row per file content ever processed."""

    __tablename__ = "batch_ledger"
    content_hash: Mapped[str] = mapped_column(String(64), primary_key=True)
    filename: Mapped[str] = mapped_column(Text)
    status: Mapped[str] = mapped_column(String(10))  # done | rejected
    reason: Mapped[str | None] = mapped_column(Text)
    recording_id: Mapped[int | None] = mapped_column(ForeignKey("recordings.id"))
    run_id: Mapped[int | None] = mapped_column(ForeignKey("batch_runs.id"))
    processed_at: Mapped[dt.datetime] = mapped_column(default=utcnow)


class BatchFile(Base):
    """A file of an inbox as last seen (name, size, mtime, its sidecar's) and the ledger key
    its content had: a file unchanged since is skipped without being read."""

    __tablename__ = "batch_files"
    directory: Mapped[str] = mapped_column(Text, primary_key=True)
    filename: Mapped[str] = mapped_column(Text, primary_key=True)
    size_bytes: Mapped[int] = mapped_column(BigInteger)
    mtime_ns: Mapped[int] = mapped_column(BigInteger)
    sidecar: Mapped[str] = mapped_column(String(64), default="")  # "size:mtime_ns" or ""
    ledger_key: Mapped[str] = mapped_column(String(64))
    seen_at: Mapped[dt.datetime] = mapped_column(default=utcnow)


class RecordingAnalysis(Base):
    """The dashboard's analysis of a recording (``GET /recordings/{id}/analysis``), computed
    once on its first read and kept: ``key`` names what it depends on (code version, sample
    cap, mesh frequency, teeth)."""

    __tablename__ = "recording_analyses"
    recording_id: Mapped[int] = mapped_column(
        ForeignKey("recordings.id", ondelete="CASCADE"), primary_key=True)
    key: Mapped[str] = mapped_column(String(64), primary_key=True)
    result: Mapped[dict[str, Any]] = mapped_column()
    created_at: Mapped[dt.datetime] = mapped_column(default=utcnow)


class ReferenceLibrary(Base):
    """One reference-signature library: its grid and how it was built. Its signatures
    are the :class:`LibrarySignature` rows with ``model_hash == key``."""

    __tablename__ = "reference_libraries"
    key: Mapped[str] = mapped_column(String(64), primary_key=True)  # diagnostics.library_key
    asset_code: Mapped[str] = mapped_column(String(100), default="", index=True)  # "" = reference
    status: Mapped[str] = mapped_column(String(12), default="building")  # building | complete
    grid: Mapped[dict[str, Any]] = mapped_column()
    settings: Mapped[dict[str, Any]] = mapped_column(default=dict)
    gearbox: Mapped[dict[str, Any]] = mapped_column(default=dict)
    meta: Mapped[dict[str, Any]] = mapped_column(default=dict)
    created_at: Mapped[dt.datetime] = mapped_column(default=utcnow)
    updated_at: Mapped[dt.datetime] = mapped_column(default=utcnow)


class AssetThresholds(Base):
    """An asset's own alarm thresholds (mm; rise and fall of each level: the hysteresis).
    Without a row the defaults of ``app.services.trends`` hold."""

    __tablename__ = "asset_thresholds"
    gearbox_id: Mapped[int] = mapped_column(ForeignKey("gearboxes.id", ondelete="CASCADE"),
                                            primary_key=True)
    warning_rise_mm: Mapped[float] = mapped_column(Float)
    warning_fall_mm: Mapped[float] = mapped_column(Float)
    alarm_rise_mm: Mapped[float] = mapped_column(Float)
    alarm_fall_mm: Mapped[float] = mapped_column(Float)
    updated_by: Mapped[str] = mapped_column(String(100))
    updated_at: Mapped[dt.datetime] = mapped_column(default=utcnow)


class AssetAudit(Base):
    """The audit trail of an asset: alarms acknowledged and thresholds changed, who and when."""

    __tablename__ = "asset_audit"
    __table_args__ = (Index("ix_asset_audit_asset_at", "asset_code", "at"),)
    id: Mapped[int] = mapped_column(primary_key=True)
    asset_code: Mapped[str] = mapped_column(String(100))
    action: Mapped[str] = mapped_column(String(40))  # "acknowledge" | "thresholds"
    level: Mapped[str | None] = mapped_column(String(20))  # alarm level acknowledged
    recording_id: Mapped[int | None] = mapped_column(Integer)  # newest recording then
    actor: Mapped[str] = mapped_column(String(100))  # name given, and the key's prefix
    note: Mapped[str | None] = mapped_column(Text)
    detail: Mapped[dict[str, Any]] = mapped_column(default=dict)
    at: Mapped[dt.datetime] = mapped_column(default=utcnow)
