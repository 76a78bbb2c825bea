"""Recordings carry an optional odometer reading; it never runs backwards for an asset."""

from __future__ import annotations

import json
from pathlib import Path

from fastapi.testclient import TestClient

from app.services.batch import sidecar_params
from tests.app.fake_analysis import amplitude_for_wear, sine_csv


def _upload(client: TestClient, key: str, data: bytes, **form: object):
    return client.post("/api/v1/recordings", headers={"X-API-Key": key},
                       files={"file": ("r.csv", data, "text/csv")},
                       data={k: str(v) for k, v in form.items()})


def test_odometer_stored_and_returned(client: TestClient, keys: dict) -> None:
    r = _upload(client, keys["ingest"], sine_csv(amplitude_for_wear(0.1)), asset="GB1",
                rpm=4380, torque_nm=500, recorded_at="2026-01-01T08:00:00Z",
                odometer_km=120500.5)
    assert r.status_code == 201, r.text
    assert r.json()["odometer_km"] == 120500.5
    got = client.get(f"/api/v1/recordings/{r.json()['id']}",
                     headers={"X-API-Key": keys["read"]}).json()
    assert got["odometer_km"] == 120500.5
    r = _upload(client, keys["ingest"], sine_csv(amplitude_for_wear(0.12)), asset="GB1",
                recorded_at="2026-01-02T08:00:00Z")
    assert r.status_code == 201 and r.json()["odometer_km"] is None


def test_km_going_backwards_is_422_naming_both_readings(client: TestClient, keys: dict) -> None:
    ok = _upload(client, keys["ingest"], sine_csv(amplitude_for_wear(0.1)), asset="GB1",
                 recorded_at="2026-03-01T08:00:00Z", odometer_km=50000)
    assert ok.status_code == 201
    # later, but fewer km
    r = _upload(client, keys["ingest"], sine_csv(amplitude_for_wear(0.11)), asset="GB1",
                recorded_at="2026-04-01T08:00:00Z", odometer_km=49000)
    assert r.status_code == 422, r.text
    msg = r.json()["detail"]
    assert "odometer runs backwards" in msg and "49000 km" in msg and "50000 km" in msg
    assert f"recording {ok.json()['id']}" in msg
    # earlier, but more km (the reverse)
    r = _upload(client, keys["ingest"], sine_csv(amplitude_for_wear(0.12)), asset="GB1",
                recorded_at="2026-02-01T08:00:00Z", odometer_km=51000)
    assert r.status_code == 422 and "51000 km" in r.json()["detail"]
    # an offset that is the same instant in UTC is compared in UTC: 09:00+02:00 = 07:00Z,
    # before the first recording, so fewer km is fine
    r = _upload(client, keys["ingest"], sine_csv(amplitude_for_wear(0.13)), asset="GB1",
                recorded_at="2026-03-01T09:00:00+02:00", odometer_km=49990)
    assert r.status_code == 201, r.text
    # another asset has its own odometer
    r = _upload(client, keys["ingest"], sine_csv(amplitude_for_wear(0.14)), asset="GB2",
                recorded_at="2026-04-01T08:00:00Z", odometer_km=10)
    assert r.status_code == 201
    items = client.get("/api/v1/recordings?asset=GB1",
                       headers={"X-API-Key": keys["read"]}).json()["items"]
    assert sorted(x["odometer_km"] for x in items) == [49990, 50000]


def test_negative_odometer_is_422(client: TestClient, keys: dict) -> None:
    r = _upload(client, keys["ingest"], sine_csv(amplitude_for_wear(0.1)), asset="GB1",
                odometer_km=-5)
    assert r.status_code == 422


def test_sidecar_odometer(tmp_path: Path) -> None:
    f = tmp_path / "a.csv"
    f.write_bytes(b"")
    (tmp_path / "a.csv.json").write_text(json.dumps({"asset": "GB1", "odometer_km": 1234.5}))
    p = sidecar_params(f)
    assert p.odometer_km == 1234.5 and "odometer_km" not in p.meta
    (tmp_path / "a.csv.json").write_text(json.dumps({"odometer_km": "far"}))
    try:
        sidecar_params(f)
    except ValueError as exc:
        assert "odometer_km" in str(exc)
    else:
        raise AssertionError("a non-numeric odometer_km was accepted")
