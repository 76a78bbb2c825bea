"""The hostile corpus (tests/app/hostile_corpus.py) against the real app and the real readers.

Every case must give a clear 4xx (a JSON ``detail`` a person can act on), never a 5xx; nothing
may be stored; afterwards the service still answers ``/healthz`` and ingests a good file.
The default run posts a deterministic sample of ``HOSTILE_SAMPLE`` cases covering every
category; the full corpus of ``HOSTILE_FULL`` cases runs under ``-m slow``.
"""

from __future__ import annotations

import collections
import time
from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import func, select

from app.core.config import Settings, get_settings
from app.db import models
from app.db.session import session_scope
from tests.app import hostile_corpus as hc

HOSTILE_SAMPLE = 23 * 40  # 40 cases of each of the 23 categories
HOSTILE_FULL = 10_120  # >= 10 000, a whole number of category cycles
STORED_TABLES = (models.Recording, models.RecordingBlob, models.Diagnosis, models.Gearbox,
                 models.Car, models.Train, models.Calibration, models.Job, models.BatchLedger,
                 models.LibrarySignature)
BAD_KEYS = {"garbage": "not-a-key", "revoked-like": "gw_000000000000_" + "A" * 32,
            "sql": "gw_' OR 1=1 --_x", "long": "gw_" + "a" * 8000}


@pytest.fixture
def real_client(settings: Settings, monkeypatch: pytest.MonkeyPatch) -> Iterator[TestClient]:
    """The real app (real readers and diagnosis), no rate limit, 1 MB upload limit."""
    monkeypatch.setenv("GEARWATCH_RATE_LIMIT_PER_S", "0")
    get_settings.cache_clear()
    from app.main import create_app

    with TestClient(create_app(background=False), raise_server_exceptions=False) as c:
        yield c
    get_settings.cache_clear()


def send(client: TestClient, case: hc.Case, keys: dict[str, str]):  # noqa: ANN201
    headers = dict(case.headers)
    if case.key in keys:
        headers["X-API-Key"] = keys[case.key]
    elif case.key in BAD_KEYS:
        headers["X-API-Key"] = BAD_KEYS[case.key]
    if case.json is not None:
        return client.request(case.method, case.path, json=case.json, headers=headers)
    if case.content is not None:
        return client.request(case.method, case.path, content=case.content, headers=headers)
    if case.method == "POST" and case.path == hc.UPLOAD:
        files = {"file": (case.filename, case.body, "application/octet-stream")} \
            if case.body is not None else None
        return client.post(case.path, files=files, data=case.data, headers=headers)
    return client.request(case.method, case.path, headers=headers)


def is_clear(resp) -> bool:  # noqa: ANN001
    """A JSON ``detail``: a non-empty reason, or FastAPI's list of field errors."""
    try:
        detail = resp.json()["detail"]
    except (ValueError, KeyError, TypeError):
        return False
    if isinstance(detail, str):
        return bool(detail.strip())
    return isinstance(detail, list) and bool(detail) and all("msg" in d for d in detail)


def stored_counts(url: str) -> dict[str, int]:
    with session_scope(url) as s:
        return {t.__tablename__: int(s.scalar(select(func.count()).select_from(t)))
                for t in STORED_TABLES}


def run_corpus(client: TestClient, keys: dict[str, str], settings: Settings,
               indices: range) -> dict[str, collections.Counter]:
    before = stored_counts(settings.database_url)
    assert all(v == 0 for v in before.values())
    files_before = sorted(p.name for p in Path(settings.DATA_DIR).rglob("*"))
    stats: dict[str, collections.Counter] = collections.defaultdict(collections.Counter)
    failures: list[str] = []
    t0 = time.perf_counter()
    for i in indices:
        case = hc.case(i)
        resp = send(client, case, keys)
        stats[case.category][resp.status_code] += 1
        if not (400 <= resp.status_code < 500 and is_clear(resp)):
            failures.append(f"case({i}) -> {resp.status_code} {resp.text[:200]!r}: "
                            f"{case.describe()}")
    elapsed = time.perf_counter() - t0
    print(f"\nhostile corpus: {len(indices)} cases in {elapsed:.1f} s "
          f"({len(indices) / elapsed:.0f} cases/s)")
    total: collections.Counter = collections.Counter()
    for cat in sorted(stats):
        total.update(stats[cat])
        print(f"  {cat:34s} {dict(sorted(stats[cat].items()))}")
    print(f"  status codes overall: {dict(sorted(total.items()))}")
    assert not failures, f"{len(failures)} cases not a clear 4xx:\n" + "\n".join(failures[:30])
    assert stored_counts(settings.database_url) == before, "a refused request stored something"
    files_after = sorted(p.name for p in Path(settings.DATA_DIR).rglob("*"))
    assert set(files_after) <= set(files_before) | {"gearwatch.db", "gearwatch.db-wal",
                                                     "gearwatch.db-shm"}, files_after
    # still healthy: answers, and ingests a good file exactly once
    assert client.get("/healthz").json() == {"status": "ok"}
    h = {"X-API-Key": keys["ingest"]}
    files = {"file": ("good.csv", hc.good_recording(), "text/csv")}
    first = client.post(hc.UPLOAD, files=files, data={"rpm": "4380", "fs_hz": "25600",
                                                      "asset": "HOSTILE-OK"}, headers=h)
    assert first.status_code == 201, first.text
    again = client.post(hc.UPLOAD, files=files, data={"rpm": "4380", "fs_hz": "25600",
                                                      "asset": "HOSTILE-OK"}, headers=h)
    assert again.status_code == 200 and again.json()["id"] == first.json()["id"]
    assert stored_counts(settings.database_url)["recordings"] == 1
    return stats


def test_corpus_is_deterministic_and_covers_every_category() -> None:
    a, b = hc.case(1234), hc.case(1234)
    assert (a.category, a.body, a.data, a.filename) == (b.category, b.body, b.data, b.filename)
    cats = {hc.case(i).category.split("_")[0] for i in range(len(hc.CATEGORIES) * 8)}
    for word in ("empty", "one", "nan", "text", "mixed", "over", "binary", "gzip", "non",
                 "wrong", "absurd", "csv", "path", "wav", "npy", "json", "multipart", "auth"):
        assert word in cats, word


def test_hostile_sample(real_client: TestClient, keys: dict[str, str],
                        settings: Settings) -> None:
    stats = run_corpus(real_client, keys, settings, range(HOSTILE_SAMPLE))
    assert len(stats) >= 40  # every category with its variants showed up


@pytest.mark.slow
def test_hostile_full_corpus(real_client: TestClient, keys: dict[str, str],
                             settings: Settings) -> None:
    run_corpus(real_client, keys, settings, range(HOSTILE_FULL))
