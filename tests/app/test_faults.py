"""Faults (issue 10): kill -9 of the API during uploads, of the batch runner mid-batch, of a
Dask worker mid-map, a full disk and a read-only database. After each: nothing lost, nothing
duplicated, jobs resume or fail visibly, and ``PRAGMA integrity_check`` says ``ok``."""

from __future__ import annotations

import datetime as dt
import json
import os
import signal
import socket
import sqlite3
import subprocess
import sys
import threading
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest
from fastapi.testclient import TestClient
from sqlalchemy import event, func, select

from app.core.config import Settings
from app.db import models
from app.db.session import dispose_engines, get_engine, session_scope
from tests.app.fake_analysis import amplitude_for_wear, sine_csv
from tests.app.test_e2e import free_port, start_server, stop_server
from tests.conftest import REPO


def integrity(db: Path) -> str:
    with sqlite3.connect(db) as c:
        return c.execute("PRAGMA integrity_check").fetchone()[0]


def counts(db: Path) -> dict[str, int]:
    with sqlite3.connect(db) as c:
        out = {t: c.execute(f"SELECT count(*) FROM {t}").fetchone()[0]  # noqa: S608
               for t in ("recordings", "recording_blobs", "diagnoses", "batch_ledger")}
        out["distinct_hashes"] = c.execute(
            "SELECT count(DISTINCT content_hash || '/' || asset_code) FROM recordings"
        ).fetchone()[0]
    return out


def kill9(proc: subprocess.Popen) -> None:
    os.killpg(proc.pid, signal.SIGKILL)
    proc.wait(timeout=10)


@pytest.fixture
def env(tmp_path: Path) -> dict[str, str]:
    return {**os.environ, "PYTHONPATH": str(REPO), "GEARWATCH_DATA_DIR": str(tmp_path / "data"),
            "GEARWATCH_DATABASE_URL": "", "GEARWATCH_AUTH": "on",
            "GEARWATCH_RATE_LIMIT_PER_S": "0"}


def _key(data: Path) -> dict[str, str]:
    return {"X-API-Key": (data / "admin.key").read_text().strip()}


def test_kill_9_api_during_uploads_loses_and_duplicates_nothing(env: dict[str, str],
                                                                 tmp_path: Path) -> None:
    data = tmp_path / "data"
    port = free_port()
    proc = start_server({**env, "GEARWATCH_FAKE_DIAG_DELAY_S": "1.5"}, port)
    base = f"http://127.0.0.1:{port}"
    h = _key(data)
    kept = sine_csv(amplitude_for_wear(0.12), phase=0.1)
    inflight = sine_csv(amplitude_for_wear(0.22), phase=0.2)
    results: dict[str, object] = {}
    try:
        r = httpx.post(f"{base}/api/v1/recordings", headers=h, data={"asset": "K9", "rpm": "4380"},
                       files={"file": ("kept.csv", kept)}, timeout=30)
        assert r.status_code == 201
        kept_id = r.json()["id"]

        def slow_body() -> Iterator[bytes]:  # a body that is still arriving when the kill comes
            yield (b'--b\r\nContent-Disposition: form-data; name="file"; filename="half.csv"'
                   b"\r\n\r\n")
            for i in range(0, len(inflight), 4096):
                time.sleep(0.2)  # ~3 s in all: still arriving at the kill
                yield inflight[i:i + 4096]

        def post(name: str, **kw: object) -> None:
            try:
                results[name] = httpx.post(f"{base}/api/v1/recordings", timeout=30, **kw)
            except httpx.HTTPError as exc:
                results[name] = exc

        threads = [
            threading.Thread(target=post, args=("diagnosing",), kwargs={
                "headers": h, "data": {"asset": "K9", "rpm": "4380"},
                "files": {"file": ("inflight.csv", inflight)}}),
            threading.Thread(target=post, args=("streaming",), kwargs={
                "headers": {**h, "content-type": "multipart/form-data; boundary=b"},
                "content": slow_body()}),
        ]
        for t in threads:
            t.start()
        time.sleep(0.8)  # the first is inside the (slow) diagnosis, the second mid-body
        kill9(proc)
        for t in threads:
            t.join(timeout=30)
    finally:
        if proc.poll() is None:
            kill9(proc)
    assert all(isinstance(v, httpx.HTTPError) for v in results.values()), results
    db = data / "gearwatch.db"
    assert integrity(db) == "ok"
    c = counts(db)
    assert c["recordings"] == c["recording_blobs"] == c["diagnoses"] == 1, c  # only the kept one
    port = free_port()
    proc = start_server(env, port)
    base = f"http://127.0.0.1:{port}"
    try:
        assert httpx.get(f"{base}/api/v1/recordings/{kept_id}", headers=h).status_code == 200
        up = [httpx.post(f"{base}/api/v1/recordings", headers=h, timeout=30,
                         data={"asset": "K9", "rpm": "4380"},
                         files={"file": ("inflight.csv", inflight)}).status_code
              for _ in range(2)]
        assert up == [201, 200]  # the client retries: stored once, then recognised
    finally:
        stop_server(proc)
    c = counts(db)
    assert c["recordings"] == c["distinct_hashes"] == c["recording_blobs"] == 2, c
    assert integrity(db) == "ok"


def test_kill_9_api_with_a_job_in_flight_the_job_resumes_or_fails_visibly(
        env: dict[str, str], tmp_path: Path) -> None:
    data = tmp_path / "data"
    port = free_port()
    proc = start_server(env, port)
    h = _key(data)
    try:
        r = httpx.post(f"http://127.0.0.1:{port}/api/v1/simulations", headers=h, timeout=10,
                       json={"rpm": 4380, "torque_nm": 100, "seconds": 0.2})
        assert r.status_code == 202
        job_id = r.json()["id"]
    finally:
        kill9(proc)
    db = data / "gearwatch.db"
    assert integrity(db) == "ok"
    with sqlite3.connect(db) as c:  # pretend the lease ran out while the service was down
        old = (dt.datetime.now(dt.UTC) - dt.timedelta(seconds=600)).isoformat(" ")
        c.execute("UPDATE jobs SET heartbeat_at = ? WHERE status = 'running'", (old,))
    port = free_port()
    proc = start_server(env, port)
    try:
        deadline = time.monotonic() + 90
        while time.monotonic() < deadline:
            j = httpx.get(f"http://127.0.0.1:{port}/api/v1/jobs/{job_id}", headers=h).json()
            assert "status" in j, j
            if j["status"] in ("done", "failed"):
                break
            time.sleep(0.3)
    finally:
        stop_server(proc)
    assert j["status"] in ("done", "failed"), j
    if j["status"] == "failed":
        assert j["error"], j  # visible, with its reason
    else:
        assert j["progress"] == 1.0 and j["result"]
    with sqlite3.connect(db) as c:
        assert c.execute("SELECT count(*) FROM jobs").fetchone()[0] == 1  # not duplicated


def _write_inbox(inbox: Path, n: int) -> None:
    inbox.mkdir(parents=True, exist_ok=True)
    for i in range(n):
        (inbox / f"r{i:03d}.csv").write_bytes(sine_csv(amplitude_for_wear(0.1), phase=i * 0.01))
        (inbox / f"r{i:03d}.csv.json").write_text(json.dumps({"rpm": 4380, "asset": f"B{i % 4}"}))


@pytest.mark.parametrize("workers", [1, 2])
def test_kill_9_batch_runner_mid_batch(settings: Settings, tmp_path: Path, workers: int) -> None:
    n = 40
    inbox = tmp_path / "inbox"
    _write_inbox(inbox, n)
    db = Path(settings.database_url.removeprefix("sqlite:///"))
    env = {**os.environ, "PYTHONPATH": str(REPO), "GEARWATCH_FAKE_DIAG_DELAY_S": "0.1"}
    cmd = [sys.executable, "-m", "tests.app.fake_launch", "batch", str(inbox),
           "--workers", str(workers)]
    proc = subprocess.Popen(cmd, cwd=REPO, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 90
        while counts(db)["batch_ledger"] < 8:
            assert proc.poll() is None and time.monotonic() < deadline
            time.sleep(0.02)
    finally:
        kill9(proc)  # the whole group: the runner and its worker processes
    assert integrity(db) == "ok"
    mid = counts(db)
    assert 8 <= mid["recordings"] < n
    assert mid["recordings"] == mid["recording_blobs"] == mid["diagnoses"] == mid["batch_ledger"]
    env.pop("GEARWATCH_FAKE_DIAG_DELAY_S")
    out = subprocess.run([*cmd, "--json"], cwd=REPO, env=env, capture_output=True, text=True,
                         timeout=180)
    assert out.returncode == 0, out.stderr
    rep = json.loads(out.stdout)
    assert (rep["processed"], rep["skipped"]) == (n - mid["recordings"], mid["recordings"])
    end = counts(db)
    assert end == {"recordings": n, "recording_blobs": n, "diagnoses": n, "batch_ledger": n,
                   "distinct_hashes": n}
    assert integrity(db) == "ok"


# --- Dask ---------------------------------------------------------------------------------------

def _slow_square(x: int) -> int:
    time.sleep(0.25)
    return x * x


def _wait_port(port: int, timeout: float = 60) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        with socket.socket() as s:
            if s.connect_ex(("127.0.0.1", port)) == 0:
                return
        time.sleep(0.2)
    raise RuntimeError(f"nothing listens on 127.0.0.1:{port}")


def test_kill_9_dask_worker_mid_map_completes_exactly_once(tmp_path: Path) -> None:
    """The library build runs its signature jobs through diagnostics.executor.DaskExecutor:
    a worker killed mid-map has its tasks re-run elsewhere; every result arrives once."""
    pytest.importorskip("distributed")
    from distributed import Client

    from diagnostics.executor import DaskExecutor

    port = free_port()
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    dask = [sys.executable, "-m", "distributed.cli"]
    procs = [subprocess.Popen([*dask[:2], "distributed.cli.dask_scheduler", "--host",
                               "127.0.0.1", "--port", str(port), "--dashboard-address", ":0"],
                              env=env, cwd=tmp_path, stdout=subprocess.DEVNULL,
                              stderr=subprocess.DEVNULL, start_new_session=True)]
    try:
        _wait_port(port)
        addr = f"tcp://127.0.0.1:{port}"
        for _ in range(2):
            procs.append(subprocess.Popen(
                [sys.executable, "-m", "distributed.cli.dask_worker", addr, "--nthreads", "1",
                 "--nworkers", "1", "--no-nanny", "--host", "127.0.0.1",
                 "--dashboard-address", ":0"], env=env, cwd=tmp_path,
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, start_new_session=True))
        with Client(addr, timeout=30) as c:
            c.wait_for_workers(2, timeout=60)
        done: list[int] = []
        result: dict[str, object] = {}

        def run() -> None:
            with DaskExecutor(addr, timeout_s=30) as ex:
                result["out"] = ex.map(_slow_square, list(range(24)),
                                       progress=lambda frac, _msg: done.append(frac))

        t = threading.Thread(target=run)
        t.start()
        deadline = time.monotonic() + 60
        while (not done or done[-1] < 0.2) and time.monotonic() < deadline:
            time.sleep(0.05)
        assert done and 0.2 <= done[-1] < 1.0, f"not mid-map when killing: {done}"
        kill9(procs[1])  # one worker dies mid-map
        t.join(timeout=120)
        assert not t.is_alive()
        assert result["out"] == [x * x for x in range(24)]
    finally:
        for p in procs:
            if p.poll() is None:
                kill9(p)


# --- storage faults -------------------------------------------------------------------------

@pytest.fixture
def pragma(settings: Settings) -> Iterator[list[str]]:
    """PRAGMAs run on every new connection of the service's engine (pool reset around)."""
    stmts: list[str] = []
    eng = get_engine(settings.database_url)

    def on_connect(dbapi_conn, _rec) -> None:  # noqa: ANN001
        for stmt in stmts:
            dbapi_conn.execute(stmt)

    event.listen(eng, "connect", on_connect)
    yield stmts
    event.remove(eng, "connect", on_connect)
    dispose_engines()


def _upload(client: TestClient, key: str, phase: float):  # noqa: ANN202
    return client.post("/api/v1/recordings", headers={"X-API-Key": key},
                       data={"asset": "DISK", "rpm": "4380"},
                       files={"file": ("d.csv", sine_csv(amplitude_for_wear(0.1), phase=phase))})


def _n_recordings(settings: Settings) -> int:
    with session_scope(settings.database_url) as s:
        return int(s.scalar(select(func.count()).select_from(models.RecordingRow)))


def test_read_only_database_is_503_and_stores_nothing(client: TestClient, keys: dict[str, str],
                                                      settings: Settings,
                                                      pragma: list[str]) -> None:
    assert _upload(client, keys["ingest"], 0.0).status_code == 201
    pragma.append("PRAGMA query_only=ON")
    get_engine(settings.database_url).dispose()
    r = _upload(client, keys["ingest"], 1.0)
    assert r.status_code == 503 and "read-only" in r.json()["detail"]
    assert client.get("/api/v1/recordings", headers={"X-API-Key": keys["read"]}
                      ).status_code == 200  # reads still work
    pragma.clear()
    get_engine(settings.database_url).dispose()
    assert _n_recordings(settings) == 1
    assert _upload(client, keys["ingest"], 1.0).status_code == 201
    assert _n_recordings(settings) == 2
    assert integrity(Path(settings.database_url.removeprefix("sqlite:///"))) == "ok"


def test_full_disk_is_503_and_stores_nothing(client: TestClient, keys: dict[str, str],
                                             settings: Settings, pragma: list[str],
                                             monkeypatch: pytest.MonkeyPatch) -> None:
    """The database is full (uploads kept in it, GEARWATCH_BLOB_STORE=database)."""
    monkeypatch.setattr(settings, "BLOB_STORE", "database")
    assert _upload(client, keys["ingest"], 0.0).status_code == 201
    db = Path(settings.database_url.removeprefix("sqlite:///"))
    with sqlite3.connect(db) as c:
        pages = c.execute("PRAGMA page_count").fetchone()[0]
    pragma.append(f"PRAGMA max_page_count={pages + 2}")  # SQLITE_FULL on the next big write
    get_engine(settings.database_url).dispose()
    codes = [_upload(client, keys["ingest"], 1.0 + i).status_code for i in range(3)]
    assert codes == [503, 503, 503]
    assert client.get("/healthz").status_code == 200
    pragma.clear()
    get_engine(settings.database_url).dispose()
    assert _n_recordings(settings) == 1
    with sqlite3.connect(db) as c:
        assert c.execute("SELECT count(*) FROM recording_blobs").fetchone()[0] == 1
    assert _upload(client, keys["ingest"], 1.0).status_code == 201  # space again: works
    assert integrity(db) == "ok"


def test_full_upload_store_is_503_and_stores_nothing(client: TestClient, keys: dict[str, str],
                                                     settings: Settings,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    """The disk of DATA_DIR/blobs is full (the sqlite default keeps uploads there)."""
    import errno
    import os

    from app.crud import blobfiles

    assert settings.blob_dir is not None
    assert _upload(client, keys["ingest"], 0.0).status_code == 201
    real_write = os.write

    def full(fd: int, data: bytes) -> int:
        real_write(fd, bytes(data)[:100])  # a partial file, then the disk is full
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(blobfiles.os, "write", full)
    r = _upload(client, keys["ingest"], 1.0)
    assert r.status_code == 503 and "nothing was stored" in r.json()["detail"], r.text
    monkeypatch.setattr(blobfiles.os, "write", real_write)
    assert _n_recordings(settings) == 1
    files = [p for p in settings.blob_root.rglob("*") if p.is_file()]
    assert len(files) == 1 and not files[0].name.endswith(".tmp")  # no partial file left
    assert _upload(client, keys["ingest"], 1.0).status_code == 201  # space again: works
    assert _n_recordings(settings) == 2
