"""REST API through TestClient (sqlite; the analysis stand-in of ``fake_analysis``)."""

from __future__ import annotations

import hashlib

from fastapi.testclient import TestClient

from tests.app.fake_analysis import amplitude_for_wear, sine_csv

DIAG_KEYS = {"wear_mm", "wear_interval_mm", "condition", "motion", "mesh_hz", "features",
             "model_version"}


def _upload(client: TestClient, key: str, data: bytes, name: str = "r.csv", **form: object):
    return client.post("/api/v1/recordings", headers={"X-API-Key": key},
                       files={"file": (name, data, "text/csv")},
                       data={k: str(v) for k, v in form.items()})


def test_healthz(client: TestClient) -> None:
    r = client.get("/healthz")
    assert r.status_code == 200 and r.json() == {"status": "ok"}
    assert r.headers["x-content-type-options"] == "nosniff"


def test_upload_then_same_file_returns_existing(client: TestClient, keys: dict) -> None:
    data = sine_csv(amplitude_for_wear(0.25))
    r1 = _upload(client, keys["ingest"], data, rpm=4380, torque_nm=100, asset="T1-C1-GB1")
    assert r1.status_code == 201, r1.text
    body = r1.json()
    assert DIAG_KEYS <= set(body["diagnosis"])
    assert body["diagnosis"]["condition"] == "worn"
    assert abs(body["diagnosis"]["wear_mm"] - 0.25) < 1e-3
    assert body["content_hash"] == hashlib.sha256(data).hexdigest()
    r2 = _upload(client, keys["ingest"], data, name="again.csv", asset="T1-C1-GB1")
    assert r2.status_code == 200 and r2.json()["id"] == body["id"]
    # the same file with another operating point is not silently given the first one's
    r3 = _upload(client, keys["ingest"], data, rpm=5000, torque_nm=100, asset="T1-C1-GB1")
    assert r3.status_code == 409
    assert r3.json()["detail"].startswith(f"this file is already stored as recording {body['id']}")
    assert "rpm 4380.0 (sent 5000.0)" in r3.json()["detail"]
    listed = client.get("/api/v1/recordings", headers={"X-API-Key": keys["read"]}).json()
    assert [x["id"] for x in listed["items"]] == [body["id"]]
    got = client.get(f"/api/v1/recordings/{body['id']}", headers={"X-API-Key": keys["read"]})
    assert got.status_code == 200 and got.json()["diagnosis"] == body["diagnosis"]


def test_bad_file_is_422_with_reason_and_nothing_stored(client: TestClient, keys: dict) -> None:
    r = _upload(client, keys["ingest"], b"time_s,a\n1,2\n", asset="X1")
    assert r.status_code == 422
    assert r.json()["detail"] == "`r.csv` has 1 samples; at least 100 are needed"
    r = _upload(client, keys["ingest"], b"\xff\xfe\x00binary", asset="X1")
    assert r.status_code == 422 and "not UTF-8" in r.json()["detail"]
    assert client.get("/api/v1/recordings", headers={"X-API-Key": keys["read"]}
                      ).json()["items"] == []
    assert client.get("/api/v1/assets", headers={"X-API-Key": keys["read"]}).json()["items"] == []


def test_bad_form_fields_are_422(client: TestClient, keys: dict) -> None:
    data = sine_csv(1.0)
    for form in ({"rpm": -5}, {"units": "furlongs"}, {"asset": "../../etc/passwd"},
                 {"fs_hz": "nan"}):
        r = _upload(client, keys["ingest"], data, **form)
        assert r.status_code == 422, (form, r.text)


def test_upload_over_the_limit_is_413(client: TestClient, keys: dict) -> None:
    big = b"0.0,1.0\n" * (1024 * 1024 // 8 + 20_000)  # > 1 MB limit of the test settings
    r = _upload(client, keys["ingest"], big)
    assert r.status_code == 413 and "GEARWATCH_MAX_UPLOAD_MB" in r.json()["detail"]


def test_spectrum_of_a_stored_recording(client: TestClient, keys: dict) -> None:
    rid = _upload(client, keys["ingest"], sine_csv(3.0)).json()["id"]
    r = client.get(f"/api/v1/recordings/{rid}/spectrum", headers={"X-API-Key": keys["read"]})
    assert r.status_code == 200
    s = r.json()
    peak = s["freq_hz"][max(range(len(s["amplitude"])), key=s["amplitude"].__getitem__)]
    assert abs(peak - 2628.0) < 25.0  # the stored samples are those uploaded
    assert client.get("/api/v1/recordings/999/spectrum",
                      headers={"X-API-Key": keys["read"]}).status_code == 404


def test_assets_tree_and_geometry(client: TestClient, keys: dict) -> None:
    h = {"X-API-Key": keys["admin"]}
    r = client.post("/api/v1/assets", headers=h, json={
        "asset": "401-3-1", "train": "401", "car": "3",
        "geometry": {"gear_pair.teeth_pinion": 23, "gear_pair.teeth_wheel": 71}})
    assert r.status_code == 201, r.text
    assert (r.json()["train"], r.json()["car"]) == ("401", "3")
    r = client.post("/api/v1/assets", headers=h, json={"asset": "401-3-1", "train": "401",
                                                       "car": "4"})
    assert r.status_code == 200 and r.json()["car"] == "4"
    bad = client.post("/api/v1/assets", headers=h,
                      json={"asset": "X", "geometry": {"gear_pair.teeth_pinion": 2}})
    assert bad.status_code == 422 and "teeth_pinion" in bad.json()["detail"]
    bad = client.post("/api/v1/assets", headers=h, json={"asset": "X", "geometry": {"nope.x": 1}})
    assert bad.status_code == 422 and "nope" in bad.json()["detail"]
    _upload(client, keys["ingest"], sine_csv(amplitude_for_wear(0.05)), asset="401-3-1")
    items = client.get("/api/v1/assets", headers={"X-API-Key": keys["read"]}).json()["items"]
    assert [(a["asset"], a["n_recordings"], a["last_condition"]) for a in items] == [
        ("401-3-1", 1, "healthy")]


def test_trend_with_hysteresis(client: TestClient, keys: dict) -> None:
    wears = [0.05, 0.21, 0.18, 0.16, 0.31, 0.28, 0.26]
    for i, w in enumerate(wears):
        r = _upload(client, keys["ingest"], sine_csv(amplitude_for_wear(w)), asset="GB9",
                    recorded_at=f"2026-01-{i + 1:02d}T08:00:00Z")
        assert r.status_code == 201
    t = client.get("/api/v1/assets/GB9/trend", headers={"X-API-Key": keys["read"]}).json()
    assert [round(p["wear_mm"], 3) for p in t["points"]] == wears
    assert [p["alarm"] for p in t["points"]] == [
        "normal", "warning", "warning", "normal", "alarm", "alarm", "warning"]
    assert t["alarm"] == "warning"
    assert "rms" in t["points"][0]["features"]
    # a window of the newest points keeps the alarms worked out over the whole history
    w = client.get("/api/v1/assets/GB9/trend", params={"limit": 3},
                   headers={"X-API-Key": keys["read"]}).json()
    assert w["n_recordings"] == 7 and w["alarm"] == "warning"
    assert [p["alarm"] for p in w["points"]] == ["alarm", "alarm", "warning"]
    assert [round(p["wear_mm"], 3) for p in w["points"]] == wears[-3:]
    assert client.get("/api/v1/assets/NOPE/trend",
                      headers={"X-API-Key": keys["read"]}).status_code == 404


def test_calibration_is_accepted_as_a_job(client: TestClient, keys: dict) -> None:
    """With ``Prefer: respond-async``: 202 at once with a queued ``calibration`` job (the loop
    runs in a worker: see test_calibration_jobs.py); the record is readable before it has run."""
    r = client.post("/api/v1/calibrations",
                    headers={"X-API-Key": keys["ingest"], "Prefer": "respond-async"},
                    files={"file": ("c.csv", sine_csv(1.0, seconds=0.06), "text/csv")},
                    data={"asset": "GB-C", "rpm": "4380"})
    assert r.status_code == 202, r.text
    job = r.json()
    assert (job["kind"], job["status"], job["progress"]) == ("calibration", "queued", 0.0)
    rec = client.get(r.headers["location"], headers={"X-API-Key": keys["read"]})
    assert rec.status_code == 200 and rec.json()["job_id"] == job["id"]
    assert rec.json()["status"] == "queued" and rec.json()["result"] is None


def test_simulation_is_queued_as_a_job(client: TestClient, keys: dict) -> None:
    r = client.post("/api/v1/simulations", headers={"X-API-Key": keys["ingest"]},
                    json={"rpm": 4380, "torque_nm": 100, "wear_mm": 0.1, "seconds": 0.2})
    assert r.status_code == 202
    job = r.json()
    assert (job["status"], job["progress"], job["kind"]) == ("queued", 0.0, "simulation")
    g = client.get(f"/api/v1/jobs/{job['id']}", headers={"X-API-Key": keys["read"]})
    assert g.status_code == 200 and g.json()["params"]["rpm"] == 4380
    assert client.post("/api/v1/simulations", headers={"X-API-Key": keys["ingest"]},
                       json={"rpm": -1, "torque_nm": 100}).status_code == 422


def test_library_lists_the_table(client: TestClient, keys: dict, settings) -> None:
    from app.crud.library import replace_signatures
    from app.db.session import session_scope

    with session_scope(settings.database_url) as s:
        replace_signatures(session=s, model_hash="m1", signatures=[
            {"wear_mm": 0.1, "rpm": 4380, "torque_nm": 100, "features": {"rms": 1.0}}])
    r = client.get("/api/v1/library", headers={"X-API-Key": keys["read"]}).json()
    assert r["count"] == 1 and r["model_hashes"] == ["m1"]
    assert r["items"][0]["features"] == {"rms": 1.0}


def test_admin_creates_and_revokes_keys(client: TestClient, keys: dict) -> None:
    r = client.post("/api/v1/apikeys", headers={"X-API-Key": keys["admin"]},
                    json={"role": "read", "name": "depot"})
    assert r.status_code == 201
    new = r.json()
    assert client.get("/api/v1/assets", headers={"X-API-Key": new["key"]}).status_code == 200
    d = client.delete(f"/api/v1/apikeys/{new['prefix']}", headers={"X-API-Key": keys["admin"]})
    assert d.status_code == 200 and d.json()["key"] is None
    assert client.get("/api/v1/assets", headers={"X-API-Key": new["key"]}).status_code == 401


def test_healthy_baseline_makes_later_diagnoses_relative(client: TestClient, keys: dict,
                                                         settings) -> None:
    """A recording marked healthy: the asset's later diagnoses match relative to it (here the
    stand-in's wear is RMS/100 above the baseline's); clearing it restores absolute matching."""
    h_in, h_ad = {"X-API-Key": keys["ingest"]}, {"X-API-Key": keys["admin"]}
    healthy = _upload(client, keys["ingest"], sine_csv(10.0), asset="GB-B", rpm=4380)
    assert healthy.status_code == 201
    hid = healthy.json()["id"]
    other = _upload(client, keys["ingest"], sine_csv(5.0), asset="GB-O", rpm=4380).json()["id"]
    r = client.put("/api/v1/assets/GB-B/baseline", headers=h_ad, json={"recording_id": other})
    assert r.status_code == 422 and "not a recording of asset `GB-B`" in r.json()["detail"]
    assert client.put("/api/v1/assets/GB-B/baseline", headers=h_in,
                      json={"recording_id": hid}).status_code == 403
    assert client.put("/api/v1/assets/NOPE/baseline", headers=h_ad,
                      json={"recording_id": hid}).status_code == 404
    r = client.put("/api/v1/assets/GB-B/baseline", headers=h_ad, json={"recording_id": hid})
    assert r.status_code == 200 and r.json()["baseline_recording_id"] == hid
    worn = _upload(client, keys["ingest"], sine_csv(30.0), asset="GB-B", rpm=4380).json()
    rms_h = healthy.json()["diagnosis"]["features"]["rms"]
    rms_w = worn["diagnosis"]["features"]["rms"]
    assert worn["diagnosis"]["baseline"] == {"recording_id": hid, "used": True}
    assert abs(worn["diagnosis"]["wear_mm"] - (rms_w - rms_h) / 100) < 1e-6
    # other assets are not affected
    plain = _upload(client, keys["ingest"], sine_csv(30.0), asset="GB-O", rpm=4380).json()
    assert "baseline" not in plain["diagnosis"]
    r = client.delete("/api/v1/assets/GB-B/baseline", headers=h_ad)
    assert r.status_code == 200 and r.json()["baseline_recording_id"] is None
    again = _upload(client, keys["ingest"], sine_csv(31.0), asset="GB-B", rpm=4380).json()
    assert "baseline" not in again["diagnosis"]
    assert abs(again["diagnosis"]["wear_mm"] - again["diagnosis"]["features"]["rms"] / 100) < 1e-6
