"""Storage suite, run on sqlite and on PostgreSQL (the ``db_url``/``db_settings`` fixtures)."""

from __future__ import annotations

import datetime as dt
import hashlib
from pathlib import Path

import pytest
from sqlalchemy import func, select, text

from app.core.config import Settings
from app.crud import apikeys, jobs
from app.crud import recordings as rec_crud
from app.crud.library import list_signatures, replace_signatures
from app.db.models import ApiKey, Diagnosis, Job, RecordingBlob, RecordingRow
from app.db.session import get_engine, session_scope
from app.services.ingest import IngestParams, ingest_recording
from simulator.errors import InputError
from tests.app.fake_analysis import amplitude_for_wear, sine_csv

# a CSV the reader refuses (a non-numeric row after 200 good ones)
BAD_CSV = b"time_s,accel\n" + b"".join(b"%d,1.0\n" % i for i in range(200)) + b"x,y\n"


def _files(root: Path) -> list[Path]:
    """The files under ``root`` (directories left out), sorted."""
    return sorted(p for p in root.rglob("*") if p.is_file())


def _count(url: str, model: type) -> int:
    with session_scope(url) as s:
        return int(s.scalar(select(func.count()).select_from(model)))


def test_sqlite_runs_in_wal_mode(sqlite_url: str) -> None:
    with get_engine(sqlite_url).connect() as c:
        assert c.execute(text("PRAGMA journal_mode")).scalar() == "wal"


@pytest.mark.parametrize(("in_files", "compression"), [(False, "none"), (False, "zlib"),
                                                      (True, "none"), (True, "zlib")])
def test_ingest_is_idempotent_and_lossless(db_url: str, fake: None, tmp_path: Path,
                                           in_files: bool, compression: str) -> None:
    data = sine_csv(amplitude_for_wear(0.12))
    params = IngestParams(rpm=4380, torque_nm=100, asset="T1-C1-GB1")
    root = tmp_path / "blobs"
    kw = {"compression": compression, "blob_dir": root if in_files else None}
    with session_scope(db_url) as s:
        first = ingest_recording(session=s, data=data, filename="a.csv", params=params, **kw)
        rid = first.recording.id
    with session_scope(db_url) as s:
        again = ingest_recording(session=s, data=data, filename="renamed.csv", params=params,
                                 **kw)
        assert (again.created, again.recording.id) == (False, rid)
        # the stored file comes back byte for byte, and its hash is the sha256 of the file
        assert rec_crud.recording_bytes(session=s, recording_id=rid, blob_root=root) == data
        assert again.recording.content_hash == hashlib.sha256(data).hexdigest()
        blob = s.get(RecordingBlob, rid)
        assert (blob.data is None, blob.compression) == (in_files, compression)
    # the same file for another asset is another recording (and, in files, the same file)
    with session_scope(db_url) as s:
        other = ingest_recording(session=s, data=data, filename="a.csv",
                                 params=IngestParams(asset="T1-C1-GB2"), **kw)
        assert other.created and other.recording.id != rid
    assert _count(db_url, RecordingRow) == 2
    assert _count(db_url, Diagnosis) == 2
    stored = _files(root) if in_files else []
    assert len(stored) == in_files  # one file for both recordings; no temporary left
    if in_files:
        assert stored[0].name.startswith(hashlib.sha256(data).hexdigest())
        if compression == "none":
            assert stored[0].read_bytes() == data


def test_uploads_kept_in_the_database_stay_readable_once_new_ones_go_to_files(
        db_url: str, fake: None, tmp_path: Path) -> None:
    """An installation upgraded past migration 0006 has old uploads in recording_blobs.data
    and new ones in files: both read back byte for byte."""
    root = tmp_path / "blobs"
    old, new = sine_csv(1.0), sine_csv(2.0)
    with session_scope(db_url) as s:
        a = ingest_recording(session=s, data=old, filename="old.csv", params=IngestParams(),
                             compression="zlib").recording.id
    with session_scope(db_url) as s:
        b = ingest_recording(session=s, data=new, filename="new.csv", params=IngestParams(),
                             blob_dir=root).recording.id
    with session_scope(db_url) as s:
        assert rec_crud.recording_bytes(session=s, recording_id=a, blob_root=root) == old
        assert rec_crud.recording_bytes(session=s, recording_id=b, blob_root=root) == new
        assert s.get(RecordingBlob, a).file_name is None
        assert s.get(RecordingBlob, b).data is None


def test_a_second_ingest_before_the_first_is_committed_is_refused_not_lost(
        db_url: str, fake: None) -> None:
    """The analysis runs outside any transaction, so an ingest ends the session's read
    transaction first; with the previous ingest's rows flushed but not committed, that
    would have rolled them back silently (found 2026-12-16). It is an error instead."""
    with session_scope(db_url) as s:
        ingest_recording(session=s, data=sine_csv(1.0), filename="a.csv", params=IngestParams())
        with pytest.raises(RuntimeError, match="uncommitted changes"):
            ingest_recording(session=s, data=sine_csv(2.0), filename="b.csv",
                             params=IngestParams())
        s.commit()
    assert _count(db_url, RecordingRow) == 1


def test_a_damaged_or_missing_blob_file_is_an_error_not_wrong_data(tmp_path: Path) -> None:
    from app.crud import blobfiles

    data = b"time_s,a\n0,1\n"
    digest = hashlib.sha256(data).hexdigest()
    name = blobfiles.put(tmp_path, digest, data)
    assert blobfiles.get(tmp_path, name) == data
    assert blobfiles.put(tmp_path, digest, data) == name  # the same content: the same file
    (tmp_path / name).write_bytes(data.replace(b"1", b"2"))
    with pytest.raises(blobfiles.BlobFileError, match="is damaged"):
        blobfiles.get(tmp_path, name)
    (tmp_path / name).unlink()
    with pytest.raises(blobfiles.BlobFileError, match="is missing"):
        blobfiles.get(tmp_path, name)


def test_failed_ingest_stores_nothing(db_url: str, fake: None, tmp_path: Path) -> None:
    with pytest.raises(InputError, match="non-numeric"):
        with session_scope(db_url) as s:
            ingest_recording(session=s, data=BAD_CSV, filename="bad.csv",
                             params=IngestParams(asset="NEW-ASSET"), blob_dir=tmp_path / "b")
    # staged during the analysis, removed when it refused the file: no file, no temporary
    assert _files(tmp_path / "b") == []
    assert _count(db_url, RecordingRow) == 0
    assert _count(db_url, RecordingBlob) == 0
    with session_scope(db_url) as s:  # not even the asset it would have auto-registered
        assert s.execute(text("SELECT count(*) FROM gearboxes")).scalar() == 0


def test_the_bytes_are_written_during_the_analysis_and_named_after_it(
        db_url: str, fake: None, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """The upload's bytes are written and fsynced under a temporary name while the analysis
    runs (not after it), and take their own name only once it has accepted them."""
    import time

    from app.services import ingest

    data, root = sine_csv(amplitude_for_wear(0.12)), tmp_path / "blobs"
    digest = hashlib.sha256(data).hexdigest()
    seen: dict[str, list[str]] = {}
    real = ingest.analyse

    def analyse_when_staged(*args, **kwargs):  # the analysis waits for the temporary file
        for _ in range(500):
            seen["during"] = [p.name for p in _files(root)]
            if seen["during"]:
                break
            time.sleep(0.01)
        return real(*args, **kwargs)

    monkeypatch.setattr(ingest, "analyse", analyse_when_staged)
    with session_scope(db_url) as s:
        rid = ingest_recording(session=s, data=data, filename="a.csv",
                               params=IngestParams(asset="T1"), blob_dir=root).recording.id
    assert len(seen["during"]) == 1 and seen["during"][0].endswith(".tmp"), seen
    assert [p.name for p in _files(root)] == [digest]
    with session_scope(db_url) as s:
        assert rec_crud.recording_bytes(session=s, recording_id=rid, blob_root=root) == data


def test_a_bad_file_is_refused_as_bad_even_when_its_bytes_cannot_be_written(
        db_url: str, fake: None, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Staging fails (disk full) while the analysis refuses the file: the client hears why the
    file is bad (InputError, 422), not that the disk is full; a good file hears of the disk."""
    import errno

    from app.crud import blobfiles

    def full(*args, **kwargs):
        raise OSError(errno.ENOSPC, "No space left on device")

    monkeypatch.setattr(blobfiles.os, "write", full)
    with pytest.raises(InputError, match="non-numeric"):
        with session_scope(db_url) as s:
            ingest_recording(session=s, data=BAD_CSV, filename="bad.csv", params=IngestParams(),
                             blob_dir=tmp_path / "b")
    with pytest.raises(blobfiles.BlobStoreUnavailable, match="No space left"):
        with session_scope(db_url) as s:
            ingest_recording(session=s, data=sine_csv(1.0), filename="a.csv",
                             params=IngestParams(), blob_dir=tmp_path / "b")
    assert _files(tmp_path / "b") == []
    assert _count(db_url, RecordingRow) == 0


def test_service_start_removes_only_stale_upload_temporaries(settings: Settings) -> None:
    """A process killed during an upload's analysis leaves its staged temporary; the next
    start removes it however young, but not one whose writer still holds its lock (another
    worker's upload in progress) nor a stored file."""
    import fcntl
    import os

    from fastapi.testclient import TestClient

    from app.crud import blobfiles
    from app.main import create_app

    root = settings.blob_root
    stale = [root / ".ab12.1.2.tmp", root / "ab" / ".ab12.1.3.tmp"]  # (the older place)
    live = root / ".cd34.1.2.tmp"
    kept = blobfiles.put(root, "ef" + "0" * 62, b"bytes")
    for p in (*stale, live):
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_bytes(b"partial")
    fd = os.open(live, os.O_RDONLY)
    fcntl.flock(fd, fcntl.LOCK_EX)  # as stage() holds it while the upload is analysed
    try:
        with TestClient(create_app(background=False)):  # an app process starts
            pass
        assert not any(p.exists() for p in stale) and live.exists() and (root / kept).exists()
    finally:
        os.close(fd)


def test_api_keys_are_stored_hashed_and_verified(db_url: str) -> None:
    with session_scope(db_url) as s:
        row, clear = apikeys.create_api_key(session=s, role="ingest")
    with session_scope(db_url) as s:
        stored = s.scalar(select(ApiKey))
        assert clear not in (stored.key_hash, stored.prefix)
        assert stored.key_hash == hashlib.sha256(clear.encode()).hexdigest()
        assert apikeys.verify_api_key(session=s, presented=clear).role == "ingest"
        wrong = clear[:-1] + ("Y" if clear.endswith("X") else "X")  # one character off
        assert apikeys.verify_api_key(session=s, presented=wrong) is None
        assert apikeys.verify_api_key(session=s, presented="nonsense") is None
        assert apikeys.revoke_api_key(session=s, prefix=row.prefix)
    with session_scope(db_url) as s:
        assert apikeys.verify_api_key(session=s, presented=clear) is None


def test_job_claim_is_exclusive_and_stale_jobs_are_requeued(db_url: str) -> None:
    with session_scope(db_url) as s:
        job_id = jobs.create_job(session=s, kind="simulation", params={"rpm": 1}).id
    with session_scope(db_url) as s:
        got = jobs.claim_next_job(session=s, owner="w1")
        assert got is not None and got.id == job_id and got.attempts == 1
    with session_scope(db_url) as s:
        assert jobs.claim_next_job(session=s, owner="w2") is None  # already taken
        jobs.set_progress(session=s, job_id=job_id, progress=0.4)
    with session_scope(db_url) as s:
        assert s.get(Job, job_id).progress == pytest.approx(0.4)
        # the worker dies: its heartbeat goes stale, the job goes back to the queue
        s.get(Job, job_id).heartbeat_at = dt.datetime.now(dt.UTC) - dt.timedelta(minutes=5)
    with session_scope(db_url) as s:
        assert jobs.recover_stale_jobs(session=s) == 1
        assert s.get(Job, job_id).status == "queued"
    for attempt in (2, 3):
        with session_scope(db_url) as s:
            assert jobs.claim_next_job(session=s, owner="w3").attempts == attempt
            s.get(Job, job_id).heartbeat_at = dt.datetime.now(dt.UTC) - dt.timedelta(minutes=5)
        with session_scope(db_url) as s:
            jobs.recover_stale_jobs(session=s)
    with session_scope(db_url) as s:  # out of attempts: failed, visibly
        job = s.get(Job, job_id)
        assert job.status == "failed" and "worker lost 3 times" in job.error


def test_library_signatures_replace_and_list(db_url: str) -> None:
    sig = [{"wear_mm": w, "rpm": 4380.0, "torque_nm": 100.0, "features": {"rms": w}}
           for w in (0.0, 0.1, 0.2)]
    with session_scope(db_url) as s:
        assert replace_signatures(session=s, model_hash="abc", signatures=sig) == 3
        assert replace_signatures(session=s, model_hash="abc", signatures=sig[:2]) == 2
        replace_signatures(session=s, model_hash="def", signatures=sig[:1])
    with session_scope(db_url) as s:
        total, hashes, rows = list_signatures(session=s)
        assert (total, hashes) == (3, ["abc", "def"])
        total, _, rows = list_signatures(session=s, model_hash="abc")
        assert total == 2 and [r.wear_mm for r in rows] == [0.0, 0.1]


def test_concurrent_uploads_of_one_file_store_one_recording(db_url: str, fake: None) -> None:
    """Eight writers race with the same file: one recording, all eight see its id."""
    from concurrent.futures import ThreadPoolExecutor

    data = sine_csv(amplitude_for_wear(0.1))

    def one(_i: int) -> int:
        with session_scope(db_url) as s:
            return ingest_recording(session=s, data=data, filename="r.csv",
                                    params=IngestParams(asset="RACE")).recording.id

    with ThreadPoolExecutor(8) as pool:
        ids = list(pool.map(one, range(8)))
    assert len(set(ids)) == 1
    assert _count(db_url, RecordingRow) == 1


def test_trend_reads_the_newest_window_and_the_latest_diagnosis(db_url: str, fake: None) -> None:
    wears = [0.05, 0.21, 0.18, 0.31, 0.26]
    for i, w in enumerate(wears):
        with session_scope(db_url) as s:
            ingest_recording(session=s, data=sine_csv(amplitude_for_wear(w)), filename="a.csv",
                             params=IngestParams(asset="TR-1", recorded_at=dt.datetime(
                                 2026, 1, 5 - i, tzinfo=dt.UTC)))  # stored newest first
    with session_scope(db_url) as s:  # a re-diagnosis of the oldest: the trend shows it
        oldest = max(s.scalars(select(RecordingRow)), key=lambda r: -r.recorded_at.timestamp())
        s.add(Diagnosis(recording_id=oldest.id, model_version="v2", wear_mm=0.07,
                        condition="healthy", result={"wear_interval_mm": [0.0, 0.1],
                                                     "features": {"rms": 2.5, "fm4": None}}))
    with session_scope(db_url, write=False) as s:
        history = rec_crud.wear_history(session=s, asset="TR-1")
        rows = rec_crud.trend_rows(session=s, asset="TR-1", features=("rms", "fm4", "gone"),
                                   limit=3)
        everything = rec_crud.trend_rows(session=s, asset="TR-1", features=("rms",), limit=99)
    # oldest first: recorded 1 Jan (re-diagnosed 0.07) ... 5 Jan (0.05)
    assert [round(w, 3) for _, w in history] == [0.07, 0.31, 0.18, 0.21, 0.05]
    assert [i for i, _ in history][-3:] == [r["recording_id"] for r in rows]
    assert [round(r["wear_mm"], 3) for r in rows] == [0.18, 0.21, 0.05]
    assert [r["recorded_at"].day for r in rows] == [3, 4, 5]
    assert set(rows[0]["features"]) == {"rms", "fm4", "gone"}
    assert rows[0]["features"]["gone"] is None
    assert isinstance(rows[0]["features"]["rms"], float)
    first = everything[0]
    assert first["features"] == {"rms": 2.5} and first["wear_interval_mm"] == [0.0, 0.1]
