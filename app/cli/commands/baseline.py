"""``gearwatch baseline FILE --gearbox G.toml --out TWIN.toml``: the twin of one gearbox."""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Annotated

import typer


def register(app: typer.Typer) -> None:
    @app.command()
    def baseline(
        file: Annotated[Path, typer.Argument(help="healthy recording (CSV, .csv.gz, WAV, .npy)")],
        gearbox: Path = typer.Option(..., "--gearbox", help="gearbox file (TOML)"),  # noqa: B008
        out: Path = typer.Option(..., "--out", help="where to write the twin's gearbox file"),  # noqa: B008
        channel: str = typer.Option(None, "--channel", help="accelerometer channel"),
        fs: float = typer.Option(None, "--fs", help="sampling rate, Hz (no time column)"),
        rpm: float = typer.Option(None, "--rpm", help="input-shaft speed, r/min"),
        tach_channel: str = typer.Option(None, "--tach-channel", help="tachometer channel"),
        tach_ppr: int = typer.Option(None, "--tach-ppr", help="tachometer pulses per revolution"),
        torque_nm: float = typer.Option(None, "--torque-nm",
                                        help="input torque, N m (fitted when not given)"),
        as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
    ) -> None:
        """Fit the gearbox's nominal parameters to a healthy recording; write the twin."""
        # deferred: the numerics take seconds to import; other commands skip them
        from diagnostics.io import read_recording
        from diagnostics.tacho import recording_track
        from diagnostics.train import channels_of, tach_ratio
        from diagnostics.twin import fit_twin
        from simulator.params import gearbox_toml, load_gearbox

        gb = load_gearbox(gearbox)
        ch, tc, ppr = channels_of(gb, channel, tach_channel, tach_ppr)
        if rpm is not None and tach_channel is not None:
            raise ValueError("give --rpm or --tach-channel, not both")
        if rpm is not None:
            tc = ppr = None  # the declared speed wins over the file's tachometer
        rec = read_recording(file, fs_hz=fs, channel=ch)
        track = None if tc is None else recording_track(
            file, channel=tc, pulses_per_rev=ppr, fs_hz=rec.fs_hz, ratio=tach_ratio(gb))
        if track is None and rpm is None:
            rpm = rec.meta.get("rpm")

        def progress(f: float, msg: str) -> None:
            print(f"baseline: {100 * f:5.1f} % {msg}", file=sys.stderr, flush=True)

        res = fit_twin(rec.signal, rec.fs_hz, gb=gb, rpm=rpm, torque_nm=torque_nm, track=track,
                       progress=progress, source=f"{file.name} channel {rec.channel}")
        header = (f"Twin of {gb.name}: nominal parameters fitted to {file.name} (channel "
                  f"{rec.channel}) by gearwatch baseline;\nerror {res['error_before']:.2f} -> "
                  f"{res['error_after']:.2f} dB ({res['metric'][:60]}...)")
        out.write_text(gearbox_toml(res["gearbox"], header=header))
        obj = {"error_before": res["error_before"], "error_after": res["error_after"],
               "parameters": res["parameters"], "out": str(out),
               "operating_point": res["operating_point"], "simulations": res["simulations"],
               "by_group_before": res["by_group_before"], "by_group_after": res["by_group_after"]}
        if as_json:
            typer.echo(json.dumps(obj))
            return
        typer.echo(f"twin written to {out}: error {obj['error_before']:.2f} -> "
                   f"{obj['error_after']:.2f} dB")
        for k, v in obj["parameters"].items():
            typer.echo(f"  {k:24s} {v}")
