"""FastAPI dependency aliases: settings, a database session, the caller's API key and role."""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Annotated

from fastapi import Depends, HTTPException, Path, Request, status
from fastapi.security import APIKeyHeader
from sqlalchemy.orm import Session

from app.api.ratelimit import PRINCIPAL
from app.core.config import Settings, get_settings
from app.crud import apikeys
from app.crud import recordings as rec_crud
from app.db.models import RecordingRow
from app.db.session import session_factory, session_scope
from app.schemas import ASSET_PATTERN, DB_INT_MAX, ErrorPublic
from app.services import analysis
from app.services.library_store import stored_gearbox

SettingsDep = Annotated[Settings, Depends(get_settings)]
_header = APIKeyHeader(name="X-API-Key", auto_error=False,
                       description="an API key from `gearwatch apikey create --role ROLE`")


def get_session(settings: SettingsDep) -> Iterator[Session]:
    """One session per request; committed when the route returns, rolled back on error."""
    with session_scope(settings.database_url, write=False) as session:
        yield session


# scope="function": commit (or roll back) before the response is sent. The default ("request")
# commits after it, so a crash in between lost writes the client had seen acknowledged.
SessionDep = Annotated[Session, Depends(get_session, scope="function")]
RecordingId = Annotated[int, Path(ge=1, le=DB_INT_MAX)]
AssetId = Annotated[str, Path(pattern=ASSET_PATTERN)]
# the error answers of a route on one asset
ASSET_ERRORS = {401: {"model": ErrorPublic}, 403: {"model": ErrorPublic},
                404: {"model": ErrorPublic}}


def asset_model_or_404(session: Session, asset: str | None) -> analysis.Gearbox:
    """The model a diagnosis of ``asset`` uses (its geometry, and its calibration once that
    library is built; ``analysis.diagnosis_model``), the reference gearbox's for None; 404 for
    an unknown asset."""
    gearbox = analysis.gearbox_for(None) if asset is None else \
        stored_gearbox(session=session, asset=asset)
    if gearbox is None:
        raise HTTPException(404, f"no asset `{asset}`; list them with GET /api/v1/assets")
    return analysis.diagnosis_model(gearbox)[0]


def recording_or_404(session: Session, recording_id: int) -> RecordingRow:
    """The stored recording ``recording_id``; 404 when there is none."""
    rec = rec_crud.get_recording(session=session, recording_id=recording_id)
    if rec is None:
        raise HTTPException(404, f"no recording with id {recording_id}")
    return rec


@dataclass(frozen=True)
class Principal:
    """Who is calling: the key's role and public prefix (``auth-off`` when auth is off)."""

    role: str
    key_prefix: str


def require_role(required: str) -> Callable[..., Principal]:
    """A dependency admitting keys whose role is ``required`` or higher (read < ingest < admin)."""

    def dep(request: Request, settings: SettingsDep,
            key: Annotated[str | None, Depends(_header)]) -> Principal:
        if not settings.auth_enabled:
            return Principal(role="admin", key_prefix="auth-off")
        verified = getattr(request.state, PRINCIPAL, None)  # by app.api.auth_gate
        if verified is not None and apikeys.role_allows(verified[0], required):
            request.state.key_prefix = verified[1]
            return Principal(role=verified[0], key_prefix=verified[1])
        if not key:
            raise HTTPException(status.HTTP_401_UNAUTHORIZED,
                                "missing API key: send it in the X-API-Key header "
                                "(create one with `gearwatch apikey create --role read`)",
                                headers={"WWW-Authenticate": "X-API-Key"})
        with session_factory(settings.database_url)() as s:
            row = apikeys.verify_api_key(session=s, presented=key)
            role, prefix = (row.role, row.prefix) if row else (None, "")
        if role is None:
            raise HTTPException(status.HTTP_401_UNAUTHORIZED,
                                "invalid or revoked API key",
                                headers={"WWW-Authenticate": "X-API-Key"})
        if not apikeys.role_allows(role, required):
            raise HTTPException(status.HTTP_403_FORBIDDEN,
                                f"this route needs a key with role `{required}` "
                                f"(or higher); yours has role `{role}`")
        request.state.key_prefix = prefix
        return Principal(role=role, key_prefix=prefix)

    dep.__name__ = f"require_{required}"
    dep.gearwatch_role = required  # type: ignore[attr-defined]  # read by app.api.auth_gate
    return dep


ReadKey = Annotated[Principal, Depends(require_role("read"))]
IngestKey = Annotated[Principal, Depends(require_role("ingest"))]
AdminKey = Annotated[Principal, Depends(require_role("admin"))]
ApiKeyDep = ReadKey  # any valid key
