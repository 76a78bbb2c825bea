"""Persisted background jobs: queue, atomic claim, progress, lease heartbeats.

A job row survives restarts. Workers claim a queued job with a conditional UPDATE (safe with
several API processes on one database) and heartbeat while they run; a running job whose
heartbeat is older than the lease is re-queued (up to ``MAX_ATTEMPTS``) or failed visibly.
"""

from __future__ import annotations

import datetime as dt
import uuid
from typing import Any

from sqlalchemy import select, update
from sqlalchemy.orm import Session

from app.db.models import Job, utcnow

MAX_ATTEMPTS = 3
LEASE_S = 60.0  # a running job without a heartbeat for this long is presumed dead


def create_job(*, session: Session, kind: str, params: dict[str, Any]) -> Job:
    job = Job(id=str(uuid.uuid4()), kind=kind, status="queued", progress=0.0, params=params)
    session.add(job)
    session.flush()
    return job


def get_job(*, session: Session, job_id: str) -> Job | None:
    return session.get(Job, job_id)


def list_jobs(*, session: Session, limit: int = 100) -> list[Job]:
    return list(session.scalars(select(Job).order_by(Job.created_at.desc()).limit(limit)))


def has_queued_job(*, session: Session, kinds: list[str] | None = None) -> bool:
    """Whether a job (of one of ``kinds``) waits in the queue (a read, no lock)."""
    q = select(Job.id).where(Job.status == "queued").limit(1)
    if kinds:
        q = q.where(Job.kind.in_(kinds))
    return session.scalar(q) is not None


def claim_next_job(*, session: Session, owner: str, kinds: list[str] | None = None) -> Job | None:
    """Atomically move the oldest queued job to running for ``owner``; None when none."""
    q = select(Job.id).where(Job.status == "queued").order_by(Job.created_at).limit(5)
    if kinds:
        q = q.where(Job.kind.in_(kinds))
    for job_id in session.scalars(q).all():
        claimed = claim_job(session=session, job_id=job_id, owner=owner)
        session.commit()
        if claimed:
            return session.get(Job, job_id, populate_existing=True)
    return None


def claim_job(*, session: Session, job_id: str, owner: str) -> bool:
    """Move the queued job ``job_id`` to running for ``owner``; False if someone else has it."""
    now = utcnow()
    res = session.execute(
        update(Job).where(Job.id == job_id, Job.status == "queued")
        .values(status="running", lease_owner=owner, heartbeat_at=now, updated_at=now,
                attempts=Job.attempts + 1))
    return res.rowcount == 1


def set_progress(*, session: Session, job_id: str, progress: float) -> None:
    p = min(max(float(progress), 0.0), 1.0)
    now = utcnow()
    session.execute(update(Job).where(Job.id == job_id, Job.status == "running")
                    .values(progress=p, heartbeat_at=now, updated_at=now))


def heartbeat(*, session: Session, job_ids: list[str]) -> None:
    if job_ids:
        session.execute(update(Job).where(Job.id.in_(job_ids), Job.status == "running")
                        .values(heartbeat_at=utcnow()))


def finish_job(*, session: Session, job_id: str, result: dict[str, Any]) -> None:
    session.execute(update(Job).where(Job.id == job_id)
                    .values(status="done", progress=1.0, result=result, error=None,
                            updated_at=utcnow()))


def fail_job(*, session: Session, job_id: str, error: str) -> None:
    session.execute(update(Job).where(Job.id == job_id)
                    .values(status="failed", error=error[:2000], updated_at=utcnow()))


def recover_stale_jobs(*, session: Session, lease_s: float = LEASE_S) -> int:
    """Re-queue running jobs whose worker stopped heart-beating; fail those out of attempts."""
    cutoff = utcnow() - dt.timedelta(seconds=lease_s)
    stale = list(session.scalars(select(Job).where(Job.status == "running",
                                                   Job.heartbeat_at < cutoff)))
    for job in stale:
        if job.attempts >= MAX_ATTEMPTS:
            job.status, job.error = "failed", (
                f"worker lost {job.attempts} times (process killed or machine restarted); "
                "submit the job again")
        else:
            job.status, job.lease_owner, job.progress = "queued", None, 0.0
        job.updated_at = utcnow()
    session.flush()
    return len(stale)
