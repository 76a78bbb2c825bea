"""The reference library in the service database: build once per model, load fast, match.

A library is stored under its key (:func:`diagnostics.library.library_key`: model hash of the
gearbox's parameters and calibrated effects, code version, signature settings): one
``reference_libraries`` row (grid, settings, status) and one ``library_signatures`` row per grid
point (``spread`` holds the realisations' feature values, ``features`` the feature summary of
realisation 0, ``spectrum`` its compact spectrum). It is rebuilt only when the key changes or
the grid asks for points not yet stored; those already stored are reused.

Loading reads only the columns matching needs (the realisation samples), so a cached library
loads in well under 0.2 s; the per-point feature summaries and spectra stay in the database for
``GET /api/v1/library``.
"""

from __future__ import annotations

import logging
import threading
from collections.abc import Mapping, Sequence
from dataclasses import asdict
from typing import Any

from sqlalchemy import delete, select, tuple_
from sqlalchemy.orm import Session

from app.core.asset_model import gearbox_for, model_overrides
from app.core.config import Settings, get_settings
from app.crud import assets as assets_crud
from app.db.models import LibrarySignature, ReferenceLibrary, utcnow
from app.db.session import session_scope
from app.services.job_kinds import ProgressFn, job_kind
from diagnostics.executor import ProgressCallback, make_executor
from diagnostics.library import (
    SIGNATURE_SCHEMA,
    Library,
    LibraryGrid,
    Signature,
    SignatureSettings,
    build_library,
    default_grid,
    library_key,
)
from diagnostics.matching import Baseline, ConditionThresholds, LibraryMatcher
from simulator.params import Gearbox

log = logging.getLogger("gearwatch.library")

# FeatureSet.to_dict() entries too bulky for the per-point summary row (kept out of the DB)
_BULKY = ("spectrum", "poincare", "envelope")

_cache: dict[tuple[str, str], Library] = {}
_cache_lock = threading.Lock()


def _round_point(w: float, rpm: float, tq: float) -> tuple[float, float, float]:
    return (round(w, 6), round(rpm, 3), round(tq, 3))


def _row_of(key: str, sig: Signature) -> LibrarySignature:
    feats = {k: v for k, v in sig.features.items() if k not in _BULKY}
    spread = {"schema": SIGNATURE_SCHEMA, "samples": sig.samples, "motion": sig.motion,
              "elapsed_s": round(sig.elapsed_s, 4), "index": list(sig.index)}
    return LibrarySignature(model_hash=key, wear_mm=round(sig.wear_mm, 6),
                            rpm=round(sig.rpm, 3), torque_nm=round(sig.torque_nm, 3),
                            features=feats, spread=spread,
                            spectrum=dict(sig.features.get("spectrum") or {}))


def stored_signatures(*, session: Session, key: str) -> list[Signature]:
    """The signatures stored under ``key`` (realisation samples and motion only)."""
    rows = session.execute(
        select(LibrarySignature.wear_mm, LibrarySignature.rpm, LibrarySignature.torque_nm,
               LibrarySignature.spread).where(LibrarySignature.model_hash == key)).all()
    out = []
    for w, rpm, tq, spread in rows:
        if not isinstance(spread, Mapping) or spread.get("schema") != SIGNATURE_SCHEMA:
            continue
        out.append(Signature(wear_mm=w, rpm=rpm, torque_nm=tq, samples=dict(spread["samples"]),
                             motion=str(spread.get("motion", "unknown")),
                             elapsed_s=float(spread.get("elapsed_s", 0.0)),
                             index=tuple(spread.get("index", (0, 0, 0)))))
    return out


def save_signatures(*, session: Session, key: str, signatures: Sequence[Signature]) -> int:
    """Insert (or replace) the rows of ``signatures`` under ``key``."""
    if not signatures:
        return 0
    points = [_round_point(s.wear_mm, s.rpm, s.torque_nm) for s in signatures]
    for chunk in range(0, len(points), 200):
        session.execute(delete(LibrarySignature).where(
            LibrarySignature.model_hash == key,
            tuple_(LibrarySignature.wear_mm, LibrarySignature.rpm,
                   LibrarySignature.torque_nm).in_(points[chunk:chunk + 200])))
    session.add_all([_row_of(key, s) for s in signatures])
    session.flush()
    return len(signatures)


def load_library(*, session: Session, key: str, use_cache: bool = True) -> Library | None:
    """The complete library stored under ``key``, or None (absent, or still building)."""
    url = str(session.get_bind().url)
    if use_cache:
        with _cache_lock:
            hit = _cache.get((url, key))
        if hit is not None:
            return hit
    row = session.get(ReferenceLibrary, key)
    if row is None or row.status != "complete":
        return None
    grid = LibraryGrid.from_dict(row.grid)
    try:
        lib = Library.from_signatures(key, grid, stored_signatures(session=session, key=key),
                                      meta={**row.meta, "settings": row.settings,
                                            "asset": row.asset_code})
    except ValueError:  # rows lost or from an older schema: treat as absent, rebuild
        return None
    with _cache_lock:
        _cache[(url, key)] = lib
    return lib


def clear_cache() -> None:
    """Forget the in-process library cache (tests, benchmarks)."""
    with _cache_lock:
        _cache.clear()
        _matchers.clear()


def library_status(*, session: Session, key: str) -> dict[str, Any] | None:
    row = session.get(ReferenceLibrary, key)
    if row is None:
        return None
    return {"key": row.key, "asset": row.asset_code, "status": row.status, "grid": row.grid,
            "settings": row.settings, "meta": row.meta,
            "updated_at": row.updated_at.isoformat() if row.updated_at else None}


def _upsert_row(session: Session, key: str, *, asset_code: str, status: str, grid: LibraryGrid,
                sig_settings: SignatureSettings, gearbox: Gearbox,
                meta: Mapping[str, Any] | None = None) -> None:
    row = session.get(ReferenceLibrary, key)
    if row is None:
        row = ReferenceLibrary(key=key, asset_code=asset_code, grid=grid.to_dict())
        session.add(row)
    row.status, row.grid, row.asset_code = status, grid.to_dict(), asset_code
    row.settings, row.gearbox = asdict(sig_settings), gearbox.to_dict()
    if meta is not None:
        row.meta = {k: v for k, v in meta.items() if k not in ("gearbox", "settings")}
    row.updated_at = utcnow()
    session.flush()


def ensure_library(*, settings: Settings, gearbox: Gearbox, grid: LibraryGrid | None = None,
                   sig_settings: SignatureSettings | None = None, asset_code: str = "",
                   force: bool = False, progress: ProgressCallback | None = None,
                   max_workers: int | None = None) -> tuple[Library, bool]:
    """Load the gearbox's library, building (only the missing points of) it when needed.

    Parameters
    ----------
    settings : Settings
        Database URL and ``DASK_SCHEDULER`` (unset: the local process pool).
    gearbox : Gearbox
        The asset's model; its calibrated ``effects`` are part of the key.
    grid : LibraryGrid, optional
        Default :func:`diagnostics.library.default_grid` of the gearbox.
    force : bool
        Simulate every point again even when stored.
    progress : callable, optional
        ``progress(fraction, message)``.

    Returns
    -------
    (Library, bool)
        The library and whether anything was simulated.
    """
    st = sig_settings or SignatureSettings()
    grid = grid or default_grid(gearbox)
    key = library_key(gearbox, st)
    url = settings.database_url
    with session_scope(url) as s:
        row = s.get(ReferenceLibrary, key)
        if not force and row is not None and row.status == "complete" and \
                LibraryGrid.from_dict(row.grid) == grid:
            lib = load_library(session=s, key=key)
            if lib is not None:
                if progress is not None:
                    progress(1.0, "library up to date")
                return lib, False
        existing = [] if force else stored_signatures(session=s, key=key)
        _upsert_row(s, key, asset_code=asset_code, status="building", grid=grid,
                    sig_settings=st, gearbox=gearbox)
    stored = {_round_point(x.wear_mm, x.rpm, x.torque_nm) for x in existing}
    with make_executor(settings.DASK_SCHEDULER, max_workers=max_workers) as ex:
        lib = build_library(gearbox, grid, settings=st, executor=ex, progress=progress,
                            existing=existing)
    new = [lib.signature(i, j, k) for i, j, k in grid.points()
           if _round_point(grid.wear_mm[i], grid.rpm[j], grid.torque_nm[k]) not in stored]
    with session_scope(url) as s:
        save_signatures(session=s, key=key, signatures=new)
        _upsert_row(s, key, asset_code=asset_code, status="complete", grid=grid,
                    sig_settings=st, gearbox=gearbox, meta=lib.meta)
    with _cache_lock:
        _cache[(url, key)] = lib
    log.info("library %s: %d points simulated in %.1f s", key, len(new), lib.meta["build_s"])
    return lib, bool(new)


def library_state(*, settings: Settings, gearbox: Gearbox,
                  sig_settings: SignatureSettings | None = None) -> dict[str, Any]:
    """``{"key", "status"}`` of the gearbox's default library: ``complete``, ``building`` (a
    build started and has not finished, or failed) or ``absent``."""
    key = library_key(gearbox, sig_settings or SignatureSettings())
    with session_scope(settings.database_url, write=False) as s:
        row = s.get(ReferenceLibrary, key)
        status = row.status if row is not None else "absent"
    return {"key": key, "status": status}


def stored_gearbox(*, session: Session, asset: str) -> Gearbox | None:
    """The model of a stored asset: the reference gearbox with the asset's stored overrides
    (geometry, and calibrated ``effects`` once the closed loop has added some); None when the
    service does not know the asset."""
    row = assets_crud.get_gearbox(session=session, asset=asset)
    return None if row is None else gearbox_for(model_overrides(row))


def gearbox_of_asset(*, settings: Settings, asset: str | None) -> Gearbox:
    """The model of an asset (:func:`stored_gearbox`); without an asset, the reference
    gearbox; ``ValueError`` for an asset the service does not know."""
    if not asset:
        return gearbox_for(None)
    with session_scope(settings.database_url) as s:
        gearbox = stored_gearbox(session=s, asset=asset)
    if gearbox is None:
        raise ValueError(f"`--asset` {asset!r} is not a known gearbox; register it by "
                         "uploading a recording with that asset id")
    return gearbox


def gearbox_of_asset_or_reference(*, settings: Settings, asset: str | None
                                  ) -> tuple[Gearbox, str | None]:
    """``(gearbox_of_asset, None)``, or ``(the reference gearbox, why)`` when the service
    does not know the asset or has no database yet: the CLI's commands also run on a machine
    without the service."""
    try:
        return gearbox_of_asset(settings=settings, asset=asset), None
    except Exception as exc:  # noqa: BLE001 - unknown asset or no database: the reference
        return gearbox_for(None), str(exc)


def thresholds_from(settings: Settings) -> ConditionThresholds:
    """The condition thresholds of the settings (``GEARWATCH_WEAR_*_MM``)."""
    return ConditionThresholds(healthy_below=settings.WEAR_HEALTHY_BELOW_MM,
                               early_wear_below=settings.WEAR_EARLY_BELOW_MM,
                               worn_below=settings.WEAR_WORN_BELOW_MM)


_matchers: dict[tuple[str, str], tuple[Library, ConditionThresholds, LibraryMatcher]] = {}


def matcher_for(*, settings: Settings, gearbox: Gearbox,
                baseline: Baseline | None = None,
                sig_settings: SignatureSettings | None = None) -> LibraryMatcher | None:
    """The wear matcher of the gearbox's stored library, or None when it is not built
    (``gearwatch library build``; the service builds the default one at start-up).

    The matcher is made once per loaded library and thresholds (its preparation, a
    least-squares wear trend per feature and node, is the costly part) and shared: a
    ``baseline`` gets a copy (:meth:`LibraryMatcher.with_baseline`)."""
    key = library_key(gearbox, sig_settings or SignatureSettings())
    with session_scope(settings.database_url, write=False) as s:  # no write lock to read
        lib = load_library(session=s, key=key)
    if lib is None:
        return None
    th = thresholds_from(settings)
    ck = (str(settings.database_url), key)
    with _cache_lock:
        hit = _matchers.get(ck)
    if hit is not None and hit[0] is lib and hit[1] == th:
        m = hit[2]
    else:
        m = LibraryMatcher(lib, thresholds=th)
        with _cache_lock:
            _matchers[ck] = (lib, th, m)
    return m.with_baseline(baseline) if baseline is not None else m


@job_kind("library_build")
def build_job(params: Mapping[str, Any], progress: ProgressFn) -> dict[str, Any]:
    """The service's ``library_build`` job: ``params`` may hold ``asset``, ``wear_mm``,
    ``rpm``, ``torque_nm`` (lists) and ``force``; returns the library summary."""
    settings = get_settings()
    gearbox = gearbox_of_asset(settings=settings, asset=params.get("asset"))
    base = default_grid(gearbox)
    rpm = params.get("rpm")
    grid = LibraryGrid(wear_mm=tuple(params.get("wear_mm") or base.wear_mm),
                       shaft_hz=tuple(r / 60.0 for r in rpm) if rpm else base.shaft_hz,
                       torque_nm=tuple(params.get("torque_nm") or base.torque_nm))
    lib, built = ensure_library(settings=settings, gearbox=gearbox, grid=grid,
                                asset_code=params.get("asset") or "",
                                force=bool(params.get("force")),
                                progress=lambda f, _m: progress(0.99 * f),
                                max_workers=settings.LIBRARY_WORKERS)
    return lib.summary() | {"built": built}


class MatcherHook:
    """The ``matcher=`` hook of ``diagnostics.diagnose.diagnose`` around a LibraryMatcher.

    It returns the matcher's whole answer: ``wear_mm``, ``wear_interval_mm``, ``condition``
    and, under ``match``, the evidence (class probabilities, reduced chi-square, library key,
    features used). A recording the matcher cannot use (no matching feature) gives condition
    ``unknown`` with the reason in ``match.error`` rather than a failure.
    """

    def __init__(self, matcher: LibraryMatcher) -> None:
        self.matcher = matcher

    def with_baseline(self, baseline: Baseline | None) -> MatcherHook:
        """The same hook matching relative to an asset's healthy ``baseline``."""
        return MatcherHook(self.matcher.with_baseline(baseline))

    def __call__(self, features: Any, operating_point: Mapping[str, Any]) -> dict[str, Any]:
        try:
            res = self.matcher(features, operating_point)
        except ValueError as exc:
            return {"wear_mm": None, "wear_interval_mm": None, "condition": "unknown",
                    "match": {"error": str(exc)}}
        evidence = {k: v for k, v in res.items()
                    if k not in ("wear_mm", "wear_interval_mm", "condition")}
        return {"wear_mm": res["wear_mm"], "wear_interval_mm": res["wear_interval_mm"],
                "condition": res["condition"], "match": evidence}


def diagnosis_matcher(*, settings: Settings, gearbox: Gearbox,
                      baseline: Baseline | None = None) -> MatcherHook | None:
    """The ``matcher=`` hook (:class:`MatcherHook`) for this gearbox, or None when its
    library is not built."""
    m = matcher_for(settings=settings, gearbox=gearbox, baseline=baseline)
    return None if m is None else MatcherHook(m)
