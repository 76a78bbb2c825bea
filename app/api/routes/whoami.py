"""``GET /api/v1/whoami``: the role of the caller's key, so the dashboard shows only the
controls that key may use and names the role a page needs."""

from __future__ import annotations

from fastapi import APIRouter
from pydantic import BaseModel, Field

from app.api.deps import ReadKey, SettingsDep
from app.schemas import ErrorPublic

router = APIRouter(prefix="/api/v1", tags=["auth"])


class WhoAmI(BaseModel):
    role: str = Field(description="`read`, `ingest` or `admin`")
    key_prefix: str = Field(description="the key's public prefix (`auth-off` without auth)")
    auth: bool = Field(description="whether the service checks keys at all")


@router.get("/whoami", response_model=WhoAmI,
            responses={401: {"model": ErrorPublic}})
def whoami(key: ReadKey, settings: SettingsDep) -> WhoAmI:
    """The caller's role and key prefix (any valid key may ask)."""
    return WhoAmI(role=key.role, key_prefix=key.key_prefix, auth=settings.auth_enabled)
