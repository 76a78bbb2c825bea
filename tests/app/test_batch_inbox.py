"""The batch inbox under files that fail: a conflicting or failing file is rejected with its
reason and the scan goes on; an interrupted run is closed by the next; files already done are
recognised by name, size and mtime without reading them; reports stay bounded."""

from __future__ import annotations

import builtins
import io
import json
import os
import pathlib
from pathlib import Path

import pytest
from sqlalchemy import select

from app.core.config import Settings
from app.db.models import BatchLedger, BatchRun
from app.db.session import session_scope
from app.services import batch
from app.services.batch import run_batch
from tests.app.fake_analysis import amplitude_for_wear, sine_csv


def _file(inbox: Path, name: str, phase: float, **sidecar: object) -> Path:
    inbox.mkdir(parents=True, exist_ok=True)
    p = inbox / name
    p.write_bytes(sine_csv(amplitude_for_wear(0.1), phase=phase))
    if sidecar:
        (inbox / f"{name}.json").write_text(json.dumps(sidecar))
    return p


def test_a_conflicting_file_is_rejected_and_later_files_are_processed(
        settings: Settings, fake: None, tmp_path: Path) -> None:
    inbox = tmp_path / "inbox"
    first = _file(inbox, "a.csv", 0.0, rpm=4380, asset="GB0")
    assert run_batch(settings=settings, directory=inbox)["processed"] == 1
    # the same bytes for the same asset with another rpm: the API answers 409 for this
    (inbox / "b_again.csv").write_bytes(first.read_bytes())
    (inbox / "b_again.csv.json").write_text(json.dumps({"rpm": 3000, "asset": "GB0"}))
    _file(inbox, "c.csv", 0.5, rpm=4380, asset="GB0")
    rep = run_batch(settings=settings, directory=inbox)
    status = {f["file"]: f for f in rep["files"]}
    assert status["b_again.csv"]["status"] == "rejected"
    assert "already stored as recording" in status["b_again.csv"]["reason"]
    assert status["c.csv"]["status"] == "processed"
    assert (rep["processed"], rep["rejected"], rep["skipped"]) == (1, 1, 1)
    again = run_batch(settings=settings, directory=inbox)  # the inbox is not blocked
    assert (again["processed"], again["rejected"], again["skipped"]) == (0, 0, 3)
    with session_scope(settings.database_url) as s:
        runs = list(s.scalars(select(BatchRun)))
        ledger = {r.filename: r.status for r in s.scalars(select(BatchLedger))}
    assert len(runs) == 3 and all(r.finished_at is not None for r in runs)
    assert ledger == {"a.csv": "done", "b_again.csv": "rejected", "c.csv": "done"}


def test_a_file_whose_analysis_fails_is_rejected_and_the_scan_goes_on(
        settings: Settings, fake: None, tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    inbox = tmp_path / "inbox"
    _file(inbox, "a_boom.csv", 0.0)
    _file(inbox, "b_fine.csv", 0.3)
    real = batch.analyse

    def analyse(data: bytes, *, filename: str, **kw: object):  # noqa: ANN202
        if "boom" in filename:
            raise RuntimeError("numerical trouble")
        return real(data, filename=filename, **kw)

    monkeypatch.setattr(batch, "analyse", analyse)
    rep = run_batch(settings=settings, directory=inbox)
    status = {f["file"]: f for f in rep["files"]}
    assert status["a_boom.csv"]["status"] == "rejected"
    assert "RuntimeError: numerical trouble" in status["a_boom.csv"]["reason"]
    assert status["b_fine.csv"]["status"] == "processed"


def test_an_unfinished_run_is_closed_by_the_next(settings: Settings, fake: None,
                                                 tmp_path: Path) -> None:
    inbox = tmp_path / "inbox"
    _file(inbox, "a.csv", 0.0)
    with session_scope(settings.database_url) as s:  # as a run killed midway leaves it
        s.add(BatchRun(directory=str(inbox.resolve())))
    run_batch(settings=settings, directory=inbox)
    with session_scope(settings.database_url) as s:
        runs = list(s.scalars(select(BatchRun).order_by(BatchRun.id)))
    assert len(runs) == 2 and all(r.finished_at is not None for r in runs)
    assert runs[0].report["status"] == "interrupted"
    assert runs[1].report["status"] == "finished"


def test_a_scan_of_done_files_reads_no_file_content(settings: Settings, fake: None,
                                                    tmp_path: Path,
                                                    monkeypatch: pytest.MonkeyPatch) -> None:
    inbox = tmp_path / "inbox"
    for i in range(12):
        _file(inbox, f"r{i:02d}.csv", i * 0.01, rpm=4380)
    (inbox / "bad.csv").write_bytes(b"time_s,a\n0,1\n")
    first = run_batch(settings=settings, directory=inbox)
    assert (first["processed"], first["rejected"]) == (12, 1)
    opened: list[str] = []
    root = str(inbox.resolve())

    def spy(real):  # noqa: ANN001, ANN202
        def wrapper(file, *a, **kw):  # noqa: ANN001, ANN202
            if str(file).startswith(root):
                opened.append(Path(file).name)
            return real(file, *a, **kw)
        return wrapper

    monkeypatch.setattr(builtins, "open", spy(builtins.open))
    monkeypatch.setattr(io, "open", spy(io.open))
    monkeypatch.setattr(os, "open", spy(os.open))
    monkeypatch.setattr(pathlib.Path, "open", spy(pathlib.Path.open))
    second = run_batch(settings=settings, directory=inbox)
    assert (second["processed"], second["rejected"], second["skipped"]) == (0, 0, 13)
    assert opened == []
    # the spy sees reads: a changed file is read (and only it)
    (inbox / "r03.csv").write_bytes(sine_csv(amplitude_for_wear(0.1), phase=9.0))
    third = run_batch(settings=settings, directory=inbox)
    assert (third["processed"], third["skipped"]) == (1, 12)
    assert set(opened) == {"r03.csv", "r03.csv.json"}


def test_reports_list_a_bounded_number_of_skipped_files(settings: Settings, fake: None,
                                                        tmp_path: Path,
                                                        monkeypatch: pytest.MonkeyPatch
                                                        ) -> None:
    inbox = tmp_path / "inbox"
    for i in range(9):
        _file(inbox, f"r{i:02d}.csv", i * 0.01)
    monkeypatch.setattr(batch, "REPORT_SKIPPED_LISTED", 4)
    run_batch(settings=settings, directory=inbox)
    rep = run_batch(settings=settings, directory=inbox)
    assert rep["skipped"] == 9
    assert [f["status"] for f in rep["files"]] == ["skipped"] * 4
    assert rep["not_listed"] == 5


def test_a_run_whose_pid_now_names_another_process_is_closed(settings: Settings, fake: None,
                                                             tmp_path: Path) -> None:
    """A container restart reuses the pid (often 1): the pid alone does not say the run's
    process is alive; its start time does."""
    import socket

    inbox = tmp_path / "inbox"
    _file(inbox, "a.csv", 0.0)
    with session_scope(settings.database_url) as s:
        s.add(BatchRun(directory=str(inbox.resolve()),
                       owner=f"{socket.gethostname()}:{os.getpid()}:1"))  # started at tick 1
        s.add(BatchRun(directory=str(inbox.resolve()),
                       owner=f"{socket.gethostname()}:{os.getpid()}:{batch._started(os.getpid())}"))
    run_batch(settings=settings, directory=inbox)
    with session_scope(settings.database_url) as s:
        runs = list(s.scalars(select(BatchRun).order_by(BatchRun.id)))
    assert [r.report.get("status") for r in runs] == ["interrupted", None, "finished"]
