"""``gearwatch prognosis ASSET``: km and date at which the asset's wear reaches its limit."""

from __future__ import annotations

import json

import typer

from app.core.config import get_settings
from app.db.session import migrate, session_scope


def register(app: typer.Typer) -> None:
    @app.command()
    def prognosis(
        asset: str = typer.Argument(..., help="asset id (the gearbox)"),
        as_json: bool = typer.Option(False, "--json", help="print the prognosis object"),
    ) -> None:
        """Km and date at which the asset's wear reaches its severe threshold.

        An Archard wear-growth fit of the asset's stored wear estimates, with the 90 %
        interval; exits 2 with the reason when the history does not support one.
        """
        # deferred: the numerics take seconds to import; other commands skip them
        from app.services.prognosis import asset_prognosis

        settings = get_settings()
        migrate(settings.database_url)
        with session_scope(settings.database_url, write=False) as s:
            try:
                out = asset_prognosis(session=s, settings=settings, asset=asset)
            except LookupError as exc:  # an unknown asset is bad input: exit 2
                raise ValueError(str(exc).replace("GET /api/v1/assets",
                                                  "the dashboard or GET /api/v1/assets")
                                 ) from exc
        if as_json:
            typer.echo(json.dumps(out))
            return
        lo, med, hi = out["limit_at_km"]
        d_lo, d_med, d_hi = out["limit_at_date"]
        typer.echo(f"{asset}: limit {out['limit_mm']} mm, based on {out['based_on']} "
                   f"estimates ({out['left_out']} left out)")
        if med is not None:
            typer.echo(f"  limit at {med:,.0f} km (90 %: {lo:,.0f} - "
                       f"{'never' if hi is None else f'{hi:,.0f}'} km)")
            typer.echo(f"  wear rate {out['wear_rate_mm_per_1000km']:.4g} mm per 1000 km, "
                       f"wear coefficient {out['wear_coefficient']:.3g} m^2/N")
        typer.echo(f"  date {d_med} (90 %: {d_lo} - {d_hi})")
