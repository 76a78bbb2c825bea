"""The Dask path: a real scheduler and two workers on 127.0.0.1 build the same library as the
local pool (the job function is pure; every realisation carries its own seed)."""

from __future__ import annotations

import os
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from diagnostics.executor import DaskExecutor, LocalExecutor
from diagnostics.library import LibraryGrid, SignatureSettings, build_library
from simulator.params import reference_gearbox

pytestmark = pytest.mark.dask
BIN = Path(sys.executable).parent
ROOT = Path(__file__).resolve().parents[2]
# scheduler and workers must import the code under test (this checkout), not whatever the venv's
# editable install points at (another worktree)
WORKER_ENV = {**os.environ, "PYTHONPATH": os.pathsep.join(
    p for p in (str(ROOT), os.environ.get("PYTHONPATH", "")) if p)}


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


cluster_procs: list[subprocess.Popen] = []  # the running cluster's [scheduler, worker, worker]


@pytest.fixture
def cluster():
    dask = BIN / "dask" if (BIN / "dask").exists() else shutil.which("dask")
    if dask is None:
        pytest.skip("the `dask` command is not installed")
    port = _free_port()
    addr = f"tcp://127.0.0.1:{port}"
    procs = [subprocess.Popen([str(dask), "scheduler", "--host", "127.0.0.1", "--port",
                               str(port), "--no-dashboard"], env=WORKER_ENV, cwd=ROOT,
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)]
    try:
        for _ in range(2):
            procs.append(subprocess.Popen(
                [str(dask), "worker", addr, "--nthreads", "1", "--nworkers", "1",
                 "--no-dashboard", "--host", "127.0.0.1"], env=WORKER_ENV, cwd=ROOT,
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        from distributed import Client

        deadline = time.time() + 60
        with Client(addr, timeout=30) as c:
            while len(c.scheduler_info()["workers"]) < 2:
                if time.time() > deadline:
                    pytest.fail("two dask workers did not register within 60 s")
                time.sleep(0.2)
        cluster_procs[:] = procs
        yield addr
    finally:
        for p in reversed(procs):
            p.terminate()
        for p in procs:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()


def test_dask_cluster_builds_the_same_library_as_the_local_pool(cluster):
    gb = reference_gearbox()
    grid = LibraryGrid((0.0, 0.3), (60.0,), (100.0, 3000.0))
    st = SignatureSettings(realisations=2)
    seen: list[float] = []
    with DaskExecutor(cluster) as ex:
        workers = set(ex._client.scheduler_info()["workers"])
        a = build_library(gb, grid, settings=st, executor=ex, progress=lambda f, m: seen.append(f))
    with LocalExecutor(max_workers=2) as ex:
        b = build_library(gb, grid, settings=st, executor=ex)
    assert len(workers) == 2
    assert a.meta["executor"] == "dask" and b.meta["executor"] == "local"
    assert a.key == b.key
    np.testing.assert_array_equal(np.isnan(a.samples), np.isnan(b.samples))
    np.testing.assert_allclose(np.nan_to_num(a.samples), np.nan_to_num(b.samples), rtol=1e-12)
    assert (a.motion == b.motion).all()
    assert seen[-1] == 1.0 and seen == sorted(seen)


def test_a_worker_killed_mid_build_changes_nothing(cluster):
    """kill -9 of one of the two workers while the library is being built: its signature jobs
    are re-run on the other one and the library equals the local pool's, job for job."""
    import signal
    import threading

    gb = reference_gearbox()
    grid = LibraryGrid((0.0, 0.2, 0.4), (60.0,), (100.0, 3000.0))
    st = SignatureSettings(realisations=2)
    seen: list[float] = []
    out: dict[str, object] = {}

    def build() -> None:
        with DaskExecutor(cluster) as ex:
            out["lib"] = build_library(gb, grid, settings=st, executor=ex,
                                       progress=lambda f, m: seen.append(f))

    t = threading.Thread(target=build)
    t.start()
    deadline = time.time() + 120
    while (not seen or seen[-1] <= 0.0) and time.time() < deadline:
        time.sleep(0.05)
    assert seen and 0.0 < seen[-1] < 1.0, f"not mid-build when killing: {seen}"
    victim = cluster_procs[1]
    victim.send_signal(signal.SIGKILL)
    victim.wait(timeout=10)
    t.join(timeout=300)
    assert not t.is_alive(), "the build did not finish after a worker was killed"
    a = out["lib"]
    with LocalExecutor(max_workers=2) as ex:
        b = build_library(gb, grid, settings=st, executor=ex)
    assert a.key == b.key
    np.testing.assert_array_equal(np.isnan(a.samples), np.isnan(b.samples))
    np.testing.assert_allclose(np.nan_to_num(a.samples), np.nan_to_num(b.samples), rtol=1e-12)
    assert (a.motion == b.motion).all()
    assert seen[-1] == 1.0
