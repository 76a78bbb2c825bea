"""The dashboard analysis of a stored recording: computed once, kept, and gated like uploads.

``GET /api/v1/recordings/{id}/analysis`` used to parse the whole stored file and run every
transform on every request, on the request thread: on a 46 MB recording one read took
seconds and about a gigabyte, and six at once more than 3 GB, for any read key. Now:

- the first read computes it on the process's analysis threads (``analysis_pool`` of
  :mod:`app.services.ingest`, ``GEARWATCH_ANALYSIS_CONCURRENCY`` at a time, the same gate as
  uploads), with the stored bytes loaded there too, so request threads hold no recording;
- the computation reads at most ``GEARWATCH_ANALYSIS_MAX_SAMPLES`` samples (the first ones);
- the result is stored (``recording_analyses``) under a key of everything it depends on, and
  later reads, from any process, return it without touching the recording. Only the default
  view is stored (a request with its own ``fmax_hz`` is computed, gated and bounded alike,
  but not kept, so one read key cannot fill the database with variants).

``GET /api/v1/recordings/{id}/spectrum`` is kept the same way (its own key, ``view="spectrum"``;
only the default ``max_points``).
"""

from __future__ import annotations

import hashlib
import json
import logging
from collections.abc import Callable
from typing import Any

from sqlalchemy.exc import IntegrityError

from app.db.models import RecordingAnalysis
from app.db.session import session_scope
from app.services.ingest import analysis_pool

log = logging.getLogger("gearwatch.analysis")
ANALYSIS_VERSION = "2"  # bump when the computation changes: stored analyses are then redone


def cache_key(**depends_on: Any) -> str:
    """A stable key of what an analysis depends on (JSON-able values)."""
    blob = json.dumps({"version": ANALYSIS_VERSION, **depends_on}, sort_keys=True,
                      default=str)
    return hashlib.sha256(blob.encode()).hexdigest()


def stored(*, url: str, recording_id: int, key: str) -> dict[str, Any] | None:
    """The stored analysis of ``recording_id`` under ``key``, or None."""
    with session_scope(url, write=False) as s:
        row = s.get(RecordingAnalysis, (recording_id, key))
        return dict(row.result) if row is not None else None


def _store(*, url: str, recording_id: int, key: str, result: dict[str, Any]) -> None:
    try:
        with session_scope(url) as s:
            if s.get(RecordingAnalysis, (recording_id, key)) is None:
                s.add(RecordingAnalysis(recording_id=recording_id, key=key, result=result))
    except IntegrityError:  # another process stored it first: the same content
        pass


def analysis_of(*, url: str, recording_id: int, key: str, keep: bool,
                compute: Callable[[], dict[str, Any]]) -> dict[str, Any]:
    """The analysis under ``key``: the stored one, else ``compute()`` run on the analysis
    threads (waiting for its turn like an upload) and, when ``keep``, stored."""
    if keep:
        found = stored(url=url, recording_id=recording_id, key=key)
        if found is not None:
            return found

    def job() -> dict[str, Any]:
        if keep:  # computed by an earlier request while this one waited for the gate
            again = stored(url=url, recording_id=recording_id, key=key)
            if again is not None:
                return again
        result = compute()
        if keep:
            _store(url=url, recording_id=recording_id, key=key, result=result)
        return result

    return analysis_pool().submit(job).result()
