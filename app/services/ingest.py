"""Ingest one recording: hash, dedupe, read, diagnose, store — as one transaction.

Used by ``POST /api/v1/recordings`` and by the batch runner, so both store the same thing.
"""

from __future__ import annotations

import datetime as dt
import functools
import hashlib
import itertools
import os
import re
import threading
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from app.core import asset_model
from app.core.config import get_settings
from app.core.memory import trim, tune_malloc
from app.crud import assets as assets_crud
from app.crud import blobfiles
from app.crud import recordings as rec_crud
from app.db.models import RecordingRow, as_utc
from app.db.session import begin_write, end_read
from app.schemas import ASSET_PATTERN
from app.services import analysis
from simulator.errors import InputError

UNITS = ("m/s2", "g")


@dataclass(frozen=True)
class IngestParams:
    """Operating point and metadata given with a file (form fields or a sidecar JSON)."""

    rpm: float | None = None
    torque_nm: float | None = None
    fs_hz: float | None = None
    asset: str | None = None
    units: str = "m/s2"
    channel: str | None = None
    recorded_at: dt.datetime | None = None
    odometer_km: float | None = None  # the train's odometer when recorded, km
    tach_channel: str | None = None  # the file's tachometer pulse column (name or index)
    tach_ppr: int | None = None  # its pulses per revolution (default: the gearbox's tachometer)
    meta: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name, lo, hi in (("rpm", 1.0, 30000.0), ("torque_nm", 0.0, 1e5),
                             ("fs_hz", 100.0, 1e6), ("odometer_km", 0.0, 1e8)):
            v = getattr(self, name)
            if v is not None and not (lo <= v <= hi):  # also rejects NaN
                raise InputError(f"`{name}` must lie in [{lo:g}, {hi:g}], got {v!r}")
        if self.units not in UNITS:
            raise InputError(f"`units` must be one of {', '.join(UNITS)}, got {self.units!r}")
        if self.asset is not None and not re.fullmatch(ASSET_PATTERN, self.asset):
            raise InputError(f"`asset` must match {ASSET_PATTERN}, got {self.asset[:60]!r}")
        if self.channel is not None and len(self.channel) > 100:
            raise InputError("`channel` is longer than 100 characters")
        if self.tach_channel is not None and len(self.tach_channel) > 100:
            raise InputError("`tach_channel` is longer than 100 characters")
        if self.tach_ppr is not None and self.tach_channel is None:
            raise InputError("`tach_ppr` goes with `tach_channel`: name the tachometer's column")
        if self.tach_ppr is not None and not 1 <= self.tach_ppr <= 10000:
            raise InputError(f"`tach_ppr` must lie in [1, 10000], got {self.tach_ppr!r}")
        if self.recorded_at is not None:  # stored in UTC (app.db.models.UTCDateTime)
            try:
                object.__setattr__(self, "recorded_at", as_utc(self.recorded_at))
            except OverflowError:
                raise InputError(f"`recorded_at` {self.recorded_at.isoformat()} lies outside "
                                 "the years 1-9999 in UTC") from None


class RecordingConflict(InputError):
    """The same file is stored for this asset already, with other parameters (API: 409)."""


def check_odometer(*, session: Session, params: IngestParams) -> None:
    """InputError (API: 422) when the asset's odometer would run backwards with this reading:
    a recording made earlier with more km, or later with fewer."""
    if params.odometer_km is None or not params.asset:
        return
    t = (params.recorded_at or dt.datetime.now(dt.UTC)).astimezone(dt.UTC)
    other = rec_crud.odometer_conflict(session=session, asset=params.asset, recorded_at=t,
                                       odometer_km=params.odometer_km)
    if other is not None:
        raise InputError(
            f"odometer runs backwards for asset `{params.asset}`: {params.odometer_km:g} km "
            f"at {t.isoformat()} against {other.odometer_km:g} km at "
            f"{other.recorded_at.isoformat()} (recording {other.id}); check `odometer_km` "
            "and `recorded_at`")


def _same_or_conflict(existing: RecordingRow, params: IngestParams) -> RecordingRow:
    """``existing`` if the request asks nothing that contradicts it, else RecordingConflict:
    a re-sent file must not silently get the first upload's operating point or channel."""
    differ = []
    for name in ("rpm", "torque_nm"):
        given, stored = getattr(params, name), getattr(existing, name)
        if given is not None and (stored is None or abs(given - stored) > 1e-9 * abs(given)):
            differ.append(f"{name} {stored!r} (sent {given!r})")
    if params.units != existing.units:
        differ.append(f"units {existing.units!r} (sent {params.units!r})")
    if params.channel is not None and params.channel != existing.channel:
        differ.append(f"channel {existing.channel!r} (sent {params.channel!r})")
    fs_given = (existing.meta or {}).get("fs_hz_given")
    if params.fs_hz is not None and fs_given != params.fs_hz:
        differ.append(f"fs_hz {fs_given!r} (sent {params.fs_hz!r})")
    if differ:
        raise RecordingConflict(
            f"this file is already stored as recording {existing.id} with " + ", ".join(differ)
            + "; send it under another asset to analyse it with other parameters")
    return existing


@dataclass(frozen=True)
class IngestResult:
    recording: RecordingRow
    created: bool  # False: the same file for the same asset was already stored


def content_hash(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


@dataclass(frozen=True)
class Analysed:
    """What the analysis made of a file: reader metadata and the diagnosis (picklable)."""

    fs_hz: float
    n_samples: int
    channel: str | None
    warnings: list[str]
    diagnosis: dict[str, Any]


_pool: ThreadPoolExecutor | None = None
_pool_lock = threading.Lock()
_analyses = itertools.count(1)
_backlog = 0  # see analysis_backlog
TRIM_EVERY = 16  # analyses between two malloc_trim calls (app.core.memory)


def analysis_pool() -> ThreadPoolExecutor:
    """The per-process analysis threads (``GEARWATCH_ANALYSIS_CONCURRENCY`` of them).

    The analysis is CPU-bound numpy work: run by many request threads at once in one process
    it only trades the GIL back and forth (throughput measured: docs/reliability.md), and
    run by whichever request thread comes, every one of them grows a malloc
    arena of its own (memory not flat under load, see :mod:`app.core.memory`). So requests
    hand the analysis to these fixed threads and wait; reads are not gated."""
    global _pool
    with _pool_lock:
        if _pool is None:
            tune_malloc()
            _pool = ThreadPoolExecutor(max_workers=get_settings().ANALYSIS_CONCURRENCY,
                                       thread_name_prefix="analysis")
        return _pool


def analysis_backlog() -> int:
    """Uploads of this process waiting for their analysis or in it."""
    return _backlog


def _forget_pool_after_fork() -> None:
    global _pool, _pool_lock, _backlog
    _pool, _pool_lock = None, threading.Lock()  # the parent's threads do not exist here
    _backlog = 0


os.register_at_fork(after_in_child=_forget_pool_after_fork)


def _analyse_in_pool(data: bytes, *, stage: Callable[[], blobfiles.Staged] | None,
                     **kwargs: Any) -> tuple[Analysed, blobfiles.Staged | None]:
    """:func:`analyse` on the process's analysis threads, counted in :func:`analysis_backlog`
    while it waits and runs; meanwhile this thread runs ``stage`` (the upload's bytes written
    and fsynced under a temporary name, a part of a 1 MB upload's latency now spent during the
    analysis). A refused file's staged bytes are removed again; a file
    that could not be staged is refused only once the analysis has accepted it (a bad file
    is told as bad first)."""
    global _backlog
    with _pool_lock:
        _backlog += 1
    try:
        job = analysis_pool().submit(_analyse_and_trim, data, **kwargs)
        staged, failed = None, None
        try:
            staged = stage() if stage is not None else None
        except blobfiles.BlobStoreUnavailable as exc:
            failed = exc
        try:
            analysed = job.result()
        except BaseException:
            if staged is not None:
                blobfiles.discard(staged)
            raise
        if failed is not None:
            raise failed
        return analysed, staged
    finally:
        with _pool_lock:
            _backlog -= 1


def _analyse_and_trim(*args: Any, **kwargs: Any) -> Analysed:
    try:
        return analyse(*args, **kwargs)
    finally:
        if next(_analyses) % TRIM_EVERY == 0:
            trim()


def analyse(data: bytes, *, filename: str, params: IngestParams,
            geometry: dict[str, Any] | None, max_bytes: int | None = None,
            baseline: dict[str, Any] | None = None) -> Analysed:
    """Read and diagnose a file (no storage; safe to run in a worker process).

    ``geometry`` holds the asset's model overrides (``app.core.asset_model.model_overrides``:
    dotted geometry keys and calibrated ``effects``).

    A bad file raises the reader's :class:`~simulator.errors.InputError`.
    """
    rec = analysis.read_recording(data, filename=filename, fs_hz=params.fs_hz,
                                  channel=params.channel, units=params.units,
                                  max_bytes=max_bytes)
    # a calibrated asset is diagnosed with its calibrated model once that library is built
    gearbox, model_info, model_warnings = analysis.diagnosis_model(
        analysis.gearbox_for(geometry))
    kw: dict[str, Any] = {"baseline": baseline} if baseline is not None else {}  # healthy rec.
    tach = _tach(data, filename, params, float(rec.fs_hz), gearbox)
    if tach is not None:  # the tachometer's angle track: speed and order tracking from it
        kw["tach"] = tach
    if baseline is None and get_settings().REFINE_AFTER_UPLOAD:
        kw["refine"] = "cached"  # local signatures another upload's refine job simulated
    diag = analysis.diagnose(rec, rpm=params.rpm, torque_nm=params.torque_nm, gearbox=gearbox,
                             **kw)
    diag.setdefault("model_version", analysis.model_version(gearbox))
    if params.asset:  # the form field, not only a sidecar's, names the asset diagnosed
        diag["asset"] = params.asset
    if model_info is not None:
        diag["model"] = model_info
    twin = asset_model.twin_of(geometry)
    if twin is not None:  # the twin version this diagnosis used (its model_version: the hash)
        diag["twin"] = twin
    if model_warnings:
        diag["warnings"] = [*(diag.get("warnings") or []), *model_warnings]
    warnings = [str(w) for w in (getattr(rec, "warnings", None) or [])] + model_warnings
    return Analysed(fs_hz=float(rec.fs_hz), n_samples=int(len(rec.signal)),
                    channel=getattr(rec, "channel", None), warnings=warnings,
                    diagnosis=analysis.json_safe(diag))


def _tach(data: bytes, filename: str, params: IngestParams, fs_hz: float,
          gearbox: Any) -> Any:
    """The angle track of the file's tachometer column, or None when none is named; pulses per
    revolution from the form, else the asset's gearbox's tachometer."""
    if params.tach_channel is None:
        return None
    ppr = params.tach_ppr
    if ppr is None:
        tach = analysis.gearbox_layout(gearbox)["tachometer"]
        if tach is None:
            raise InputError("`tach_channel` needs `tach_ppr` (pulses per revolution): the "
                             "asset's gearbox has no tachometer to take it from")
        ppr = int(tach["pulses_per_rev"])
    try:
        return analysis.tach_track(data, filename=filename, channel=params.tach_channel,
                                   pulses_per_rev=ppr, fs_hz=fs_hz, gearbox=gearbox)
    except InputError:
        raise
    except ValueError as exc:
        raise InputError(f"tachometer channel `{params.tach_channel}`: {exc}") from exc


def ingest_recording(*, session: Session, data: bytes, filename: str, params: IngestParams,
                     max_bytes: int | None = None, source: str = "api",
                     digest: str | None = None, analysed: Analysed | None = None,
                     compression: str = "none", blob_dir: Path | None = None) -> IngestResult:
    """Store a recording and its diagnosis, or return the stored one (idempotent).

    Nothing is committed here: the caller commits, and any error (a bad file raises the
    reader's :class:`~simulator.errors.InputError`) leaves the database untouched.
    ``analysed`` lets the batch runner pass an analysis done in a worker process.
    ``blob_dir`` (``Settings.blob_dir``): keep the bytes in a file there, written before the
    write transaction begins (:mod:`app.crud.blobfiles`), instead of in the database.
    """
    digest = digest or content_hash(data)
    existing = rec_crud.find_recording(session=session, content_hash=digest, asset=params.asset)
    if existing is not None:
        return IngestResult(_same_or_conflict(existing, params), False)
    check_odometer(session=session, params=params)
    if analysed is None:
        # analyse with no transaction open, so no lock is held during the slow part
        gb_row = assets_crud.get_gearbox(session=session, asset=params.asset) if params.asset \
            else None
        geometry = asset_model.model_overrides(gb_row)
        baseline = assets_crud.baseline_of(session=session, gb=gb_row)
        gb_id = gb_row.id if gb_row is not None else None  # gearboxes are never deleted
        end_read(session)
        analysed, staged = _analyse_in_pool(
            data, filename=filename, params=params, geometry=geometry, max_bytes=max_bytes,
            baseline=baseline, stage=None if blob_dir is None else functools.partial(
                rec_crud.stage_blob_file, blob_dir=blob_dir, digest=digest, data=data,
                compression=compression))
        # named now, outside the write lock: an existing name is always a whole file
        blob_file = None if staged is None else blobfiles.finish(staged)
        # inside the writers' queue only the writes: the same file stored by someone else
        # meanwhile fails the insert on the unique key (the IntegrityError below), and the
        # asset's gearbox found before the analysis still exists
        begin_write(session)
    else:
        blob_file = _put_file(blob_dir, digest, data, compression)
        gb_id = None
    if gb_id is None and params.asset:
        gb_id = assets_crud.ensure_gearbox(session=session, asset=params.asset).id
    try:
        with session.begin_nested():
            row = rec_crud.create_recording(
                session=session, content_hash=digest, data=data, asset=params.asset,
                gearbox_id=gb_id, filename=filename,
                fs_hz=analysed.fs_hz, n_samples=analysed.n_samples, channel=analysed.channel,
                units=params.units, rpm=params.rpm, torque_nm=params.torque_nm,
                recorded_at=params.recorded_at, source=source, warnings=analysed.warnings,
                meta=analysis.json_safe(_meta(params)), diagnosis=analysed.diagnosis,
                compression=compression, blob_file=blob_file, odometer_km=params.odometer_km)
    except IntegrityError:  # a concurrent upload of the same file won the race
        existing = rec_crud.find_recording(session=session, content_hash=digest,
                                           asset=params.asset)
        if existing is None:
            raise
        return IngestResult(_same_or_conflict(existing, params), False)
    return IngestResult(row, True)


def _put_file(blob_dir: Path | None, digest: str, data: bytes, compression: str) -> str | None:
    if blob_dir is None:
        return None
    return rec_crud.store_blob_file(blob_dir=blob_dir, digest=digest, data=data,
                                    compression=compression)


def _meta(params: IngestParams) -> dict[str, Any]:
    meta = dict(params.meta)
    if params.fs_hz is not None:  # re-reading the stored file needs the rate it was read with
        meta["fs_hz_given"] = params.fs_hz
    if params.tach_channel is not None:
        meta["tach"] = {"channel": params.tach_channel, "pulses_per_rev": params.tach_ppr}
    return meta

