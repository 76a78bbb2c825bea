"""Batch diagnostics of a directory, exactly once per file content.

Each new file is read, diagnosed and stored together with its ledger row in ONE transaction,
so a crash (even ``kill -9``) at any instant leaves either both or neither: the next run skips
what was committed and redoes the rest. The ledger is keyed by the file's sha256, so a file is
processed once however often it is renamed, copied back or rescanned, and two runners at once
cannot both store it (the second hits the ledger's primary key and counts it as skipped).

Files stay where they are (the inbox may be a depot's drop folder, read-only to GearWatch):
instead of moving them to ``done/``, each file's name, size and mtime (and its sidecar's) are
kept with its ledger key (``batch_files``), so a scan stats every file but reads only new or
changed ones, and an inbox of N files already done costs N ``stat`` calls, no reads.
"""

from __future__ import annotations

import contextlib
import datetime as dt
import fcntl
import hashlib
import json
import logging
import math
import multiprocessing as mp
import os
import socket
import time
from collections import deque
from collections.abc import Iterator
from concurrent.futures import Executor, ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from sqlalchemy import select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from app.core import asset_model
from app.core.config import Settings
from app.crud import assets as assets_crud
from app.db.models import BatchFile, BatchLedger, BatchRun, utcnow
from app.db.session import session_scope
from app.services import analysis
from app.services.ingest import Analysed, IngestParams, analyse, content_hash, ingest_recording
from simulator.errors import InputError

log = logging.getLogger("gearwatch.batch")
SKIP_SUFFIXES = (".json", ".part", ".tmp", ".partial", ".lock")
SIDECAR_KEYS = {"rpm", "torque_nm", "fs_hz", "asset", "units", "channel", "recorded_at",
                "odometer_km", "tach_channel", "tach_ppr"}
REPORT_SKIPPED_LISTED = 20  # skipped or pending files named in a report; the rest counted
REPORT_MAX_FILES = 1000  # entries of any status in one report (the counts stay exact)
REASON_CHARS = 500  # a rejection's reason as stored and reported
# an unfinished run of another machine is taken as interrupted only after this long
OTHER_HOST_RUN_STALE_S = 24 * 3600.0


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
    for k in ("rpm", "torque_nm", "fs_hz", "odometer_km"):
        if meta.get(k) is not None:
            v = meta[k]
            if (isinstance(v, bool) or not isinstance(v, int | float)
                    or (isinstance(v, int) and abs(v) > 1e300) or not math.isfinite(v)):
                raise InputError(f"sidecar `{side.name}`: `{k}` must be a number, got {v!r}")
            kw[k] = float(v)
    for k in ("asset", "units", "channel", "tach_channel"):
        if meta.get(k) is not None:
            kw[k] = str(meta[k])
    if meta.get("tach_ppr") is not None:  # the tachometer's pulses per revolution
        v = meta["tach_ppr"]
        if isinstance(v, bool) or not isinstance(v, int) or not 1 <= v <= 100000:
            raise InputError(f"sidecar `{side.name}`: `tach_ppr` must be a whole number of "
                             f"pulses per revolution in [1, 100000], got {v!r}")
        kw["tach_ppr"] = v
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
    seen: tuple[int, int, str]  # size, mtime_ns and sidecar signature, stat-ed before the read


@dataclass(frozen=True)
class _Failed:
    """An analysis that raised something other than a refusal of the file (picklable)."""

    reason: str


def _signature(path: Path) -> tuple[int, int, str]:
    """Size and mtime (ns) of ``path`` and ``size:mtime_ns`` of its sidecar ("" if none)."""
    st = path.stat()
    try:
        side = sidecar_of(path).stat()
        side_sig = f"{side.st_size}:{side.st_mtime_ns}"
    except FileNotFoundError:
        side_sig = ""
    return st.st_size, st.st_mtime_ns, side_sig


def _prepare(path: Path, max_bytes: int, seen: tuple[int, int, str]) -> _Item:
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
    return _Item(path, data, digest, key, params, seen)


def _analyse_job(data: bytes, filename: str, params: IngestParams,
                 model: tuple[dict[str, Any] | None, dict[str, Any] | None],
                 max_bytes: int) -> Analysed | InputError | _Failed:
    geometry, baseline = model
    try:
        return analyse(data, filename=filename, params=params, geometry=geometry,
                       max_bytes=max_bytes, baseline=baseline)
    except InputError as exc:
        return exc
    except Exception as exc:  # noqa: BLE001 - one file's failure must not stop the inbox
        log.exception("analysis of %s failed", filename)
        return _Failed(f"the analysis failed ({type(exc).__name__}: {exc})"[:REASON_CHARS])


def run_batch(*, settings: Settings, directory: Path, workers: int = 1,
              min_age_s: float = 0.0) -> dict[str, Any]:
    """Diagnose every new file of ``directory``; returns the run's summary report.

    ``workers > 1`` analyses files in a process pool while this process stores results.
    Files modified less than ``min_age_s`` ago are left for the next run (``pending``): the
    scheduler uses this so a file still being copied into the inbox is not read half-written.
    A file counts as new when its bytes or its sidecar's bytes have not been seen before; a
    file whose name, size and mtime (and its sidecar's) are as when it was last processed is
    skipped without being read (``batch_files``). A file the reader refuses, one stored
    already with other parameters and one whose analysis fails are ``rejected`` with their
    reason, once; the scan goes on. The report names every processed and rejected file but
    only the first :data:`REPORT_SKIPPED_LISTED` skipped or pending ones (``not_listed``
    counts the rest). A run left unfinished by a process that is gone is closed
    (``status: interrupted``) when the next run starts.
    """
    url = settings.database_url
    directory = Path(directory).resolve()
    files = candidate_files(directory)
    owner = f"{socket.gethostname()}:{os.getpid()}:{_started(os.getpid())}"[:300]
    with session_scope(url) as s:
        _close_interrupted(s, directory=str(directory), by=owner)
        run = BatchRun(directory=str(directory), owner=owner)
        s.add(run)
        s.flush()
        run_id, started = run.id, run.started_at
    report: dict[str, Any] = {"run_id": run_id, "directory": str(directory),
                              "started_at": started.isoformat(), "seen": len(files),
                              "processed": 0, "skipped": 0, "rejected": 0, "pending": 0,
                              "files": [], "not_listed": 0}
    try:
        _scan(settings=settings, directory=directory, files=files, workers=workers,
              min_age_s=min_age_s, run_id=run_id, report=report)
    except BaseException as exc:
        report["status"] = "failed"
        report["error"] = f"{type(exc).__name__}: {exc}"[:REASON_CHARS]
        _finish_run(url, run_id, report, quiet=True)
        raise
    report["status"] = "finished"
    _finish_run(url, run_id, report)
    log.info("batch run %s on %s: %d seen, %d processed, %d skipped, %d rejected", run_id,
             directory, report["seen"], report["processed"], report["skipped"],
             report["rejected"])
    return report


def _scan(*, settings: Settings, directory: Path, files: list[Path], workers: int,
          min_age_s: float, run_id: int, report: dict[str, Any]) -> None:
    url = settings.database_url
    with session_scope(url, write=False) as s:
        done = set(s.scalars(select(BatchLedger.content_hash)))
        known = {f.filename: ((f.size_bytes, f.mtime_ns, f.sidecar), f.ledger_key)
                 for f in s.scalars(select(BatchFile).where(
                     BatchFile.directory == str(directory)))}
    max_bytes = settings.max_upload_bytes
    window: deque[tuple[_Item, Any]] = deque()
    quiet_listed = 0

    def note(entry: dict[str, Any]) -> None:
        nonlocal quiet_listed
        report[entry["status"]] += 1
        quiet = entry["status"] in ("skipped", "pending")
        if (quiet and quiet_listed >= REPORT_SKIPPED_LISTED) \
                or len(report["files"]) >= REPORT_MAX_FILES:
            report["not_listed"] += 1
            return
        quiet_listed += quiet
        report["files"].append(entry)

    def drain_one() -> None:
        item, fut = window.popleft()
        if isinstance(item.params, InputError):
            outcome: Analysed | InputError | _Failed = item.params
        elif isinstance(fut, tuple):
            outcome = _analyse_job(*fut)
        else:
            outcome = fut.result()
        note(_store(url=url, item=item, outcome=outcome, run_id=run_id, max_bytes=max_bytes,
                    compression=settings.BLOB_COMPRESSION, blob_dir=settings.blob_dir,
                    directory=str(directory)))

    if workers > 1:
        analysis.warm_up()  # compile once here; forked workers inherit the compiled code
    now = time.time()
    with _executor(workers) as pool:
        for p in files:  # stream: at most 2 x workers files in memory
            try:
                seen = _signature(p)
                if min_age_s and now - seen[1] / 1e9 < min_age_s:
                    note({"file": p.name, "status": "pending"})  # may still be being written
                    continue
                prior = known.get(p.name)
                if prior is not None and prior[0] == seen and prior[1] in done:
                    note({"file": p.name, "status": "skipped"})  # unchanged: not read again
                    continue
                item = _prepare(p, max_bytes, seen)
            except OSError as exc:  # gone meanwhile, or unreadable: the next scan retries
                note({"file": p.name, "status": "pending",
                      "reason": f"cannot read it: {exc.strerror or exc}"})
                continue
            if item.key in done:
                _remember(url, directory=str(directory), item=item)
                note({"file": p.name, "status": "skipped"})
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


def _finish_run(url: str, run_id: int, report: dict[str, Any], *, quiet: bool = False) -> None:
    report["finished_at"] = utcnow().isoformat()
    try:
        with session_scope(url) as s:
            run = s.get(BatchRun, run_id)
            run.finished_at, run.report = utcnow(), report
    except Exception:
        if not quiet:
            raise
        log.exception("could not close batch run %s (the next run closes it)", run_id)


def _close_interrupted(session: Session, *, directory: str, by: str) -> None:
    """Close the unfinished runs of ``directory`` whose process is gone (killed)."""
    host = socket.gethostname()
    now = utcnow()
    for run in session.scalars(select(BatchRun).where(BatchRun.directory == directory,
                                                      BatchRun.finished_at.is_(None))):
        started = run.started_at if run.started_at.tzinfo else run.started_at.replace(
            tzinfo=dt.UTC)
        if not _owner_gone(run.owner, host=host, age_s=(now - started).total_seconds()):
            continue
        run.finished_at = now
        run.report = {**(run.report or {}), "run_id": run.id, "status": "interrupted",
                      "closed_by": by, "finished_at": now.isoformat()}
        log.warning("batch run %s (%s) was interrupted; closed", run.id, run.owner)


def _started(pid: int) -> str:
    """When process ``pid`` started (clock ticks since boot, from /proc), "" if unknown: with
    the pid it names one process, also after a container restart reuses the pid."""
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[19]
    except (OSError, IndexError):
        return ""


def _owner_gone(owner: str | None, *, host: str, age_s: float) -> bool:
    """Whether the process ``host:pid:start`` that opened a run is gone."""
    if not owner:
        return True  # recorded before runs had owners
    o_host, _, rest = owner.partition(":")
    o_pid, _, o_start = rest.partition(":")
    if o_host != host or not o_pid.isdigit():  # another machine's: only when long stale
        return age_s > OTHER_HOST_RUN_STALE_S
    pid = int(o_pid)
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return True
    except PermissionError:
        pass  # alive, someone else's
    return bool(o_start) and _started(pid) != o_start  # the pid now names another process


def _remember(url: str, *, directory: str, item: _Item,
              session: Session | None = None) -> None:
    """Record the file's name, size and mtime with its ledger key (see ``batch_files``)."""
    size, mtime_ns, side = item.seen
    if session is None:
        try:
            with session_scope(url) as s:
                _remember(url, directory=directory, item=item, session=s)
        except IntegrityError:  # another runner recorded it first
            pass
        return
    row = session.get(BatchFile, (directory, item.path.name))
    if row is None:
        session.add(BatchFile(directory=directory, filename=item.path.name, size_bytes=size,
                              mtime_ns=mtime_ns, sidecar=side, ledger_key=item.key))
    else:
        row.size_bytes, row.mtime_ns, row.sidecar, row.ledger_key = size, mtime_ns, side, \
            item.key
        row.seen_at = utcnow()
    session.flush()


def _model(url: str, asset: str | None) -> tuple[dict[str, Any] | None, dict[str, Any] | None]:
    """The asset's model overrides (geometry and calibrated effects) and healthy baseline."""
    if not asset:
        return None, None
    with session_scope(url, write=False) as s:
        gb = assets_crud.get_gearbox(session=s, asset=asset)
        return asset_model.model_overrides(gb), assets_crud.baseline_of(session=s, gb=gb)


def _store(*, url: str, item: _Item, outcome: Analysed | InputError | _Failed, run_id: int,
           max_bytes: int, compression: str, blob_dir: Path | None,
           directory: str) -> dict[str, Any]:
    """Commit the result of one file and its ledger row together."""
    name = item.path.name
    try:
        with session_scope(url) as s:
            if s.get(BatchLedger, item.key) is not None:
                _remember(url, directory=directory, item=item, session=s)
                return {"file": name, "status": "skipped"}
            if not isinstance(outcome, Analysed):
                return _reject(s, item=item, outcome=outcome, run_id=run_id,
                               directory=directory)
            assert isinstance(item.params, IngestParams)
            try:
                with s.begin_nested():
                    res = ingest_recording(session=s, data=item.data, filename=name,
                                           params=item.params, max_bytes=max_bytes,
                                           source="batch", digest=item.digest,
                                           analysed=outcome, compression=compression,
                                           blob_dir=blob_dir)
            except InputError as exc:  # RecordingConflict: stored with other parameters
                return _reject(s, item=item, outcome=exc, run_id=run_id, directory=directory)
            s.add(BatchLedger(content_hash=item.key, filename=name, status="done",
                              recording_id=res.recording.id, run_id=run_id))
            _remember(url, directory=directory, item=item, session=s)
            diag = res.recording.diagnoses[-1].result if res.recording.diagnoses else {}
            return {"file": name, "status": "processed", "recording_id": res.recording.id,
                    "condition": diag.get("condition"), "wear_mm": diag.get("wear_mm")}
    except IntegrityError:  # another runner committed this content first
        return {"file": name, "status": "skipped"}


def _reject(session: Session, *, item: _Item, outcome: InputError | _Failed, run_id: int,
            directory: str) -> dict[str, Any]:
    text = outcome.reason if isinstance(outcome, _Failed) else str(outcome)
    reason = (text.splitlines()[0] if text else "unreadable file")[:REASON_CHARS]
    session.add(BatchLedger(content_hash=item.key, filename=item.path.name, status="rejected",
                            reason=reason, run_id=run_id))
    _remember("", directory=directory, item=item, session=session)
    return {"file": item.path.name, "status": "rejected", "reason": reason}


@contextlib.contextmanager
def _executor(workers: int) -> Iterator[Executor | None]:
    if workers <= 1:
        yield None
        return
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
