"""``/api/v1/apikeys``: admins create and revoke keys (the clear key is returned once)."""

from __future__ import annotations

from fastapi import APIRouter, HTTPException
from sqlalchemy import select

from app.api.deps import AdminKey, SessionDep
from app.crud import apikeys
from app.db.models import ApiKey
from app.schemas import ApiKeyCreate, ApiKeyPublic, ErrorPublic

router = APIRouter(prefix="/api/v1/apikeys", tags=["apikeys"])
ERRORS = {401: {"model": ErrorPublic}, 403: {"model": ErrorPublic}}


@router.post("", response_model=ApiKeyPublic, status_code=201, responses=ERRORS)
def create_key(body: ApiKeyCreate, session: SessionDep, _key: AdminKey) -> ApiKeyPublic:
    row, clear = apikeys.create_api_key(session=session, role=body.role, name=body.name)
    return ApiKeyPublic(id=row.id, prefix=row.prefix, role=row.role, name=row.name,
                        created_at=row.created_at, key=clear)


@router.delete("/{prefix}", response_model=ApiKeyPublic,
               responses={404: {"model": ErrorPublic}, **ERRORS})
def revoke_key(prefix: str, session: SessionDep, _key: AdminKey) -> ApiKeyPublic:
    if not apikeys.revoke_api_key(session=session, prefix=prefix):
        raise HTTPException(404, f"no live API key with prefix `{prefix}`")
    row = session.scalar(select(ApiKey).where(ApiKey.prefix == prefix))
    return ApiKeyPublic(id=row.id, prefix=row.prefix, role=row.role, name=row.name,
                        created_at=row.created_at)
