"""The ``refine`` job: an upload answers with the grid estimate, the job stores the local one."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.core.config import Settings
from app.crud import jobs as jobs_crud
from app.db.session import session_scope
from app.services.worker import JOB_KINDS, execute_job


@pytest.fixture
def real_client(settings: Settings) -> Iterator[TestClient]:
    from app.main import create_app

    with TestClient(create_app(background=False)) as c:
        yield c


def _csv(wear_mm: float, noise_seed: int = 5) -> bytes:
    from simulator.dynamics import simulate
    from simulator.params import reference_gearbox

    res = simulate(reference_gearbox(), rpm=4800.0, torque_nm=400.0, wear_mm=wear_mm,
                   seconds=0.7, seed=5)
    x = np.asarray(res.accel_m_s2)
    x = x + np.random.default_rng(noise_seed).normal(0, 0.1 * x.std(), x.size)
    t = np.arange(x.size) / res.fs_hz
    return ("time_s,accel_m_s2\n" + "\n".join(f"{a:.8f},{b:.6g}" for a, b in
                                              zip(t, x, strict=True)) + "\n").encode()


def test_refine_is_a_job_kind():
    assert "refine" in JOB_KINDS


@pytest.mark.slow
def test_upload_queues_a_refine_job_that_stores_the_local_estimate(
        real_client: TestClient, keys: dict, settings: Settings) -> None:
    r = real_client.post("/api/v1/recordings", headers={"X-API-Key": keys["ingest"]},
                         data={"rpm": "4800", "torque_nm": "400"},
                         files={"file": ("w.csv", _csv(0.3), "text/csv")})
    assert r.status_code == 201, r.text
    assert r.json()["diagnosis"].get("estimate") != "local"  # the upload is not refined
    job_id = r.headers["X-Refine-Job"]
    with session_scope(settings.database_url) as s:
        job = jobs_crud.claim_next_job(session=s, owner="test", kinds=["refine"])
        assert job is not None and job.id == job_id
    execute_job(job_id, settings.database_url)
    with session_scope(settings.database_url, write=False) as s:
        job = jobs_crud.get_job(session=s, job_id=job_id)
        assert job.status == "done", job.error
    rec = real_client.get(f"/api/v1/recordings/{r.json()['id']}",
                          headers={"X-API-Key": keys["read"]}).json()
    d = rec["diagnosis"]
    assert d["estimate"] == "local" and d["wear_shape"] == "archard"
    lo, hi = d["wear_interval_mm"]
    assert lo <= 0.3 <= hi
    # the same file again is not a new recording: no second job
    again = real_client.post("/api/v1/recordings", headers={"X-API-Key": keys["ingest"]},
                             data={"rpm": "4800", "torque_nm": "400"},
                             files={"file": ("w.csv", _csv(0.3), "text/csv")})
    assert again.status_code == 200 and "X-Refine-Job" not in again.headers
    # another recording at the same operating point: the upload matches the signatures the
    # job simulated (cached on disk for every process) and needs no job of its own
    other = real_client.post("/api/v1/recordings", headers={"X-API-Key": keys["ingest"]},
                             data={"rpm": "4800", "torque_nm": "400"},
                             files={"file": ("w2.csv", _csv(0.3, noise_seed=6), "text/csv")})
    assert other.status_code == 201, other.text
    d2 = other.json()["diagnosis"]
    assert d2["estimate"] == "local" and d2["local_signatures"]["cached"] is True
    lo, hi = d2["wear_interval_mm"]
    assert lo <= 0.3 <= hi
    assert "X-Refine-Job" not in other.headers
