"""Background jobs run at a lower CPU priority than the service (uploads come first)."""

from __future__ import annotations

import os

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
