"""``gearwatch batch DIR [--json]``: diagnose every new recording of DIR exactly once."""

from __future__ import annotations

import json
import os
import time
from pathlib import Path
from typing import Annotated

import typer

from app.core.config import get_settings
from app.db.session import migrate


def register(app: typer.Typer) -> None:
    @app.command()
    def batch(
        directory: Annotated[Path, typer.Argument(
            help="folder of recordings (+ FILE.json sidecars)")],
        as_json: bool = typer.Option(False, "--json", help="print the run report as JSON"),
        workers: int = typer.Option(min(2, os.cpu_count() or 1),
                                    help="analysis worker processes"),
        watch: bool = typer.Option(False, help="rescan every GEARWATCH_BATCH_INTERVAL_S"),
    ) -> None:
        """Diagnose each new file (by content hash); files already done are skipped."""
        # deferred: the numerics take seconds to import; other commands skip them
        from app.services.batch import run_batch
        from app.services.worker import SETTLE_S

        settings = get_settings()
        migrate(settings.database_url)
        # watching an inbox: a file modified in the last SETTLE_S may still be being copied in,
        # so it waits for the next scan (one-shot runs take every file as it is)
        min_age_s = SETTLE_S if watch else 0.0
        while True:
            report = run_batch(settings=settings, directory=directory, workers=workers,
                               min_age_s=min_age_s)
            if as_json:
                typer.echo(json.dumps(report))
            else:
                for f in report["files"]:
                    extra = f.get("reason") or (
                        f"recording {f['recording_id']}: {f.get('condition')}"
                        if "recording_id" in f else "")
                    typer.echo(f"{f['status']:9s} {f['file']}  {extra}".rstrip())
                typer.echo(f"run {report['run_id']}: {report['seen']} files, "
                           f"{report['processed']} processed, {report['skipped']} skipped, "
                           f"{report['rejected']} rejected")
            if not watch:
                return
            time.sleep(settings.BATCH_INTERVAL_S)
