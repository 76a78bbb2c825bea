"""A real Dask cluster on 127.0.0.1 for tests: ``dask scheduler`` and N ``dask worker``
processes running this checkout's code (not whatever the venv's editable install points at)."""

from __future__ import annotations

import contextlib
import os
import shutil
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
BIN = Path(sys.executable).parent
WORKER_ENV = {**os.environ, "PYTHONPATH": os.pathsep.join(
    p for p in (str(ROOT), os.environ.get("PYTHONPATH", "")) if p)}


@dataclass
class Cluster:
    address: str
    procs: list[subprocess.Popen] = field(default_factory=list)  # [scheduler, worker, ...]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def local_cluster(n_workers: int = 2, *, register_s: float = 60.0) -> Iterator[Cluster]:
    """Start the cluster, wait until every worker registered, stop it all on exit; skips the
    test when the ``dask`` command is not installed."""
    dask = BIN / "dask" if (BIN / "dask").exists() else shutil.which("dask")
    if dask is None:
        pytest.skip("the `dask` command is not installed")
    from distributed import Client

    port = free_port()
    cl = Cluster(f"tcp://127.0.0.1:{port}")
    cl.procs.append(subprocess.Popen(
        [str(dask), "scheduler", "--host", "127.0.0.1", "--port", str(port), "--no-dashboard"],
        env=WORKER_ENV, cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
    try:
        for _ in range(n_workers):
            cl.procs.append(subprocess.Popen(
                [str(dask), "worker", cl.address, "--nthreads", "1", "--nworkers", "1",
                 "--no-dashboard", "--host", "127.0.0.1"], env=WORKER_ENV, cwd=ROOT,
                stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
        deadline = time.time() + register_s
        with Client(cl.address, timeout=30, set_as_default=False) as c:
            while len(c.scheduler_info()["workers"]) < n_workers:
                if time.time() > deadline:
                    pytest.fail(f"{n_workers} dask workers did not register within "
                                f"{register_s:g} s")
                time.sleep(0.2)
        yield cl
    finally:
        for p in reversed(cl.procs):
            p.terminate()
        for p in cl.procs:
            try:
                p.wait(timeout=10)
            except subprocess.TimeoutExpired:
                p.kill()
