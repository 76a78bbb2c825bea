"""Assets (train -> car -> gearbox) and each gearbox's wear trend."""

from __future__ import annotations

from fastapi import APIRouter, HTTPException, Path, Query, Response

from app.api.deps import AdminKey, IngestKey, ReadKey, SessionDep, SettingsDep
from app.api.routes.jobs import to_public as job_public
from app.core import asset_model
from app.crud import assets as assets_crud
from app.crud import fleet as fleet_crud
from app.crud import recordings as rec_crud
from app.db.models import AssetTwin, GearboxRow
from app.db.session import begin_write
from app.schemas import (
    ASSET_PATTERN,
    DB_INT_MAX,
    AssetCreate,
    AssetList,
    AssetPublic,
    BaselineSet,
    ErrorPublic,
    JobPublic,
    TrendPoint,
    TrendPublic,
    TwinCreate,
    TwinList,
    TwinPublic,
)
from app.services import analysis, prognosis, trends, twin_job
from app.services import calibration as cal_service
from app.services.library_store import library_state

router = APIRouter(prefix="/api/v1/assets", tags=["assets"])
ERRORS = {401: {"model": ErrorPublic}, 403: {"model": ErrorPublic}}
TREND_DEFAULT_POINTS = 500  # newest points of a trend unless ?limit= says otherwise
TREND_MAX_POINTS = 20000
TREND_FEATURES = ("rms", "kurtosis", "peak_to_peak", "crest_factor", "sideband_index",
                  "sideband_level_factor", "fm4", "na4")


def _one(session: SessionDep, asset: str) -> AssetPublic:
    for a in assets_crud.list_assets(session=session):
        if a["asset"] == asset:
            return AssetPublic(**a)
    raise HTTPException(404, f"no asset `{asset}`; list them with GET /api/v1/assets")


def _gearbox(session: SessionDep, asset: str) -> GearboxRow:
    gb = assets_crud.get_gearbox(session=session, asset=asset)
    if gb is None:
        raise HTTPException(404, f"no asset `{asset}`; list them with GET /api/v1/assets")
    return gb


@router.get("", response_model=AssetList, responses=ERRORS)
def list_assets(session: SessionDep, settings: SettingsDep, _key: ReadKey) -> AssetList:
    """Every gearbox with its train, car, geometry, latest condition and ``km_to_limit``."""
    items = [AssetPublic(**a) for a in assets_crud.list_assets(session=session)]
    prognosis.add_km_to_limit(session=session, settings=settings, items=items)
    return AssetList(items=items)


@router.post("", response_model=AssetPublic, status_code=201,
             responses={200: {"model": AssetPublic, "description": "updated"},
                        422: {"model": ErrorPublic}, **ERRORS})
def upsert_asset(body: AssetCreate, response: Response, session: SessionDep,
                 _key: AdminKey) -> AssetPublic:
    """Register a gearbox (creating its train and car) or update its place and geometry."""
    begin_write(session)
    try:
        _, created = assets_crud.upsert_gearbox(session=session, asset=body.asset,
                                                train=body.train, car=body.car,
                                                geometry=body.geometry)
    except (ValueError, TypeError) as exc:
        raise HTTPException(422, f"bad gear geometry: {exc}") from exc
    if not created:
        response.status_code = 200
    return _one(session, body.asset)


def _with_library(session: SessionDep, settings: SettingsDep, out: AssetPublic) -> AssetPublic:
    gb = assets_crud.get_gearbox(session=session, asset=out.asset)
    gearbox = analysis.gearbox_for(asset_model.model_overrides(gb))
    out.library = library_state(settings=settings, gearbox=gearbox)
    return out


@router.get("/{asset}", response_model=AssetPublic,
            responses={404: {"model": ErrorPublic}, **ERRORS})
def get_asset(session: SessionDep, settings: SettingsDep, _key: ReadKey,
              asset: str = Path(pattern=ASSET_PATTERN)) -> AssetPublic:
    """One gearbox with its calibrated model (effects, calibration id) and the status of its
    model's reference library."""
    return _with_library(session, settings, _one(session, asset))


@router.delete("/{asset}/calibration", response_model=AssetPublic,
               responses={404: {"model": ErrorPublic}, **ERRORS})
def revert_calibration(session: SessionDep, settings: SettingsDep, _key: AdminKey,
                       asset: str = Path(pattern=ASSET_PATTERN)) -> AssetPublic:
    """Back to the uncalibrated model: later diagnoses use the paper's model and its library
    (the calibrations stay stored)."""
    begin_write(session)
    try:
        cal_service.revert(session=session, asset=asset)
    except LookupError as exc:
        raise HTTPException(404, str(exc)) from exc
    return _with_library(session, settings, _one(session, asset))


@router.put("/{asset}/baseline", response_model=AssetPublic,
            responses={404: {"model": ErrorPublic}, 422: {"model": ErrorPublic}, **ERRORS})
def set_baseline(body: BaselineSet, session: SessionDep, settings: SettingsDep, _key: AdminKey,
                 asset: str = Path(pattern=ASSET_PATTERN)) -> AssetPublic:
    """Mark one of the asset's recordings as its healthy baseline: later diagnoses match wear on
    features relative to it (NA4 then drops out of the match). Stored diagnoses are
    not changed."""
    begin_write(session)
    gb = _gearbox(session, asset)
    try:
        assets_crud.set_baseline(session=session, gb=gb, recording_id=body.recording_id)
    except ValueError as exc:
        raise HTTPException(422, str(exc)) from exc
    return _with_library(session, settings, _one(session, asset))


@router.delete("/{asset}/baseline", response_model=AssetPublic,
               responses={404: {"model": ErrorPublic}, **ERRORS})
def clear_baseline(session: SessionDep, settings: SettingsDep, _key: AdminKey,
                   asset: str = Path(pattern=ASSET_PATTERN)) -> AssetPublic:
    """Forget the asset's healthy baseline: later diagnoses match absolute features again."""
    begin_write(session)
    gb = _gearbox(session, asset)
    assets_crud.set_baseline(session=session, gb=gb, recording_id=None)
    return _with_library(session, settings, _one(session, asset))


@router.post("/{asset}/baseline", response_model=JobPublic, status_code=202,
             responses={404: {"model": ErrorPublic}, 409: {"model": ErrorPublic},
                        422: {"model": ErrorPublic}, **ERRORS})
def make_twin(body: TwinCreate, response: Response, session: SessionDep, _key: IngestKey,
              asset: str = Path(pattern=ASSET_PATTERN)) -> JobPublic:
    """Make the asset's twin from one of its healthy recordings: the nominal parameters of
    its gearbox file (``gearbox``, else the one its current twin was fitted from, else the
    reference gearbox with its geometry) are fitted to the recording (``gearwatch
    baseline``; tens of seconds), as a ``twin`` job: 202 with the job (progress at
    ``GET /api/v1/jobs/{id}``, ``Location``). When it is done the twin is the asset's next
    version (``GET /api/v1/assets/{asset}/twins``), its diagnoses and calibrations use it
    from then on (each diagnosis names the version it used under ``twin``), its calibrated
    effects are dropped, and the library of the new model is queued. Diagnoses made before
    keep their model and say so.

    404: no such asset or recording; 409: a twin of this asset is being made; 422: the
    recording is another asset's or too short, or the gearbox file is refused."""
    begin_write(session)
    try:
        sub = twin_job.submit(session=session, asset=asset, recording_id=body.recording_id,
                              gearbox_text=body.gearbox, rpm=body.rpm,
                              torque_nm=body.torque_nm, tach_channel=body.tach_channel,
                              tach_ppr=body.tach_ppr)
    except LookupError as exc:
        raise HTTPException(404, str(exc)) from exc
    except twin_job.TwinConflict as exc:
        raise HTTPException(409, str(exc)) from exc
    except ValueError as exc:
        raise HTTPException(422, str(exc)) from exc
    session.commit()  # the job is durable before any work starts
    response.headers["Location"] = f"/api/v1/jobs/{sub.job.id}"
    return job_public(sub.job)


def _twin_public(tw: AssetTwin, gb: GearboxRow, *, with_file: bool) -> TwinPublic:
    res = dict(tw.result or {})
    return TwinPublic(asset=gb.code, version=tw.version, current=gb.twin_id == tw.id,
                      recording_id=tw.recording_id, job_id=tw.job_id,
                      model_hash=tw.model_hash, error_before=res.get("error_before"),
                      error_after=res.get("error_after"),
                      parameters=dict(res.get("parameters") or {}), created_at=tw.created_at,
                      gearbox=tw.gearbox_toml if with_file else None)


@router.get("/{asset}/twins", response_model=TwinList,
            responses={404: {"model": ErrorPublic}, **ERRORS})
def list_twins(session: SessionDep, _key: ReadKey,
               asset: str = Path(pattern=ASSET_PATTERN)) -> TwinList:
    """The asset's twins, newest version first (``current``: the one its analyses use)."""
    gb = _gearbox(session, asset)
    return TwinList(items=[_twin_public(t, gb, with_file=False)
                           for t in assets_crud.twins_of(session=session, gb=gb)])


@router.get("/{asset}/twins/{version}", response_model=TwinPublic,
            responses={404: {"model": ErrorPublic}, **ERRORS})
def get_twin(session: SessionDep, _key: ReadKey, asset: str = Path(pattern=ASSET_PATTERN),
             version: int = Path(ge=1, le=DB_INT_MAX)) -> TwinPublic:
    """One version of the asset's twin, with its gearbox file (``gearbox``, TOML)."""
    gb = _gearbox(session, asset)
    tw = assets_crud.get_twin(session=session, gb=gb, version=version)
    if tw is None:
        raise HTTPException(404, f"asset `{asset}` has no twin version {version}; list them "
                            f"with GET /api/v1/assets/{asset}/twins")
    return _twin_public(tw, gb, with_file=True)


@router.get("/{asset}/trend", response_model=TrendPublic,
            responses={404: {"model": ErrorPublic}, **ERRORS})
def get_trend(session: SessionDep, _key: ReadKey,
              asset: str = Path(pattern=ASSET_PATTERN),
              limit: int = Query(TREND_DEFAULT_POINTS, ge=1, le=TREND_MAX_POINTS,
                                 description="newest points returned")) -> TrendPublic:
    """Wear estimate and features over time, oldest first: the newest ``limit`` recordings,
    with the alarm level (hysteresis: see ``thresholds_mm``) after each recording and now,
    worked out over the asset's whole history (``n_recordings``)."""
    if assets_crud.get_gearbox(session=session, asset=asset) is None:
        raise HTTPException(404, f"no asset `{asset}`; list them with GET /api/v1/assets")
    history = rec_crud.wear_history(session=session, asset=asset)
    own = fleet_crud.thresholds_of(session=session, asset=asset)
    levels = trends.alarm_levels([w for _, w in history], thresholds=own)
    alarm_of = {rid: level for (rid, _), level in zip(history, levels, strict=True)}
    rows = rec_crud.trend_rows(session=session, asset=asset, features=TREND_FEATURES,
                               limit=limit)
    # matched by id: a recording stored between the two reads is left for the next request
    points = [TrendPoint(**row, alarm=alarm_of[row["recording_id"]]) for row in rows
              if row["recording_id"] in alarm_of]
    return TrendPublic(asset=asset, alarm=levels[-1] if levels else "normal",
                       thresholds_mm={**trends.THRESHOLDS, **(own or {})}, n_recordings=len(levels),
                       points=points)
