"""``gearwatch stiffness``: mesh stiffness over one mesh period (interfaces.md)."""

from __future__ import annotations

import json
import warnings

import typer

from simulator.params import reference_gearbox


def register(app: typer.Typer) -> None:
    @app.command()
    def stiffness(
        wear_mm: float = typer.Option(0.0, "--wear-mm", help="uniform flank wear depth h, mm"),
        points: int = typer.Option(256, "--points", help="samples over one mesh period"),
        as_json: bool = typer.Option(False, "--json", help="print one JSON object on stdout"),
    ) -> None:
        """Time-varying mesh stiffness of the reference gearbox by the potential-energy method."""
        # deferred: the numerics take seconds to import; other commands skip them
        from simulator.stiffness import mesh_stiffness

        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            curve = mesh_stiffness(reference_gearbox(), wear_mm=wear_mm, points=points)
        for w in caught:
            typer.echo(f"warning: {w.message}", err=True)
        if as_json:
            typer.echo(json.dumps({
                "angle_deg": [float(a) for a in curve.angle_deg],
                "stiffness_n_m": [float(k) for k in curve.stiffness_n_m],
                "mean_n_m": curve.mean_n_m,
                "contact_ratio_transverse": curve.contact_ratio_transverse,
                "contact_ratio_axial": curve.contact_ratio_axial,
            }))
            return
        typer.echo(f"wear h = {wear_mm:g} mm, {points} points over one mesh period "
                   f"({curve.angle_deg[-1] + curve.angle_deg[1]:.4g} deg of pinion rotation)")
        typer.echo(f"mean mesh stiffness   {curve.mean_n_m:.4e} N/m")
        typer.echo(f"peak-to-peak / mean   {curve.fluctuation:.4f}")
        typer.echo(f"contact ratios        transverse {curve.contact_ratio_transverse:.4f}, "
                   f"axial {curve.contact_ratio_axial:.4f}")
