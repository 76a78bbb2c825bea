"""``gearwatch library build|status``: the reference-signature library."""

from __future__ import annotations

import json
import sys
import time
from collections.abc import Callable

import typer

from app.core.config import get_settings
from app.db.session import migrate, session_scope

library_app = typer.Typer(help="The reference-signature library the wear matcher uses.",
                          no_args_is_help=True)


def parse_list(text: str | None, name: str) -> tuple[float, ...] | None:
    """``"0,0.05,0.1"`` -> (0.0, 0.05, 0.1); ``"0:0.4:9"`` -> 9 values evenly from 0 to 0.4."""
    if text is None or not text.strip():
        return None
    try:
        if ":" in text:
            a, b, n = text.split(":")
            k = int(n)
            if k < 1:
                raise ValueError
            lo, hi = float(a), float(b)
            vals = [lo + (hi - lo) * i / max(k - 1, 1) for i in range(k)]
        else:
            vals = [float(v) for v in text.split(",") if v.strip()]
    except ValueError:
        raise ValueError(f"`--{name}` must be a comma-separated list of numbers or "
                         f"START:STOP:COUNT, got {text!r}") from None
    return tuple(sorted({round(v, 6) for v in vals}))


class StderrBar:
    """A text progress bar on stderr (stdout stays clean for ``--json``)."""

    def __init__(self, label: str, width: int = 30, stream=None) -> None:  # noqa: ANN001
        self.label, self.width = label, width
        self.stream = stream or sys.stderr
        self.t0 = time.perf_counter()
        self._last = -1.0

    def __call__(self, fraction: float, message: str = "") -> None:
        f = min(max(float(fraction), 0.0), 1.0)
        if f < 1.0 and f - self._last < 0.005:
            return
        self._last = f
        n = int(round(f * self.width))
        bar = "#" * n + "-" * (self.width - n)
        el = time.perf_counter() - self.t0
        self.stream.write(f"\r{self.label} [{bar}] {100 * f:5.1f}% {el:6.1f}s {message[:40]:<40}")
        if f >= 1.0:
            self.stream.write("\n")
        self.stream.flush()


def progress_bar(label: str) -> Callable[[float, str], None]:
    return StderrBar(label)


@library_app.command("build")
def build(
    wear_mm: str = typer.Option(None, "--wear-mm", help="wear depths, mm: `0,0.05,...` or "
                                "`0:0.4:9` (default: 9 levels over the gearbox's range)"),
    rpm: str = typer.Option(None, "--rpm", help="pinion speeds, r/min (default: 5 levels over "
                            "the service range)"),
    torque_nm: str = typer.Option(None, "--torque-nm", help="torques, N m (default: 3 levels, "
                                  "geometric, over the service range)"),
    asset: str = typer.Option(None, "--asset", help="build the library of this asset's model"),
    force: bool = typer.Option(False, "--force", help="simulate every point again"),
    workers: int = typer.Option(None, "--workers", min=1, help="local worker processes"),
    as_json: bool = typer.Option(False, "--json", help="print the library summary as JSON"),
) -> None:
    """Build or refresh the reference-signature library (cached by model hash)."""
    # deferred: the numerics take seconds to import; other commands skip them
    from app.services import library_store as store
    from diagnostics.library import LibraryGrid, default_grid

    settings = get_settings()
    migrate(settings.database_url, lock_dir=settings.DATA_DIR)
    gearbox = store.gearbox_of_asset(settings=settings, asset=asset)
    base = default_grid(gearbox)
    w = parse_list(wear_mm, "wear-mm")
    r = parse_list(rpm, "rpm")
    t = parse_list(torque_nm, "torque-nm")
    grid = LibraryGrid(wear_mm=w or base.wear_mm,
                       shaft_hz=tuple(x / 60.0 for x in r) if r else base.shaft_hz,
                       torque_nm=t or base.torque_nm)
    where = settings.DASK_SCHEDULER or "local process pool"
    nw, ns, nt = grid.shape
    typer.echo(f"library: {nw} wear x {ns} speeds x {nt} torques = {nw * ns * nt} points "
               f"on {where}", err=True)
    lib, built = store.ensure_library(settings=settings, gearbox=gearbox, grid=grid,
                                      asset_code=asset or "", force=force,
                                      progress=progress_bar("library"),
                                      max_workers=workers or settings.LIBRARY_WORKERS)
    summary = lib.summary() | {"built": built}
    if as_json:
        typer.echo(json.dumps(summary))
    else:
        state = (f"built in {lib.meta.get('build_s', 0):.1f} s" if built
                 else "already up to date")
        typer.echo(f"library {lib.key}: {nw * ns * nt} signatures, {state}", err=True)


@library_app.command("status")
def status(
    asset: str = typer.Option(None, "--asset", help="the library of this asset's model"),
    as_json: bool = typer.Option(False, "--json", help="print as JSON"),
) -> None:
    """Whether the (asset's) library is built for the current model and code."""
    # deferred: the numerics take seconds to import; other commands skip them
    from app.services import library_store as store
    from diagnostics.library import library_key

    settings = get_settings()
    migrate(settings.database_url, lock_dir=settings.DATA_DIR)
    gearbox = store.gearbox_of_asset(settings=settings, asset=asset)
    key = library_key(gearbox)
    with session_scope(settings.database_url) as s:
        st = store.library_status(session=s, key=key) or {"key": key, "status": "missing"}
    if as_json:
        typer.echo(json.dumps(st, default=str))
    else:
        typer.echo(f"library {key}: {st['status']}", err=True)


def register(app: typer.Typer) -> None:
    app.add_typer(library_app, name="library")
