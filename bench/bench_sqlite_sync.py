"""What sqlite's ``synchronous=FULL`` costs a commit against ``NORMAL`` (WAL), on this disk.

Times small write transactions through the service's own session code (``session_scope``:
``BEGIN IMMEDIATE``, the write gate, the commit) on a fresh database under ``--dir``, the
two modes alternating in rounds so that other load on the machine hits both alike. Each
transaction adds one ``batch_ledger`` row, about what an upload's commit writes once its bytes
are in the blob store. Prints p50 / p99 per commit and the difference.

    python bench/bench_sqlite_sync.py [--n 200] [--rounds 3] [--dir /path/on/the/data/disk]
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
import uuid
from pathlib import Path

import numpy as np

from app.core.config import get_settings
from app.db.models import BatchLedger
from app.db.session import dispose_engines, migrate, session_scope


def commits(url: str, n: int) -> list[float]:
    out = []
    for _ in range(n):
        t0 = time.perf_counter()
        with session_scope(url) as s:
            s.add(BatchLedger(content_hash=uuid.uuid4().hex, filename="f.csv", status="done"))
        out.append((time.perf_counter() - t0) * 1e3)
    return out


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=200, help="commits per mode and round")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--dir", default=None, help="where the database goes (default: a temp dir)")
    a = ap.parse_args()
    la = os.getloadavg()
    print(f"load average (1, 5, 15 min): {la[0]:.1f} {la[1]:.1f} {la[2]:.1f} on "
          f"{os.cpu_count()} CPUs (other work on the machine inflates every figure)")
    root = Path(tempfile.mkdtemp(prefix="gw-sync-", dir=a.dir))
    times: dict[str, list[float]] = {"FULL": [], "NORMAL": []}
    for r in range(a.rounds):
        for mode in ("FULL", "NORMAL") if r % 2 == 0 else ("NORMAL", "FULL"):
            os.environ["GEARWATCH_SQLITE_SYNCHRONOUS"] = mode
            get_settings.cache_clear()
            url = f"sqlite:///{root / f'{mode}-{r}.db'}"
            migrate(url)
            commits(url, 10)  # warm the pool and the file
            times[mode] += commits(url, a.n)
            dispose_engines()
    for mode, xs in times.items():
        print(f"synchronous={mode:6s}: {len(xs)} commits, p50 {statistics.median(xs):.2f} ms, "
              f"p99 {np.percentile(xs, 99):.2f} ms, mean {statistics.fmean(xs):.2f} ms")
    d50 = statistics.median(times["FULL"]) - statistics.median(times["NORMAL"])
    print(f"FULL - NORMAL: {d50:+.2f} ms per commit at the median (filesystem of {root})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
