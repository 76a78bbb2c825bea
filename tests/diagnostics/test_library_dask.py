"""The Dask path: a real scheduler and two workers on 127.0.0.1 build the same library as the
local pool (the job function is pure; every realisation carries its own seed)."""

from __future__ import annotations

import time
from collections.abc import Iterator

import numpy as np
import pytest

from diagnostics.executor import DaskExecutor, LocalExecutor
from diagnostics.library import LibraryGrid, SignatureSettings, build_library
from simulator.params import reference_gearbox
from tests.dask_cluster import Cluster, local_cluster

pytestmark = pytest.mark.dask


@pytest.fixture
def cluster() -> Iterator[Cluster]:
    with local_cluster(2) as cl:
        yield cl


def test_dask_cluster_builds_the_same_library_as_the_local_pool(cluster):
    gb = reference_gearbox()
    grid = LibraryGrid((0.0, 0.3), (60.0,), (100.0, 3000.0))
    st = SignatureSettings(realisations=2)
    seen: list[float] = []
    with DaskExecutor(cluster.address) as ex:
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
        with DaskExecutor(cluster.address) as ex:
            out["lib"] = build_library(gb, grid, settings=st, executor=ex,
                                       progress=lambda f, m: seen.append(f))

    t = threading.Thread(target=build)
    t.start()
    deadline = time.time() + 120
    while (not seen or seen[-1] <= 0.0) and time.time() < deadline:
        time.sleep(0.05)
    assert seen and 0.0 < seen[-1] < 1.0, f"not mid-build when killing: {seen}"
    victim = cluster.procs[1]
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
