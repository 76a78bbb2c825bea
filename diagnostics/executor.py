"""Where the reference-signature jobs run: in this process, a local process pool, or Dask.

The same pure, picklable job function is handed to every executor, so a library built on a
Dask cluster is bit-for-bit the library the embedded pool builds (each job carries its own
seed; nothing depends on which worker ran it or in what order).

* :class:`SerialExecutor` - in this process, one job after another (tests, benchmark baseline).
* :class:`LocalExecutor` - :class:`concurrent.futures.ProcessPoolExecutor`, the embedded default.
* :class:`DaskExecutor` - a ``distributed.Client`` connected to a running scheduler, used when
  the setting ``GEARWATCH_DASK_SCHEDULER`` (``tcp://host:8786``) is given.

Every executor reports progress as a fraction 0..1 through an optional callback
``progress(fraction, message)`` after each finished job.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Sequence
from concurrent.futures import ProcessPoolExecutor, as_completed
from typing import Any, Protocol, TypeVar

T = TypeVar("T")
R = TypeVar("R")

ProgressCallback = Callable[[float, str], None]
"""``progress(fraction, message)``: fraction in [0, 1] of the work done, a short message."""


class Executor(Protocol):
    """Runs ``fn`` over ``items`` and returns the results in the order of ``items``."""

    name: str

    def map(self, fn: Callable[[T], R], items: Sequence[T], *,
            progress: ProgressCallback | None = None) -> list[R]: ...

    def close(self) -> None: ...


def _report(progress: ProgressCallback | None, done: int, total: int, label: str) -> None:
    if progress is not None:
        progress(done / total if total else 1.0, f"{label}: {done}/{total} signatures")


class SerialExecutor:
    """Run the jobs one by one in this process."""

    name = "serial"

    def map(self, fn: Callable[[T], R], items: Sequence[T], *,
            progress: ProgressCallback | None = None) -> list[R]:
        out: list[R] = []
        _report(progress, 0, len(items), self.name)
        for i, item in enumerate(items):
            out.append(fn(item))
            _report(progress, i + 1, len(items), self.name)
        return out

    def close(self) -> None:
        return None

    def __enter__(self) -> SerialExecutor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class LocalExecutor:
    """A local process pool (the embedded default).

    Parameters
    ----------
    max_workers : int, optional
        Worker processes; default ``os.cpu_count()``.
    """

    name = "local"

    def __init__(self, max_workers: int | None = None) -> None:
        if max_workers is not None and (not isinstance(max_workers, int) or max_workers < 1):
            raise ValueError(f"`max_workers` must be a positive integer, got {max_workers!r}")
        self.max_workers = max_workers or os.cpu_count() or 1
        self._pool: ProcessPoolExecutor | None = None

    def _get_pool(self) -> ProcessPoolExecutor:
        if self._pool is None:
            self._pool = ProcessPoolExecutor(max_workers=self.max_workers)
        return self._pool

    def map(self, fn: Callable[[T], R], items: Sequence[T], *,
            progress: ProgressCallback | None = None) -> list[R]:
        pool = self._get_pool()
        futures = {pool.submit(fn, item): i for i, item in enumerate(items)}
        out: list[Any] = [None] * len(items)
        _report(progress, 0, len(items), self.name)
        for done, fut in enumerate(as_completed(futures), start=1):
            out[futures[fut]] = fut.result()
            _report(progress, done, len(items), self.name)
        return out

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def __enter__(self) -> LocalExecutor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class DaskExecutor:
    """Jobs on a Dask distributed cluster.

    Parameters
    ----------
    address : str
        Scheduler address, e.g. ``tcp://127.0.0.1:8786``.
    timeout_s : float
        Seconds to wait for the scheduler to answer.
    """

    name = "dask"

    def __init__(self, address: str, *, timeout_s: float = 10.0) -> None:
        if not isinstance(address, str) or not address.strip():
            raise ValueError(f"`address` must be a Dask scheduler address, got {address!r}")
        from distributed import Client

        self.address = address
        try:
            self._client = Client(address, timeout=timeout_s, set_as_default=False)
        except OSError as exc:  # nobody answers at that address
            raise ValueError(
                f"`GEARWATCH_DASK_SCHEDULER`={address!r}: no Dask scheduler answers there "
                f"({exc}); start one with `dask scheduler` or unset the setting") from exc

    def map(self, fn: Callable[[T], R], items: Sequence[T], *,
            progress: ProgressCallback | None = None) -> list[R]:
        # pure=False: every job is submitted even if two are equal (they carry their own seeds).
        # Inside a Dask task (a service job run on the cluster that builds a library) this
        # thread gives up its worker slot while it waits, so the sub-jobs can run on the same
        # worker; otherwise a cluster with one single-threaded worker would deadlock.
        seceded = _secede_if_in_task()
        try:
            return self._map(fn, items, progress)
        finally:
            if seceded:
                from distributed import rejoin

                rejoin()

    def _map(self, fn: Callable[[T], R], items: Sequence[T],
             progress: ProgressCallback | None) -> list[R]:
        from distributed import as_completed as dask_as_completed

        with self._client.as_current():
            futures = [self._client.submit(fn, item, pure=False) for item in items]
            index = {f.key: i for i, f in enumerate(futures)}
            out: list[Any] = [None] * len(items)
            _report(progress, 0, len(items), self.name)
            for done, fut in enumerate(dask_as_completed(futures), start=1):
                out[index[fut.key]] = fut.result()
                _report(progress, done, len(items), self.name)
        return out

    def close(self) -> None:
        self._client.close()

    def __enter__(self) -> DaskExecutor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _secede_if_in_task() -> bool:
    """Leave the worker's thread pool when called from inside a running Dask task."""
    try:
        from distributed import get_worker, secede
    except ImportError:
        return False
    try:
        get_worker()
    except ValueError:  # not in a Dask worker
        return False
    try:
        secede()
    except (KeyError, ValueError, AttributeError):  # a worker thread, but not a task's
        return False
    return True


def make_executor(scheduler: str | None = None, *,
                  max_workers: int | None = None) -> SerialExecutor | LocalExecutor | DaskExecutor:
    """The executor the settings ask for.

    Parameters
    ----------
    scheduler : str, optional
        ``GEARWATCH_DASK_SCHEDULER``; ``None`` or ``""`` gives the local process pool,
        ``"serial"`` runs in this process.
    max_workers : int, optional
        Size of the local pool (ignored for Dask).
    """
    if scheduler is None or not scheduler.strip():
        return LocalExecutor(max_workers=max_workers)
    if scheduler.strip() == "serial":
        return SerialExecutor()
    return DaskExecutor(scheduler.strip())
