"""End to end against a real uvicorn process on 127.0.0.1 (random free port)."""

from __future__ import annotations

import os
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

from tests.app.fake_analysis import amplitude_for_wear, sine_csv
from tests.conftest import REPO


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def start_server(env: dict[str, str], port: int, *args: str,
                 launcher: str = "tests.app.fake_launch") -> subprocess.Popen:
    proc = subprocess.Popen([sys.executable, "-m", launcher, "serve", "--host", "127.0.0.1",
                             "--port", str(port), *args], cwd=REPO, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE,
                            start_new_session=True)
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"server exited: {proc.stderr.read().decode()[-2000:]}")
        try:
            if httpx.get(f"http://127.0.0.1:{port}/healthz", timeout=1).status_code == 200:
                return proc
        except httpx.HTTPError:
            time.sleep(0.1)
    proc.kill()
    raise RuntimeError("server did not answer /healthz within 60 s")


def stop_server(proc: subprocess.Popen) -> None:
    if proc.poll() is None:
        os.killpg(proc.pid, signal.SIGTERM)
        try:
            proc.wait(timeout=15)
        except subprocess.TimeoutExpired:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()


@pytest.fixture
def server(tmp_path: Path) -> Iterator[tuple[str, Path, subprocess.Popen]]:
    data = tmp_path / "data"
    env = {**os.environ, "PYTHONPATH": str(REPO), "GEARWATCH_DATA_DIR": str(data),
           "GEARWATCH_DATABASE_URL": "", "GEARWATCH_AUTH": "on"}
    port = free_port()
    proc = start_server(env, port)
    try:
        yield f"http://127.0.0.1:{port}", data, proc
    finally:
        stop_server(proc)


def test_first_start_upload_and_read_back(server) -> None:
    base, data, proc = server
    key_file = data / "admin.key"
    assert key_file.stat().st_mode & 0o777 == 0o600
    key = key_file.read_text().strip()
    db = (data / "gearwatch.db").read_bytes()
    assert key.encode() not in db  # only the hash is stored
    h = {"X-API-Key": key}
    with httpx.Client(base_url=base, timeout=30) as c:
        assert c.get("/api/v1/assets").status_code == 401
        up = c.post("/api/v1/recordings", headers=h, data={"asset": "E2E-1", "rpm": "4380"},
                    files={"file": ("e.csv", sine_csv(amplitude_for_wear(0.15)), "text/csv")})
        assert up.status_code == 201, up.text
        rid = up.json()["id"]
        assert up.json()["diagnosis"]["condition"] == "early_wear"
        got = c.get(f"/api/v1/recordings/{rid}", headers=h)
        assert got.status_code == 200 and got.json()["asset"] == "E2E-1"
        assert c.get("/", headers=h).status_code == 200  # the dashboard is served
        job = c.post("/api/v1/simulations", headers=h,
                     json={"rpm": 4380, "torque_nm": 100, "seconds": 0.2}).json()
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            j = c.get(f"/api/v1/jobs/{job['id']}", headers=h).json()
            if j["status"] in ("done", "failed"):
                break
            time.sleep(0.2)
        assert j["status"] in ("done", "failed"), j
        if j["status"] == "failed":  # visible, with the reason, never a silent hang
            assert j["error"], j
        else:
            assert j["progress"] == 1.0 and j["result"]["mesh_hz"] > 0
    # a restart keeps everything and does not create a second admin key
    stderr_first = b""
    assert proc.poll() is None
    stop_server(proc)
    stderr_first = proc.stderr.read()
    assert b"Created the local admin API key" in stderr_first
    env = {**os.environ, "PYTHONPATH": str(REPO), "GEARWATCH_DATA_DIR": str(data),
           "GEARWATCH_DATABASE_URL": ""}
    port = free_port()
    proc2 = start_server(env, port)
    try:
        r = httpx.get(f"http://127.0.0.1:{port}/api/v1/recordings/{rid}", headers=h, timeout=10)
        assert r.status_code == 200
    finally:
        stop_server(proc2)
    assert b"Created the local admin API key" not in proc2.stderr.read()
    assert key_file.read_text().strip() == key
