"""``gearwatch calibrate``: the closed loop on one recording (residual, traced effects, errors)."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated

import typer


def register(app: typer.Typer) -> None:
    @app.command()
    def calibrate(
        file: Annotated[Path, typer.Argument(help="recording (CSV, .csv.gz, WAV, .npy)")],
        rpm: float = typer.Option(None, help="pinion speed, r/min (default: sidecar or bench)"),
        torque_nm: float = typer.Option(None, "--torque-nm", help="pinion torque, N m"),
        fs: float = typer.Option(None, help="sampling rate, Hz (when the file has no time column)"),
        asset: str = typer.Option(None, help="asset id (reported; the model is the reference)"),
        as_json: bool = typer.Option(False, "--json", help="print the result object as JSON"),
    ) -> None:
        """Residual against the model, effects traced and added, error before and after."""
        # deferred: the numerics take seconds to import; other commands skip them
        from diagnostics.calibration import calibrate_recording
        from diagnostics.io import read_recording

        rec = read_recording(file, fs_hz=fs)

        def progress(f: float) -> None:
            print(f"calibrate: {100 * f:5.1f} %", file=sys.stderr, flush=True)

        out = calibrate_recording(rec, rpm=rpm, torque_nm=torque_nm, progress=progress)
        if asset is not None:
            out["asset"] = asset
        if as_json:
            typer.echo(json.dumps(out))
            return
        typer.echo(f"error before {out['error_before']:.2f} dB, after {out['error_after']:.2f} dB")
        for e in out["effects_added"]:
            typer.echo(f"  + {e['name']} {e['parameters']} (-{100 * e['error_reduction']:.0f} %)"
                       f": {e['evidence']}")
        if not out["effects_added"]:
            typer.echo("  no candidate effect earned its place")
