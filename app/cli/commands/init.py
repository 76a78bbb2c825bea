"""``gearwatch init``: create the database and, once, the local admin key."""

from __future__ import annotations

import typer

from app.core.config import get_settings
from app.services.bootstrap import init_service, sign_in_message


def register(app: typer.Typer) -> None:
    @app.command()
    def init(url: str = typer.Option("http://127.0.0.1:8000/",
                                     help="dashboard address to mention")) -> None:
        """Apply migrations; on first start create an admin key and say how to sign in."""
        settings = get_settings()
        key = init_service(settings)
        typer.echo(sign_in_message(settings, key, url), err=True)
