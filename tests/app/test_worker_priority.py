"""Background jobs run at a lower CPU priority than the service (uploads come first)."""

from __future__ import annotations

import os
import time

from app.core.config import Settings
from app.db.session import migrate
from app.services import worker


def test_job_processes_run_below_the_service_priority(settings: Settings) -> None:
    migrate(settings.database_url)
    runner = worker.JobRunner(settings)
    try:
        runner._submit("no-such-job").result(timeout=120)  # starts the job pool
        child = runner._pool.submit(os.nice, 0).result(timeout=60)
    finally:
        if runner._pool is not None:
            runner._pool.shutdown(wait=True)
    assert child >= min(19, os.nice(0) + worker.JOB_NICENESS)


def test_stopping_the_runner_ends_its_job_processes(settings: Settings) -> None:
    """A job still running when the service stops must not outlive it (it held the service's
    stdout and a core: a bench reading that stdout waited for the orphan)."""
    migrate(settings.database_url)
    runner = worker.JobRunner(settings)
    runner._submit("no-such-job").result(timeout=120)  # starts the job pool
    sleeping = runner._pool.submit(time.sleep, 600)  # a long job, still running at stop()
    deadline = time.monotonic() + 60
    while not sleeping.running() and time.monotonic() < deadline:
        time.sleep(0.1)
    procs = list(runner._pool._processes.values())
    assert procs and any(p.is_alive() for p in procs)
    t0 = time.monotonic()
    runner.stop()
    assert time.monotonic() - t0 < 15
    time.sleep(0.5)
    assert not [p.pid for p in procs if p.is_alive()]
