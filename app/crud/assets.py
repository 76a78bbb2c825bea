"""Storage of assets: train -> car -> gearbox (the gearbox code is the API's asset id)."""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import Any

from sqlalchemy import func, select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from app.core import asset_model
from app.crud import recordings as rec_crud
from app.db.models import AssetTwin, Car, Diagnosis, GearboxRow, RecordingRow, Train


def baseline_of(*, session: Session, gb: GearboxRow | None) -> dict[str, Any] | None:
    """The asset's healthy baseline for matching: ``{"recording_id", "features", "rpm",
    "torque_nm"}`` from the marked recording's latest diagnosis; None when none is marked."""
    if gb is None or gb.baseline_recording_id is None:
        return None
    rec = rec_crud.get_recording(session=session, recording_id=gb.baseline_recording_id)
    diag = rec_crud.latest_diagnosis(rec) if rec is not None else None
    if diag is None:
        return None
    res = dict(diag.result or {})
    return {"recording_id": rec.id, "features": dict(res.get("features") or {}),
            "rpm": res.get("rpm") or rec.rpm, "torque_nm": res.get("torque_nm") or rec.torque_nm}


def set_baseline(*, session: Session, gb: GearboxRow, recording_id: int | None) -> GearboxRow:
    """Mark ``recording_id`` (one of this asset's recordings, diagnosed with a known speed) as
    the healthy baseline, or clear it with None; ``ValueError`` says why a recording cannot be
    the baseline."""
    if recording_id is not None:
        rec = rec_crud.get_recording(session=session, recording_id=recording_id)
        if rec is None or rec.gearbox_id != gb.id:
            raise ValueError(f"recording {recording_id} is not a recording of asset "
                             f"`{gb.code}`")
        diag = rec_crud.latest_diagnosis(rec)
        res = dict(diag.result or {}) if diag else {}
        if not res.get("features") or not (res.get("rpm") or rec.rpm):
            raise ValueError(f"recording {recording_id} has no diagnosis with features and a "
                             "shaft speed to compare with; upload it with `rpm`")
    gb.baseline_recording_id = recording_id
    session.flush()
    return gb


def set_calibrated_model(*, session: Session, gb: GearboxRow, effects: Mapping[str, Any],
                         calibration_id: int | None) -> GearboxRow:
    """Make ``effects`` the asset's calibrated model ({} and None: back to the uncalibrated
    model); the model hash follows."""
    gb.effects = {k: dict(v) for k, v in effects.items()}
    gb.calibration_id = calibration_id if gb.effects else None
    gb.model_hash = asset_model.model_hash(gb.geometry, gb.effects, gb.twin)
    session.flush()
    return gb


def twins_of(*, session: Session, gb: GearboxRow) -> list[AssetTwin]:
    """The asset's twins, newest version first."""
    return list(session.scalars(select(AssetTwin).where(AssetTwin.gearbox_id == gb.id)
                                .order_by(AssetTwin.version.desc())))


def get_twin(*, session: Session, gb: GearboxRow, version: int) -> AssetTwin | None:
    return session.scalar(select(AssetTwin).where(AssetTwin.gearbox_id == gb.id,
                                                  AssetTwin.version == version))


def add_twin(*, session: Session, gb: GearboxRow, recording_id: int, job_id: str | None,
             gearbox_toml: str, design_toml: str, result: Mapping[str, Any]) -> AssetTwin:
    """Store a new version of the asset's twin and make it the asset's model: later
    diagnoses and calibrations use it. The calibrated effects are dropped (they were found
    against the older model); the model hash follows."""
    last = session.scalar(select(func.max(AssetTwin.version))
                          .where(AssetTwin.gearbox_id == gb.id))
    tw = AssetTwin(gearbox_id=gb.id, version=int(last or 0) + 1, recording_id=recording_id,
                   job_id=job_id, gearbox_toml=gearbox_toml, design_toml=design_toml,
                   model_hash=asset_model.gearbox_from_toml(gearbox_toml).model_hash(),
                   result=dict(result))
    session.add(tw)
    session.flush()
    gb.twin_id = tw.id
    session.flush()
    session.refresh(gb, ["twin"])
    set_calibrated_model(session=session, gb=gb, effects={}, calibration_id=None)
    return tw


def _get_or_insert(session: Session, query: Any, make: Callable[[], Any]) -> tuple[Any, bool]:
    """The row ``query`` finds, else a new one from ``make()``; safe when another transaction
    inserts the same unique row concurrently (the loser re-reads the winner's row)."""
    row = session.scalar(query)
    if row is not None:
        return row, False
    try:
        with session.begin_nested():
            row = make()
            session.add(row)
            session.flush()
        return row, True
    except IntegrityError:
        row = session.scalar(query)
        if row is None:
            raise
        return row, False


def _car(*, session: Session, train: str, car: str) -> Car:
    t, _ = _get_or_insert(session, select(Train).where(Train.code == train),
                          lambda: Train(code=train))
    c, _ = _get_or_insert(session, select(Car).where(Car.train_id == t.id, Car.code == car),
                          lambda: Car(train_id=t.id, code=car))
    return c


def get_gearbox(*, session: Session, asset: str) -> GearboxRow | None:
    return session.scalar(select(GearboxRow).where(GearboxRow.code == asset))


def upsert_gearbox(*, session: Session, asset: str, train: str | None = None,
                   car: str | None = None,
                   geometry: Mapping[str, Any] | None = None,
                   replace: bool = False) -> tuple[GearboxRow, bool]:
    """Create the gearbox ``asset`` (and its train and car), or update its place/geometry.

    ``geometry`` holds dotted overrides of the reference gearbox (and the bearings and
    tachometer under ``asset_model.LAYOUT_KEY``); a bad key raises ``ValueError`` naming it. An
    empty ``geometry`` leaves the stored one unless ``replace``. Returns ``(gearbox, created)``.
    """
    geometry = dict(geometry or {})
    bad = sorted(k for k in geometry if "." not in k and k != asset_model.LAYOUT_KEY)
    if bad:
        raise ValueError(f"geometry keys are dotted `section.field` names, got {bad}")
    mhash = asset_model.model_hash(geometry)  # validates the overrides
    car_row = _car(session=session, train=train, car=car or "-") if train else None
    gb, created = _get_or_insert(
        session, select(GearboxRow).where(GearboxRow.code == asset),
        lambda: GearboxRow(code=asset, car_id=car_row.id if car_row else None, geometry=geometry,
                        model_hash=mhash))
    if created:
        return gb, True
    if car_row is not None:
        gb.car_id = car_row.id
    if geometry or replace:
        gb.geometry = geometry
        gb.model_hash = asset_model.model_hash(geometry, gb.effects, gb.twin)
    session.flush()
    return gb, False


def ensure_gearbox(*, session: Session, asset: str) -> GearboxRow:
    """The gearbox ``asset``; an unknown id is registered with the reference geometry."""
    gb = get_gearbox(session=session, asset=asset)
    if gb is None:
        gb, _ = upsert_gearbox(session=session, asset=asset)
    return gb


def asset_place(gb: GearboxRow) -> tuple[str | None, str | None]:
    if gb.car is None:
        return None, None
    return gb.car.train.code, gb.car.code


def list_assets(*, session: Session) -> list[dict[str, Any]]:
    """Every gearbox with its place and its latest diagnosis (one query each, no N+1)."""
    counts = dict(session.execute(
        select(RecordingRow.gearbox_id, func.count()).group_by(RecordingRow.gearbox_id)).all())
    last_rec = (select(RecordingRow.gearbox_id, func.max(RecordingRow.recorded_at).label("t"))
                .group_by(RecordingRow.gearbox_id).subquery())
    latest: dict[int, tuple[Any, Any, Any]] = {}
    rows = session.execute(
        select(RecordingRow.gearbox_id, RecordingRow.recorded_at, Diagnosis.condition,
               Diagnosis.wear_mm)
        .join(last_rec, (last_rec.c.gearbox_id == RecordingRow.gearbox_id)
              & (last_rec.c.t == RecordingRow.recorded_at))
        .join(Diagnosis, Diagnosis.recording_id == RecordingRow.id)
        .order_by(Diagnosis.id)).all()
    for gid, t, cond, wear in rows:
        latest[gid] = (t, cond, wear)
    out = []
    for gb in session.scalars(select(GearboxRow).order_by(GearboxRow.code)):
        train, car = asset_place(gb)
        t, cond, wear = latest.get(gb.id, (None, None, None))
        out.append({"asset": gb.code, "train": train, "car": car, "geometry": gb.geometry,
                    "model_hash": gb.model_hash, "created_at": gb.created_at,
                    "calibrated_effects": dict(gb.effects or {}),
                    "calibration_id": gb.calibration_id,
                    "baseline_recording_id": gb.baseline_recording_id,
                    "twin_version": gb.twin.version if gb.twin_id is not None and gb.twin
                    else None,
                    "n_recordings": counts.get(gb.id, 0), "last_condition": cond,
                    "last_wear_mm": wear, "last_recorded_at": t})
    return out
