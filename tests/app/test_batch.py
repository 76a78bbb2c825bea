"""Batch runner: each file exactly once (ledger by content hash), sidecars, reports, and a
kill -9 in the middle that loses and duplicates nothing."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from sqlalchemy import func, select

from app.core.config import Settings
from app.db.models import BatchLedger, BatchRun, RecordingRow
from app.db.session import session_scope
from app.services.batch import run_batch, sidecar_of
from tests.app.fake_analysis import amplitude_for_wear, sine_csv
from tests.conftest import REPO


def _write(inbox: Path, n: int, start: int = 0) -> None:
    inbox.mkdir(parents=True, exist_ok=True)
    for i in range(start, start + n):
        # distinct content per file: a different phase each
        (inbox / f"rec{i:03d}.csv").write_bytes(sine_csv(amplitude_for_wear(0.1), phase=i * 0.01))
        (inbox / f"rec{i:03d}.csv.json").write_text(json.dumps(
            {"rpm": 4380, "torque_nm": 100, "asset": f"GB{i % 3}", "operator": "night shift"}))


def _counts(url: str) -> tuple[int, int, int]:
    with session_scope(url) as s:
        recs = s.scalar(select(func.count()).select_from(RecordingRow))
        distinct = s.scalar(select(func.count(func.distinct(RecordingRow.content_hash))))
        ledger = s.scalar(select(func.count()).select_from(BatchLedger))
    return int(recs), int(distinct), int(ledger)


def test_each_file_once_with_sidecars_and_rejections(settings: Settings, fake: None,
                                                     tmp_path: Path) -> None:
    inbox = tmp_path / "inbox"
    _write(inbox, 5)
    (inbox / "broken.csv").write_bytes(b"time_s,a\n0,1\n")
    (inbox / "copy_of_rec000.csv").write_bytes((inbox / "rec000.csv").read_bytes())
    (inbox / "copy_of_rec000.csv.json").write_bytes((inbox / "rec000.csv.json").read_bytes())
    (inbox / ".hidden.csv").write_bytes(b"ignored")
    (inbox / "upload.csv.part").write_bytes(b"still being copied")
    r1 = run_batch(settings=settings, directory=inbox)
    assert (r1["seen"], r1["processed"], r1["rejected"], r1["skipped"]) == (7, 5, 1, 1)
    rej = [f for f in r1["files"] if f["status"] == "rejected"]
    assert rej == [{"file": "broken.csv", "status": "rejected",
                    "reason": "`broken.csv` has 1 samples; at least 100 are needed"}]
    _write(inbox, 2, start=5)
    r2 = run_batch(settings=settings, directory=inbox)
    assert (r2["processed"], r2["skipped"], r2["rejected"]) == (2, 7, 0)
    assert _counts(settings.database_url) == (7, 7, 8)  # 7 recordings + 1 rejected in ledger
    with session_scope(settings.database_url) as s:
        rec = s.scalar(select(RecordingRow).where(RecordingRow.filename == "rec004.csv"))
        assert (rec.asset_code, rec.rpm, rec.source) == ("GB1", 4380.0, "batch")
        assert rec.meta["operator"] == "night shift"
        runs = list(s.scalars(select(BatchRun).order_by(BatchRun.id)))
        assert [r.report["processed"] for r in runs] == [5, 2]
        assert all(r.finished_at is not None for r in runs)


def test_bad_sidecar_is_rejected_with_reason(settings: Settings, fake: None,
                                             tmp_path: Path) -> None:
    inbox = tmp_path / "inbox"
    _write(inbox, 1)
    (inbox / "rec000.csv.json").write_text('{"rpm": "fast"}')
    rep = run_batch(settings=settings, directory=inbox)
    assert rep["rejected"] == 1
    assert "`rpm` must be a number" in rep["files"][0]["reason"]


@pytest.mark.parametrize(("sidecar", "reason"), [
    ('{"asset": "../../etc/passwd"}', "`asset` must match"),
    ('{"asset": "=HYPERLINK(\\"x\\")"}', "`asset` must match"),
    ('{"units": "furlongs"}', "`units` must be"),
    ('{"channel": "%s"}' % ("c" * 101), "`channel` is longer"),
])
def test_sidecar_fields_follow_the_api_rules(settings: Settings, fake: None, tmp_path: Path,
                                             sidecar: str, reason: str) -> None:
    inbox = tmp_path / "inbox"
    _write(inbox, 1)
    (inbox / "rec000.csv.json").write_text(sidecar)
    rep = run_batch(settings=settings, directory=inbox)
    assert (rep["rejected"], rep["processed"]) == (1, 0)
    assert reason in rep["files"][0]["reason"]


def test_batch_cli_json(settings: Settings, tmp_path: Path) -> None:
    inbox = tmp_path / "inbox"
    _write(inbox, 3)
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    out = subprocess.run([sys.executable, "-m", "tests.app.fake_launch", "batch", str(inbox),
                          "--json", "--workers", "2"], cwd=REPO, env=env, capture_output=True,
                         text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    rep = json.loads(out.stdout)
    assert (rep["seen"], rep["processed"]) == (3, 3)
    bad = subprocess.run([sys.executable, "-m", "tests.app.fake_launch", "batch",
                          str(tmp_path / "nope")], cwd=REPO, env=env, capture_output=True,
                         text=True, timeout=60)
    assert bad.returncode == 2 and "does not exist" in bad.stderr


def test_kill_9_mid_batch_loses_and_duplicates_nothing(settings: Settings,
                                                       tmp_path: Path) -> None:
    n = 50
    inbox = tmp_path / "inbox"
    _write(inbox, n)
    env = {**os.environ, "PYTHONPATH": str(REPO), "GEARWATCH_FAKE_DIAG_DELAY_S": "0.08"}
    cmd = [sys.executable, "-m", "tests.app.fake_launch", "batch", str(inbox), "--workers", "1"]
    proc = subprocess.Popen(cmd, cwd=REPO, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    try:
        deadline = time.monotonic() + 60
        while _counts(settings.database_url)[2] < 10:
            assert proc.poll() is None, "batch ended before it could be killed"
            assert time.monotonic() < deadline
            time.sleep(0.02)
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    recs, distinct, ledger = _counts(settings.database_url)
    assert 10 <= recs < n and recs == distinct == ledger  # killed midway, consistent
    env.pop("GEARWATCH_FAKE_DIAG_DELAY_S")
    rerun = subprocess.run([*cmd, "--json"], cwd=REPO, env=env, capture_output=True, text=True,
                           timeout=120)
    assert rerun.returncode == 0, rerun.stderr
    rep = json.loads(rerun.stdout)
    assert rep["processed"] == n - recs and rep["skipped"] == recs
    assert _counts(settings.database_url) == (n, n, n)
    with session_scope(settings.database_url) as s:  # the killed run was closed by the rerun
        runs = list(s.scalars(select(BatchRun).order_by(BatchRun.id)))
    assert [r.report.get("status") for r in runs] == ["interrupted", "finished"]
    assert all(r.finished_at is not None for r in runs)


@pytest.mark.parametrize("bad", ["no such dir"])
def test_missing_directory_is_input_error(settings: Settings, bad: str) -> None:
    from simulator.errors import InputError

    with pytest.raises(InputError, match="does not exist"):
        run_batch(settings=settings, directory=Path(bad))


def test_in_service_scheduler_scans_the_inbox(settings: Settings, fake: None, tmp_path: Path,
                                              monkeypatch: pytest.MonkeyPatch) -> None:
    """With GEARWATCH_INBOX_DIR set, the running service diagnoses new files by itself."""
    from fastapi.testclient import TestClient

    from app.core.config import get_settings
    from app.main import create_app

    inbox = tmp_path / "inbox"
    _write(inbox, 3)
    monkeypatch.setenv("GEARWATCH_INBOX_DIR", str(inbox))
    monkeypatch.setenv("GEARWATCH_BATCH_INTERVAL_S", "0.2")
    get_settings.cache_clear()
    with TestClient(create_app()) as c:
        deadline = time.monotonic() + 30
        while _counts(settings.database_url)[0] < 3 and time.monotonic() < deadline:
            time.sleep(0.1)
        assert _counts(settings.database_url)[0] == 3
        _write(inbox, 2, start=3)  # files arriving later are picked up by a later scan
        while _counts(settings.database_url)[0] < 5 and time.monotonic() < deadline:
            time.sleep(0.1)
        assert _counts(settings.database_url) == (5, 5, 5)
        key = {"X-API-Key": _admin_key(settings)}
        runs = c.get("/api/v1/batch/runs", headers=key).json()["items"]
        assert sum(r["processed"] for r in runs) == 5


def _admin_key(settings: Settings) -> str:
    from app.crud.apikeys import create_api_key

    with session_scope(settings.database_url) as s:
        return create_api_key(session=s, role="read")[1]


def test_sidecar_added_later_oversized_and_young_files(settings: Settings, fake: None,
                                                       tmp_path: Path) -> None:
    inbox = tmp_path / "inbox"
    _write(inbox, 1)
    side = inbox / "rec000.csv.json"
    side_text = side.read_text()
    side.unlink()
    (inbox / "huge.csv").write_bytes(b"0" * (settings.max_upload_bytes + 1))
    r1 = run_batch(settings=settings, directory=inbox)
    status = {f["file"]: f["status"] for f in r1["files"]}
    assert status == {"rec000.csv": "processed", "huge.csv": "rejected"}
    huge = next(f for f in r1["files"] if f["file"] == "huge.csv")
    assert "above the" in huge["reason"] and "GEARWATCH_MAX_UPLOAD_MB" in huge["reason"]
    side.write_text(side_text)  # the metadata arrives after the file: a new unit of work
    r2 = run_batch(settings=settings, directory=inbox)
    assert {f["file"]: f["status"] for f in r2["files"]} == {"rec000.csv": "processed",
                                                             "huge.csv": "skipped"}
    with session_scope(settings.database_url) as s:
        assets = sorted(r.asset_code for r in s.scalars(select(RecordingRow)))
    assert assets == ["", "GB0"]  # the second run stored it under the sidecar's asset
    (inbox / "fresh.csv").write_bytes(sine_csv(1.0))
    r3 = run_batch(settings=settings, directory=inbox, min_age_s=60)
    assert r3["pending"] == 3 and r3["processed"] == 0  # everything here is younger than 60 s


def test_batch_diagnoses_use_the_assets_healthy_baseline(settings: Settings, fake: None,
                                                         tmp_path: Path) -> None:
    from app.crud import assets as assets_crud

    inbox = tmp_path / "inbox"
    _write(inbox, 1)  # rec000 -> GB0
    assert run_batch(settings=settings, directory=inbox)["processed"] == 1
    with session_scope(settings.database_url) as s:
        first = s.scalars(select(RecordingRow)).one()
        gb = assets_crud.get_gearbox(session=s, asset="GB0")
        assets_crud.set_baseline(session=s, gb=gb, recording_id=first.id)
        first_id = first.id
    _write(inbox, 3, start=3)  # rec003 -> GB0, rec004 -> GB1, rec005 -> GB2
    rep = run_batch(settings=settings, directory=inbox)
    assert rep["processed"] == 3
    with session_scope(settings.database_url) as s:
        diags = {r.filename: r.diagnoses[-1].result for r in s.scalars(select(RecordingRow))}
    assert diags["rec003.csv"]["baseline"] == {"recording_id": first_id, "used": True}
    assert "baseline" not in diags["rec004.csv"] and "baseline" not in diags["rec000.csv"]


def test_name_json_is_a_sidecar_as_well_as_name_csv_json(settings: Settings, fake: None,
                                                         tmp_path: Path) -> None:
    inbox = tmp_path / "inbox"
    inbox.mkdir()
    body = sine_csv(1.0)
    (inbox / "short.csv").write_bytes(body)
    (inbox / "short.json").write_text('{"asset": "GB-S", "rpm": 3000}')
    (inbox / "both.csv").write_bytes(sine_csv(2.0))
    (inbox / "both.json").write_text('{"asset": "GB-X", "rpm": 1000}')
    (inbox / "both.csv.json").write_text('{"asset": "GB-B", "rpm": 2000}')
    assert sidecar_of(inbox / "gz.csv.gz").name == "gz.json"
    assert sidecar_of(inbox / "data.bin").name == "data.bin.json"
    r = run_batch(settings=settings, directory=inbox)
    assert (r["processed"], r["rejected"]) == (2, 0), r
    with session_scope(settings.database_url) as s:
        got = {rec.filename: (rec.asset_code, rec.rpm) for rec in s.scalars(select(RecordingRow))}
    assert got == {"short.csv": ("GB-S", 3000.0), "both.csv": ("GB-B", 2000.0)}
