"""A job that runs as a Dask task and itself fans work out through DaskExecutor (the API's
``library_build`` job on the cluster) must not deadlock, even on one single-threaded worker."""

from __future__ import annotations

import math

import pytest

from diagnostics.executor import DaskExecutor
from tests.dask_cluster import local_cluster

pytestmark = [pytest.mark.dask, pytest.mark.timeout(180)]


def _outer(address: str) -> list[float]:
    """Runs on the worker: fans four square roots out to the same cluster."""
    with DaskExecutor(address) as ex:
        return ex.map(math.sqrt, [1.0, 4.0, 9.0, 16.0])


def test_nested_map_on_a_single_worker_cluster():
    from distributed import Client

    with local_cluster(1) as cl, Client(cl.address, timeout=30, set_as_default=False) as c:
        fut = c.submit(_outer, cl.address, pure=False)
        # without seceding, the outer task holds the only thread its sub-tasks need
        assert fut.result(timeout=60) == [1.0, 2.0, 3.0, 4.0]
