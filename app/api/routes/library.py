"""``GET /api/v1/library``: the reference signatures the library table holds."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query

from app.api.deps import ReadKey, SessionDep
from app.crud import library as lib_crud
from app.schemas import ErrorPublic, LibraryPublic, SignaturePublic

router = APIRouter(prefix="/api/v1/library", tags=["library"])


@router.get("", response_model=LibraryPublic,
            responses={401: {"model": ErrorPublic}, 403: {"model": ErrorPublic}})
def list_library(session: SessionDep, _key: ReadKey,
                 model_hash: Annotated[str | None, Query(max_length=64)] = None,
                 limit: Annotated[int, Query(ge=1, le=10000)] = 1000,
                 offset: Annotated[int, Query(ge=0)] = 0) -> LibraryPublic:
    total, hashes, rows = lib_crud.list_signatures(session=session, model_hash=model_hash,
                                                   limit=limit, offset=offset)
    return LibraryPublic(count=total, model_hashes=hashes, items=[
        SignaturePublic(id=r.id, model_hash=r.model_hash, wear_mm=r.wear_mm, rpm=r.rpm,
                        torque_nm=r.torque_nm, features=r.features, spread=r.spread)
        for r in rows])
