"""An asset's twin through the service: ``POST /api/v1/assets/{id}/baseline`` as a ``twin``
job, its versions, and the diagnoses and calibrations that use it.

The service's real job, storage, routing and model code runs; the twin fit itself is the
stand-in of ``fake_analysis`` (it writes a real gearbox file whose ``[twin] sensor_gain`` is
the recording's RMS), so which model a later analysis received is visible in its gearbox.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import pytest
from fastapi.testclient import TestClient

from app.core.asset_model import gearbox_from_toml
from app.core.config import Settings
from app.crud import jobs as jobs_crud
from app.db.models import AssetTwin, Job
from app.db.session import session_scope
from app.services import analysis
from app.services.worker import execute_job
from simulator.params import load_gearbox
from tests.app.fake_analysis import sine_csv

ROOT = Path(__file__).resolve().parents[2]
SPUR = (ROOT / "examples" / "gearboxes" / "phm09-spur.toml").read_text()


def _upload(client: TestClient, key: str, amplitude: float, asset: str, phase: float = 0.0
            ) -> dict:
    r = client.post("/api/v1/recordings", headers={"X-API-Key": key},
                    files={"file": ("r.csv", sine_csv(amplitude, seconds=0.2, phase=phase),
                                    "text/csv")},
                    data={"asset": asset, "rpm": "4380"})
    assert r.status_code == 201, r.text
    return r.json()


def _baseline(client: TestClient, key: str, asset: str, **body: Any):
    return client.post(f"/api/v1/assets/{asset}/baseline", headers={"X-API-Key": key},
                       json=body)


def _run_twin(settings: Settings) -> str:
    with session_scope(settings.database_url) as s:
        job = jobs_crud.claim_next_job(session=s, owner="test", kinds=["twin"])
        assert job is not None, "no queued twin job"
        job_id = job.id
    execute_job(job_id, settings.database_url)
    return job_id


@pytest.fixture
def seen(monkeypatch: pytest.MonkeyPatch, client: TestClient) -> dict[str, list]:
    """The gearbox each diagnosis, calibration and twin fit of the adapter received."""
    out: dict[str, list] = {"diagnose": [], "calibrate": [], "baseline_twin": []}
    for name in out:
        real = getattr(analysis, name)

        def wrapper(*a: Any, _real=real, _name=name, **kw: Any) -> Any:  # noqa: ANN001
            out[_name].append(kw.get("gearbox"))
            return _real(*a, **kw)

        monkeypatch.setattr(analysis, name, wrapper)
    return out


def test_twin_versions_are_used_by_later_diagnoses_and_calibrations(
        client: TestClient, keys: dict, settings: Settings, seen: dict,
        progress_seen: list[float]) -> None:
    h = {"X-API-Key": keys["read"]}
    first = _upload(client, keys["ingest"], 2.0, "GB-T")  # RMS 1.414
    assert "twin" not in first["diagnosis"] and "model_current" not in first["diagnosis"]
    hash0 = client.get("/api/v1/assets/GB-T", headers=h).json()["model_hash"]
    assert client.get("/api/v1/assets/GB-T", headers=h).json()["twin_version"] is None

    r = _baseline(client, keys["ingest"], "GB-T", recording_id=first["id"])
    assert r.status_code == 202, r.text
    job = r.json()
    assert (job["kind"], job["status"], job["progress"]) == ("twin", "queued", 0.0)
    assert r.headers["location"] == f"/api/v1/jobs/{job['id']}"
    # one twin of an asset at a time: 409 while it is queued
    again = _baseline(client, keys["ingest"], "GB-T", recording_id=first["id"])
    assert again.status_code == 409 and job["id"] in again.json()["detail"]

    _run_twin(settings)
    done = client.get(f"/api/v1/jobs/{job['id']}", headers=h).json()
    assert (done["status"], done["progress"]) == ("done", 1.0), done
    res = done["result"]
    assert (res["asset"], res["version"], res["recording_id"]) == ("GB-T", 1, first["id"])
    assert (res["error_before"], res["error_after"]) == (20.0, 8.0)
    assert any(0.2 < p < 0.9 for p in progress_seen)  # the fit's own progress came through
    assert seen["baseline_twin"][-1].name == "reference"  # no file given: the asset's model
    with session_scope(settings.database_url, write=False) as s:  # its library is queued
        builds = s.query(Job).filter(Job.kind == "library_build").all()
        assert [b.id for b in builds] == [res["library_job_id"]]

    asset = client.get("/api/v1/assets/GB-T", headers=h).json()
    assert asset["twin_version"] == 1 and asset["model_hash"] == res["model_hash"] != hash0
    twins = client.get("/api/v1/assets/GB-T/twins", headers=h).json()["items"]
    assert [(t["version"], t["current"], t["gearbox"]) for t in twins] == [(1, True, None)]
    one = client.get("/api/v1/assets/GB-T/twins/1", headers=h).json()
    assert "[twin]" in one["gearbox"]
    gain1 = gearbox_from_toml(one["gearbox"]).twin.sensor_gain
    assert gain1 == pytest.approx(2 / 2 ** 0.5, rel=1e-3)  # the stand-in's RMS of that file

    # a later diagnosis uses twin 1 and says so; the earlier one keeps its model and says so
    later = _upload(client, keys["ingest"], 2.0, "GB-T", phase=0.5)
    assert later["diagnosis"]["twin"]["version"] == 1
    assert later["diagnosis"]["model_current"] is True
    assert seen["diagnose"][-1].twin.sensor_gain == pytest.approx(gain1)
    old = client.get(f"/api/v1/recordings/{first['id']}", headers=h).json()["diagnosis"]
    assert old["model_current"] is False and "twin" not in old
    assert "before any twin" in old["model_note"] and "twin version 1" in old["model_note"]

    # a calibration of the asset runs against the twin and names its version
    r = client.post("/api/v1/calibrations", headers={"X-API-Key": keys["ingest"]},
                    files={"file": ("c.csv", sine_csv(1.0, seconds=0.06), "text/csv")},
                    data={"asset": "GB-T", "rpm": "4380"})
    assert r.status_code == 200, r.text
    assert seen["calibrate"][-1].twin.sensor_gain == pytest.approx(gain1)
    cid = int(r.headers["location"].rsplit("/", 1)[1])
    cal = client.get(f"/api/v1/calibrations/{cid}", headers=h).json()
    assert cal["result"]["twin"]["version"] == 1
    # ... with the twin's healthy recording as its baseline (the change from it is judged)
    assert cal["result"]["baseline"] is True
    assert cal["result"]["baseline_recording_id"] == first["id"]

    # version 2 from another gearbox file (two stages), on another healthy recording
    other = _upload(client, keys["ingest"], 4.0, "GB-T", phase=1.0)  # RMS 2.828
    r = _baseline(client, keys["ingest"], "GB-T", recording_id=other["id"], gearbox=SPUR,
                  torque_nm=6.0)
    assert r.status_code == 202, r.text
    _run_twin(settings)
    res2 = client.get(f"/api/v1/jobs/{r.json()['id']}", headers=h).json()["result"]
    assert res2["version"] == 2 and res2["parameters"]["torque_nm"] == 6.0
    assert len(seen["baseline_twin"][-1].train().stages) == 2
    twins = client.get("/api/v1/assets/GB-T/twins", headers=h).json()["items"]
    assert [(t["version"], t["current"]) for t in twins] == [(2, True), (1, False)]
    newest = _upload(client, keys["ingest"], 2.0, "GB-T", phase=1.5)
    assert newest["diagnosis"]["twin"]["version"] == 2
    used = seen["diagnose"][-1]
    assert len(used.train().stages) == 2
    assert used.twin.sensor_gain == pytest.approx(4 / 2 ** 0.5, rel=1e-3)
    was = client.get(f"/api/v1/recordings/{later['id']}", headers=h).json()["diagnosis"]
    assert was["twin"]["version"] == 1 and was["model_current"] is False
    assert "diagnosed with twin version 1" in was["model_note"]
    assert "now twin version 2" in was["model_note"]
    assert client.get("/api/v1/assets/GB-T", headers=h).json()["twin_version"] == 2

    # version 3 without a file: refitted from the file of the current twin (two stages)
    r = _baseline(client, keys["ingest"], "GB-T", recording_id=newest["id"])
    assert r.status_code == 202, r.text
    _run_twin(settings)
    assert seen["baseline_twin"][-1].name == load_gearbox(
        ROOT / "examples" / "gearboxes" / "phm09-spur.toml").name
    assert client.get("/api/v1/assets/GB-T", headers=h).json()["twin_version"] == 3


def test_twin_request_errors(client: TestClient, keys: dict, settings: Settings,
                             monkeypatch: pytest.MonkeyPatch) -> None:
    h = {"X-API-Key": keys["read"]}
    mine = _upload(client, keys["ingest"], 2.0, "GB-A")
    theirs = _upload(client, keys["ingest"], 2.0, "GB-B")
    # role-gated like calibrations: a read key may not make a twin
    assert _baseline(client, keys["read"], "GB-A", recording_id=mine["id"]).status_code == 403
    r = _baseline(client, keys["ingest"], "NOPE", recording_id=mine["id"])
    assert r.status_code == 404 and "no asset `NOPE`" in r.json()["detail"]
    r = _baseline(client, keys["ingest"], "GB-A", recording_id=99999)
    assert r.status_code == 404 and "no recording with id 99999" in r.json()["detail"]
    r = _baseline(client, keys["ingest"], "GB-A", recording_id=theirs["id"])
    assert r.status_code == 422 and "not a recording of asset `GB-A`" in r.json()["detail"]
    r = _baseline(client, keys["ingest"], "GB-A", recording_id=mine["id"],
                  gearbox="[gear_pair]\nteeth_pinion = 'many'\n")
    assert r.status_code == 422 and r.json()["detail"].startswith("bad gearbox file")
    r = _baseline(client, keys["ingest"], "GB-A", recording_id=mine["id"], gearbox="[[[")
    assert r.status_code == 422 and "not valid TOML" in r.json()["detail"]
    r = _baseline(client, keys["ingest"], "GB-A", recording_id=mine["id"],
                  tach_channel="tach_V")
    assert r.status_code == 422 and "pulses per revolution" in r.json()["detail"]
    r = _baseline(client, keys["ingest"], "GB-A", recording_id=mine["id"], rpm=-5)
    assert r.status_code == 422
    assert client.get("/api/v1/assets/GB-A/twins/1", headers=h).status_code == 404
    assert client.get("/api/v1/assets/NOPE/twins", headers=h).status_code == 404
    with session_scope(settings.database_url, write=False) as s:
        assert s.query(Job).filter(Job.kind == "twin").count() == 0

    # a fit that fails: the job says why, no version is stored, the model is unchanged
    r = _baseline(client, keys["ingest"], "GB-A", recording_id=mine["id"])
    assert r.status_code == 202
    monkeypatch.setenv("GEARWATCH_FAKE_TWIN_FAIL", "1")
    _run_twin(settings)
    job = client.get(f"/api/v1/jobs/{r.json()['id']}", headers=h).json()
    assert job["status"] == "failed" and "told to fail" in job["error"]
    with session_scope(settings.database_url, write=False) as s:
        assert s.query(AssetTwin).count() == 0
    assert client.get("/api/v1/assets/GB-A", headers=h).json()["twin_version"] is None
    # the failed job no longer blocks the next request
    monkeypatch.delenv("GEARWATCH_FAKE_TWIN_FAIL")
    assert _baseline(client, keys["ingest"], "GB-A",
                     recording_id=mine["id"]).status_code == 202
