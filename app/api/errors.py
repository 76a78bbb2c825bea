"""Map the project's exceptions to JSON HTTP errors with a reason a person can act on."""

from __future__ import annotations

import logging
from typing import Any

from fastapi import FastAPI, Request
from fastapi.encoders import jsonable_encoder
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from sqlalchemy.exc import OperationalError
from sqlalchemy.exc import TimeoutError as PoolTimeout

from app.crud.blobfiles import BlobStoreUnavailable
from app.services.analysis import json_safe
from app.services.ingest import RecordingConflict
from simulator.errors import InputError

log = logging.getLogger("gearwatch.api")


def _first_line(exc: Exception) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def _error_public(err: Any) -> Any:
    """One field error as JSON; an echoed input that is not a short scalar is summarised (a
    deeply nested or huge body would otherwise overflow the encoder's recursion: 500)."""
    err = dict(err)
    inp = err.get("input")
    if isinstance(inp, dict | list | tuple):
        err["input"] = f"({type(inp).__name__} of {len(inp)} item(s))"
    elif isinstance(inp, str | bytes) and len(inp) > 200:
        err["input"] = f"{inp[:200]!r}... ({len(inp)} characters)"
    return json_safe(jsonable_encoder(err))


def install_error_handlers(app: FastAPI) -> None:
    @app.exception_handler(RequestValidationError)
    async def _invalid(_req: Request, exc: RequestValidationError) -> JSONResponse:
        # FastAPI's own handler echoes the input and fails (500) on a NaN/inf in it
        return JSONResponse({"detail": [_error_public(e) for e in exc.errors()]},
                            status_code=422)

    @app.exception_handler(InputError)
    async def _input(_req: Request, exc: InputError) -> JSONResponse:
        return JSONResponse({"detail": _first_line(exc)}, status_code=422)

    @app.exception_handler(RecordingConflict)
    async def _conflict(_req: Request, exc: RecordingConflict) -> JSONResponse:
        return JSONResponse({"detail": _first_line(exc)}, status_code=409)

    @app.exception_handler(PoolTimeout)
    async def _pool(_req: Request, exc: PoolTimeout) -> JSONResponse:
        log.error("database connection pool exhausted: %s", _first_line(exc))
        return JSONResponse({"detail": "the service is overloaded (no database connection "
                                       "free); retry later (nothing was stored)"},
                            status_code=503, headers={"Retry-After": "5"})

    @app.exception_handler(BlobStoreUnavailable)
    async def _blobs(_req: Request, exc: BlobStoreUnavailable) -> JSONResponse:
        log.error("upload store: %s", exc.strerror)
        return JSONResponse({"detail": "the storage is full or not writable; retry later "
                                       "(nothing was stored)"}, status_code=503)

    @app.exception_handler(OperationalError)
    async def _db(_req: Request, exc: OperationalError) -> JSONResponse:
        log.error("database error: %s", _first_line(exc))
        return JSONResponse({"detail": "the database is unavailable or read-only; "
                                       "retry later (nothing was stored)"}, status_code=503)
