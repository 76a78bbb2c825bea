"""The ``twin`` job: an asset's twin fitted on one of its healthy recordings.

``POST /api/v1/assets/{id}/baseline`` (:func:`submit`) checks the request and queues the job;
:func:`run_job` (in a worker process) reads the stored recording, fits the nominal parameters
of the asset's gearbox file to it (``gearwatch baseline``, through
:func:`app.services.analysis.baseline_twin`, tens of seconds, with progress) and, in one
transaction, stores the twin as the asset's next version (``asset_twins``), makes it the
asset's model and queues the ``library_build`` of that model. From then on the asset's
diagnoses and calibrations use the twin (``app.core.asset_model.gearbox_for``) and each
diagnosis records the version it used; diagnoses made before keep theirs.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.core import asset_model
from app.core.config import get_settings
from app.crud import assets as assets_crud
from app.crud import jobs as jobs_crud
from app.crud import recordings as rec_crud
from app.db.models import AssetTwin, GearboxRow, Job
from app.db.session import session_scope
from app.services import analysis
from app.services.job_kinds import ProgressFn, job_kind

KIND = "twin"
MIN_SAMPLES = 4096  # the fit compares the model with the recording over whole revolutions


class TwinConflict(Exception):
    """A twin of this asset is being made already (409)."""


@dataclass(frozen=True)
class Submitted:
    job: Job


def pending_job(*, session: Session, asset: str) -> Job | None:
    """The asset's ``twin`` job still queued or running, if any."""
    for job in session.scalars(select(Job).where(Job.kind == KIND,
                                                 Job.status.in_(("queued", "running")))):
        if (job.params or {}).get("asset") == asset:
            return job
    return None


def design_of(*, gb: GearboxRow, gearbox_text: str | None) -> str:
    """The gearbox file a twin is fitted from: the one given, else the one the asset's
    current twin was fitted from, else the reference gearbox with the asset's geometry
    (``ValueError`` for a file that does not parse or is inconsistent)."""
    if gearbox_text is not None:
        asset_model.gearbox_from_toml(gearbox_text)  # its errors are the client's (422)
        return gearbox_text
    if gb.twin is not None:
        return gb.twin.design_toml
    return analysis.gearbox_file(analysis.gearbox_for(asset_model.overrides(gb.geometry)))


def submit(*, session: Session, asset: str, recording_id: int, gearbox_text: str | None,
           rpm: float | None, torque_nm: float | None, tach_channel: str | None,
           tach_ppr: int | None) -> Submitted:
    """Check the request and queue the ``twin`` job; the caller commits.

    ``LookupError``: no such asset or recording (404); ``TwinConflict``: one is being made
    (409); ``ValueError``: the recording is not this asset's, is too short, or the gearbox
    file is refused (422)."""
    gb = assets_crud.get_gearbox(session=session, asset=asset)
    if gb is None:
        raise LookupError(f"no asset `{asset}`; list them with GET /api/v1/assets")
    rec = rec_crud.get_recording(session=session, recording_id=recording_id)
    if rec is None:
        raise LookupError(f"no recording with id {recording_id}")
    if rec.gearbox_id != gb.id:
        raise ValueError(f"recording {recording_id} is not a recording of asset `{asset}` "
                         "(upload it with this asset id)")
    if rec.n_samples < MIN_SAMPLES:
        raise ValueError(f"recording {recording_id} has {rec.n_samples} samples; a twin needs "
                         f"at least {MIN_SAMPLES}")
    try:
        design = design_of(gb=gb, gearbox_text=gearbox_text)
    except (ValueError, TypeError) as exc:
        raise ValueError(f"bad gearbox file: {exc}") from None
    # a tachometer channel without pulses per revolution (here or in the file) is refused
    analysis.speed_channels(asset_model.gearbox_from_toml(design), rec.channel, tach_channel,
                            tach_ppr)
    busy = pending_job(session=session, asset=asset)
    if busy is not None:
        raise TwinConflict(f"a twin of asset `{asset}` is being made already (job {busy.id}, "
                           f"{busy.status}): wait for it (GET /api/v1/jobs/{busy.id})")
    job = jobs_crud.create_job(session=session, kind=KIND, params={
        "asset": asset, "recording_id": int(recording_id), "gearbox": design,
        "rpm": rpm, "torque_nm": torque_nm, "tach_channel": tach_channel,
        "tach_ppr": tach_ppr})
    job.params = {**job.params, "job_id": job.id}  # a re-run finds the twin it stored
    session.flush()
    return Submitted(job)


def _public_result(tw: AssetTwin, asset: str) -> dict[str, Any]:
    return {"asset": asset, "version": tw.version, "twin_id": tw.id,
            "recording_id": tw.recording_id, "model_hash": tw.model_hash, **dict(tw.result)}


@job_kind(KIND)
def run_job(params: Mapping[str, Any], progress: ProgressFn) -> dict[str, Any]:
    """The ``twin`` job: see the module docstring. Re-run after a worker died once the twin
    was stored, it returns that twin (no second version is made)."""
    settings = get_settings()
    url = settings.database_url
    asset, rid = str(params["asset"]), int(params["recording_id"])
    with session_scope(url, write=False) as s:
        done = s.scalar(select(AssetTwin).where(AssetTwin.job_id == params.get("job_id"))) \
            if params.get("job_id") else None
        if done is not None:
            return _public_result(done, asset)
        rec = rec_crud.get_recording(session=s, recording_id=rid)
        if rec is None:
            raise ValueError(f"recording {rid} does not exist (deleted since the request?)")
        data = rec_crud.recording_bytes(session=s, recording_id=rid,
                                        blob_root=settings.blob_root)
        info = {"filename": rec.filename, "fs_hz": (rec.meta or {}).get("fs_hz_given"),
                "units": rec.units, "channel": rec.channel,
                "rpm": params.get("rpm") or rec.rpm,
                "torque_nm": params.get("torque_nm")}
    progress(0.02)
    design_text = str(params["gearbox"])
    design = asset_model.gearbox_from_toml(design_text)
    res = analysis.baseline_twin(
        data, filename=info["filename"], gearbox=design, fs_hz=info["fs_hz"],
        channel=info["channel"], units=info["units"], rpm=info["rpm"],
        torque_nm=info["torque_nm"], tach_channel=params.get("tach_channel"),
        tach_ppr=params.get("tach_ppr"), max_bytes=settings.max_upload_bytes,
        progress=lambda f: progress(0.02 + 0.96 * f))
    twin_text = str(res.pop("gearbox_toml"))
    with session_scope(url) as s:
        gb = assets_crud.get_gearbox(session=s, asset=asset)
        if gb is None:
            raise ValueError(f"asset `{asset}` was deleted while its twin was fitted")
        tw = assets_crud.add_twin(session=s, gb=gb, recording_id=rid,
                                  job_id=params.get("job_id"), gearbox_toml=twin_text,
                                  design_toml=design_text, result=res)
        lib_job = jobs_crud.create_job(session=s, kind="library_build",
                                       params={"asset": asset, "twin_version": tw.version})
        out = _public_result(tw, asset) | {"library_job_id": lib_job.id}
    return out
