"""``GET /api/v1/library``: the reference signatures the library table holds."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, HTTPException, Query
from pydantic import BaseModel, Field

from app.api.deps import AdminKey, ReadKey, SessionDep, SettingsDep, asset_model_or_404
from app.api.routes.jobs import to_public
from app.crud import jobs as jobs_crud
from app.crud import library as lib_crud
from app.schemas import (
    ASSET_PATTERN,
    DB_INT_MAX,
    ErrorPublic,
    JobPublic,
    LibraryPublic,
    SignaturePublic,
)
from app.services.library_store import library_state

router = APIRouter(prefix="/api/v1/library", tags=["library"])


@router.get("", response_model=LibraryPublic,
            responses={401: {"model": ErrorPublic}, 403: {"model": ErrorPublic},
                       404: {"model": ErrorPublic}})
def list_library(session: SessionDep, settings: SettingsDep, _key: ReadKey,
                 model_hash: Annotated[str | None, Query(max_length=64)] = None,
                 asset: Annotated[str | None, Query(pattern=ASSET_PATTERN, description=(
                     "the library this asset's diagnoses match against now (its calibrated "
                     "model's once complete, else its uncalibrated one)"))] = None,
                 reference: Annotated[bool, Query(description=(
                     "the reference gearbox's library (diagnoses without an asset)"))] = False,
                 limit: Annotated[int, Query(ge=1, le=10000)] = 1000,
                 offset: Annotated[int, Query(ge=0, le=DB_INT_MAX)] = 0) -> LibraryPublic:
    """Reference signatures: all of them, or one library's (``model_hash``, ``asset`` or
    ``reference``; at most one of the three)."""
    if sum((model_hash is not None, asset is not None, reference)) > 1:
        raise HTTPException(422, "give at most one of `model_hash`, `asset` and `reference`")
    if asset is not None or reference:
        gearbox = asset_model_or_404(session, asset)
        model_hash = library_state(settings=settings, gearbox=gearbox)["key"]
    total, hashes, rows = lib_crud.list_signatures(session=session, model_hash=model_hash,
                                                   limit=limit, offset=offset)
    if model_hash is not None:
        hashes = [model_hash] if total else []
    return LibraryPublic(count=total, model_hashes=hashes, items=[
        SignaturePublic(id=r.id, model_hash=r.model_hash, wear_mm=r.wear_mm, rpm=r.rpm,
                        torque_nm=r.torque_nm, features=r.features, spread=r.spread)
        for r in rows])


class LibraryBuildCreate(BaseModel):
    """A library build request: the asset's model (default: the reference gearbox) over a grid
    (defaults: 9 wear x 5 speeds x 3 torques over the gearbox's service envelope)."""

    asset: str | None = Field(default=None, max_length=100)
    wear_mm: list[Annotated[float, Field(ge=0, le=2)]] | None = Field(default=None,
                                                                      max_length=64)
    rpm: list[Annotated[float, Field(gt=0, le=60000)]] | None = Field(default=None,
                                                                      max_length=64)
    torque_nm: list[Annotated[float, Field(gt=0, le=1e6)]] | None = Field(default=None,
                                                                          max_length=64)
    force: bool = False


@router.post("/builds", response_model=JobPublic, status_code=202,
             responses={401: {"model": ErrorPublic}, 403: {"model": ErrorPublic}})
def create_library_build(body: LibraryBuildCreate, session: SessionDep,
                         _key: AdminKey) -> JobPublic:
    """Queue a ``library_build`` job (progress at ``/api/v1/jobs/{id}``)."""
    job = jobs_crud.create_job(session=session, kind="library_build",
                               params=body.model_dump())
    return to_public(job)
