"""Background work inside the service: the job runner and the inbox scheduler.

The job runner is one thread per API process. It re-queues jobs whose worker died (lease
expired), claims queued jobs atomically and runs each in a worker process (a local process
pool, or the Dask cluster at ``GEARWATCH_DASK_SCHEDULER``). The worker writes its own progress
to the database, so ``GET /api/v1/jobs/{id}`` shows it from any API process, and a restart
loses nothing: queued jobs wait, interrupted ones are re-run.
"""

from __future__ import annotations

import logging
import multiprocessing as mp
import os
import socket
import threading
import time
import traceback
from concurrent.futures import Future, ProcessPoolExecutor
from pathlib import Path
from typing import Any

from app.core.config import Settings
from app.crud import jobs as jobs_crud
from app.db.models import Job
from app.db.session import session_scope
from app.services import calibration, library_store, model_jobs, refine_job, twin_job
from app.services.batch import run_batch, scan_lock
from app.services.job_kinds import JOB_KINDS, JobOutcome

log = logging.getLogger("gearwatch.worker")
POLL_S = 0.5  # how often an idle runner looks for queued jobs
# how often the runner heartbeats its running jobs and re-queues others' stale ones (the
# lease is jobs_crud.LEASE_S, 60 s). Each round was a write transaction, and with a job
# running an fsynced commit: at every 50 ms step that was 2-3 commits per upload in the
# writers' queue the uploads wait in (docs/reliability.md)
HEARTBEAT_S = 5.0
SETTLE_S = 2.0  # inbox files younger than this may still be being copied: next scan

# the modules whose job kinds this runner serves (each registers its kinds on import)
JOB_MODULES = (calibration, library_store, model_jobs, refine_job, twin_job)


JOB_NICENESS = 10  # background jobs (refinements, library builds, calibrations) yield the
# CPU to the uploads and reads the service answers while they run


def _background_priority() -> None:
    """Initializer of the job processes: a lower scheduling priority than the service's."""
    try:
        os.nice(JOB_NICENESS)
    except OSError:  # not permitted on this platform: run at the service's priority
        pass


def execute_job(job_id: str, database_url: str) -> None:
    """Run one claimed job to completion in this (worker) process, persisting progress."""
    with session_scope(database_url, write=False) as s:  # a read: no writers' gate
        job = jobs_crud.get_job(session=s, job_id=job_id)
        if job is None or job.status != "running":
            return
        kind, params = job.kind, dict(job.params)

    def progress(p: float) -> None:
        with session_scope(database_url) as s2:
            jobs_crud.set_progress(session=s2, job_id=job_id, progress=p)

    try:
        fn = JOB_KINDS[kind]
        result = fn(params, progress)
    except Exception as exc:  # noqa: BLE001 - a failed job is reported on its row
        log.warning("job %s (%s) failed: %s", job_id, kind, exc)
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        if not isinstance(exc, ValueError):
            msg = f"{type(exc).__name__}: {msg}\n{traceback.format_exc(limit=3)}"
        with session_scope(database_url) as s:
            jobs_crud.fail_job(session=s, job_id=job_id, error=msg)
        return
    with session_scope(database_url) as s:  # the job's rows and its status: one commit
        if isinstance(result, JobOutcome):
            result.store(s)
            result = result.result
        jobs_crud.finish_job(session=s, job_id=job_id, result=result)


def run_or_wait(*, settings: Settings, job_id: str, timeout_s: float) -> Job:
    """Run the queued job ``job_id`` in this thread (a synchronous ``POST``), or, when a
    worker has claimed it already, wait for it up to ``timeout_s``; the job row as it ends."""
    url = settings.database_url
    with session_scope(url) as s:
        claimed = jobs_crud.claim_job(session=s, job_id=job_id, owner=f"request:{os.getpid()}")
    if claimed:
        execute_job(job_id, url)
    deadline = time.monotonic() + timeout_s
    while True:
        with session_scope(url, write=False) as s:
            job = jobs_crud.get_job(session=s, job_id=job_id)
            if job is None:
                raise ValueError(f"job {job_id} vanished")
            if job.status in ("done", "failed") or time.monotonic() >= deadline:
                s.expunge(job)
                return job
        time.sleep(0.25)


class JobRunner:
    """Claims queued jobs and runs them in worker processes (see module docstring)."""

    def __init__(self, settings: Settings) -> None:
        self.settings = settings
        self.owner = f"{socket.gethostname()}:{os.getpid()}"
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._running: dict[str, Future[Any]] = {}
        self._pool: Any = None
        self._last_heartbeat = float("-inf")

    def _submit(self, job_id: str) -> Future[Any]:
        url = self.settings.database_url
        if self.settings.DASK_SCHEDULER:
            if self._pool is None:
                from distributed import Client  # optional: only with GEARWATCH_DASK_SCHEDULER

                self._pool = Client(self.settings.DASK_SCHEDULER)
            return self._pool.submit(execute_job, job_id, url, pure=False)
        if self._pool is None:
            self._pool = ProcessPoolExecutor(max_workers=self.settings.JOB_WORKERS,
                                             mp_context=mp.get_context("spawn"),
                                             initializer=_background_priority)
        return self._pool.submit(execute_job, job_id, url)

    def step(self) -> bool:
        """One scheduling round; True when a job was started."""
        url = self.settings.database_url
        for jid in [j for j, f in self._running.items() if f.done()]:
            fut = self._running.pop(jid)
            if fut.exception() is not None:  # the worker process itself died
                with session_scope(url) as s:
                    jobs_crud.fail_job(session=s, job_id=jid,
                                       error=f"worker process failed: {fut.exception()}")
        if time.monotonic() - self._last_heartbeat >= HEARTBEAT_S:
            with session_scope(url) as s:
                jobs_crud.recover_stale_jobs(session=s)
                jobs_crud.heartbeat(session=s, job_ids=list(self._running))
            self._last_heartbeat = time.monotonic()
        if len(self._running) >= self.settings.JOB_WORKERS:
            return False
        with session_scope(url, write=False) as s:  # a read: the writers' gate only to claim
            if not jobs_crud.has_queued_job(session=s, kinds=list(JOB_KINDS)):
                return False
        with session_scope(url) as s:
            job = jobs_crud.claim_next_job(session=s, owner=self.owner, kinds=list(JOB_KINDS))
        if job is None:
            return False
        self._running[job.id] = self._submit(job.id)
        return True

    def _loop(self) -> None:
        while not self._stop.is_set():
            try:
                started = self.step()
            except Exception:  # noqa: BLE001 - keep the runner alive; log and retry
                log.exception("job runner round failed")
                started = False
            self._stop.wait(0.05 if started else POLL_S)

    def start(self) -> None:
        self._thread = threading.Thread(target=self._loop, name="gearwatch-jobs", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5)
        if self._pool is not None:
            if isinstance(self._pool, ProcessPoolExecutor):
                self._end_local_workers()
            else:
                self._pool.close()

    def _end_local_workers(self) -> None:
        """Stop the local job processes with the service. A job cut short stays ``running``
        until its lease expires and the next runner re-queues it (module docstring); left alive,
        it would outlive the service, hold its stdout and keep a core busy for nobody."""
        pool = self._pool
        procs = list((getattr(pool, "_processes", None) or {}).values())  # before shutdown
        pool.shutdown(wait=False, cancel_futures=True)
        for p in procs:
            if p.is_alive():
                p.terminate()
        for p in procs:
            p.join(timeout=5)
            if p.is_alive():
                p.kill()
                p.join(timeout=5)


class InboxScheduler:
    """Runs :func:`app.services.batch.run_batch` on ``INBOX_DIR`` every ``BATCH_INTERVAL_S``."""

    def __init__(self, settings: Settings) -> None:
        self.settings = settings
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self.last_report: dict[str, Any] | None = None

    def scan_once(self) -> dict[str, Any] | None:
        inbox = self.settings.INBOX_DIR
        if inbox is None or not Path(inbox).is_dir():
            return None
        with scan_lock(self.settings) as got:
            if not got:
                return None
            self.last_report = run_batch(settings=self.settings, directory=Path(inbox),
                                         min_age_s=SETTLE_S)
            return self.last_report

    def _loop(self) -> None:
        while not self._stop.is_set():
            try:
                self.scan_once()
            except Exception:  # noqa: BLE001
                log.exception("inbox scan failed")
            self._stop.wait(self.settings.BATCH_INTERVAL_S)

    def start(self) -> None:
        if self.settings.INBOX_DIR is None:
            return
        self._thread = threading.Thread(target=self._loop, name="gearwatch-inbox", daemon=True)
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5)
