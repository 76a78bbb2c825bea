"""Build the FastAPI application: mount routers and the dashboard, nothing else."""

from __future__ import annotations

import asyncio
import contextlib
import logging
from collections.abc import AsyncIterator
from pathlib import Path

from fastapi import FastAPI
from fastapi.staticfiles import StaticFiles

from app.api.auth_gate import AuthGate
from app.api.errors import install_error_handlers
from app.api.limits import BodySizeLimit
from app.api.ratelimit import RateLimit
from app.api.routes import analysis as analysis_routes
from app.api.routes import (
    apikeys,
    assets,
    batch,
    calibrations,
    dashboard,
    docs_offline,
    fleet,
    gearbox,
    health,
    jobs,
    library,
    model,
    observability,
    pages,
    prognosis,
    recordings,
    reports,
    simulations,
    whoami,
)
from app.api.security import SecurityHeaders
from app.api.timing import ServerTiming
from app.core.config import get_settings
from app.core.memory import tune_malloc
from app.db.session import Checkpointer, migrate
from app.services import analysis as analysis_service
from app.services.bootstrap import prepare_blob_store
from app.services.worker import InboxScheduler, JobRunner

ROUTERS = (health, recordings, assets, prognosis, calibrations, simulations, jobs, library,
           batch, apikeys, analysis_routes, model, observability, dashboard, docs_offline,
           reports, fleet, gearbox, whoami)
log = logging.getLogger("gearwatch")


@contextlib.asynccontextmanager
async def lifespan(app: FastAPI) -> AsyncIterator[None]:
    settings = get_settings()
    tune_malloc()  # before the request threads exist (app.core.memory)
    migrate(settings.database_url, lock_dir=Path(settings.DATA_DIR))
    prepare_blob_store(settings)
    if not settings.auth_enabled:
        log.warning("authentication is OFF (GEARWATCH_AUTH=off): local single-user run only")
    runner, inbox = JobRunner(settings), InboxScheduler(settings)
    checkpointer = Checkpointer(settings.database_url)
    checkpointer.start()
    # the OpenAPI schema (about half a second of CPU) is built now, not on the first /docs
    await asyncio.to_thread(app.openapi)
    await asyncio.to_thread(docs_offline.swagger_schema, app)  # and Swagger UI's 3.0 rendition
    if app.state.background:
        await asyncio.to_thread(analysis_service.warm_up)
        runner.start()
        inbox.start()
    try:
        yield
    finally:
        inbox.stop()
        runner.stop()
        checkpointer.stop()


def create_app(*, background: bool = True) -> FastAPI:
    """The GearWatch app; ``background=False`` skips the job runner and inbox scheduler."""
    app = FastAPI(title="GearWatch", version="0.1.0", lifespan=lifespan,
                  docs_url=None, redoc_url=None,  # served offline by routes/docs_offline
                  description="Helical-gear wear monitoring. Authenticate with X-API-Key.")
    app.state.background = background
    install_error_handlers(app)
    for mod in ROUTERS:
        app.include_router(mod.router)
    app.add_middleware(BodySizeLimit)
    app.add_middleware(RateLimit)
    app.add_middleware(AuthGate)  # outside RateLimit: the limiter keys on the verified key
    app.add_middleware(SecurityHeaders)
    app.add_middleware(ServerTiming)
    if pages.FRONTEND_DIR.is_dir():  # the dashboard: rendered pages, static scripts
        app.include_router(pages.router)
        app.mount("/static", StaticFiles(directory=pages.FRONTEND_DIR / "static"),
                  name="static")
    return app
