"""Pydantic models of the REST API (``XxxCreate`` in, ``XxxPublic`` out)."""

from __future__ import annotations

import datetime as dt
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field, field_validator, model_validator

Role = Literal["read", "ingest", "admin"]
ASSET_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_.:-]{0,99}$"
# largest id/offset a database INTEGER holds (sqlite and PostgreSQL BIGINT): larger ones are 422
DB_INT_MAX = 2**63 - 1


class ErrorPublic(BaseModel):
    detail: str = Field(description="what was wrong and how to fix it")


class Health(BaseModel):
    status: Literal["ok"]


class DiagnosisPublic(BaseModel):
    """The ``diagnose --json`` object of interfaces.md (more keys may be present)."""

    model_config = ConfigDict(extra="allow")
    wear_mm: float | None = None
    wear_interval_mm: list[float] | None = None
    condition: str
    motion: str | None = None
    mesh_hz: float | None = None
    features: dict[str, Any] = Field(default_factory=dict)
    model_version: str


class RecordingPublic(BaseModel):
    id: int
    asset: str | None
    filename: str
    content_hash: str = Field(description="sha256 of the uploaded file, hex")
    size_bytes: int
    fs_hz: float
    n_samples: int
    channel: str | None
    units: str
    rpm: float | None
    torque_nm: float | None
    recorded_at: dt.datetime
    odometer_km: float | None = Field(default=None, description="odometer reading, km")
    created_at: dt.datetime
    source: str
    warnings: list[str]
    diagnosis: DiagnosisPublic | None


class RecordingList(BaseModel):
    items: list[RecordingPublic]


class SpectrumPublic(BaseModel):
    model_config = ConfigDict(extra="allow")
    recording_id: int
    freq_hz: list[float]
    amplitude: list[float]


class AssetCreate(BaseModel):
    asset: str = Field(pattern=ASSET_PATTERN, description="gearbox id used by recordings")
    train: str | None = Field(default=None, min_length=1, max_length=100)
    car: str | None = Field(default=None, min_length=1, max_length=100)
    geometry: dict[str, float | int] = Field(
        default_factory=dict,
        description="dotted overrides of the reference gearbox, e.g. "
                    "{\"gear_pair.teeth_pinion\": 23}")

    @field_validator("car")
    @classmethod
    def _car_needs_train(cls, v: str | None, info: Any) -> str | None:
        if v is not None and not info.data.get("train"):
            raise ValueError("`car` needs `train` (train -> car -> gearbox)")
        return v


class AssetPublic(BaseModel):
    asset: str
    train: str | None
    car: str | None
    geometry: dict[str, Any]
    model_hash: str
    created_at: dt.datetime
    n_recordings: int = 0
    last_condition: str | None = None
    last_wear_mm: float | None = None
    last_recorded_at: dt.datetime | None = None
    calibrated_effects: dict[str, Any] = Field(
        default_factory=dict, description="the calibrated model's extra effects (name -> "
        "parameters), set by an accepted calibration; {} = the uncalibrated model")
    calibration_id: int | None = Field(default=None,
                                       description="the calibration that set them")
    baseline_recording_id: int | None = Field(
        default=None, description="the recording marked healthy: wear is matched on features "
        "relative to it (PUT /api/v1/assets/{asset}/baseline)")
    twin_version: int | None = Field(
        default=None, description="the version of the asset's twin its analyses use (POST "
        "/api/v1/assets/{asset}/baseline); null = the gearbox file model (reference and "
        "geometry)")
    library: dict[str, Any] | None = Field(
        default=None, description="the current model's reference library: key and status "
        "(complete | building | absent); shown by GET /api/v1/assets/{asset}")
    km_to_limit: float | None = Field(
        default=None, description="median km left until the wear reaches the severe "
        "threshold (GET /api/v1/assets/{asset}/prognosis), from the latest odometer reading; "
        "null when there is no prognosis")


class AssetList(BaseModel):
    items: list[AssetPublic]


class TrendPoint(BaseModel):
    recording_id: int
    recorded_at: dt.datetime
    wear_mm: float | None
    wear_interval_mm: list[float] | None
    condition: str
    motion: str | None
    features: dict[str, float | None]
    alarm: str


class TrendPublic(BaseModel):
    asset: str
    alarm: Literal["normal", "warning", "alarm"]
    thresholds_mm: dict[str, float]
    n_recordings: int = Field(description="recordings in the asset's history; `points` holds "
                              "the newest `limit` of them")
    points: list[TrendPoint]


class CalibrationPublic(BaseModel):
    """The ``calibrate --json`` object of interfaces.md."""

    model_config = ConfigDict(extra="allow")
    metric: str
    error_before: float
    error_after: float
    effects_added: list[dict[str, Any]]
    candidates: list[dict[str, Any]]


class CalibrationRecord(BaseModel):
    """A stored calibration: its job's state until it has run, then its result."""

    id: int
    asset: str | None
    status: Literal["queued", "running", "done", "failed"]
    progress: float = Field(ge=0, le=1)
    error: str | None
    job_id: str | None
    filename: str
    content_hash: str = Field(description="sha256 of the uploaded recording, hex")
    params: dict[str, Any] = Field(description="rpm, torque_nm, fs_hz, units given with it")
    applied: bool = Field(description="its effects became the asset's calibrated model")
    created_at: dt.datetime
    finished_at: dt.datetime | None
    result: CalibrationPublic | None = Field(description="the `calibrate --json` object")


class CalibrationList(BaseModel):
    items: list[CalibrationRecord]


class SimulationCreate(BaseModel):
    rpm: float = Field(gt=0, le=30000)
    torque_nm: float = Field(ge=0, le=1e5)
    wear_mm: float = Field(default=0.0, ge=0, le=2.0)
    seconds: float = Field(default=1.0, gt=0, le=30)
    fs_hz: float | None = Field(default=None, gt=0, le=1e6)
    asset: str | None = Field(default=None, pattern=ASSET_PATTERN)


MAX_RESPONSE_SAMPLES = 200_000  # seconds x fs_hz of one response job
MAX_SWEEP_PERIODS = 200_000  # points x periods of one bifurcation job


class ResponseCreate(BaseModel):
    """The dynamic response at one operating point (``response`` job): phase plane, Poincaré
    section, motion class and spectrum summary (seed Fig. 7, 8)."""

    rpm: float = Field(gt=0, le=30000, description="pinion speed, r/min")
    torque_nm: float = Field(ge=0, le=1e5)
    wear_mm: float = Field(default=0.0, ge=0, le=2.0)
    seconds: float = Field(default=0.2, gt=0, le=2.0, description="recorded after the transient")
    fs_hz: float | None = Field(default=None, ge=1000, le=1e6,
                                description="default: the gearbox's sampling rate")
    max_points: int = Field(default=2000, ge=16, le=20000,
                            description="phase plane and spectrum are decimated to this length")
    asset: str | None = Field(default=None, pattern=ASSET_PATTERN)

    @model_validator(mode="after")
    def _bounded(self) -> ResponseCreate:
        n = self.seconds * (self.fs_hz or 25600.0)
        if n > MAX_RESPONSE_SAMPLES:
            raise ValueError(f"`seconds` x `fs_hz` = {n:.0f} samples; at most "
                             f"{MAX_RESPONSE_SAMPLES} per response")
        return self


class BifurcationCreate(BaseModel):
    """A bifurcation sweep (``bifurcation`` job, seed Fig. 6): ``points`` values from ``start``
    to ``stop`` of the pinion shaft frequency (Hz) or the wear depth (mm)."""

    over: Literal["shaft_hz", "wear_mm"]
    start: float = Field(ge=0, le=500)
    stop: float = Field(ge=0, le=500)
    points: int = Field(ge=2, le=400)
    periods: int = Field(default=200, ge=8, le=2000,
                         description="recorded mesh periods per value (Poincaré samples)")
    torque_nm: float = Field(ge=0, le=1e5)
    rpm: float | None = Field(default=None, gt=0, le=30000,
                              description="pinion speed of a sweep over wear, r/min")
    wear_mm: float = Field(default=0.0, ge=0, le=2.0,
                           description="wear depth of a sweep over shaft frequency, mm")
    asset: str | None = Field(default=None, pattern=ASSET_PATTERN)

    @model_validator(mode="after")
    def _consistent(self) -> BifurcationCreate:
        if self.over == "shaft_hz" and min(self.start, self.stop) <= 0:
            raise ValueError("`start` and `stop` (shaft frequencies, Hz) must be positive")
        if self.over == "wear_mm":
            if max(self.start, self.stop) > 2.0:
                raise ValueError("`start` and `stop` (wear depths, mm) must lie in [0, 2]")
            if self.rpm is None:
                raise ValueError("`rpm` is required for a sweep over `wear_mm`")
        if self.points * self.periods > MAX_SWEEP_PERIODS:
            raise ValueError(f"`points` x `periods` = {self.points * self.periods}; at most "
                             f"{MAX_SWEEP_PERIODS} per sweep")
        return self


class JobPublic(BaseModel):
    id: str
    kind: str
    status: Literal["queued", "running", "done", "failed"]
    progress: float = Field(ge=0, le=1)
    params: dict[str, Any]
    result: dict[str, Any] | None
    error: str | None
    attempts: int
    created_at: dt.datetime
    updated_at: dt.datetime


class SignaturePublic(BaseModel):
    id: int
    model_hash: str
    wear_mm: float
    rpm: float
    torque_nm: float
    features: dict[str, Any]
    spread: dict[str, Any]


class LibraryPublic(BaseModel):
    count: int
    model_hashes: list[str]
    items: list[SignaturePublic]


class BatchReport(BaseModel):
    run_id: int
    directory: str
    started_at: dt.datetime
    finished_at: dt.datetime | None
    seen: int
    processed: int
    skipped: int
    rejected: int
    pending: int = 0
    files: list[dict[str, Any]]
    not_listed: int = Field(default=0, description="skipped or pending files not in `files`")
    status: str | None = Field(default=None, description="finished | failed | interrupted; "
                               "null while running")


class BatchRunList(BaseModel):
    items: list[BatchReport]


class ApiKeyCreate(BaseModel):
    role: Role
    name: str = Field(default="", max_length=100)


class ApiKeyPublic(BaseModel):
    id: int
    prefix: str
    role: Role
    name: str
    created_at: dt.datetime
    key: str | None = Field(default=None, description="the clear key, shown once at creation")


class BaselineSet(BaseModel):
    """The recording of this asset to use as its healthy baseline."""

    recording_id: int = Field(ge=1, le=DB_INT_MAX)


MAX_GEARBOX_FILE_CHARS = 200_000  # a gearbox file is a few kB; more is not one


class TwinCreate(BaseModel):
    """Make the asset's twin: fit the nominal parameters of its gearbox file to one of its
    healthy recordings (``gearwatch baseline``)."""

    recording_id: int = Field(ge=1, le=DB_INT_MAX, description="a healthy recording of "
                              "this asset")
    gearbox: str | None = Field(
        default=None, min_length=1, max_length=MAX_GEARBOX_FILE_CHARS,
        description="the gearbox file (TOML text: stages, shafts, bearings, sensor, "
        "tachometer) to fit; default the file the asset's current twin was fitted from, else "
        "the reference gearbox with the asset's geometry")
    rpm: float | None = Field(default=None, gt=0, le=30000, description="input-shaft speed, "
                              "r/min (default the recording's, or the tachometer's)")
    torque_nm: float | None = Field(default=None, gt=0, le=1e5,
                                    description="input torque, N m (fitted when not given)")
    tach_channel: str | None = Field(default=None, min_length=1, max_length=100,
                                     description="tachometer pulse channel of the recording "
                                     "(default the gearbox file's [tachometer])")
    tach_ppr: int | None = Field(default=None, ge=1, le=100000,
                                 description="tachometer pulses per revolution")


class TwinPublic(BaseModel):
    """One version of an asset's twin."""

    asset: str
    version: int
    current: bool = Field(description="the version the asset's analyses use now")
    recording_id: int = Field(description="the healthy recording it was fitted on")
    job_id: str | None
    model_hash: str
    error_before: float | None = Field(description="the gearbox file's error on the "
                                       "recording, dB")
    error_after: float | None = Field(description="the twin's error on it, dB")
    parameters: dict[str, Any] = Field(description="the fitted nominal parameters")
    created_at: dt.datetime
    gearbox: str | None = Field(default=None, description="the twin's gearbox file (TOML); "
                                "given by GET .../twins/{version}")


class TwinList(BaseModel):
    items: list[TwinPublic]


class PrognosisPublic(BaseModel):
    """The asset's wear prognosis (interfaces.md; more keys may be present)."""

    model_config = ConfigDict(extra="allow")
    wear_rate_mm_per_1000km: float | None = Field(description="Archard fit, at the mean load "
                                                  "of the recordings")
    wear_coefficient: float | None = Field(description="Archard dimensional wear "
                                           "coefficient k of dh/ds = k p, m^2/N")
    limit_mm: float = Field(description="the severe threshold, mm")
    limit_at_km: list[float | None] = Field(description="[lo, median, hi] odometer km at "
                                            "which the fitted depth reaches limit_mm (90 %)")
    limit_at_date: list[str | None] = Field(description="[lo, median, hi] dates YYYY-MM-DD")
    based_on: int = Field(description="estimates fitted")
    left_out: int = Field(description="estimates left out (condition unknown, interval "
                          "wider than the condition class, no odometer reading)")
