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
from app.db.models import BatchLedger, BatchRun, Recording
from app.db.session import session_scope
from app.services.batch import run_batch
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
        recs = s.scalar(select(func.count()).select_from(Recording))
        distinct = s.scalar(select(func.count(func.distinct(Recording.content_hash))))
        ledger = s.scalar(select(func.count()).select_from(BatchLedger))
    return int(recs), int(distinct), int(ledger)


def test_each_file_once_with_sidecars_and_rejections(settings: Settings, fake: None,
                                                     tmp_path: Path) -> None:
    inbox = tmp_path / "inbox"
    _write(inbox, 5)
    (inbox / "broken.csv").write_bytes(b"time_s,a\n0,1\n")
    (inbox / "copy_of_rec000.csv").write_bytes((inbox / "rec000.csv").read_bytes())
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
        rec = s.scalar(select(Recording).where(Recording.filename == "rec004.csv"))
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


@pytest.mark.parametrize("bad", ["no such dir"])
def test_missing_directory_is_input_error(settings: Settings, bad: str) -> None:
    from simulator.errors import InputError

    with pytest.raises(InputError, match="does not exist"):
        run_batch(settings=settings, directory=Path(bad))
