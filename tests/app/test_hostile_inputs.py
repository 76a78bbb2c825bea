"""The hostile corpus (tests/app/hostile_corpus.py) against the real app and the real readers.

Every case must give a clear 4xx (a JSON ``detail`` a person can act on), never a 5xx; nothing
may be stored; afterwards the service still answers ``/healthz`` and ingests a good file.
The default run posts a deterministic sample of ``HOSTILE_SAMPLE`` cases covering every
category; the full corpus of ``HOSTILE_FULL`` cases runs under ``-m slow``.

``test_refusal_budgets`` takes one full-size file of each class of hostile recording and, in a
fresh process per class, records what the reader's refusal costs: the peak RSS it adds and the
best of three times. Every refusal must stay within ``REFUSAL_SECONDS`` and ``REFUSAL_RSS``.
"""

from __future__ import annotations

import collections
import json
import os
import subprocess
import sys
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

HOSTILE_SAMPLE = len(hc.CATEGORIES) * 40  # 40 cases of each category
HOSTILE_FULL = len(hc.CATEGORIES) * 420  # >= 10 000, a whole number of category cycles
REFUSAL_SECONDS = 0.100  # a refusal costs at most this, s (best of 3 runs)
REFUSAL_RSS = 50e6  # ... and adds at most this to the peak RSS, bytes
REFUSAL_MAX_BYTES = 50 * 2**20  # the reader's size limit as the service sets it (50 MB)
STORED_TABLES = (models.RecordingRow, models.RecordingBlob, models.Diagnosis, models.GearboxRow,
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


# Run in a fresh interpreter per class: read the file, warm the reader up on small valid
# files (imports, compiled code), then reset the kernel's peak-RSS mark (/proc/self/clear_refs)
# and refuse the file once for its peak RSS and three more times for its best time.
_CHILD = r"""
import gc, json, resource, sys, time
from pathlib import Path
import numpy as np, io as _io, gzip
from diagnostics.io import read_recording
from simulator.errors import InputError

name, path, kw, max_bytes = sys.argv[1], sys.argv[2], json.loads(sys.argv[3]), int(sys.argv[4])
data = Path(path).read_bytes()
ok = b"t,a\n" + b"".join(b"%d,%d\n" % (i, i % 5) for i in range(3000))
read_recording(ok, filename="ok.csv")
read_recording(gzip.compress(ok), filename="ok.csv.gz")
npy = _io.BytesIO(); np.save(npy, np.arange(3000.0) % 7)
read_recording(npy.getvalue(), filename="ok.npy", fs_hz=1e3)


def refuse():
    try:
        read_recording(data, filename=name, max_bytes=max_bytes, **kw)
    except InputError as exc:
        return str(exc)
    raise SystemExit("not refused: " + name)


def status(key):
    for line in Path("/proc/self/status").read_text().splitlines():
        if line.startswith(key + ":"):
            return int(line.split()[1]) * 1024
    raise KeyError(key)


gc.collect()
try:
    Path("/proc/self/clear_refs").write_text("5")  # peak RSS := current RSS
    before, how = status("VmRSS"), "VmHWM"
except OSError:
    before, how = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024, "ru_maxrss"
msg = refuse()
peak = status("VmHWM") if how == "VmHWM" else \
    resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024
times = []
for _ in range(3):
    t0 = time.perf_counter()
    refuse()
    times.append(time.perf_counter() - t0)
print(json.dumps({"rss": peak - before, "best_s": min(times), "message": msg, "how": how}))
"""


def test_refusal_budgets(tmp_path: Path) -> None:
    """Each class of hostile recording is refused within REFUSAL_SECONDS and REFUSAL_RSS, with
    a message of at most 1000 bytes."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join(
        [str(Path(__file__).resolve().parents[2])] + sys.path)}
    rows, over = [], []
    for label, build in hc.REFUSALS.items():
        fname, data, kw = build()
        path = tmp_path / "input.bin"
        path.write_bytes(data)
        out = subprocess.run([sys.executable, "-c", _CHILD, fname, str(path), json.dumps(kw),
                              str(REFUSAL_MAX_BYTES)], env=env, capture_output=True, text=True,
                             timeout=300, check=False)
        assert out.returncode == 0, f"{label}: {out.stderr[-2000:]}"
        got = json.loads(out.stdout.strip().splitlines()[-1])
        rows.append(f"  {label:40s} {len(data) / 1e6:8.2f} MB  {got['best_s'] * 1e3:7.2f} ms"
                    f"  {got['rss'] / 1e6:7.1f} MB RSS ({got['how']})  {got['message'][:60]!r}")
        if got["best_s"] > REFUSAL_SECONDS or got["rss"] > REFUSAL_RSS \
                or len(got["message"].encode()) > 1000:
            over.append(label)
    print("\nrefusal costs (best of 3; peak RSS added by the first refusal):")
    print("\n".join(rows))
    assert not over, "over the refusal budget: " + ", ".join(over) + "\n" + "\n".join(rows)
