"""End to end against a real uvicorn process on 127.0.0.1 (random free port)."""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import httpx
import pytest

from bench._server import free_port, stop_server
from bench._server import start_server as start_server_argv
from tests.app.fake_analysis import amplitude_for_wear, sine_csv
from tests.conftest import REPO


def start_server(env: dict[str, str], port: int, *args: str,
                 launcher: str = "tests.app.fake_launch") -> subprocess.Popen:
    """``python -m LAUNCHER serve`` on 127.0.0.1:``port`` (the fake analysis by default)."""
    return start_server_argv([sys.executable, "-m", launcher, "serve", "--host", "127.0.0.1",
                              "--port", str(port), *args], env, port, stderr=subprocess.PIPE)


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
                     json={"rpm": 4380, "torque_nm": 100, "seconds": 0.7}).json()
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline:  # the runner claims it and a worker starts it
            j = c.get(f"/api/v1/jobs/{job['id']}", headers=h).json()
            if j["status"] != "queued":
                break
            time.sleep(0.2)
        assert j["status"] in ("running", "done") and j["attempts"] == 1, j
    # a restart keeps everything and does not create a second admin key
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


@pytest.mark.slow
def test_simulation_job_runs_to_completion(server) -> None:
    """A real simulation (simulator.dynamics) through the job runner: progress reaches 1."""
    pytest.importorskip("simulator.dynamics", reason="simulator.dynamics not merged")
    base, data, _proc = server
    h = {"X-API-Key": (data / "admin.key").read_text().strip()}
    with httpx.Client(base_url=base, timeout=30) as c:
        job = c.post("/api/v1/simulations", headers=h,
                     json={"rpm": 4380, "torque_nm": 100, "wear_mm": 0.1, "seconds": 0.7}).json()
        deadline = time.monotonic() + 600
        while time.monotonic() < deadline:
            j = c.get(f"/api/v1/jobs/{job['id']}", headers=h).json()
            if j["status"] in ("done", "failed"):
                break
            time.sleep(1)
    assert j["status"] == "done", j
    assert j["progress"] == 1.0 and abs(j["result"]["mesh_hz"] - 2628.0) < 1e-6
    assert j["result"]["motion"] in ("period-1", "period-2", "period-n", "quasi-periodic",
                                     "chaotic")
