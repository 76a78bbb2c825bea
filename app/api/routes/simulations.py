"""Simulation jobs (progress at ``/api/v1/jobs/{id}``): a simulated recording's summary, the
dynamic response at one operating point, a bifurcation sweep."""

from __future__ import annotations

from fastapi import APIRouter, HTTPException
from pydantic import BaseModel

from app.api.deps import IngestKey, SessionDep
from app.api.routes.jobs import to_public
from app.core import asset_model
from app.crud import assets as assets_crud
from app.crud import jobs as jobs_crud
from app.db.session import begin_write
from app.schemas import (
    BifurcationCreate,
    ErrorPublic,
    JobPublic,
    ResponseCreate,
    SimulationCreate,
)

router = APIRouter(prefix="/api/v1/simulations", tags=["simulations"])
RESPONSES = {401: {"model": ErrorPublic}, 403: {"model": ErrorPublic},
             422: {"model": ErrorPublic}}


def _queue(session: SessionDep, kind: str, body: BaseModel) -> JobPublic:
    begin_write(session)
    params = body.model_dump()
    asset = params.get("asset")
    gb = assets_crud.get_gearbox(session=session, asset=asset) if asset else None
    if asset and gb is None:
        raise HTTPException(404, f"no asset `{asset}`; list them with GET /api/v1/assets")
    params["geometry"] = asset_model.model_overrides(gb) or {}
    return to_public(jobs_crud.create_job(session=session, kind=kind, params=params))


@router.post("", response_model=JobPublic, status_code=202,
             responses={404: {"model": ErrorPublic}, **RESPONSES})
def create_simulation(body: SimulationCreate, session: SessionDep, _key: IngestKey) -> JobPublic:
    """Queue a simulation of the asset's model (geometry and calibrated effects; the reference
    gearbox without an asset) at an operating point; returns the job."""
    return _queue(session, "simulation", body)


@router.post("/responses", response_model=JobPublic, status_code=202,
             responses={404: {"model": ErrorPublic}, **RESPONSES})
def create_response(body: ResponseCreate, session: SessionDep, _key: IngestKey) -> JobPublic:
    """Queue a ``response`` job: the phase plane of the mesh deflection, its Poincaré section,
    the motion class and the acceleration spectrum at one operating point (seed Fig. 7, 8),
    with the asset's model (geometry and kernel-side calibrated effects)."""
    return _queue(session, "response", body)


@router.post("/bifurcations", response_model=JobPublic, status_code=202,
             responses={404: {"model": ErrorPublic}, **RESPONSES})
def create_bifurcation(body: BifurcationCreate, session: SessionDep,
                       _key: IngestKey) -> JobPublic:
    """Queue a ``bifurcation`` job: per value of the pinion shaft frequency or the wear depth,
    the Poincaré samples and the motion class (seed Fig. 6), progress as points finish."""
    return _queue(session, "bifurcation", body)
