"""Batch diagnostics of a directory, exactly once per file content.

Each new file is read, diagnosed and stored together with its ledger row in ONE transaction,
so a crash (even ``kill -9``) at any instant leaves either both or neither: the next run skips
what was committed and redoes the rest. The ledger is keyed by the file's sha256, so a file is
processed once however often it is renamed, copied back or rescanned, and two runners at once
cannot both store it (the second hits the ledger's primary key and counts it as skipped).
"""

from __future__ import annotations

import contextlib
import datetime as dt
import fcntl
import json
import logging
import math
from collections.abc import Iterator
from concurrent.futures import Executor, ProcessPoolExecutor
from pathlib import Path
from typing import Any

from sqlalchemy import select
from sqlalchemy.exc import IntegrityError

from app.core.config import Settings
from app.crud import assets as assets_crud
from app.db.models import BatchLedger, BatchRun, utcnow
from app.db.session import session_scope, write_transaction
from app.services.ingest import Analysed, IngestParams, analyse, content_hash, ingest_recording
from simulator.errors import InputError

log = logging.getLogger("gearwatch.batch")
SKIP_SUFFIXES = (".json", ".part", ".tmp", ".partial", ".lock")
SIDECAR_KEYS = {"rpm", "torque_nm", "fs_hz", "asset", "units", "channel", "recorded_at"}


def candidate_files(directory: Path) -> list[Path]:
    """Recording files of ``directory`` (not recursive; sidecars, hidden and partial files
    excluded), in name order."""
    if not directory.is_dir():
        raise InputError(f"batch directory `{directory}` does not exist or is not a directory")
    return sorted(p for p in directory.iterdir()
                  if p.is_file() and not p.name.startswith(".")
                  and not p.name.lower().endswith(SKIP_SUFFIXES))


def sidecar_params(path: Path) -> IngestParams:
    """Operating point from ``FILE.json`` next to ``FILE`` (all keys optional)."""
    side = path.with_name(path.name + ".json")
    if not side.exists():
        return IngestParams()
    try:
        meta = json.loads(side.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise InputError(f"sidecar `{side.name}` is not valid JSON: {exc}") from exc
    if not isinstance(meta, dict):
        raise InputError(f"sidecar `{side.name}` must hold a JSON object")
    kw: dict[str, Any] = {}
    for k in ("rpm", "torque_nm", "fs_hz"):
        if meta.get(k) is not None:
            v = meta[k]
            if (isinstance(v, bool) or not isinstance(v, int | float)
                    or (isinstance(v, int) and abs(v) > 1e300) or not math.isfinite(v)):
                raise InputError(f"sidecar `{side.name}`: `{k}` must be a number, got {v!r}")
            kw[k] = float(v)
    for k in ("asset", "units", "channel"):
        if meta.get(k) is not None:
            kw[k] = str(meta[k])
    if meta.get("recorded_at"):
        try:
            t = dt.datetime.fromisoformat(str(meta["recorded_at"]))
        except ValueError as exc:
            raise InputError(f"sidecar `{side.name}`: `recorded_at` is not ISO 8601") from exc
        kw["recorded_at"] = t if t.tzinfo else t.replace(tzinfo=dt.UTC)
    extra = {k: v for k, v in meta.items() if k not in SIDECAR_KEYS}
    return IngestParams(**kw, meta=extra)


def _prepare(path: Path) -> tuple[bytes, str, IngestParams | InputError]:
    data = path.read_bytes()
    try:
        params: IngestParams | InputError = sidecar_params(path)
    except InputError as exc:
        params = exc
    return data, content_hash(data), params


def _analyse_job(data: bytes, filename: str, params: IngestParams, geometry: dict[str, Any] | None,
                 max_bytes: int) -> Analysed | InputError:
    try:
        return analyse(data, filename=filename, params=params, geometry=geometry,
                       max_bytes=max_bytes)
    except InputError as exc:
        return exc


def run_batch(*, settings: Settings, directory: Path, workers: int = 1) -> dict[str, Any]:
    """Diagnose every new file of ``directory``; returns the run's summary report.

    ``workers > 1`` analyses files in a process pool while this process stores results.
    """
    url = settings.database_url
    directory = Path(directory).resolve()
    files = candidate_files(directory)
    with session_scope(url) as s:
        run = BatchRun(directory=str(directory))
        s.add(run)
        s.flush()
        run_id, started = run.id, run.started_at
    report: dict[str, Any] = {"run_id": run_id, "directory": str(directory),
                              "started_at": started.isoformat(), "seen": len(files),
                              "processed": 0, "skipped": 0, "rejected": 0, "files": []}
    with session_scope(url) as s:
        done = set(s.scalars(select(BatchLedger.content_hash)))
    todo: list[tuple[Path, bytes, str, IngestParams | InputError]] = []
    for p in files:
        data, digest, params = _prepare(p)
        if digest in done:
            report["skipped"] += 1
            report["files"].append({"file": p.name, "status": "skipped"})
        else:
            done.add(digest)  # the same content twice in one run counts once
            todo.append((p, data, digest, params))
    max_bytes = settings.max_upload_bytes
    with _executor(workers) as pool:
        futures = []
        for p, data, _digest, params in todo:
            if isinstance(params, InputError):
                futures.append(None)
                continue
            geometry = _geometry(url, params.asset)
            args = (data, p.name, params, geometry, max_bytes)
            futures.append(pool.submit(_analyse_job, *args) if pool else args)
        for (p, data, digest, params), fut in zip(todo, futures, strict=True):
            if fut is None:
                outcome: Analysed | InputError = params  # type: ignore[assignment]
            elif isinstance(fut, tuple):
                outcome = _analyse_job(*fut)
            else:
                outcome = fut.result()
            entry = _store(url=url, path=p, data=data, digest=digest, params=params,
                           outcome=outcome, run_id=run_id, max_bytes=max_bytes)
            report[entry["status"]] += 1
            report["files"].append(entry)
    report["finished_at"] = utcnow().isoformat()
    with session_scope(url) as s:
        run = s.get(BatchRun, run_id)
        run.finished_at, run.report = utcnow(), report
    log.info("batch run %s on %s: %d seen, %d processed, %d skipped, %d rejected", run_id,
             directory, report["seen"], report["processed"], report["skipped"],
             report["rejected"])
    return report


def _geometry(url: str, asset: str | None) -> dict[str, Any] | None:
    if not asset:
        return None
    with session_scope(url) as s:
        gb = assets_crud.get_gearbox(session=s, asset=asset)
        return dict(gb.geometry) if gb else None


def _store(*, url: str, path: Path, data: bytes, digest: str,
           params: IngestParams | InputError, outcome: Analysed | InputError, run_id: int,
           max_bytes: int) -> dict[str, Any]:
    """Commit the result of one file and its ledger row together."""
    try:
        with session_scope(url) as s:
            write_transaction(s)
            if s.get(BatchLedger, digest) is not None:
                return {"file": path.name, "status": "skipped"}
            if isinstance(outcome, InputError):
                reason = str(outcome).splitlines()[0] if str(outcome) else "unreadable file"
                s.add(BatchLedger(content_hash=digest, filename=path.name, status="rejected",
                                  reason=reason, run_id=run_id))
                s.flush()
                return {"file": path.name, "status": "rejected", "reason": reason}
            assert isinstance(params, IngestParams)
            res = ingest_recording(session=s, data=data, filename=path.name, params=params,
                                   max_bytes=max_bytes, source="batch", digest=digest,
                                   analysed=outcome)
            s.add(BatchLedger(content_hash=digest, filename=path.name, status="done",
                              recording_id=res.recording.id, run_id=run_id))
            s.flush()
            diag = res.recording.diagnoses[-1].result if res.recording.diagnoses else {}
            return {"file": path.name, "status": "processed", "recording_id": res.recording.id,
                    "condition": diag.get("condition"), "wear_mm": diag.get("wear_mm")}
    except IntegrityError:  # another runner committed this content first
        return {"file": path.name, "status": "skipped"}


@contextlib.contextmanager
def _executor(workers: int) -> Iterator[Executor | None]:
    if workers <= 1:
        yield None
        return
    import multiprocessing as mp

    with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("fork")) as pool:
        yield pool


@contextlib.contextmanager
def scan_lock(settings: Settings) -> Iterator[bool]:
    """Non-blocking lock so only one scheduler of this machine scans the inbox at a time."""
    path = Path(settings.DATA_DIR) / "batch-scan.lock"
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "a") as fh:
        try:
            fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            yield False
            return
        try:
            yield True
        finally:
            fcntl.flock(fh, fcntl.LOCK_UN)
