"""A job that runs as a Dask task and itself fans work out through DaskExecutor (the API's
``library_build`` job on the cluster) must not deadlock, even on one single-threaded worker."""

from __future__ import annotations

import math
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

from diagnostics.executor import DaskExecutor

pytestmark = [pytest.mark.dask, pytest.mark.timeout(180)]
BIN = Path(sys.executable).parent
REPO = Path(__file__).resolve().parents[2]


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _outer(address: str) -> list[float]:
    """Runs on the worker: fans four square roots out to the same cluster."""
    with DaskExecutor(address) as ex:
        return ex.map(math.sqrt, [1.0, 4.0, 9.0, 16.0])


def test_nested_map_on_a_single_worker_cluster():
    dask = BIN / "dask" if (BIN / "dask").exists() else shutil.which("dask")
    if dask is None:
        pytest.skip("the `dask` command is not installed")
    from distributed import Client

    port = _free_port()
    addr = f"tcp://127.0.0.1:{port}"
    env = {"PYTHONPATH": str(REPO), "PATH": "/usr/bin:/bin"}
    procs = [subprocess.Popen([str(dask), "scheduler", "--host", "127.0.0.1", "--port",
                               str(port), "--no-dashboard"], env=env, cwd=REPO,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        procs.append(subprocess.Popen([str(dask), "worker", addr, "--nthreads", "1",
                                       "--nworkers", "1", "--no-dashboard", "--host",
                                       "127.0.0.1"], env=env, cwd=REPO,
                                      stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        with Client(addr, timeout=30, set_as_default=False) as c:
            deadline = time.time() + 60
            while len(c.scheduler_info()["workers"]) < 1:
                assert time.time() < deadline, "the dask worker did not register in 60 s"
                time.sleep(0.2)
            fut = c.submit(_outer, addr, pure=False)
            # without seceding, the outer task holds the only thread its sub-tasks need
            assert fut.result(timeout=60) == [1.0, 2.0, 3.0, 4.0]
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
