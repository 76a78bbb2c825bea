"""Build the FastAPI application: mount routers and the static dashboard, nothing else."""

from __future__ import annotations

from fastapi import FastAPI

from app.api.routes import dashboard


def create_app() -> FastAPI:
    app = FastAPI(title="GearWatch", version="0.1.0")

    @app.get("/healthz")
    def healthz() -> dict[str, str]:
        return {"status": "ok"}

    app.include_router(dashboard.router)
    return app
