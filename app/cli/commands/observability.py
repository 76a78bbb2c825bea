"""``gearwatch observability``: predicted wear-interval width over the operating range."""

from __future__ import annotations

import json
from pathlib import Path

import typer

from app.core.config import get_settings


def register(app: typer.Typer) -> None:
    @app.command()
    def observability(
        gearbox: Path | None = typer.Option(None, "--gearbox", help="gearbox TOML file "  # noqa: B008
                                            "(default: the reference gearbox)"),
        asset: str = typer.Option(None, "--asset", help="the model of this asset"),
        wear_mm: float = typer.Option(0.2, "--wear-mm", help="wear depth to predict for, mm"),
        library: Path | None = typer.Option(None, "--library", help="a library JSON file "  # noqa: B008
                                            "(Library.to_dict) instead of the stored one"),
        as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
    ) -> None:
        """Predicted 95 % interval width of the wear estimate at each operating point."""
        # deferred: the numerics take seconds to import; other commands skip them
        from diagnostics.library import Library
        from diagnostics.observability import interval_width_map

        if library is not None:
            try:
                lib = Library.from_dict(json.loads(library.read_text()))
            except (OSError, KeyError, TypeError, json.JSONDecodeError) as exc:
                raise ValueError(f"`--library` {library}: not a library JSON file "
                                 f"({type(exc).__name__}: {exc})") from None
        else:
            lib = _stored_library(gearbox, asset)
        obs = interval_width_map(lib, wear_mm)
        d = obs.to_dict()
        if as_json:
            typer.echo(json.dumps(d))
            return
        typer.echo(f"predicted 95 % interval width (mm) at {obs.wear_mm:g} mm wear; "
                   "rows torque N m, columns r/min")
        typer.echo("torque \\ rpm " + " ".join(f"{r:7.0f}" for r in obs.rpm))
        for t, row in zip(obs.torque_nm, obs.interval_width_mm, strict=True):
            typer.echo(f"{t:12.0f} " + " ".join(f"{w:7.3f}" for w in row))
        typer.echo(d["advice"])


def _stored_library(gearbox_file: Path | None, asset: str | None):  # noqa: ANN202
    """The stored grid library of the gearbox file's (or the asset's) model; ValueError with
    the fix when it is not built."""
    # deferred: the numerics take seconds to import; other commands skip them
    from app.services import library_store as store
    from simulator.params import load_gearbox

    settings = get_settings()
    gb = (load_gearbox(gearbox_file) if gearbox_file is not None
          else store.gearbox_of_asset(settings=settings, asset=asset))
    m = store.matcher_for(settings=settings, gearbox=gb)
    if m is None:
        raise ValueError("no reference library for this gearbox: build it with "
                         "`gearwatch library build` (or pass --library FILE)")
    return m.library
