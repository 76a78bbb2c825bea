"""The sqlite writers' gate (app.db.writegate): one writing transaction at a time across
threads and processes, let go at commit, rollback or close; a wait has a limit."""

from __future__ import annotations

import multiprocessing as mp
import threading
import time
from pathlib import Path

import pytest
from sqlalchemy import text
from sqlalchemy.exc import OperationalError

from app.db.session import begin_write, session_factory, write_gate
from app.db.writegate import WriteGate


def _url(tmp_path: Path) -> str:
    url = f"sqlite:///{tmp_path / 'g.db'}"
    with session_factory(url)() as s:
        begin_write(s)
        s.execute(text("CREATE TABLE IF NOT EXISTS t (who TEXT, at REAL)"))
        s.commit()
    return url


def _gate(url: str) -> WriteGate:
    gate = write_gate(url)
    assert gate is not None
    return gate


def test_the_gate_is_held_from_begin_write_to_commit_rollback_or_close(tmp_path: Path) -> None:
    url = _url(tmp_path)
    gate = _gate(url)
    assert isinstance(gate, WriteGate) and not gate.held
    f = session_factory(url)
    with f() as s:
        s.execute(text("SELECT 1"))
        assert not gate.held  # a reading transaction does not pass the gate
        begin_write(s)
        assert gate.held
        s.execute(text("INSERT INTO t VALUES ('a', 0)"))
        s.commit()
        assert not gate.held
        begin_write(s)
        s.rollback()
        assert not gate.held
        begin_write(s)
    assert not gate.held  # closed without commit: the connection's check-in lets it go
    assert (tmp_path / "g.db.write-gate").exists()


def test_writers_of_two_threads_take_turns(tmp_path: Path) -> None:
    url = _url(tmp_path)
    f = session_factory(url)
    spans: list[tuple[float, float]] = []

    def write(name: str) -> None:
        with f() as s:
            begin_write(s)
            t0 = time.monotonic()
            s.execute(text("INSERT INTO t VALUES (:w, :t)"), {"w": name, "t": t0})
            time.sleep(0.05)
            s.commit()
            spans.append((t0, time.monotonic()))

    threads = [threading.Thread(target=write, args=(f"w{i}",)) for i in range(4)]
    for t in threads:
        t.start()
    for t in threads:
        t.join(timeout=30)
    spans.sort()
    assert len(spans) == 4
    assert all(a[1] <= b[0] for a, b in zip(spans, spans[1:], strict=False))  # no overlap


def _hold_gate(url: str, ready, release) -> None:  # noqa: ANN001 - mp events
    from app.db.session import dispose_engines
    dispose_engines()
    with session_factory(url)() as s:
        begin_write(s)
        ready.set()
        release.wait(30)
        s.commit()


def test_a_writer_waits_for_another_process_and_gives_up_with_a_clear_error(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    url = _url(tmp_path)
    ctx = mp.get_context("fork")
    ready, release = ctx.Event(), ctx.Event()
    p = ctx.Process(target=_hold_gate, args=(url, ready, release))
    p.start()
    try:
        assert ready.wait(30)
        monkeypatch.setattr(_gate(url), "timeout_s", 0.3)
        t0 = time.monotonic()
        with session_factory(url)() as s, pytest.raises(OperationalError,
                                                       match="database is locked"):
            begin_write(s)
        assert 0.25 < time.monotonic() - t0 < 5
        assert not _gate(url).held
        release.set()
        p.join(30)
        with session_factory(url)() as s:  # the other process is done: the gate is free
            begin_write(s)
            s.execute(text("INSERT INTO t VALUES ('after', 0)"))
            s.commit()
    finally:
        release.set()
        p.join(30)


@pytest.mark.parametrize(("workers", "backlog", "closes"), [(2, 2, True), (2, 1, False),
                                                            (1, 5, False)])
def test_a_busy_worker_lets_an_uploading_client_reconnect(
        client, keys, settings, monkeypatch: pytest.MonkeyPatch,  # noqa: ANN001
        workers: int, backlog: int, closes: bool) -> None:
    """With several server processes, an upload answered while this process has
    ``BUSY_BACKLOG`` others waiting for analysis carries ``Connection: close``."""
    from app.api.routes import recordings
    from tests.app.fake_analysis import sine_csv

    monkeypatch.setattr(settings, "WORKERS", workers)
    monkeypatch.setattr(recordings, "analysis_backlog", lambda: backlog)
    r = client.post("/api/v1/recordings", headers={"X-API-Key": keys["ingest"]},
                    files={"file": ("r.csv", sine_csv(1.0), "text/csv")},
                    data={"rpm": "1800"})
    assert r.status_code == 201, r.text
    assert (r.headers.get("connection") == "close") is closes
