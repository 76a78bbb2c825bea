"""``response`` and ``bifurcation`` jobs of the model explorer: queued through the API, run
with the real simulator at tiny sizes, bounded with 422 on excess."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from app.core.config import Settings
from app.crud import assets as assets_crud
from app.crud import jobs as jobs_crud
from app.db.session import session_scope
from app.services import job_kinds, worker
from app.services.worker import execute_job
from diagnostics.features import compute_features
from simulator.dynamics import simulate as simulate_plain
from simulator.effects import simulate as simulate_with_effects
from simulator.params import reference_gearbox

MOTIONS = {"period-1", "period-2", "period-n", "quasi-periodic", "chaotic"}
TEETH_PINION = 36  # reference gearbox (seed Table 1)


def _run(settings: Settings, job_id: str) -> None:
    with session_scope(settings.database_url) as s:
        job = jobs_crud.claim_next_job(session=s, owner="test")
        assert job is not None and job.id == job_id
    execute_job(job_id, settings.database_url)


def _job(client: TestClient, keys: dict, job_id: str) -> dict:
    return client.get(f"/api/v1/jobs/{job_id}", headers={"X-API-Key": keys["read"]}).json()


def test_response_job_returns_phase_plane_poincare_spectrum_and_motion(
        client: TestClient, keys: dict, settings: Settings) -> None:
    r = client.post("/api/v1/simulations/responses", headers={"X-API-Key": keys["ingest"]},
                    json={"rpm": 4380, "torque_nm": 100, "wear_mm": 0.1, "seconds": 0.03,
                          "max_points": 300})
    assert r.status_code == 202, r.text
    assert (r.json()["kind"], r.json()["status"]) == ("response", "queued")
    _run(settings, r.json()["id"])
    job = _job(client, keys, r.json()["id"])
    assert job["status"] == "done", job["error"]
    res = job["result"]
    mesh = 4380 / 60 * TEETH_PINION
    assert res["mesh_hz"] == pytest.approx(mesh)
    assert res["motion"] in MOTIONS
    ph, pc = res["phase"], res["poincare"]
    assert 0 < len(ph["x"]) == len(ph["v"]) <= 300
    assert ph["n_samples"] == round(0.03 * 25600)
    # one Poincaré sample per mesh period of the 30 ms record
    assert len(pc["x"]) == len(pc["v"]) == pytest.approx(0.03 * mesh, abs=1)
    # the mesh deflection is a compression of microns (seed Fig. 7)
    assert 1e-8 < max(abs(v) for v in ph["x"]) < 1e-3
    spec = res["spectrum"]
    assert len(spec["freq_hz"]) == len(spec["amplitude"]) <= 300
    h1 = next(hh for hh in spec["harmonics"] if hh.get("harmonic", hh.get("order")) == 1)
    assert abs(h1["hz"] - mesh) < 50
    assert res["summary"]["rms"] > 0


def test_bifurcation_job_sweeps_with_progress(client: TestClient, keys: dict,
                                              settings: Settings,
                                              progress_seen: list[float]) -> None:
    seen = progress_seen
    r = client.post("/api/v1/simulations/bifurcations", headers={"X-API-Key": keys["ingest"]},
                    json={"over": "shaft_hz", "start": 40, "stop": 80, "points": 3,
                          "periods": 20, "torque_nm": 100, "wear_mm": 0.0})
    assert r.status_code == 202, r.text
    _run(settings, r.json()["id"])
    job = _job(client, keys, r.json()["id"])
    assert job["status"] == "done", job["error"]
    pts = job["result"]["points"]
    assert [p["value"] for p in pts] == [40.0, 60.0, 80.0]
    assert [p["mesh_hz"] for p in pts] == pytest.approx([v * TEETH_PINION for v in (40, 60, 80)])
    assert all(len(p["poincare_m"]) == 20 and p["motion"] in MOTIONS for p in pts)
    assert len(seen) >= 3 and seen == sorted(seen) and 0 < seen[0] < 1

    r = client.post("/api/v1/simulations/bifurcations", headers={"X-API-Key": keys["ingest"]},
                    json={"over": "wear_mm", "start": 0, "stop": 0.4, "points": 2,
                          "periods": 10, "torque_nm": 100, "rpm": 2580})
    assert r.status_code == 202, r.text
    _run(settings, r.json()["id"])
    job = _job(client, keys, r.json()["id"])
    assert job["status"] == "done", job["error"]
    assert [p["value"] for p in job["result"]["points"]] == [0.0, 0.4]


@pytest.mark.parametrize("path,body,why", [
    ("responses", {"rpm": 4380, "torque_nm": 100, "seconds": 3}, "seconds"),
    ("responses", {"rpm": 4380, "torque_nm": 100, "seconds": 1.5, "fs_hz": 200000},
     "samples"),
    ("responses", {"rpm": 4380, "torque_nm": 100, "max_points": 10 ** 6}, "max_points"),
    ("bifurcations", {"over": "shaft_hz", "start": 40, "stop": 80, "points": 401,
                      "torque_nm": 100}, "points"),
    ("bifurcations", {"over": "shaft_hz", "start": 40, "stop": 80, "points": 400,
                      "periods": 1000, "torque_nm": 100}, "at most"),
    ("bifurcations", {"over": "shaft_hz", "start": 0, "stop": 80, "points": 5,
                      "torque_nm": 100}, "positive"),
    ("bifurcations", {"over": "wear_mm", "start": 0, "stop": 0.4, "points": 5,
                      "torque_nm": 100}, "`rpm` is required"),
    ("bifurcations", {"over": "wear_mm", "start": 0, "stop": 5, "points": 5, "rpm": 2000,
                      "torque_nm": 100}, "[0, 2]"),
    ("bifurcations", {"over": "speed", "start": 1, "stop": 2, "points": 5,
                      "torque_nm": 100}, "over"),
])
def test_sizes_are_bounded_with_422(client: TestClient, keys: dict, settings: Settings,
                                    path: str, body: dict, why: str) -> None:
    r = client.post(f"/api/v1/simulations/{path}", headers={"X-API-Key": keys["ingest"]},
                    json=body)
    assert r.status_code == 422, r.text
    assert why in r.text
    with session_scope(settings.database_url, write=False) as s:
        assert jobs_crud.list_jobs(session=s) == []


@pytest.mark.parametrize("path", ["", "/responses"])
def test_unknown_asset_is_404(client: TestClient, keys: dict, settings: Settings,
                              path: str) -> None:
    r = client.post(f"/api/v1/simulations{path}", headers={"X-API-Key": keys["ingest"]},
                    json={"rpm": 4380, "torque_nm": 100, "asset": "NOPE"})
    assert r.status_code == 404 and "NOPE" in r.json()["detail"]
    with session_scope(settings.database_url, write=False) as s:
        assert jobs_crud.list_jobs(session=s) == []


ECCENTRIC = {"eccentricity": {"pinion_um": 40.0}}


def test_simulation_job_of_a_calibrated_asset_simulates_its_effects(
        client: TestClient, keys: dict, settings: Settings,
        progress_seen: list[float]) -> None:
    """The job simulates the asset's calibrated model (``simulator.effects.simulate``), not
    the plain gearbox, and reports progress as it goes."""
    with session_scope(settings.database_url) as s:
        gb, _ = assets_crud.upsert_gearbox(session=s, asset="ECC-1")
        assets_crud.set_calibrated_model(session=s, gb=gb, effects=ECCENTRIC, calibration_id=None)
    r = client.post("/api/v1/simulations", headers={"X-API-Key": keys["ingest"]},
                    json={"rpm": 4380, "torque_nm": 100, "seconds": 0.7, "asset": "ECC-1"})
    assert r.status_code == 202, r.text
    _run(settings, r.json()["id"])
    job = _job(client, keys, r.json()["id"])
    assert job["status"] == "done", job["error"]
    want = simulate_with_effects(reference_gearbox().replace(effects=ECCENTRIC), rpm=4380,
                                 torque_nm=100, seconds=0.7)
    f = compute_features(want.accel_m_s2, want.fs_hz, pinion_hz=4380 / 60,
                         teeth_pinion=TEETH_PINION, teeth_wheel=90)
    assert job["result"]["rms"] == pytest.approx(f.rms, rel=1e-6)
    plain = compute_features(simulate_plain(reference_gearbox(), rpm=4380, torque_nm=100,
                                            seconds=0.7).accel_m_s2, want.fs_hz,
                             pinion_hz=4380 / 60, teeth_pinion=TEETH_PINION, teeth_wheel=90)
    assert abs(f.rms / plain.rms - 1) > 0.05  # the effect is visible at all
    assert len(progress_seen) >= 3 and progress_seen == sorted(progress_seen)
    assert 0 < progress_seen[0] < 0.5


def test_every_job_kind_is_registered_once() -> None:
    assert set(job_kinds.JOB_KINDS) >= {"simulation", "response", "bifurcation",
                                         "library_build", "calibration"}
    assert worker.JOB_KINDS is job_kinds.JOB_KINDS
    with pytest.raises(ValueError, match="`simulation` is registered twice"):
        job_kinds.job_kind("simulation")(lambda params, progress: {})
