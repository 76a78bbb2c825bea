"""``GET /api/v1/batch/runs``: the summary report of each batch run."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Query
from sqlalchemy import select

from app.api.deps import ReadKey, SessionDep
from app.db.models import BatchRun
from app.schemas import BatchReport, BatchRunList, ErrorPublic

router = APIRouter(prefix="/api/v1/batch", tags=["batch"])


@router.get("/runs", response_model=BatchRunList,
            responses={401: {"model": ErrorPublic}, 403: {"model": ErrorPublic}})
def list_runs(session: SessionDep, _key: ReadKey,
              limit: Annotated[int, Query(ge=1, le=1000)] = 20) -> BatchRunList:
    runs = session.scalars(select(BatchRun).order_by(BatchRun.id.desc()).limit(limit))
    items = []
    for r in runs:
        rep = r.report or {}
        items.append(BatchReport(run_id=r.id, directory=r.directory, started_at=r.started_at,
                                 finished_at=r.finished_at, seen=rep.get("seen", 0),
                                 processed=rep.get("processed", 0),
                                 skipped=rep.get("skipped", 0), rejected=rep.get("rejected", 0),
                                 pending=rep.get("pending", 0),
                                 files=rep.get("files", []),
                                 not_listed=rep.get("not_listed", 0),
                                 status=rep.get("status")))
    return BatchRunList(items=items)
