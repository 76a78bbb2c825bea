"""Durability and exposure on one machine: sqlite fsyncs every commit (synchronous=FULL), the
database and stored uploads are readable by their owner only, and an upload temporary is
removed at start once no live process holds it, however young."""

from __future__ import annotations

import hashlib
import os
import signal
import stat
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from sqlalchemy import text

from app.crud import blobfiles
from app.db.session import dispose_engines, get_engine, migrate, session_scope
from tests.conftest import REPO


@pytest.fixture
def open_umask() -> Iterator[None]:
    old = os.umask(0o022)  # the usual default: files 0644 unless created otherwise
    try:
        yield
    finally:
        os.umask(old)


def _mode(p: Path) -> int:
    return stat.S_IMODE(p.stat().st_mode)


def test_sqlite_commits_are_fsynced(sqlite_url: str) -> None:
    with get_engine(sqlite_url).connect() as c:
        assert c.execute(text("PRAGMA synchronous")).scalar() == 2  # FULL


def test_database_and_blob_files_are_private(tmp_path: Path, open_umask: None) -> None:
    db = tmp_path / "data" / "gearwatch.db"
    url = f"sqlite:///{db}"
    try:
        migrate(url)
        with session_scope(url) as s:
            s.execute(text("CREATE TABLE probe (x INTEGER)"))  # something in the WAL
        assert _mode(db) == 0o600
        for side in (Path(f"{db}-wal"), Path(f"{db}-shm")):
            assert not side.exists() or _mode(side) == 0o600, side
    finally:
        dispose_engines()
    root = tmp_path / "data" / "blobs"
    data = b"0.0,1.0\n" * 10
    name = blobfiles.put(root, hashlib.sha256(data).hexdigest(), data)
    assert _mode(root / name) == 0o600
    assert _mode(root) & 0o077 == 0


STAGER = """
import sys, time
from pathlib import Path
from app.crud import blobfiles
blobfiles.stage(Path(sys.argv[1]), "ab" + "0" * 62, b"partial upload")
print("staged", flush=True)
time.sleep(60)
"""


def test_a_killed_uploads_temporary_is_removed_at_once_a_live_one_is_kept(
        tmp_path: Path) -> None:
    root = tmp_path / "blobs"
    env = {**os.environ, "PYTHONPATH": str(REPO)}
    proc = subprocess.Popen([sys.executable, "-c", STAGER, str(root)], env=env, cwd=REPO,
                            stdout=subprocess.PIPE, text=True)
    try:
        assert proc.stdout is not None and proc.stdout.readline().strip() == "staged"
        tmps = list(root.glob(".*.tmp"))
        assert len(tmps) == 1
        assert blobfiles.sweep_stale(root) == 0 and tmps[0].exists()  # its owner is alive
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
    assert time.time() - tmps[0].stat().st_mtime < 600  # young: an age rule would keep it
    assert blobfiles.sweep_stale(root) == 1 and not tmps[0].exists()
