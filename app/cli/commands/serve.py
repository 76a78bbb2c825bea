"""``gearwatch serve``: the API and the dashboard."""

from __future__ import annotations

import os

import typer
import uvicorn

from app.core.config import get_settings
from app.services.bootstrap import init_service, sign_in_message


def register(app: typer.Typer) -> None:
    @app.command()
    def serve(
        host: str = typer.Option("127.0.0.1", help="interface to listen on"),
        port: int = typer.Option(8000, help="TCP port"),
        workers: int | None = typer.Option(None, help="uvicorn worker processes "
                                           "[default: GEARWATCH_WORKERS or 1]"),
    ) -> None:
        """Serve the REST API and the browser dashboard (first start: creates an admin key)."""
        settings = get_settings()
        if workers is None:
            workers = settings.WORKERS
        os.environ["GEARWATCH_WORKERS"] = str(workers)  # the worker processes read it
        url = f"http://{host}:{port}/"
        typer.echo(sign_in_message(settings, init_service(settings), url), err=True)
        typer.echo(f"GearWatch on {url}", err=True)
        uvicorn.run("app.main:create_app", factory=True, host=host, port=port, workers=workers,
                    log_level="info")
