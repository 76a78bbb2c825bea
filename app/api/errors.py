"""Map the project's exceptions to JSON HTTP errors with a reason a person can act on."""

from __future__ import annotations

import logging

from fastapi import FastAPI, Request
from fastapi.responses import JSONResponse
from sqlalchemy.exc import OperationalError

from app.services.analysis import AnalysisUnavailable, CalibrationUnavailable
from simulator.errors import InputError

log = logging.getLogger("gearwatch.api")


def _first_line(exc: Exception) -> str:
    text = str(exc).strip()
    return text.splitlines()[0] if text else type(exc).__name__


def install_error_handlers(app: FastAPI) -> None:
    @app.exception_handler(InputError)
    async def _input(_req: Request, exc: InputError) -> JSONResponse:
        return JSONResponse({"detail": _first_line(exc)}, status_code=422)

    @app.exception_handler(CalibrationUnavailable)
    async def _calib(_req: Request, exc: CalibrationUnavailable) -> JSONResponse:
        return JSONResponse({"detail": _first_line(exc)}, status_code=501)

    @app.exception_handler(AnalysisUnavailable)
    async def _unavail(_req: Request, exc: AnalysisUnavailable) -> JSONResponse:
        return JSONResponse({"detail": f"analysis not available in this build: "
                                       f"{_first_line(exc)}"}, status_code=503)

    @app.exception_handler(OperationalError)
    async def _db(_req: Request, exc: OperationalError) -> JSONResponse:
        log.error("database error: %s", _first_line(exc))
        return JSONResponse({"detail": "the database is unavailable or read-only; "
                                       "retry later (nothing was stored)"}, status_code=503)
