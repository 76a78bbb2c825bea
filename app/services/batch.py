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
import hashlib
import json
import logging
import math
import time
from collections import deque
from collections.abc import Iterator
from concurrent.futures import Executor, ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sqlalchemy import select
from sqlalchemy.exc import IntegrityError

from app.core.config import Settings
from app.crud import assets as assets_crud
from app.db.models import BatchLedger, BatchRun, utcnow
from app.db.session import session_scope
from app.services import analysis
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


RECORDING_SUFFIXES = (".csv", ".wav", ".npy", ".txt")  # what NAME.json may stand beside


def sidecar_of(path: Path) -> Path:
    """The sidecar of a recording: ``NAME.csv.json`` when present, else ``NAME.json``
    (``NAME`` without its recording suffix and any ``.gz``)."""
    full = path.with_name(path.name + ".json")
    if full.exists():
        return full
    stem = path.name[:-3] if path.name.lower().endswith(".gz") else path.name
    dot = stem.rfind(".")
    if dot > 0 and stem[dot:].lower() in RECORDING_SUFFIXES:
        return path.with_name(stem[:dot] + ".json")
    return full


def sidecar_params(path: Path) -> IngestParams:
    """Operating point from the sidecar ``NAME.csv.json`` or ``NAME.json`` next to the file
    (all keys optional)."""
    side = sidecar_of(path)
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
    try:  # the same rules as the API's form fields
        return IngestParams(**kw, meta=extra)
    except InputError as exc:
        raise InputError(f"sidecar `{side.name}`: {exc}") from exc


@dataclass
class _Item:
    path: Path
    data: bytes
    digest: str  # sha256 of the file: the recording's content hash
    key: str  # ledger key: sha256 of the file and of its sidecar, if any
    params: IngestParams | InputError


def _prepare(path: Path, max_bytes: int) -> _Item:
    side = sidecar_of(path)
    side_bytes = side.read_bytes() if side.exists() else b""
    size = path.stat().st_size
    if size > max_bytes:  # never read an oversized file into memory: hash it in chunks
        h = hashlib.sha256()
        with path.open("rb") as fh:
            while chunk := fh.read(1 << 20):
                h.update(chunk)
        digest = h.hexdigest()
        params: IngestParams | InputError = InputError(
            f"`{path.name}` is {size} bytes, above the {max_bytes}-byte limit "
            "(GEARWATCH_MAX_UPLOAD_MB)")
        data = b""
    else:
        data = path.read_bytes()
        digest = content_hash(data)
        try:
            params = sidecar_params(path)
        except InputError as exc:
            params = exc
    key = digest if not side_bytes else hashlib.sha256(
        digest.encode() + b"\0sidecar\0" + side_bytes).hexdigest()
    return _Item(path, data, digest, key, params)


def _analyse_job(data: bytes, filename: str, params: IngestParams,
                 model: tuple[dict[str, Any] | None, dict[str, Any] | None],
                 max_bytes: int) -> Analysed | InputError:
    geometry, baseline = model
    try:
        return analyse(data, filename=filename, params=params, geometry=geometry,
                       max_bytes=max_bytes, baseline=baseline)
    except InputError as exc:
        return exc


def run_batch(*, settings: Settings, directory: Path, workers: int = 1,
              min_age_s: float = 0.0) -> dict[str, Any]:
    """Diagnose every new file of ``directory``; returns the run's summary report.

    ``workers > 1`` analyses files in a process pool while this process stores results.
    Files modified less than ``min_age_s`` ago are left for the next run (``pending``): the
    scheduler uses this so a file still being copied into the inbox is not read half-written.
    A file counts as new when its bytes or its sidecar's bytes have not been seen before.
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
                              "processed": 0, "skipped": 0, "rejected": 0, "pending": 0,
                              "files": []}
    with session_scope(url, write=False) as s:
        done = set(s.scalars(select(BatchLedger.content_hash)))
    max_bytes = settings.max_upload_bytes
    window: deque[tuple[_Item, Any]] = deque()

    def drain_one() -> None:
        item, fut = window.popleft()
        if isinstance(item.params, InputError):
            outcome: Analysed | InputError = item.params
        elif isinstance(fut, tuple):
            outcome = _analyse_job(*fut)
        else:
            outcome = fut.result()
        entry = _store(url=url, item=item, outcome=outcome, run_id=run_id, max_bytes=max_bytes,
                       compression=settings.BLOB_COMPRESSION, blob_dir=settings.blob_dir)
        report[entry["status"]] += 1
        report["files"].append(entry)

    if workers > 1:
        analysis.warm_up()  # compile once here; forked workers inherit the compiled code
    now = time.time()
    with _executor(workers) as pool:
        for p in files:  # stream: at most 2 x workers files in memory
            if min_age_s and now - p.stat().st_mtime < min_age_s:
                report["pending"] += 1  # may still be being written: next scan
                report["files"].append({"file": p.name, "status": "pending"})
                continue
            item = _prepare(p, max_bytes)
            if item.key in done:
                report["skipped"] += 1
                report["files"].append({"file": p.name, "status": "skipped"})
                continue
            done.add(item.key)  # the same content twice in one run counts once
            fut: Any = None
            if not isinstance(item.params, InputError):
                args = (item.data, p.name, item.params, _model(url, item.params.asset),
                        max_bytes)
                fut = pool.submit(_analyse_job, *args) if pool else args
            window.append((item, fut))
            while len(window) > 2 * max(workers, 1) - 1:
                drain_one()
        while window:
            drain_one()
    report["finished_at"] = utcnow().isoformat()
    with session_scope(url) as s:
        run = s.get(BatchRun, run_id)
        run.finished_at, run.report = utcnow(), report
    log.info("batch run %s on %s: %d seen, %d processed, %d skipped, %d rejected", run_id,
             directory, report["seen"], report["processed"], report["skipped"],
             report["rejected"])
    return report


def _model(url: str, asset: str | None) -> tuple[dict[str, Any] | None, dict[str, Any] | None]:
    """The asset's model overrides (geometry and calibrated effects) and healthy baseline."""
    if not asset:
        return None, None
    with session_scope(url, write=False) as s:
        gb = assets_crud.get_gearbox(session=s, asset=asset)
        return assets_crud.model_overrides(gb), assets_crud.baseline_of(session=s, gb=gb)


def _store(*, url: str, item: _Item, outcome: Analysed | InputError, run_id: int,
           max_bytes: int, compression: str, blob_dir: Path | None) -> dict[str, Any]:
    """Commit the result of one file and its ledger row together."""
    name = item.path.name
    try:
        with session_scope(url) as s:
            if s.get(BatchLedger, item.key) is not None:
                return {"file": name, "status": "skipped"}
            if isinstance(outcome, InputError):
                reason = str(outcome).splitlines()[0] if str(outcome) else "unreadable file"
                s.add(BatchLedger(content_hash=item.key, filename=name, status="rejected",
                                  reason=reason, run_id=run_id))
                s.flush()
                return {"file": name, "status": "rejected", "reason": reason}
            assert isinstance(item.params, IngestParams)
            res = ingest_recording(session=s, data=item.data, filename=name,
                                   params=item.params, max_bytes=max_bytes, source="batch",
                                   digest=item.digest, analysed=outcome,
                                   compression=compression, blob_dir=blob_dir)
            s.add(BatchLedger(content_hash=item.key, filename=name, status="done",
                              recording_id=res.recording.id, run_id=run_id))
            s.flush()
            diag = res.recording.diagnoses[-1].result if res.recording.diagnoses else {}
            return {"file": name, "status": "processed", "recording_id": res.recording.id,
                    "condition": diag.get("condition"), "wear_mm": diag.get("wear_mm")}
    except IntegrityError:  # another runner committed this content first
        return {"file": name, "status": "skipped"}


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
