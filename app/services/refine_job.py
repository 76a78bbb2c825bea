"""The ``refine`` job: a stored recording's wear estimate refined at its operating point.

An upload answers with the grid estimate (fast); this job re-reads the stored file, diagnoses
it again with signatures simulated at the recording's refined speed and torque
(``diagnostics.refine`` through :func:`app.services.analysis.diagnose` with ``refine=True``)
and stores the result as the recording's newest diagnosis, which the API and the dashboard
show from then on.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from typing import Any

from sqlalchemy.orm import Session

from app.core import asset_model
from app.core.config import get_settings
from app.crud import assets as assets_crud
from app.crud import jobs as jobs_crud
from app.crud import recordings as rec_crud
from app.db.models import Diagnosis
from app.db.session import session_scope
from app.services import analysis
from app.services.job_kinds import JobOutcome, job_kind

KIND = "refine"
PROGRESS_AFTER_S = 1.0  # a refinement that took longer (it simulated its point) reports it


def needed(diagnosis: Mapping[str, Any] | None) -> bool:
    """Whether an upload's diagnosis still wants this job: not when the upload itself matched
    signatures cached at its operating point (``estimate: "local"``: what the job would
    store, observability advice of an ``unknown`` one included)."""
    return (diagnosis or {}).get("estimate") != "local"


def enqueue(*, session: Session, recording_id: int) -> str:
    """Queue the refinement of a stored recording; returns the job id."""
    return jobs_crud.create_job(session=session, kind=KIND,
                                params={"recording_id": int(recording_id)}).id


@job_kind(KIND)
def run_job(params: Mapping[str, Any], progress: Callable[[float], None]) -> JobOutcome:
    """Refine recording ``params["recording_id"]``; returns the new diagnosis' answer, the
    diagnosis stored with the job's ``done`` status (one commit).

    Every upload queues one, so its database writes are kept to that commit: progress is
    stored only when the refinement took more than :data:`PROGRESS_AFTER_S` (it simulated
    signatures at a new operating point, seconds); at a cached point it is tens of ms, and
    each stored progress was one more fsynced commit in the writers' queue the uploads wait
    in (docs/reliability.md)."""
    settings = get_settings()
    rid = int(params["recording_id"])
    with session_scope(settings.database_url, write=False) as s:
        rec = rec_crud.get_recording(session=s, recording_id=rid)
        if rec is None:
            raise ValueError(f"recording {rid} does not exist (deleted since the upload?)")
        data = rec_crud.recording_bytes(session=s, recording_id=rid,
                                        blob_root=settings.blob_root)
        gb_row = assets_crud.get_gearbox(session=s, asset=rec.asset_code) \
            if rec.asset_code else None
        geometry = asset_model.model_overrides(gb_row)
        meta = dict(rec.meta or {})
        info = {"filename": rec.filename, "fs_hz": meta.get("fs_hz_given"),
                "units": rec.units, "channel": rec.channel, "rpm": rec.rpm,
                "torque_nm": rec.torque_nm,
                "asset": rec.asset_code or None}
    t0 = time.monotonic()
    parsed = analysis.read_recording(data, filename=info["filename"], fs_hz=info["fs_hz"],
                                     channel=info["channel"], units=info["units"])
    if info["asset"]:
        parsed.meta["asset"] = info["asset"]
    gearbox, _model_info, _warn = analysis.diagnosis_model(analysis.gearbox_for(geometry))
    diag = analysis.diagnose(parsed, rpm=info["rpm"], torque_nm=info["torque_nm"],
                             gearbox=gearbox, refine=True)
    diag.setdefault("model_version", analysis.model_version(gearbox))
    twin = asset_model.twin_of(geometry)
    if twin is not None:  # the twin version this diagnosis used
        diag["twin"] = twin
    if time.monotonic() - t0 > PROGRESS_AFTER_S:
        progress(0.95)
    wear = diag.get("wear_mm")
    row = Diagnosis(recording_id=rid, model_version=str(diag.get("model_version", "")),
                    wear_mm=float(wear) if wear is not None else None,
                    condition=str(diag.get("condition", "unknown")),
                    motion=diag.get("motion"), mesh_hz=diag.get("mesh_hz"),
                    result=analysis.json_safe(diag))
    return JobOutcome(
        result={"recording_id": rid, "estimate": diag.get("estimate"), "wear_mm": wear,
                "wear_interval_mm": diag.get("wear_interval_mm"),
                "condition": diag.get("condition")},
        store=lambda s: s.add(row))
