"""Calibrations as jobs and the calibrated model of an asset (issue 6 steps 3-4, issue 7).

Fast tests run the service's real job, storage and routing code with the analysis stand-in of
``fake_analysis`` (its calibration "finds" eccentricity when the RMS is above a threshold); one
slow test runs the real closed loop end to end.
"""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from app.core.config import Settings
from app.crud import calibrations as cal_crud
from app.crud import jobs as jobs_crud
from app.db.models import Calibration, CalibrationInput, Job, ReferenceLibrary
from app.db.session import session_scope
from app.services.worker import execute_job
from tests.app.fake_analysis import ECCENTRIC_RMS, sine_csv

QUIET = sine_csv(1.0, seconds=0.06)  # RMS 0.71: the stand-in adds no effect
ECCENTRIC = sine_csv(3 * ECCENTRIC_RMS, seconds=0.06)  # RMS 10.6: "eccentricity"


def _calibrate(client: TestClient, key: str, data: bytes, *, wait: bool = False,
               **form: object):
    headers = {"X-API-Key": key} if wait else {"X-API-Key": key, "Prefer": "respond-async"}
    return client.post("/api/v1/calibrations", headers=headers,
                       files={"file": ("cal.csv", data, "text/csv")},
                       data={k: str(v) for k, v in form.items()})


def _run_next(settings: Settings, kind: str) -> str:
    """Claim the oldest queued job of ``kind`` and run it in this process (as a worker)."""
    with session_scope(settings.database_url) as s:
        job = jobs_crud.claim_next_job(session=s, owner="test", kinds=[kind])
        assert job is not None, f"no queued {kind} job"
        job_id = job.id
    execute_job(job_id, settings.database_url)
    return job_id


def _count(settings: Settings, model) -> int:  # noqa: ANN001
    with session_scope(settings.database_url, write=False) as s:
        return s.query(model).count()


def test_calibration_is_queued_run_as_a_job_and_stored(client: TestClient, keys: dict,
                                                       settings: Settings,
                                                       progress_seen: list[float]) -> None:
    seen = progress_seen
    r = _calibrate(client, keys["ingest"], QUIET, asset="GB-7", rpm=4380, torque_nm=100)
    assert r.status_code == 202, r.text
    job = r.json()
    assert (job["kind"], job["status"], job["progress"]) == ("calibration", "queued", 0.0)
    cid = job["params"]["calibration_id"]
    assert r.headers["location"] == f"/api/v1/calibrations/{cid}"
    h = {"X-API-Key": keys["read"]}
    rec = client.get(f"/api/v1/calibrations/{cid}", headers=h).json()
    assert (rec["status"], rec["result"], rec["asset"]) == ("queued", None, "GB-7")
    assert rec["params"] == {"rpm": 4380.0, "torque_nm": 100.0, "fs_hz": None, "units": "m/s2"}
    # the same file, asset and operating point while it waits: the same job, 200
    again = _calibrate(client, keys["ingest"], QUIET, asset="GB-7", rpm=4380, torque_nm=100)
    assert again.status_code == 200 and again.json()["id"] == job["id"]
    assert _count(settings, Calibration) == 1
    # the recording is kept byte for byte (a restart before the job runs loses nothing)
    with session_scope(settings.database_url, write=False) as s:
        assert cal_crud.load_input(session=s, content_hash=rec["content_hash"]) == QUIET

    _run_next(settings, "calibration")
    done = client.get(f"/api/v1/jobs/{job['id']}", headers=h).json()
    assert (done["status"], done["progress"]) == ("done", 1.0)
    assert {"metric", "error_before", "error_after", "effects_added", "candidates"} <= set(
        done["result"])
    assert done["result"]["effects_added"] == [] and done["result"]["applied"] is False
    assert seen and all(0.0 <= p <= 1.0 for p in seen) and seen == sorted(seen)
    assert any(0.2 < p < 0.9 for p in seen)  # the calibration's own progress came through
    rec = client.get(f"/api/v1/calibrations/{cid}", headers=h).json()
    assert rec["status"] == "done" and rec["finished_at"] is not None
    assert rec["result"]["metric"] == "stand-in error"
    listed = client.get("/api/v1/calibrations", headers=h, params={"asset": "GB-7"}).json()
    assert [c["id"] for c in listed["items"]] == [cid]
    assert client.get("/api/v1/calibrations", headers=h,
                      params={"asset": "NOPE"}).status_code == 404
    assert client.get("/api/v1/calibrations/999", headers=h).status_code == 404
    # nothing accepted: the asset keeps the uncalibrated model, no library is rebuilt
    asset = client.get("/api/v1/assets/GB-7", headers=h).json()
    assert (asset["calibrated_effects"], asset["calibration_id"]) == ({}, None)
    with session_scope(settings.database_url, write=False) as s:
        assert s.query(Job).filter(Job.kind == "library_build").count() == 0


def test_without_prefer_the_request_answers_the_calibrate_object(
        client: TestClient, keys: dict, settings: Settings,
        monkeypatch: pytest.MonkeyPatch) -> None:
    """interfaces.md: ``POST /api/v1/calibrations`` -> the ``calibrate --json`` object."""
    r = _calibrate(client, keys["ingest"], ECCENTRIC, wait=True, asset="GB-5", rpm=4380)
    assert r.status_code == 200, r.text
    out = r.json()
    assert {"metric", "error_before", "error_after", "effects_added", "candidates"} <= set(out)
    assert [e["name"] for e in out["effects_added"]] == ["eccentricity"]
    cid = int(r.headers["location"].rsplit("/", 1)[1])
    h = {"X-API-Key": keys["read"]}
    rec = client.get(f"/api/v1/calibrations/{cid}", headers=h).json()
    assert rec["status"] == "done" and rec["applied"] is True
    assert rec["result"]["error_after"] == out["error_after"]
    job = client.get(f"/api/v1/jobs/{rec['job_id']}", headers=h).json()
    assert (job["status"], job["progress"]) == ("done", 1.0)
    # it was applied like a queued one: the asset's model, and its library rebuild queued
    asset = client.get("/api/v1/assets/GB-5", headers=h).json()
    assert asset["calibrated_effects"] == {"eccentricity": out["effects_added"][0]["parameters"]}
    with session_scope(settings.database_url, write=False) as s:
        assert s.query(Job).filter(Job.kind == "library_build").count() == 1
    # a calibration that fails on an accepted file: 422 with its reason, recorded as failed
    monkeypatch.setenv("GEARWATCH_FAKE_CAL_FAIL", "1")
    r = _calibrate(client, keys["ingest"], QUIET, wait=True, asset="GB-5")
    assert r.status_code == 422 and "told to fail" in r.json()["detail"]


def test_bad_file_is_422_and_nothing_stored(client: TestClient, keys: dict,
                                            settings: Settings) -> None:
    r = _calibrate(client, keys["ingest"], b"time_s,a\n1,2\n", asset="GB-8")
    assert r.status_code == 422 and "at least 100" in r.json()["detail"]
    short = sine_csv(1.0, seconds=0.01)  # 256 samples: the reader takes it, the loop cannot
    r = _calibrate(client, keys["ingest"], short, asset="GB-8")
    assert r.status_code == 422 and "at least 1024" in r.json()["detail"], r.text
    for model in (Calibration, CalibrationInput, Job):
        assert _count(settings, model) == 0
    assert client.get("/api/v1/assets", headers={"X-API-Key": keys["read"]}).json()[
        "items"] == []


def test_failed_calibration_is_reported_on_job_and_record(client: TestClient, keys: dict,
                                                          settings: Settings,
                                                          monkeypatch: pytest.MonkeyPatch
                                                          ) -> None:
    cid = _calibrate(client, keys["ingest"], QUIET).json()["params"]["calibration_id"]
    monkeypatch.setenv("GEARWATCH_FAKE_CAL_FAIL", "1")
    job_id = _run_next(settings, "calibration")
    h = {"X-API-Key": keys["read"]}
    job = client.get(f"/api/v1/jobs/{job_id}", headers=h).json()
    assert job["status"] == "failed" and "told to fail" in job["error"]
    rec = client.get(f"/api/v1/calibrations/{cid}", headers=h).json()
    assert rec["status"] == "failed" and "told to fail" in rec["error"]
    assert rec["result"] is None and rec["asset"] is None


def _upload(client: TestClient, key: str, data: bytes, asset: str) -> dict:
    r = client.post("/api/v1/recordings", headers={"X-API-Key": key},
                    files={"file": ("r.csv", data, "text/csv")},
                    data={"asset": asset, "rpm": "4380"})
    assert r.status_code == 201, r.text
    return r.json()


def test_accepted_effects_become_the_assets_model(client: TestClient, keys: dict,
                                                  settings: Settings) -> None:
    h = {"X-API-Key": keys["read"]}
    before = _upload(client, keys["ingest"], sine_csv(2.0), "GB-9")
    assert "model" not in before["diagnosis"]
    hash0 = client.get("/api/v1/assets/GB-9", headers=h).json()["model_hash"]
    cid = _calibrate(client, keys["ingest"], ECCENTRIC, asset="GB-9").json()["params"][
        "calibration_id"]
    job_id = _run_next(settings, "calibration")
    result = client.get(f"/api/v1/jobs/{job_id}", headers=h).json()["result"]
    assert [e["name"] for e in result["effects_added"]] == ["eccentricity"]
    assert result["applied"] is True and result["calibration_id"] == cid

    asset = client.get("/api/v1/assets/GB-9", headers=h).json()
    assert asset["calibration_id"] == cid
    assert asset["calibrated_effects"] == {"eccentricity": {"pinion_um": pytest.approx(
        result["effects_added"][0]["parameters"]["pinion_um"])}}
    assert asset["model_hash"] != hash0  # the model (and so its library key) changed
    assert asset["library"]["status"] == "absent"
    assert client.get(f"/api/v1/calibrations/{cid}", headers=h).json()["applied"] is True
    with session_scope(settings.database_url, write=False) as s:
        builds = s.query(Job).filter(Job.kind == "library_build").all()
        assert [(b.status, b.params["asset"], b.id) for b in builds] == [
            ("queued", "GB-9", result["library_job_id"])]
        lib_key = asset["library"]["key"]

    # while the calibrated library is not built: the uncalibrated one, with a warning
    during = _upload(client, keys["ingest"], sine_csv(2.0, phase=0.3), "GB-9")
    model = during["diagnosis"]["model"]
    assert (model["calibrated"], model["used"], model["effects"]) == (
        True, "uncalibrated", ["eccentricity"])
    assert any("uncalibrated library" in w for w in during["diagnosis"]["warnings"])
    assert any("uncalibrated library" in w for w in during["warnings"])

    with session_scope(settings.database_url) as s:  # the rebuilt library completes
        s.add(ReferenceLibrary(key=lib_key, asset_code="GB-9", status="complete", grid={}))
    assert client.get("/api/v1/assets/GB-9", headers=h).json()["library"]["status"] == \
        "complete"
    after = _upload(client, keys["ingest"], sine_csv(2.0, phase=0.6), "GB-9")
    assert after["diagnosis"]["model"]["used"] == "calibrated"
    assert not after["diagnosis"].get("warnings") and after["warnings"] == []

    # a second calibration starts from the calibrated model: nothing more to add
    _calibrate(client, keys["ingest"], sine_csv(3 * ECCENTRIC_RMS, phase=1.0, seconds=0.06),
               asset="GB-9")
    job2 = _run_next(settings, "calibration")
    r2 = client.get(f"/api/v1/jobs/{job2}", headers=h).json()["result"]
    assert r2["effects_added"] == [] and r2["applied"] is False
    assert client.get("/api/v1/assets/GB-9", headers=h).json()["calibration_id"] == cid

    # an admin reverts to the uncalibrated model
    assert client.delete("/api/v1/assets/GB-9/calibration",
                         headers={"X-API-Key": keys["ingest"]}).status_code == 403
    rv = client.delete("/api/v1/assets/GB-9/calibration", headers={"X-API-Key": keys["admin"]})
    assert rv.status_code == 200, rv.text
    assert (rv.json()["calibrated_effects"], rv.json()["calibration_id"],
            rv.json()["model_hash"]) == ({}, None, hash0)
    plain = _upload(client, keys["ingest"], sine_csv(2.0, phase=0.9), "GB-9")
    assert "model" not in plain["diagnosis"]
    assert client.delete("/api/v1/assets/NOPE/calibration",
                         headers={"X-API-Key": keys["admin"]}).status_code == 404


def test_rerun_after_a_crash_applies_once(client: TestClient, keys: dict,
                                          settings: Settings) -> None:
    """A worker that died after storing the result (before marking the job done) is re-run:
    the stored result is returned, nothing is calibrated or queued twice."""
    from app.services.calibration import run_job

    cid = _calibrate(client, keys["ingest"], ECCENTRIC, asset="GB-10").json()["params"][
        "calibration_id"]
    _run_next(settings, "calibration")
    first = run_job({"calibration_id": cid}, lambda p: None)
    assert first["applied"] is True
    with session_scope(settings.database_url, write=False) as s:
        assert s.query(Job).filter(Job.kind == "library_build").count() == 1


def test_calibration_without_asset_applies_nothing(client: TestClient, keys: dict,
                                                   settings: Settings) -> None:
    cid = _calibrate(client, keys["ingest"], ECCENTRIC).json()["params"]["calibration_id"]
    _run_next(settings, "calibration")
    rec = client.get(f"/api/v1/calibrations/{cid}", headers={"X-API-Key": keys["read"]}).json()
    assert rec["result"]["effects_added"] and rec["applied"] is False
    assert _count(settings, Job) == 1  # no library build without an asset


@pytest.mark.slow
def test_real_calibration_job_finds_eccentricity_and_calibrates_the_asset(
        settings: Settings, keys: dict) -> None:
    """The real closed loop through the API: a recording of the reference gearbox with pinion
    runout is calibrated as a job; eccentricity is accepted and becomes the asset's model.

    The operating point is in the service range and period-1 (3000 r/min, 1500 N m), as in
    tests/diagnostics/test_calibration.py. At the light-load test-bench point (4380 r/min,
    100 N m) the motion is chaotic and the fitted runout is not a measurement of the true one
    (4.3 um for 15 um, with a second effect added)."""
    import io

    import numpy as np

    from app.main import create_app
    from simulator import effects as fx
    from simulator.params import reference_gearbox

    run = fx.simulate(reference_gearbox(), rpm=3000.0, torque_nm=1500.0, seconds=1.2,
                      effects={"eccentricity": {"pinion_um": 15.0, "pinion_phase_rad": 0.4}})
    x = run.accel_m_s2 + 0.02 * np.std(run.accel_m_s2) * np.random.default_rng(1).standard_normal(
        run.accel_m_s2.size)
    buf = io.StringIO()
    np.savetxt(buf, np.column_stack([np.arange(x.size) / run.fs_hz, x]), fmt="%.7g",
               delimiter=",", header="time_s,accel_m_s2", comments="")
    with TestClient(create_app(background=False)) as client:
        r = _calibrate(client, keys["ingest"], buf.getvalue().encode(), asset="REAL-1",
                       rpm=3000, torque_nm=1500)
        assert r.status_code == 202, r.text
        job_id = _run_next(settings, "calibration")
        h = {"X-API-Key": keys["read"]}
        job = client.get(f"/api/v1/jobs/{job_id}", headers=h).json()
        assert job["status"] == "done", job["error"]
        names = [e["name"] for e in job["result"]["effects_added"]]
        assert names == ["eccentricity"], job["result"]["candidates"]
        assert job["result"]["error_after"] < job["result"]["error_before"]
        asset = client.get("/api/v1/assets/REAL-1", headers=h).json()
        assert "eccentricity" in asset["calibrated_effects"]
        assert asset["calibrated_effects"]["eccentricity"]["pinion_um"] == pytest.approx(
            15.0, rel=0.3)
        assert job["result"]["library_job_id"] is not None
