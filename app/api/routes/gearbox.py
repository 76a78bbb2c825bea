"""The gearbox of an asset: its geometry (dotted overrides of the reference gearbox) read,
edited with checks, and its history of changes (who, when, before and after)."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, HTTPException
from pydantic import BaseModel, Field

from app.api.deps import ASSET_ERRORS, AdminKey, AssetId, ReadKey, SessionDep
from app.api.routes.fleet import AuditPublic, actor_of
from app.crud import assets as assets_crud
from app.crud import fleet as fleet_crud
from app.db.session import begin_write
from app.schemas import ErrorPublic
from app.services import analysis

router = APIRouter(prefix="/api/v1/assets", tags=["gearbox"])
ERRORS = ASSET_ERRORS


class GearboxField(BaseModel):
    key: str
    label: str
    unit: str
    min: float
    max: float
    integer: bool


# The geometry a depot sets per gearbox (keys of simulator/data/reference_gearbox.toml) and the
# ranges checked before the simulator's own checks: what a railway gear pair can be.
FIELDS = (
    GearboxField(key="gear_pair.teeth_pinion", label="pinion teeth", unit="", min=8, max=200,
                 integer=True),
    GearboxField(key="gear_pair.teeth_wheel", label="wheel teeth", unit="", min=8, max=400,
                 integer=True),
    GearboxField(key="gear_pair.normal_module_mm", label="normal module", unit="mm", min=0.5,
                 max=30, integer=False),
    GearboxField(key="gear_pair.helix_angle_deg", label="helix angle", unit="deg", min=0,
                 max=45, integer=False),
    GearboxField(key="gear_pair.normal_pressure_angle_deg", label="pressure angle", unit="deg",
                 min=10, max=35, integer=False),
    GearboxField(key="gear_pair.face_width_mm", label="face width", unit="mm", min=5, max=500,
                 integer=False),
)


class GearboxPublic(BaseModel):
    asset: str
    overrides: dict[str, float | int] = Field(description="the asset's dotted overrides")
    values: dict[str, float | int] = Field(description="the effective value of each field")
    fields: list[GearboxField]
    history: list[AuditPublic] = Field(description="changes, newest first")


class GearboxSet(BaseModel):
    geometry: dict[str, float | int] = Field(
        description="values of the fields (dotted keys); fields left out keep the reference")
    by: str | None = Field(default=None, max_length=60)


def _value(gb: Any, key: str) -> float | int:
    section, name = key.split(".", 1)
    return getattr(getattr(gb, section), name)


def _public(session: SessionDep, asset: str) -> GearboxPublic:
    row = assets_crud.get_gearbox(session=session, asset=asset)
    if row is None:
        raise HTTPException(404, f"no asset `{asset}`; list them with GET /api/v1/assets")
    gb = analysis.gearbox_for(row.geometry)
    history = [AuditPublic(**fleet_crud.as_dict(r)) for r in
               fleet_crud.audit_trail(session=session, asset=asset, limit=200)
               if r.action == "gearbox"]
    return GearboxPublic(asset=asset, overrides=dict(row.geometry or {}),
                         values={f.key: _value(gb, f.key) for f in FIELDS}, fields=list(FIELDS),
                         history=history)


def check_geometry(geometry: dict[str, float | int]) -> dict[str, float | int]:
    """The geometry as stored (integers where the field is), or ValueError in words."""
    known = {f.key: f for f in FIELDS}
    out: dict[str, float | int] = {}
    for k, v in geometry.items():
        f = known.get(k)
        if f is None:
            raise ValueError(f"`{k}` is not a gearbox field here; the fields are "
                             f"{', '.join(known)}")
        if f.integer and float(v) != int(v):
            raise ValueError(f"{f.label} must be a whole number, got {v:g}")
        if not f.min <= float(v) <= f.max:
            raise ValueError(f"{f.label} must be between {f.min:g} and {f.max:g} {f.unit}"
                             .rstrip() + f", got {v:g}")
        out[k] = int(v) if f.integer else float(v)
    analysis.gearbox_for(out)  # the simulator's own checks (e.g. contact ratio)
    return out


@router.get("/{asset}/gearbox", response_model=GearboxPublic, responses=ERRORS)
def get_gearbox(session: SessionDep, _key: ReadKey, asset: AssetId) -> GearboxPublic:
    """The asset's gearbox: the fields a depot sets, their values, and the change history."""
    return _public(session, asset)


@router.put("/{asset}/gearbox", response_model=GearboxPublic,
            responses={422: {"model": ErrorPublic}, **ERRORS})
def set_gearbox(body: GearboxSet, session: SessionDep, key: AdminKey,
                asset: AssetId) -> GearboxPublic:
    """Set the asset's gearbox geometry (checked; noted in the history). Later diagnoses and
    spectra use it: the mesh frequency is the pinion speed times its teeth."""
    begin_write(session)
    row = assets_crud.get_gearbox(session=session, asset=asset)
    if row is None:
        raise HTTPException(404, f"no asset `{asset}`; list them with GET /api/v1/assets")
    if not body.geometry:
        raise HTTPException(422, "gearbox not saved: give at least one field")
    try:
        geometry = check_geometry(body.geometry)
    except (ValueError, TypeError) as exc:
        raise HTTPException(422, f"gearbox not saved: {exc}") from exc
    before = dict(row.geometry or {})
    # the keys outside FIELDS (set through POST /api/v1/assets) are kept
    merged = {**{k: v for k, v in before.items() if k not in {f.key for f in FIELDS}},
              **geometry}
    if merged != before:
        try:
            assets_crud.upsert_gearbox(session=session, asset=asset, geometry=merged)
        except (ValueError, TypeError) as exc:
            raise HTTPException(422, f"gearbox not saved: {exc}") from exc
        fleet_crud.record(session=session, asset=asset, action="gearbox",
                          actor=actor_of(body.by, key), detail={"before": before, "after": merged})
    return _public(session, asset)
