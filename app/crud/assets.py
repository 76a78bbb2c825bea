"""Storage of assets: train -> car -> gearbox (the gearbox code is the API's asset id)."""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from sqlalchemy import func, select
from sqlalchemy.orm import Session

from app.db.models import Car, Diagnosis, Gearbox, Recording, Train
from app.services.analysis import gearbox_for


def _model_hash(geometry: Mapping[str, Any]) -> str:
    return gearbox_for(geometry).model_hash()


def _car(*, session: Session, train: str, car: str) -> Car:
    t = session.scalar(select(Train).where(Train.code == train))
    if t is None:
        t = Train(code=train)
        session.add(t)
        session.flush()
    c = session.scalar(select(Car).where(Car.train_id == t.id, Car.code == car))
    if c is None:
        c = Car(train_id=t.id, code=car)
        session.add(c)
        session.flush()
    return c


def get_gearbox(*, session: Session, asset: str) -> Gearbox | None:
    return session.scalar(select(Gearbox).where(Gearbox.code == asset))


def upsert_gearbox(*, session: Session, asset: str, train: str | None = None,
                   car: str | None = None,
                   geometry: Mapping[str, Any] | None = None) -> tuple[Gearbox, bool]:
    """Create the gearbox ``asset`` (and its train and car), or update its place/geometry.

    ``geometry`` holds dotted overrides of the reference gearbox; a bad key raises
    ``ValueError`` naming it. Returns ``(gearbox, created)``.
    """
    geometry = dict(geometry or {})
    mhash = _model_hash(geometry)  # validates the overrides
    gb = get_gearbox(session=session, asset=asset)
    car_row = _car(session=session, train=train, car=car or "-") if train else None
    if gb is None:
        gb = Gearbox(code=asset, car_id=car_row.id if car_row else None, geometry=geometry,
                     model_hash=mhash)
        session.add(gb)
        session.flush()
        return gb, True
    if car_row is not None:
        gb.car_id = car_row.id
    if geometry:
        gb.geometry, gb.model_hash = geometry, mhash
    session.flush()
    return gb, False


def ensure_gearbox(*, session: Session, asset: str) -> Gearbox:
    """The gearbox ``asset``; an unknown id is registered with the reference geometry."""
    gb = get_gearbox(session=session, asset=asset)
    if gb is None:
        gb, _ = upsert_gearbox(session=session, asset=asset)
    return gb


def asset_place(gb: Gearbox) -> tuple[str | None, str | None]:
    if gb.car is None:
        return None, None
    return gb.car.train.code, gb.car.code


def list_assets(*, session: Session) -> list[dict[str, Any]]:
    """Every gearbox with its place and its latest diagnosis (one query each, no N+1)."""
    counts = dict(session.execute(
        select(Recording.gearbox_id, func.count()).group_by(Recording.gearbox_id)).all())
    last_rec = (select(Recording.gearbox_id, func.max(Recording.recorded_at).label("t"))
                .group_by(Recording.gearbox_id).subquery())
    latest: dict[int, tuple[Any, Any, Any]] = {}
    rows = session.execute(
        select(Recording.gearbox_id, Recording.recorded_at, Diagnosis.condition,
               Diagnosis.wear_mm)
        .join(last_rec, (last_rec.c.gearbox_id == Recording.gearbox_id)
              & (last_rec.c.t == Recording.recorded_at))
        .join(Diagnosis, Diagnosis.recording_id == Recording.id)
        .order_by(Diagnosis.id)).all()
    for gid, t, cond, wear in rows:
        latest[gid] = (t, cond, wear)
    out = []
    for gb in session.scalars(select(Gearbox).order_by(Gearbox.code)):
        train, car = asset_place(gb)
        t, cond, wear = latest.get(gb.id, (None, None, None))
        out.append({"asset": gb.code, "train": train, "car": car, "geometry": gb.geometry,
                    "model_hash": gb.model_hash, "created_at": gb.created_at,
                    "n_recordings": counts.get(gb.id, 0), "last_condition": cond,
                    "last_wear_mm": wear, "last_recorded_at": t})
    return out
