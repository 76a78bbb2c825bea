"""``gearwatch calibrate``: the closed loop on one recording (residual, traced effects, errors)."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated

import typer

from app.core.config import get_settings


def register(app: typer.Typer) -> None:
    @app.command()
    def calibrate(
        file: Annotated[Path, typer.Argument(help="recording (CSV, .csv.gz, WAV, .npy)")],
        rpm: float = typer.Option(None, help="pinion speed, r/min (default: sidecar or bench)"),
        torque_nm: float = typer.Option(None, "--torque-nm", help="pinion torque, N m"),
        fs: float = typer.Option(None, help="sampling rate, Hz (when the file has no time column)"),
        asset: str = typer.Option(None, help="asset id: its stored model is calibrated (unless "
                                  "--gearbox is given)"),
        gearbox: Path = typer.Option(None, "--gearbox",  # noqa: B008
                                     help="gearbox or twin file (TOML; default: the reference)"),
        channel: str = typer.Option(None, "--channel", help="accelerometer channel"),
        tach_channel: str = typer.Option(None, "--tach-channel", help="tachometer channel"),
        tach_ppr: int = typer.Option(None, "--tach-ppr", help="tachometer pulses per revolution"),
        nominal_fit: bool = typer.Option(False, "--nominal-fit",
                                         help="fit the nominal parameters first (when the "
                                              "gearbox file is not a twin)"),
        as_json: bool = typer.Option(False, "--json", help="print the result object as JSON"),
    ) -> None:
        """Residual against the model, effects traced and added, error before and after."""
        # deferred: the numerics take seconds to import; other commands skip them
        from app.services import library_store as store
        from diagnostics.calibration import calibrate_recording
        from diagnostics.io import read_recording
        from diagnostics.tacho import recording_track
        from diagnostics.train import channels_of, tach_ratio
        from simulator.params import load_gearbox, reference_gearbox

        notes: list[str] = []
        if gearbox is not None:
            gb = load_gearbox(gearbox)
        elif asset is not None:
            gb, why = store.gearbox_of_asset_or_reference(settings=get_settings(), asset=asset)
            if why is not None:
                notes.append(f"asset `{asset}` not found in the service's database ({why}): "
                             "the reference gearbox is calibrated")
        else:
            gb = reference_gearbox()
        ch, tc, ppr = channels_of(gb, channel, tach_channel, tach_ppr)
        if rpm is not None and tach_channel is None:
            tc = ppr = None  # a declared speed wins over the file's tachometer
        rec = read_recording(file, fs_hz=fs, channel=ch)
        track = None if tc is None else recording_track(
            file, channel=tc, pulses_per_rev=ppr, fs_hz=rec.fs_hz, ratio=tach_ratio(gb))

        def progress(f: float) -> None:
            print(f"calibrate: {100 * f:5.1f} %", file=sys.stderr, flush=True)

        out = calibrate_recording(rec, rpm=rpm, torque_nm=torque_nm, progress=progress,
                                  gearbox=gb, track=track, nominal_fit=nominal_fit)
        if asset is not None:
            out["asset"] = asset
        if notes:
            out.setdefault("warnings", []).extend(notes)
        for w in notes:
            typer.echo(f"warning: {w}", err=True)
        if as_json:
            typer.echo(json.dumps(out))
            return
        typer.echo(f"error before {out['error_before']:.2f} dB, after {out['error_after']:.2f} dB")
        for e in out["effects_added"]:
            typer.echo(f"  + {e['name']} {e['parameters']} (-{100 * e['error_reduction']:.0f} %)"
                       f": {e['evidence']}")
        if not out["effects_added"]:
            typer.echo("  no candidate effect earned its place")
