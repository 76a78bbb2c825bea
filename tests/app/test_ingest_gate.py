"""Uploads are analysed at most ``GEARWATCH_ANALYSIS_CONCURRENCY`` at a time per process,
always on the same analysis threads."""

from __future__ import annotations

import threading
import time
from concurrent.futures import ThreadPoolExecutor

import pytest

from app.core.config import Settings
from app.db.session import session_scope
from app.services import ingest
from tests.app.fake_analysis import sine_csv


@pytest.mark.parametrize("limit", [1, 2])
def test_concurrent_uploads_pass_the_analysis_gate_in_turn(settings: Settings, fake: None,
                                                           monkeypatch: pytest.MonkeyPatch,
                                                           limit: int) -> None:
    monkeypatch.setattr(settings, "ANALYSIS_CONCURRENCY", limit, raising=False)
    monkeypatch.setattr(ingest, "_pool", ThreadPoolExecutor(max_workers=limit))
    real = ingest.analyse
    running, peak, lock, names = [0], [0], threading.Lock(), set()

    def slow_analyse(*a, **k):  # noqa: ANN002, ANN003
        with lock:
            names.add(threading.current_thread().name)
            running[0] += 1
            peak[0] = max(peak[0], running[0])
        time.sleep(0.05)
        try:
            return real(*a, **k)
        finally:
            with lock:
                running[0] -= 1

    monkeypatch.setattr(ingest, "analyse", slow_analyse)
    errors: list[BaseException] = []

    def upload(i: int) -> None:
        try:
            with session_scope(settings.database_url) as s:
                ingest.ingest_recording(session=s, data=sine_csv(1.0 + i), filename=f"r{i}.csv",
                                        params=ingest.IngestParams(asset=f"G{i}"))
        except BaseException as exc:  # noqa: BLE001 - reported below
            errors.append(exc)

    threads = [threading.Thread(target=upload, args=(i,)) for i in range(6)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=60)
    assert not errors, errors
    assert peak[0] == limit
    assert len(names) == limit  # six uploads, but only the pool's threads ran analyses
