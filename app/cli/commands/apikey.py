"""``gearwatch apikey create --role ROLE``: print a new API key (only its hash is stored)."""

from __future__ import annotations

import json

import typer

from app.core.config import get_settings
from app.crud import apikeys
from app.db.session import migrate, session_scope

apikey_app = typer.Typer(help="Create and revoke API keys.", no_args_is_help=True)


@apikey_app.command("create")
def create(role: str = typer.Option(..., help="read | ingest | admin"),
           name: str = typer.Option("", help="a label, e.g. the depot system using it"),
           as_json: bool = typer.Option(False, "--json", help="print one JSON object")) -> None:
    """Create a key and print it once (it cannot be shown again)."""
    if role not in apikeys.ROLES:
        raise ValueError(f"`--role` must be one of {', '.join(apikeys.ROLES)}, got {role!r}")
    settings = get_settings()
    migrate(settings.database_url)
    with session_scope(settings.database_url) as s:
        row, clear = apikeys.create_api_key(session=s, role=role, name=name)
        prefix = row.prefix
    if as_json:
        typer.echo(json.dumps({"key": clear, "role": role, "prefix": prefix}))
    else:
        typer.echo(clear)
        typer.echo(f"role {role}; send it as the X-API-Key header. It is not stored in clear "
                   "and cannot be shown again.", err=True)


@apikey_app.command("revoke")
def revoke(prefix: str = typer.Argument(..., help="the part after gw_ up to the next _")) -> None:
    """Revoke a key by its public prefix."""
    settings = get_settings()
    migrate(settings.database_url)
    with session_scope(settings.database_url) as s:
        if not apikeys.revoke_api_key(session=s, prefix=prefix):
            raise ValueError(f"no live API key with prefix `{prefix}`")
    typer.echo(f"revoked {prefix}", err=True)


def register(app: typer.Typer) -> None:
    app.add_typer(apikey_app, name="apikey")
