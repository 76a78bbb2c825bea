"""``gearwatch bifurcation``: a bifurcation sweep over shaft frequency or wear (interfaces.md)."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import typer

from simulator.params import load_gearbox, reference_gearbox


def register(app: typer.Typer) -> None:
    @app.command()
    def bifurcation(
        over: str = typer.Option(..., "--over", help="shaft_hz (pinion shaft frequency) or "
                                 "wear_mm"),
        start: float = typer.Option(..., "--start", help="first value (Hz or mm)"),
        stop: float = typer.Option(..., "--stop", help="last value (Hz or mm)"),
        points: int = typer.Option(..., "--points", help="number of values"),
        rpm: float | None = typer.Option(None, "--rpm", help="pinion speed for a wear sweep, "
                                         "r/min"),
        wear_mm: float = typer.Option(0.0, "--wear-mm", help="wear depth for a shaft sweep, mm"),
        torque_nm: float | None = typer.Option(None, "--torque-nm", help="pinion torque, N m "
                                               "(default: the test-bench torque)"),
        periods: int = typer.Option(300, "--periods", help="recorded mesh periods per value"),
        gearbox: Path | None = typer.Option(None, "--gearbox", help="gearbox TOML file"),  # noqa: B008
        out: Path | None = typer.Option(None, "--out", help="write the full result (JSON) here"),  # noqa: B008
        as_json: bool = typer.Option(False, "--json", help="print one JSON object on stdout"),
    ) -> None:
        """Per value: the Poincaré samples of the mesh deflection and the motion class."""
        # deferred: the numerics take seconds to import; other commands skip them
        from diagnostics.jsonsafe import json_safe
        from simulator.sweeps import bifurcation as sweep

        if points < 1:
            raise ValueError(f"`--points` must be >= 1, got {points}")
        gb = reference_gearbox() if gearbox is None else load_gearbox(gearbox)
        torque = gb.operation.test_bench_torque_nm if torque_nm is None else torque_nm

        def progress(done: int, total: int) -> None:
            typer.echo(f"\r{done}/{total}", err=True, nl=done == total)

        res = sweep(gb, over=over, values=np.linspace(start, stop, points), torque_nm=torque,
                    rpm=rpm, wear_mm=wear_mm, periods=periods, progress=progress)
        d = json_safe(res.to_dict())  # NaN/inf (a classifier's missing figure) -> null
        d.update({"torque_nm": torque, "rpm": rpm, "wear_mm": wear_mm, "periods": periods})
        if out is not None:
            out.write_text(json.dumps(d))
            typer.echo(f"wrote {points} points to {out}", err=True)
        if as_json:
            typer.echo(json.dumps(d))
        else:
            for p in d["points"]:
                typer.echo(f"{p['value']:10.4f}  {p['motion']:<15s} rms {p['rms']:.4g} m/s^2")
