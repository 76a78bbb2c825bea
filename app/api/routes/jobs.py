"""Jobs: background work with persisted progress 0..1."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, HTTPException, Query

from app.api.deps import ReadKey, SessionDep
from app.crud import jobs as jobs_crud
from app.db.models import Job
from app.schemas import ErrorPublic, JobPublic

router = APIRouter(prefix="/api/v1/jobs", tags=["jobs"])
ERRORS = {401: {"model": ErrorPublic}, 403: {"model": ErrorPublic}}


def to_public(job: Job) -> JobPublic:
    return JobPublic(id=job.id, kind=job.kind, status=job.status, progress=job.progress,
                     params=job.params, result=job.result, error=job.error,
                     attempts=job.attempts, created_at=job.created_at,
                     updated_at=job.updated_at)


@router.get("", response_model=list[JobPublic], responses=ERRORS)
def list_jobs(session: SessionDep, _key: ReadKey,
              limit: Annotated[int, Query(ge=1, le=1000)] = 100) -> list[JobPublic]:
    return [to_public(j) for j in jobs_crud.list_jobs(session=session, limit=limit)]


@router.get("/{job_id}", response_model=JobPublic,
            responses={404: {"model": ErrorPublic}, **ERRORS})
def get_job(job_id: str, session: SessionDep, _key: ReadKey) -> JobPublic:
    job = jobs_crud.get_job(session=session, job_id=job_id)
    if job is None:
        raise HTTPException(404, f"no job with id {job_id}")
    return to_public(job)
