"""``POST /api/v1/simulations``: queue a simulation job (progress at ``/api/v1/jobs/{id}``)."""

from __future__ import annotations

from fastapi import APIRouter

from app.api.deps import IngestKey, SessionDep
from app.api.routes.jobs import to_public
from app.crud import assets as assets_crud
from app.crud import jobs as jobs_crud
from app.db.session import begin_write
from app.schemas import ErrorPublic, JobPublic, SimulationCreate

router = APIRouter(prefix="/api/v1/simulations", tags=["simulations"])


@router.post("", response_model=JobPublic, status_code=202,
             responses={401: {"model": ErrorPublic}, 403: {"model": ErrorPublic}})
def create_simulation(body: SimulationCreate, session: SessionDep, _key: IngestKey) -> JobPublic:
    """Queue a simulation of the (asset's) gearbox at an operating point; returns the job."""
    begin_write(session)
    params = body.model_dump()
    gb = assets_crud.get_gearbox(session=session, asset=body.asset) if body.asset else None
    params["geometry"] = assets_crud.model_overrides(gb) or {}
    job = jobs_crud.create_job(session=session, kind="simulation", params=params)
    return to_public(job)
