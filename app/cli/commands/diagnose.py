"""``gearwatch diagnose FILE``: features and matched wear state of one recording."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer

from app.core.config import get_settings


def register(app: typer.Typer) -> None:
    @app.command()
    def diagnose(
        file: Annotated[Path, typer.Argument(help="recording: .csv, .csv.gz, .wav or .npy")],
        rpm: float = typer.Option(None, "--rpm", help="pinion shaft speed, r/min"),
        torque_nm: float = typer.Option(None, "--torque-nm", help="torque, N m"),
        fs: float = typer.Option(None, "--fs", help="sampling rate, Hz (no time column)"),
        units: str = typer.Option("m/s2", "--units", help="m/s2 or g"),
        channel: str = typer.Option(None, "--channel", help="channel name or 0-based index"),
        teeth_pinion: int = typer.Option(None, "--teeth-pinion", help="pinion teeth Z1"),
        teeth_wheel: int = typer.Option(None, "--teeth-wheel",
                                        help="wheel teeth Z2 (0 = unknown)"),
        asset: str = typer.Option(None, "--asset", help="asset id (overrides the sidecar)"),
        gearbox: Path = typer.Option(None, "--gearbox", help="gearbox file (TOML; default: the"  # noqa: B008
                                     " reference train, or the asset's model)"),
        tach_channel: str = typer.Option(None, "--tach-channel",
                                         help="tachometer pulse channel (name or index)"),
        tach_ppr: int = typer.Option(None, "--tach-ppr", help="tachometer pulses per revolution"),
        as_json: bool = typer.Option(False, "--json", help="print one JSON object"),
        refine: bool = typer.Option(True, "--refine/--no-refine",
                                    help="refine the wear estimate with signatures simulated "
                                         "at the recording's operating point (a few seconds)"),
    ) -> None:
        """Features + matched wear state for one recording."""
        # deferred: the numerics take seconds to import; other commands skip them
        from diagnostics.diagnose import diagnose as run
        from diagnostics.io import read_recording
        from diagnostics.refine import Refiner
        from diagnostics.tacho import recording_track
        from diagnostics.train import channels_of, tach_ratio
        from simulator.params import load_gearbox

        gb = load_gearbox(gearbox) if gearbox is not None else None
        ch, tc, ppr = (channel, tach_channel, tach_ppr) if gb is None else \
            channels_of(gb, channel, tach_channel, tach_ppr)
        if gb is None and (tc is None) != (ppr is None):
            raise ValueError("--tach-channel and --tach-ppr go together")
        rec = read_recording(file, fs_hz=fs, channel=ch, units=units)
        track = None if tc is None else recording_track(
            file, channel=tc, pulses_per_rev=ppr, fs_hz=rec.fs_hz,
            ratio=1.0 if gb is None else tach_ratio(gb))
        if asset is not None:
            rec.meta["asset"] = asset
        matcher, evidence, gearbox, library = _wear_matcher(asset or rec.meta.get("asset"), gb)
        refiner = None
        gp = gearbox.gear_pair
        if refine and ((teeth_pinion and teeth_pinion != gp.teeth_pinion)
                       or (teeth_wheel is not None and teeth_wheel != gp.teeth_wheel)):
            refine = False
            rec.warnings.append("tooth counts differ from the gearbox model's: the estimate "
                                "is not refined at the operating point (--no-refine)")
        if refine:
            # signatures at the recording's own speed and torque; works without a grid library
            refiner = _keep_evidence(Refiner.for_library(gearbox, library), evidence)
        out = run(rec, rpm=rpm, torque_nm=torque_nm, teeth_pinion=teeth_pinion,
                  teeth_wheel=teeth_wheel, gearbox=gearbox, matcher=matcher, refiner=refiner,
                  tach=track)
        if evidence:
            out["match"] = evidence[-1]
        if matcher is None and refiner is None:
            out["warnings"].append("reference library not built (`gearwatch library build`):"
                                   " wear not estimated")
        for w in out["warnings"]:
            typer.echo(f"warning: {w}", err=True)
        if as_json:
            typer.echo(json.dumps(out))
            return
        f = out["features"]
        typer.echo(f"{file.name}: mesh {out['mesh_hz']:.2f} Hz at {out['rpm']:.1f} r/min,"
                   f" motion {out['motion']}, condition {out['condition']}")
        for k in ("rms", "kurtosis", "peak_to_peak", "crest_factor", "fm0", "fm4", "na4", "er",
                  "sideband_index", "velocity_rms_mm_s"):
            v = f[k]
            typer.echo(f"  {k:20s} {v:.4g}" if isinstance(v, float) else f"  {k:20s} {v}")


def _wear_matcher(asset: str | None, model=None):  # noqa: ANN001, ANN202
    """The stored library's matcher for ``model`` (a gearbox file's) or else the asset's model
    (the reference gearbox when the asset is unknown), wrapped to keep its evidence, with the
    gearbox and the grid library: ``(matcher, evidence, gearbox, library)``; matcher and
    library None when not built."""
    # deferred: the numerics take seconds to import; other commands skip them
    from app.services import library_store as store

    settings = get_settings()
    gearbox = model if model is not None else \
        store.gearbox_of_asset_or_reference(settings=settings, asset=asset)[0]
    try:
        hook = store.diagnosis_matcher(settings=settings, gearbox=gearbox)
    except Exception:  # noqa: BLE001 - no database yet: diagnose without a library
        hook = None
    evidence: list = []
    if hook is None:
        return None, evidence, gearbox, None
    return _keep_evidence(hook, evidence), evidence, gearbox, hook.matcher.library


def _keep_evidence(hook, evidence: list):  # noqa: ANN001, ANN202
    """``hook`` with its evidence (everything but the three answer keys) appended to
    ``evidence``."""

    def matcher(features, operating_point):  # noqa: ANN001, ANN202
        res = dict(hook(features, operating_point))
        ev = res.pop("match", None)
        if ev is None:  # a bare matcher's answer: the evidence is the rest
            ev = {k: v for k, v in res.items()
                  if k not in ("wear_mm", "wear_interval_mm", "condition", "advice")}
        evidence.append(ev)
        return res

    return matcher
