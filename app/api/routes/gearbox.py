"""The gearbox of an asset: its geometry (dotted overrides of the reference gearbox), sensor
direction, gear train (stages on named shafts), bearings and tachometer read, edited with checks,
and its history of changes (who, when, before and after). The shaft speeds and the bearing
defect orders shown are the model's own (``app.services.analysis.gearbox_layout``)."""

from __future__ import annotations

from typing import Any

from fastapi import APIRouter, HTTPException
from pydantic import BaseModel, Field

from app.api.deps import ASSET_ERRORS, AdminKey, AssetId, ReadKey, SessionDep
from app.api.routes.fleet import AuditPublic, actor_of
from app.core.asset_model import LAYOUT_KEY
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
    GearboxField(key="measurement.sensor_direction_deg",
                 label="sensor direction from the line of action", unit="deg", min=-180,
                 max=180, integer=False),
)
MAX_BEARINGS = 20
MAX_STAGES = 6


class StagePublic(BaseModel):
    name: str
    pinion_shaft: str
    wheel_shaft: str
    teeth_pinion: int
    teeth_wheel: int
    mesh_order: float = Field(description="mesh frequency per input-shaft revolution")


class BearingSet(BaseModel):
    name: str = Field(min_length=1, max_length=60)
    shaft: str = Field(min_length=1, max_length=60)
    rolling_elements: int = Field(ge=3, le=200)
    element_diameter_mm: float = Field(gt=0, le=500)
    pitch_diameter_mm: float = Field(gt=0, le=5000)
    contact_angle_deg: float = Field(default=0.0, ge=0, lt=90)


class BearingPublic(BearingSet):
    orders: dict[str, float] = Field(description="defect orders per revolution of the "
                                     "bearing's shaft: bpfo, bpfi, bsf, ftf")


class SensorPublic(BaseModel):
    location: str
    shaft: str | None
    direction_deg: float = Field(description="from the line of action, transverse plane")
    channel: str | None


class TachometerSet(BaseModel):
    shaft: str = Field(min_length=1, max_length=60)
    pulses_per_rev: int = Field(ge=1, le=10000)
    channel: str | None = Field(default=None, max_length=100,
                                description="the pulse column of the asset's files")


class StageSet(BaseModel):
    name: str = Field(min_length=1, max_length=60)
    pinion_shaft: str = Field(min_length=1, max_length=60, description="shaft of its first gear")
    wheel_shaft: str = Field(min_length=1, max_length=60, description="shaft of its second gear")
    teeth_pinion: int = Field(ge=8, le=400)
    teeth_wheel: int = Field(ge=8, le=400)


class LayoutSet(BaseModel):
    input_shaft: str | None = Field(default=None, min_length=1, max_length=60,
                                    description="the shaft whose speed is declared (default "
                                    "the first stage's pinion shaft); only with `stages`")
    stages: list[StageSet] = Field(
        default_factory=list, max_length=MAX_STAGES,
        description="the gear train in power-flow order; the first stage is the gear pair of "
        "the geometry (its teeth must be the geometry's), later stages take its module, helix, "
        "pressure angle and face width; empty: the one-pair train")
    bearings: list[BearingSet] = Field(default_factory=list, max_length=MAX_BEARINGS)
    tachometer: TachometerSet | None = None


class GearboxPublic(BaseModel):
    asset: str
    overrides: dict[str, float | int] = Field(description="the asset's dotted overrides")
    values: dict[str, float | int] = Field(description="the effective value of each field")
    fields: list[GearboxField]
    input_shaft: str
    shaft_ratios: dict[str, float] = Field(description="shaft speed per input revolution")
    stages: list[StagePublic]
    bearings: list[BearingPublic]
    sensor: SensorPublic
    tachometer: TachometerSet | None
    history: list[AuditPublic] = Field(description="changes, newest first")


class GearboxSet(BaseModel):
    geometry: dict[str, float | int] = Field(
        default_factory=dict,
        description="values of the fields (dotted keys); fields left out keep the reference")
    layout: LayoutSet | None = Field(
        default=None, description="gear train, bearings and tachometer; given, it replaces the "
        "stored ones")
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
    geometry = {k: v for k, v in (row.geometry or {}).items() if k != LAYOUT_KEY}
    return GearboxPublic(asset=asset, overrides=geometry,
                         values={f.key: _value(gb, f.key) for f in FIELDS}, fields=list(FIELDS),
                         **analysis.gearbox_layout(gb), history=history)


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
    if not body.geometry and body.layout is None:
        raise HTTPException(422, "gearbox not saved: give at least one field")
    try:
        geometry = check_geometry(body.geometry)
    except (ValueError, TypeError) as exc:
        raise HTTPException(422, f"gearbox not saved: {exc}") from exc
    before = dict(row.geometry or {})
    # a value equal to the reference gearbox's is no override (the history then shows what
    # differs); the keys outside FIELDS (set through POST /api/v1/assets) are kept; with no
    # geometry given (only the layout) the stored fields are too
    reference = analysis.gearbox_for(None)
    geometry = {k: v for k, v in geometry.items() if v != _value(reference, k)}
    merged = {**{k: v for k, v in before.items() if k not in {f.key for f in FIELDS}},
              **geometry} if body.geometry else dict(before)
    if body.layout is not None:
        layout = body.layout.model_dump(exclude_none=True)
        layout = {k: v for k, v in layout.items() if v}  # no stages, bearings, tachometer: dropped
        merged.pop(LAYOUT_KEY, None)
        if layout:
            merged[LAYOUT_KEY] = layout
        try:
            analysis.gearbox_for(merged)  # shafts named, tachometer on a shaft, ...
        except (ValueError, TypeError) as exc:
            raise HTTPException(422, f"gearbox not saved: {exc}") from exc
    elif (merged.get(LAYOUT_KEY) or {}).get("stages"):
        # the geometry alone changed: the stored train's first stage is the pair, so it
        # follows the pair's teeth
        lay = dict(merged[LAYOUT_KEY])
        first = dict(lay["stages"][0])
        for k in ("teeth_pinion", "teeth_wheel"):
            first[k] = merged.get(f"gear_pair.{k}", _value(reference, f"gear_pair.{k}"))
        lay["stages"] = [first, *lay["stages"][1:]]
        merged[LAYOUT_KEY] = lay
    if merged != before:
        try:
            assets_crud.upsert_gearbox(session=session, asset=asset, geometry=merged,
                                       replace=True)
        except (ValueError, TypeError) as exc:
            raise HTTPException(422, f"gearbox not saved: {exc}") from exc
        fleet_crud.record(session=session, asset=asset, action="gearbox",
                          actor=actor_of(body.by, key), detail={"before": before, "after": merged})
    return _public(session, asset)
