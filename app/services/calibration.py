"""Calibrations as jobs, and the calibrated model of each asset.

``submit`` keeps the uploaded recording (by content hash, so a restart loses nothing), records
the calibration and queues its ``calibration`` job. ``run_job`` (in a worker process) reads the
stored recording, runs the closed loop on the asset's *current* model (geometry and calibrated
effects) with progress, and in one transaction stores the result and, when effects were
accepted, makes them the asset's calibrated model and queues a ``library_build`` of it. Until
that library is complete, diagnoses of the asset match against the uncalibrated library and
say so (:func:`app.services.analysis.diagnosis_model`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.core import asset_model
from app.core.config import get_settings
from app.crud import assets as assets_crud
from app.crud import calibrations as cal_crud
from app.crud import jobs as jobs_crud
from app.crud import recordings as rec_crud
from app.db.models import Calibration, GearboxRow, Job
from app.db.session import session_scope
from app.services import analysis
from app.services.ingest import content_hash
from app.services.job_kinds import ProgressFn, job_kind
from simulator.errors import InputError

MIN_SAMPLES = 1024  # the closed loop compares two halves of the recording
MAX_SECONDS = 20.0  # the closed loop's run time grows with the recording's length


@dataclass(frozen=True)
class Submitted:
    calibration: Calibration
    job: Job
    created: bool  # False: the same calibration was already queued or running


def submit(*, session: Session, data: bytes, filename: str, asset: str | None,
           rpm: float | None, torque_nm: float | None, fs_hz: float | None, units: str,
           max_bytes: int | None = None) -> Submitted:
    """Check the file with the reader (a bad one raises ``InputError``: 422, nothing stored),
    store it and queue the calibration. The caller commits."""
    rec = analysis.read_recording(data, filename=filename, fs_hz=fs_hz, units=units,
                                  max_bytes=max_bytes)
    n = len(rec.signal)
    if n < MIN_SAMPLES:
        raise InputError(f"`{filename}` has {n} samples; a calibration needs at least "
                         f"{MIN_SAMPLES}")
    seconds = n / float(rec.fs_hz)
    if seconds > MAX_SECONDS:
        raise InputError(f"`{filename}` lasts {seconds:.1f} s; a calibration takes at most "
                         f"{MAX_SECONDS:g} s of recording (cut it)")
    digest = content_hash(data)
    params = {"rpm": rpm, "torque_nm": torque_nm, "fs_hz": fs_hz, "units": units}
    gb = assets_crud.ensure_gearbox(session=session, asset=asset) if asset else None
    gid = gb.id if gb else None
    same = select(Calibration).where(Calibration.content_hash == digest,
                                     Calibration.gearbox_id.is_(None) if gid is None
                                     else Calibration.gearbox_id == gid)
    for row in session.scalars(same):
        job = session.get(Job, row.job_id) if row.job_id else None
        if row.result is None and job is not None and job.status in ("queued", "running") \
                and row.params == params:
            return Submitted(row, job, False)
    cal_crud.store_input(session=session, content_hash=digest, data=data)
    cal = cal_crud.create_calibration(session=session, gearbox_id=gid, content_hash=digest,
                                      filename=filename, params=params)
    job = jobs_crud.create_job(session=session, kind="calibration",
                               params={"calibration_id": cal.id, "asset": asset, **params,
                                       "filename": filename[:255]})
    cal.job_id = job.id
    session.flush()
    return Submitted(cal, job, True)


def merged_effects(current: Mapping[str, Any], result: Mapping[str, Any]) -> dict[str, Any]:
    """The calibrated model's effects: the loop's ``model.effects`` when it gives them, else
    the current effects with the added ones (name -> parameters)."""
    model = result.get("model")
    if isinstance(model, Mapping) and isinstance(model.get("effects"), Mapping):
        return {k: dict(v) for k, v in model["effects"].items()}
    out = {k: dict(v) for k, v in current.items()}
    for e in result.get("effects_added") or []:
        out[str(e["name"])] = dict(e.get("parameters") or {})
    return out


@job_kind("calibration")
def run_job(params: Mapping[str, Any], progress: ProgressFn) -> dict[str, Any]:
    """The ``calibration`` job: see the module docstring. Re-run after a worker died once the
    result was stored, it returns the stored result (nothing is calibrated or applied twice)."""
    settings = get_settings()
    url = settings.database_url
    cal_id = int(params["calibration_id"])
    with session_scope(url, write=False) as s:
        cal = cal_crud.get_calibration(session=s, calibration_id=cal_id)
        if cal is None:
            raise ValueError(f"calibration {cal_id} does not exist (deleted?)")
        if cal.result is not None:
            return dict(cal.result)
        data = cal_crud.load_input(session=s, content_hash=cal.content_hash)
        gb = s.get(GearboxRow, cal.gearbox_id) if cal.gearbox_id else None
        overrides = asset_model.model_overrides(gb)
        current = dict(gb.effects or {}) if gb else {}
        p, filename = dict(cal.params), cal.filename or "calibration"
        twin_rec = _twin_recording(s, settings, gb)
    progress(0.01)
    rec = analysis.read_recording(data, filename=filename, fs_hz=p.get("fs_hz"),
                                  units=p.get("units") or "m/s2",
                                  max_bytes=settings.max_upload_bytes)
    gearbox = analysis.gearbox_for(overrides)
    kw: dict[str, Any] = {}
    notes: list[str] = []
    if twin_rec is not None:
        base = analysis.read_recording(twin_rec["data"], filename=twin_rec["filename"],
                                       fs_hz=twin_rec["fs_hz"], channel=twin_rec["channel"],
                                       units=twin_rec["units"],
                                       max_bytes=settings.max_upload_bytes)
        if math.isclose(float(base.fs_hz), float(rec.fs_hz), rel_tol=1e-6) and twin_rec["rpm"]:
            kw = {"baseline": base, "baseline_rpm": twin_rec["rpm"]}
        else:
            notes.append(f"the twin's healthy recording {twin_rec['id']} was not used as the "
                         "baseline: it needs the recording's sampling rate and a known speed")
    result = analysis.calibrate(rec, rpm=p.get("rpm"), torque_nm=p.get("torque_nm"),
                                gearbox=gearbox, progress=lambda f: progress(0.01 + 0.97 * f),
                                **kw)
    out = analysis.json_safe(dict(result))
    if kw:  # judged on the change from the twin's healthy recording
        out["baseline_recording_id"] = twin_rec["id"]
    if notes:
        out["warnings"] = [*(out.get("warnings") or []), *notes]
    twin = asset_model.twin_of(overrides)
    if twin is not None:  # calibrated against this version of the asset's twin
        out["twin"] = twin
    for key in ("metric", "error_before", "error_after", "effects_added", "candidates"):
        if key not in out:
            raise ValueError(f"the calibration returned no `{key}`")
    with session_scope(url) as s:
        cal = cal_crud.get_calibration(session=s, calibration_id=cal_id)
        if cal is None:
            raise ValueError(f"calibration {cal_id} was deleted while it ran")
        applied, lib_job = False, None
        gb = s.get(GearboxRow, cal.gearbox_id) if cal.gearbox_id else None
        if gb is not None and out["effects_added"]:
            effects = merged_effects(current, out)
            assets_crud.set_calibrated_model(session=s, gb=gb, effects=effects,
                                             calibration_id=cal.id)
            lib_job = jobs_crud.create_job(session=s, kind="library_build",
                                           params={"asset": gb.code, "calibration_id": cal.id})
            applied = True
        out.update(calibration_id=cal.id, applied=applied,
                   library_job_id=lib_job.id if lib_job else None)
        cal_crud.finish_calibration(session=s, calibration_id=cal.id, result=out,
                                    applied=applied)
    return out


def _twin_recording(session: Session, settings: Any, gb: GearboxRow | None
                    ) -> dict[str, Any] | None:
    """The healthy recording the asset's current twin was fitted on (bytes and reader
    options), the calibration's baseline: what the twin could not fit of it is common to the
    healthy and the calibrated recording, and effects are judged on the change beyond it.
    None without a twin, or when that recording was deleted."""
    twin = gb.twin if gb is not None and gb.twin_id is not None else None
    if twin is None:
        return None
    rec = rec_crud.get_recording(session=session, recording_id=twin.recording_id)
    if rec is None:
        return None
    data = rec_crud.recording_bytes(session=session, recording_id=rec.id,
                                    blob_root=settings.blob_root)
    return {"id": rec.id, "data": data, "filename": rec.filename,
            "fs_hz": (rec.meta or {}).get("fs_hz_given"), "channel": rec.channel,
            "units": rec.units, "rpm": rec.rpm}


def revert(*, session: Session, asset: str) -> GearboxRow:
    """Back to the uncalibrated model of ``asset`` (``LookupError`` for an unknown asset)."""
    gb = assets_crud.get_gearbox(session=session, asset=asset)
    if gb is None:
        raise LookupError(f"no asset `{asset}`; list them with GET /api/v1/assets")
    return assets_crud.set_calibrated_model(session=session, gb=gb, effects={},
                                            calibration_id=None)
