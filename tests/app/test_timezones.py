"""Times are stored in UTC and come back with their offset (``Z``) on sqlite and PostgreSQL:
a ``recorded_at`` given at +02:00 is the same instant afterwards, and trends order by it."""

from __future__ import annotations

import datetime as dt
import json
from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from app.core.config import Settings
from app.crud import apikeys
from app.db.models import BatchRun, RecordingRow
from app.db.session import session_scope
from app.services.batch import run_batch
from tests.app.fake_analysis import amplitude_for_wear, sine_csv


@pytest.fixture
def db_client(db_settings: Settings, fake: None) -> Iterator[tuple[TestClient, str]]:
    from app.main import create_app

    with session_scope(db_settings.database_url) as s:
        _, key = apikeys.create_api_key(session=s, role="admin")
    with TestClient(create_app(background=False)) as c:
        yield c, key


def _upload(c: TestClient, key: str, recorded_at: str, wear: float, phase: float) -> dict:
    r = c.post("/api/v1/recordings", headers={"X-API-Key": key},
               data={"rpm": "4380", "asset": "TZ-1", "recorded_at": recorded_at},
               files={"file": ("r.csv", sine_csv(amplitude_for_wear(wear), phase=phase))})
    assert r.status_code == 201, r.text
    return r.json()


def test_recorded_at_keeps_its_instant_and_comes_back_in_utc(
        db_client: tuple[TestClient, str]) -> None:
    c, key = db_client
    a = _upload(c, key, "2026-01-01T12:00:00+02:00", 0.05, 0.0)  # 10:00 UTC
    b = _upload(c, key, "2026-01-01T11:00:00Z", 0.15, 0.1)  # 11:00 UTC, the newest
    z = _upload(c, key, "2026-01-01T11:30:00+02:00", 0.25, 0.2)  # 09:30 UTC, the oldest
    assert a["recorded_at"] == "2026-01-01T10:00:00Z"
    got = c.get(f"/api/v1/recordings/{a['id']}", headers={"X-API-Key": key}).json()
    assert got["recorded_at"] == "2026-01-01T10:00:00Z"
    assert got["created_at"].endswith("Z")
    listed = c.get("/api/v1/recordings?asset=TZ-1", headers={"X-API-Key": key}).json()["items"]
    assert [r["id"] for r in listed] == [b["id"], a["id"], z["id"]]  # newest first
    trend = c.get("/api/v1/assets/TZ-1/trend", headers={"X-API-Key": key}).json()["points"]
    assert [p["recording_id"] for p in trend] == [z["id"], a["id"], b["id"]]
    assert [p["recorded_at"] for p in trend] == [
        "2026-01-01T09:30:00Z", "2026-01-01T10:00:00Z", "2026-01-01T11:00:00Z"]


def test_stored_times_are_aware_utc_on_read(db_settings: Settings, fake: None,
                                            tmp_path: Path) -> None:
    inbox = tmp_path / "inbox"
    inbox.mkdir()
    (inbox / "r.csv").write_bytes(sine_csv(1.0))
    (inbox / "r.csv.json").write_text(json.dumps({"recorded_at": "2026-03-01T08:00:00-05:00"}))
    assert run_batch(settings=db_settings, directory=inbox)["processed"] == 1
    with session_scope(db_settings.database_url) as s:
        rec = s.query(RecordingRow).one()
        run = s.query(BatchRun).one()
        assert rec.recorded_at == dt.datetime(2026, 3, 1, 13, 0, tzinfo=dt.UTC)
        assert rec.recorded_at.utcoffset() == dt.timedelta(0)
        assert run.started_at.utcoffset() == dt.timedelta(0)


def test_a_recorded_at_beyond_the_calendar_in_utc_is_refused(client: TestClient,
                                                             keys: dict[str, str]) -> None:
    r = client.post("/api/v1/recordings", headers={"X-API-Key": keys["ingest"]},
                    data={"recorded_at": "9999-12-31T23:00:00-23:00"},
                    files={"file": ("r.csv", sine_csv(1.0))})
    assert r.status_code == 422 and "recorded_at" in r.json()["detail"]
