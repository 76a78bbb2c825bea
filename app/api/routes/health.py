"""``GET /healthz``: liveness plus a database round trip."""

from __future__ import annotations

from fastapi import APIRouter
from sqlalchemy import text

from app.api.deps import SessionDep
from app.schemas import Health

router = APIRouter(tags=["health"])


@router.get("/healthz", response_model=Health)
def healthz(session: SessionDep) -> Health:
    """200 ``{"status": "ok"}`` when the service and its database answer (503 otherwise)."""
    session.execute(text("SELECT 1"))
    return Health(status="ok")
