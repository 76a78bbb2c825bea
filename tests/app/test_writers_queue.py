"""Uploads and background jobs keep the writers' queue short (issue 26).

On sqlite every writing transaction passes one gate (``app.db.writegate``) and, with
``synchronous=FULL``, each commit that wrote is an fsync. The job runner used to open two
writing transactions every scheduling round (heartbeats and the claim) and the ``refine`` job
queued by every upload four more, so an upload's own commit queued behind them; an upload
also read (the recording again, its gearbox) while it held the gate.
"""

from __future__ import annotations

from collections.abc import Iterator

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import event

from app.core.config import Settings
from app.crud import jobs as jobs_crud
from app.db.models import ApiKey, Job
from app.db.session import get_engine, migrate, session_scope
from app.services import worker
from app.services.job_kinds import JOB_KINDS, JobOutcome
from tests.app.fake_analysis import amplitude_for_wear, sine_csv


@pytest.fixture
def writes(settings: Settings) -> Iterator[list[str]]:
    """The statements that start a writing transaction (``BEGIN IMMEDIATE``) on the
    settings' database, in order."""
    migrate(settings.database_url)
    eng = get_engine(settings.database_url)
    seen: list[str] = []

    def spy(_conn, _cur, stmt, *_a) -> None:  # noqa: ANN001 - SQLAlchemy hook
        if stmt.strip().upper().startswith("BEGIN IMMEDIATE"):
            seen.append(stmt)

    event.listen(eng, "before_cursor_execute", spy)
    yield seen
    event.remove(eng, "before_cursor_execute", spy)


def test_an_idle_runner_writes_only_at_its_heartbeat(settings: Settings,
                                                     writes: list[str]) -> None:
    runner = worker.JobRunner(settings)
    assert runner.step() is False  # the first round heartbeats and re-queues stale leases
    first = len(writes)
    assert first == 1
    for _ in range(10):  # rounds within HEARTBEAT_S: nothing queued, nothing to write
        assert runner.step() is False
    assert len(writes) == first


def test_the_runner_claims_a_queued_job(settings: Settings, writes: list[str],
                                        monkeypatch: pytest.MonkeyPatch) -> None:
    with session_scope(settings.database_url) as s:
        job_id = jobs_crud.create_job(session=s, kind="refine", params={"recording_id": 1}).id
    runner = worker.JobRunner(settings)
    submitted: list[str] = []
    monkeypatch.setattr(runner, "_submit", lambda jid: submitted.append(jid) or _Done())
    assert runner.step() is True
    assert submitted == [job_id]
    with session_scope(settings.database_url, write=False) as s:
        assert jobs_crud.get_job(session=s, job_id=job_id).status == "running"


class _Done:
    def done(self) -> bool:
        return False


def test_a_job_outcome_is_stored_with_the_done_status_in_one_commit(
        settings: Settings, writes: list[str], monkeypatch: pytest.MonkeyPatch) -> None:
    def kind(params: dict, progress) -> JobOutcome:  # noqa: ANN001
        row = ApiKey(prefix="outcome00001", key_hash="0" * 64, role="read", name="by a job")
        return JobOutcome(result={"stored": 1}, store=lambda s: s.add(row))

    monkeypatch.setitem(JOB_KINDS, "test_outcome", kind)
    with session_scope(settings.database_url) as s:
        job_id = jobs_crud.create_job(session=s, kind="test_outcome", params={}).id
        assert jobs_crud.claim_job(session=s, job_id=job_id, owner="test")
    writes.clear()
    worker.execute_job(job_id, settings.database_url)
    assert len(writes) == 1  # the row and the done status: one writing transaction
    with session_scope(settings.database_url, write=False) as s:
        job = s.get(Job, job_id)
        assert job.status == "done" and job.result == {"stored": 1}
        assert s.query(ApiKey).filter_by(prefix="outcome00001").one().name == "by a job"


def test_a_job_outcome_whose_store_fails_fails_the_job_and_stores_nothing(
        settings: Settings, writes: list[str], monkeypatch: pytest.MonkeyPatch) -> None:
    def bad_store(s) -> None:  # noqa: ANN001
        s.add(ApiKey(prefix="outcome00002", key_hash="0" * 64, role="read"))
        s.flush()
        raise RuntimeError("disk said no")

    monkeypatch.setitem(JOB_KINDS, "test_outcome",
                        lambda params, progress: JobOutcome(result={}, store=bad_store))
    with session_scope(settings.database_url) as s:
        job_id = jobs_crud.create_job(session=s, kind="test_outcome", params={}).id
        assert jobs_crud.claim_job(session=s, job_id=job_id, owner="test")
    with pytest.raises(RuntimeError, match="disk said no"):
        worker.execute_job(job_id, settings.database_url)
    with session_scope(settings.database_url, write=False) as s:
        assert s.get(Job, job_id).status == "running"  # not done: its lease runs out, re-run
        assert s.query(ApiKey).filter_by(prefix="outcome00002").first() is None


def test_an_upload_only_writes_while_it_holds_the_writers_gate(
        client: TestClient, keys: dict, settings: Settings) -> None:
    eng = get_engine(settings.database_url)
    inside: list[list[str]] = []

    def spy(_conn, _cur, stmt, *_a) -> None:  # noqa: ANN001 - SQLAlchemy hook
        word = stmt.split()[0].upper()
        if stmt.strip().upper().startswith("BEGIN IMMEDIATE"):
            inside.append([])
        elif inside and inside[-1] is not None:
            inside[-1].append(word)

    def end(_conn) -> None:  # noqa: ANN001
        if inside:
            inside.append(None)  # type: ignore[arg-type]

    def upload(asset: str, phase: float) -> int:
        r = client.post("/api/v1/recordings", headers={"X-API-Key": keys["ingest"]},
                        data={"rpm": "4380", "asset": asset},
                        files={"file": ("a.csv", sine_csv(amplitude_for_wear(0.1),
                                                          phase=phase), "text/csv")})
        return r.status_code

    assert upload("Q-1", 0.0) == 201  # registers the asset
    event.listen(eng, "before_cursor_execute", spy)
    event.listen(eng, "commit", end)
    try:
        assert upload("Q-1", 0.5) == 201
    finally:
        event.remove(eng, "before_cursor_execute", spy)
        event.remove(eng, "commit", end)
    writing = [w for w in inside if w]
    assert len(writing) == 1, inside
    assert "SELECT" not in writing[0], writing[0]
    assert writing[0].count("INSERT") == 4  # recording, blob, diagnosis, refine job
