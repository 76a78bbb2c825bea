"""Signatures at the recording's operating point: the local refinement of a wear estimate.

The grid library (:mod:`diagnostics.library`) interpolates its signatures in speed and torque
to a recording's operating point; the response of the gear model changes regime inside a grid
cell (period-1, period-n, chaos), so that interpolation costs most of the precision wear could
give (docs/wear-observability.md). The refinement simulates the library's wear axis *at* the
recording's refined speed and torque - same :class:`~diagnostics.library.SignatureSettings`
(duration, realisations, perturbations, sensor noise), same worker
(:func:`~diagnostics.library.compute_signature`), same matcher
(:class:`~diagnostics.matching.LibraryMatcher`, its temperature calibrated on the local
signatures' own held-out wear levels) - and matches the recording against them.

Unknown torque is marginalised: the local signatures are simulated at the refined speed and
:data:`UNKNOWN_TORQUE_LEVELS` torques spaced geometrically over the grid's torque range (a
finer torque axis than the grid's three levels: the response changes regime between those),
and the likelihood is averaged over log torque between them (a flat prior in log torque; the
posterior over torque is reported). Its temperature is the larger of the torque-known one and
one calibrated on the local signatures' own held-out torque levels, each matched with the
torque not given (:meth:`~diagnostics.matching.LibraryMatcher.unknown_torque_calibration`):
the spread between torque hypotheses the marginal leaves out is then in the interval.

The likelihood temperature of the local match: with a grid library, the one calibrated on
the library's nodes taken as local signatures (every interior wear level of every node held
out in turn and matched against its node: :func:`node_temperature`, pooled over the nodes);
without one, calibrated on the local signatures' own held-out wear levels.

Local signatures are cached by library key and operating point: a recording within
:data:`SPEED_TOLERANCE` of the speed and :data:`TORQUE_TOLERANCE` of the torque of a cached
point reuses it (with its calibrated matcher). The cache lives in process and, given a
directory, also on disk (one JSON file per point), so that signatures one process simulated
(the service's ``refine`` job) serve every other process (its uploads). A refiner made with
``simulate=False`` only reads the cache: at a point nobody simulated yet it gives no answer
(None) and the grid estimate stands.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import threading
import time
from collections import OrderedDict
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any

import numpy as np

from diagnostics.executor import Executor, SerialExecutor
from diagnostics.library import (
    Library,
    LibraryGrid,
    SignatureSettings,
    build_library,
    default_grid,
    library_key,
)
from diagnostics.matching import (
    ConditionThresholds,
    LibraryMatcher,
    MatchSettings,
    OperatingPoint,
)
from simulator.params import Gearbox

# A cached local point is reused within these relative distances of speed and torque (the
# refined speed is known to far better than 0.5 %; torque from a drive's current to ~2 %).
SPEED_TOLERANCE = 0.005
TORQUE_TOLERANCE = 0.02
# torques simulated at a recording's speed when its torque is not given (geometric over the
# grid's torque range: 100-3000 N m in steps of x1.76 for the reference gearbox)
UNKNOWN_TORQUE_LEVELS = 7


def unknown_torque_levels(torque_nm: Sequence[float], n: int = UNKNOWN_TORQUE_LEVELS
                          ) -> tuple[float, ...]:
    """``n`` torques spaced geometrically between the smallest and largest of ``torque_nm``."""
    lo, hi = float(min(torque_nm)), float(max(torque_nm))
    if lo == hi:
        return (lo,)
    return tuple(float(t) for t in np.round(np.geomspace(lo, hi, n), 3))


_NODE_TEMPERATURES: dict[tuple, dict[str, Any]] = {}


def node_library(library: Library, j: int, k: int, keep: np.ndarray | None = None) -> Library:
    """The signatures of ``library`` at speed index ``j`` and torque index ``k`` (optionally
    only the wear levels where ``keep``): a one-point library, as local signatures are."""
    g = library.grid
    wear = np.asarray(g.wear_mm)
    keep = np.ones(wear.size, bool) if keep is None else np.asarray(keep, bool)
    grid = LibraryGrid(tuple(wear[keep]), (g.shaft_hz[j],), (g.torque_nm[k],))
    return Library(key=f"{library.key}|node{j},{k}", grid=grid,
                   feature_names=library.feature_names,
                   samples=library.samples[keep][:, j:j + 1, k:k + 1],
                   motion=library.motion[keep][:, j:j + 1, k:k + 1], features=[], meta={})


def node_temperature(library: Library, settings: MatchSettings | None = None,
                     thresholds: ConditionThresholds | None = None) -> dict[str, Any]:
    """Likelihood temperature for matching against local signatures, calibrated on the grid
    library's nodes: each node is matched as a local library, every interior wear level held
    out in turn (:meth:`LibraryMatcher.calibration`), and the held-out coverage pooled over
    the nodes; the smallest of ``settings.calibration_levels`` whose pooled coverage reaches
    ``settings.interval_level`` is taken. Cached by library key and settings."""
    st = settings or MatchSettings()
    ck = (library.key, repr(st), repr(thresholds))
    hit = _NODE_TEMPERATURES.get(ck)
    if hit is not None:
        return hit
    g = library.grid
    levels = [f"{t:g}" for t in st.calibration_levels]
    cover = []
    for j in range(len(g.shaft_hz)):
        for k in range(len(g.torque_nm)):
            cal = LibraryMatcher(node_library(library, j, k), settings=replace(
                st, temperature=None, calibrate=True), thresholds=thresholds).calibration()
            if cal["held_out"]:
                cover.append([cal["coverage"][t] for t in levels])
    pooled = np.mean(cover, axis=0) if cover else np.ones(len(levels))
    ok = np.nonzero(pooled >= st.interval_level)[0]
    temp = float(st.calibration_levels[ok[0]] if ok.size else st.calibration_levels[-1])
    hit = {"temperature": temp, "nodes": len(cover),
           "coverage": {t: round(float(c), 4) for t, c in zip(levels, pooled, strict=True)}}
    _NODE_TEMPERATURES[ck] = hit
    while len(_NODE_TEMPERATURES) > 16:
        _NODE_TEMPERATURES.pop(next(iter(_NODE_TEMPERATURES)))
    return hit


@dataclass
class _Entry:
    shaft_hz: float
    torque_nm: float | None
    library: Library
    matcher: LibraryMatcher
    simulated_s: float


class LocalSignatureCache:
    """Cache of local signatures (and their calibrated matchers), by library key and operating
    point; least recently used entries are dropped from memory beyond ``max_entries``.

    With a ``directory`` every entry put is also written there (``<sha1 of key>/<Hz>_<N m or
    any>.json``, written to a temporary and renamed into place), and :meth:`load` finds an
    entry another process wrote; the disk copy holds the signatures, not the matcher (each
    process calibrates its own once)."""

    def __init__(self, max_entries: int = 128, directory: str | Path | None = None) -> None:
        if not isinstance(max_entries, int) or max_entries < 1:
            raise ValueError(f"`max_entries` must be a positive integer, got {max_entries!r}")
        self.max_entries = max_entries
        self.directory = None if directory is None else Path(directory)
        self._entries: OrderedDict[tuple, _Entry] = OrderedDict()
        self._lock = threading.Lock()

    def __len__(self) -> int:
        return len(self._entries)

    def get(self, key: str, shaft_hz: float, torque_nm: float | None) -> _Entry | None:
        """The entry of ``key`` in memory whose operating point is within the tolerances."""
        with self._lock:
            for k, e in self._entries.items():
                if k[0] == key and _near(e.shaft_hz, e.torque_nm, shaft_hz, torque_nm):
                    self._entries.move_to_end(k)
                    return e
        return None

    def put(self, key: str, entry: _Entry, *, persist: bool = True) -> None:
        """Keep ``entry`` in memory and, with a directory and ``persist``, on disk."""
        with self._lock:
            self._entries[(key, entry.shaft_hz, entry.torque_nm)] = entry
            while len(self._entries) > self.max_entries:
                self._entries.popitem(last=False)
        if persist and self.directory is not None:
            folder = self._folder(key)
            folder.mkdir(parents=True, exist_ok=True)
            tq = "any" if entry.torque_nm is None else f"{entry.torque_nm:.3f}"
            path = folder / f"{entry.shaft_hz:.4f}_{tq}.json"
            tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
            tmp.write_text(json.dumps({"shaft_hz": entry.shaft_hz, "torque_nm": entry.torque_nm,
                                       "simulated_s": entry.simulated_s,
                                       "library": entry.library.to_dict()}))
            os.replace(tmp, path)

    def load(self, key: str, shaft_hz: float, torque_nm: float | None
             ) -> tuple[float, float | None, Library, float] | None:
        """``(shaft_hz, torque_nm, library, simulated_s)`` of a point of ``key`` on disk within
        the tolerances, or None (no directory, none there, or an unreadable file)."""
        if self.directory is None:
            return None
        folder = self._folder(key)
        try:
            names = sorted(p.name for p in folder.iterdir() if p.suffix == ".json"
                           and not p.name.startswith("."))
        except OSError:
            return None
        for name in names:
            hz_s, _, tq_s = name[:-5].partition("_")
            try:
                hz, tq = float(hz_s), (None if tq_s == "any" else float(tq_s))
            except ValueError:
                continue
            if not _near(hz, tq, shaft_hz, torque_nm):
                continue
            try:
                d = json.loads((folder / name).read_text())
                return (float(d["shaft_hz"]), d["torque_nm"], Library.from_dict(d["library"]),
                        float(d.get("simulated_s", 0.0)))
            except (OSError, ValueError, KeyError, TypeError):
                continue  # a damaged file: as if absent (the job simulates the point again)
        return None

    def _folder(self, key: str) -> Path:
        assert self.directory is not None
        return self.directory / hashlib.sha1(key.encode()).hexdigest()[:20]

    def clear(self) -> None:
        """Forget the entries in memory (the disk copies stay)."""
        with self._lock:
            self._entries.clear()


def _near(hz: float, tq: float | None, shaft_hz: float, torque_nm: float | None) -> bool:
    """Whether a cached point ``(hz, tq)`` serves a recording at ``(shaft_hz, torque_nm)``: both
    with or both without a torque, within :data:`SPEED_TOLERANCE` and
    :data:`TORQUE_TOLERANCE`."""
    if (tq is None) != (torque_nm is None):
        return False
    if abs(hz - shaft_hz) > SPEED_TOLERANCE * shaft_hz:
        return False
    return tq is None or abs(tq - torque_nm) <= TORQUE_TOLERANCE * torque_nm


LOCAL_CACHE = LocalSignatureCache()


class Refiner:
    """``refiner(features, operating_point)``: the wear match against signatures simulated at
    the recording's operating point (the ``refiner=`` hook of
    :func:`diagnostics.diagnose.diagnose`).

    Parameters
    ----------
    gearbox : Gearbox
        The asset's model (its ``[wear] shape`` included).
    settings : SignatureSettings, optional
        How a signature is simulated; pass the grid library's (``Library.meta["settings"]``)
        so that local and grid signatures are alike. Default ``SignatureSettings()``.
    wear_mm : sequence of float, optional
        Wear axis; default that of :func:`~diagnostics.library.default_grid`.
    torque_levels_nm : sequence of float, optional
        Torques simulated when the recording's torque is unknown; default
        :func:`unknown_torque_levels` over the default grid's torque range.
    match_settings, thresholds :
        Of the :class:`~diagnostics.matching.LibraryMatcher`.
    executor : Executor, optional
        Where the local signatures are simulated; default in this process.
    cache : LocalSignatureCache, optional
        Default the module's :data:`LOCAL_CACHE`.
    library : Library, optional
        The grid library: the local match then uses its :func:`node_temperature`.
    simulate : bool
        False: only cached signatures are used; at a point not cached the refiner answers
        None (no refinement). Default True.
    """

    def __init__(self, gearbox: Gearbox, *, settings: SignatureSettings | None = None,
                 wear_mm: Sequence[float] | None = None,
                 torque_levels_nm: Sequence[float] | None = None,
                 match_settings: MatchSettings | None = None,
                 thresholds: ConditionThresholds | None = None,
                 executor: Executor | None = None,
                 cache: LocalSignatureCache | None = None,
                 library: Library | None = None, simulate: bool = True) -> None:
        if not isinstance(gearbox, Gearbox):
            raise ValueError(f"`gearbox` must be a simulator.params.Gearbox, got "
                             f"{type(gearbox).__name__}")
        self.gearbox = gearbox
        self.settings = settings or SignatureSettings()
        grid = default_grid(gearbox)
        self.wear_mm = tuple(float(w) for w in (wear_mm if wear_mm is not None
                                                 else grid.wear_mm))
        self.torque_levels_nm = tuple(float(t) for t in (
            torque_levels_nm if torque_levels_nm is not None
            else unknown_torque_levels(grid.torque_nm)))
        LibraryGrid(self.wear_mm, (1.0,), self.torque_levels_nm)  # validates both axes
        self.match_settings = match_settings
        self.thresholds = thresholds
        self.executor = executor
        self.cache = LOCAL_CACHE if cache is None else cache
        self.library = library
        self.simulate = bool(simulate)
        self.key = f"{library_key(gearbox, self.settings)}|{self.wear_mm}|" \
                   f"{self.torque_levels_nm}|{library.key if library is not None else ''}"

    @classmethod
    def for_library(cls, gearbox: Gearbox, library: Library | None, **kwargs: Any) -> Refiner:
        """A refiner with the settings and wear axis of the grid ``library`` (when given)."""
        if library is not None:
            st = dict(library.meta.get("settings") or {})
            if st:
                kwargs.setdefault("settings", SignatureSettings(**st))
            kwargs.setdefault("wear_mm", library.grid.wear_mm)
            kwargs.setdefault("torque_levels_nm", unknown_torque_levels(library.grid.torque_nm))
            kwargs.setdefault("library", library)
        return cls(gearbox, **kwargs)

    def local(self, shaft_hz: float, torque_nm: float | None) -> tuple[_Entry | None, bool]:
        """The local signatures (and matcher) at an operating point; ``(entry, cached)``.
        ``(None, False)`` when they are not cached and the refiner does not simulate."""
        hit = self.cache.get(self.key, shaft_hz, torque_nm)
        if hit is not None:
            return hit, True
        stored = self.cache.load(self.key, shaft_hz, torque_nm)
        if stored is not None:  # simulated by another process
            hz, tq, lib, simulated_s = stored
            entry = _Entry(hz, tq, lib, self.matcher_for(lib, tq), simulated_s)
            self.cache.put(self.key, entry, persist=False)
            return entry, True
        if not self.simulate:
            return None, False
        hz = round(float(shaft_hz), 4)
        tq = None if torque_nm is None else round(float(torque_nm), 3)
        torques = self.torque_levels_nm if tq is None else (tq,)
        grid = LibraryGrid(self.wear_mm, (hz,), torques)
        t0 = time.perf_counter()
        lib = build_library(self.gearbox, grid, settings=self.settings,
                            executor=self.executor or SerialExecutor())
        entry = _Entry(hz, tq, lib, self.matcher_for(lib, tq), time.perf_counter() - t0)
        self.cache.put(self.key, entry)
        return entry, False

    def add_local(self, lib: Library, shaft_hz: float, torque_nm: float | None,
                  simulated_s: float = 0.0) -> None:
        """Put local signatures simulated elsewhere (same model, settings and wear axis, at
        ``shaft_hz`` and ``torque_nm`` or, None, at :attr:`torque_levels_nm`) in the cache,
        with their matcher built here."""
        self.cache.put(self.key, _Entry(float(shaft_hz), torque_nm, lib,
                                        self.matcher_for(lib, torque_nm), float(simulated_s)))

    def matcher_for(self, lib: Library, torque_nm: float | None) -> LibraryMatcher:
        """The calibrated matcher of local signatures ``lib`` (simulated at ``torque_nm``, or
        at :attr:`torque_levels_nm` when it is None)."""
        ms = self.match_settings or MatchSettings()
        if self.library is not None and ms.temperature is None:
            temp = node_temperature(self.library, ms, self.thresholds)["temperature"]
            ms = replace(ms, temperature=temp)
        m = LibraryMatcher(lib, settings=ms, thresholds=self.thresholds)
        if torque_nm is None and len(lib.grid.torque_nm) >= 3:
            cal = m.unknown_torque_calibration()
            ms = replace(ms, unknown_torque_temperature=cal["temperature"])
            m = LibraryMatcher(lib, settings=ms, thresholds=self.thresholds)
        m.calibration()  # once, here: a cached point then costs one likelihood evaluation
        return m

    def __call__(self, features: Mapping[str, Any] | Any, operating_point: Any
                 ) -> dict[str, Any] | None:
        """Match ``features`` (a ``FeatureSet`` or its dict) at ``operating_point`` (mapping
        with ``rpm``/``pinion_hz`` and ``torque_nm`` or None) against local signatures;
        the matcher's answer plus ``estimate = "local"`` and ``local_signatures``; None when
        the refiner does not simulate and the point is not cached."""
        op = OperatingPoint.parse(operating_point)
        t0 = time.perf_counter()
        entry, cached = self.local(op.shaft_hz, op.torque_nm)
        if entry is None:
            return None
        # at the cached point itself (within the tolerances of the recording's)
        res = entry.matcher(features, {"pinion_hz": entry.shaft_hz,
                                       "torque_nm": entry.torque_nm})
        res["estimate"] = "local"
        res["local_signatures"] = {
            "shaft_hz": entry.shaft_hz, "torque_nm": entry.torque_nm,
            "torques_simulated_nm": list(entry.library.grid.torque_nm),
            "wear_mm": list(entry.library.grid.wear_mm), "cached": cached,
            "simulated_s": round(entry.simulated_s, 3),
            "elapsed_s": round(time.perf_counter() - t0, 3)}
        return res


def interval_width(result: Mapping[str, Any]) -> float:
    """Width of a match result's ``wear_interval_mm``, mm (NaN without an interval)."""
    iv = result.get("wear_interval_mm")
    return float(iv[1] - iv[0]) if iv else math.nan
