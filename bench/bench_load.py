"""Load run: 50 concurrent clients for 60 s mixing uploads and reads against a real uvicorn.

Starts ``python -m app serve`` on a random 127.0.0.1 port with a fresh data directory (real
readers and diagnosis), gives every client its own ingest key (as depot systems would have),
and runs a closed loop of requests: 20 % uploads of new 0.8 s / 25.6 kHz recordings, the rest
reads (recording list, one recording, assets, a trend, a spectrum, the dashboard, health).
Traffic goes to 127.0.0.1 only. The server's RSS (with its child processes) is sampled every
second; the run is bounded by ``--seconds`` and ``--max-requests``.

Prints: requests, errors (any non-2xx or transport error), throughput, latency percentiles
per kind, RSS at start / end / max, and the RSS slope over the second half of the run, with
the first-10-s throughput as the in-run baseline for the last-10-s throughput (ratio).

    .venv/bin/python bench/bench_load.py [--clients 50] [--seconds 60]
"""

from __future__ import annotations

import argparse
import asyncio
import collections
import json
import os
import random
import sqlite3
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import httpx
import numpy as np
import psutil
from _server import free_port, stop_server

REPO = Path(__file__).resolve().parents[1]
FS = 25_600.0
RPM = 4380.0


def base_lines() -> list[str]:
    """A recording the diagnosis accepts (0.8 s, mesh tone + sidebands + noise), as CSV rows."""
    rng = np.random.default_rng(7)
    t = np.arange(int(0.8 * FS)) / FS
    mesh = RPM / 60 * 36
    x = (np.sin(2 * np.pi * mesh * t) * (1 + 0.1 * np.sin(2 * np.pi * RPM / 60 * t))
         + 0.3 * np.sin(2 * np.pi * 2 * mesh * t) + 0.05 * rng.standard_normal(t.size))
    return [f"{v:.6f}" for v in x]


class Load:
    def __init__(self, base: str, keys: list[str], seconds: float, max_requests: int) -> None:
        self.base, self.keys, self.seconds, self.max_requests = base, keys, seconds, max_requests
        self.lines = base_lines()
        self.lat: dict[str, list[float]] = collections.defaultdict(list)
        self.errors: collections.Counter = collections.Counter()
        self.done_at: list[float] = []
        self.ids: list[int] = []
        self.assets = [f"LOAD-{i:02d}" for i in range(10)]
        self.n = 0
        self.uploads = 0

    def body(self) -> bytes:
        self.uploads += 1
        lines = list(self.lines)
        lines[0] = f"{0.1 + self.uploads * 1e-6:.6f}"  # new content: a new recording
        return ("accel_m_s2\n" + "\n".join(lines) + "\n").encode()

    async def one(self, c: httpx.AsyncClient, key: str, rng: random.Random) -> None:
        h = {"X-API-Key": key}
        u = rng.random()
        if u < 0.20 or not self.ids:
            kind = "upload"
            req = c.post("/api/v1/recordings", headers=h, files={"file": ("l.csv", self.body())},
                         data={"rpm": str(RPM), "fs_hz": str(FS), "asset": rng.choice(self.assets)})
        elif u < 0.40:
            kind, req = "get_recording", c.get(f"/api/v1/recordings/{rng.choice(self.ids)}",
                                               headers=h)
        elif u < 0.55:
            kind, req = "list_recordings", c.get("/api/v1/recordings?limit=20", headers=h)
        elif u < 0.65:
            kind, req = "assets", c.get("/api/v1/assets", headers=h)
        elif u < 0.75:
            kind, req = "trend", c.get(f"/api/v1/assets/{rng.choice(self.assets)}/trend",
                                       headers=h)
        elif u < 0.80:
            kind, req = "spectrum", c.get(
                f"/api/v1/recordings/{rng.choice(self.ids)}/spectrum?max_points=1024", headers=h)
        elif u < 0.90:
            kind, req = "dashboard", c.get("/")
        else:
            kind, req = "healthz", c.get("/healthz")
        t0 = time.perf_counter()
        try:
            r = await req
            ok = 200 <= r.status_code < 300 or (kind == "trend" and r.status_code == 404)
            if not ok:
                self.errors[f"{kind}:{r.status_code}"] += 1
            elif kind == "upload":
                self.ids.append(r.json()["id"])
        except httpx.HTTPError as exc:
            self.errors[f"{kind}:{type(exc).__name__}"] += 1
        self.lat[kind].append(time.perf_counter() - t0)
        self.done_at.append(time.perf_counter())
        self.n += 1

    async def client(self, i: int, t_end: float) -> None:
        rng = random.Random(i)
        async with httpx.AsyncClient(base_url=self.base, timeout=60) as c:
            while time.perf_counter() < t_end and self.n < self.max_requests:
                await self.one(c, self.keys[i], rng)

    async def run(self, clients: int) -> float:
        t0 = time.perf_counter()
        await asyncio.gather(*(self.client(i, t0 + self.seconds) for i in range(clients)))
        return t0


def rss_mb(proc: psutil.Process) -> float:
    total = 0
    for p in [proc, *proc.children(recursive=True)]:
        try:
            total += p.memory_info().rss
        except psutil.NoSuchProcess:
            pass
    return total / 2**20


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--clients", type=int, default=50)
    ap.add_argument("--seconds", type=float, default=60.0)
    ap.add_argument("--max-requests", type=int, default=200_000)
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="gw-load-"))
    port = free_port()
    env = {**os.environ, "PYTHONPATH": str(REPO), "GEARWATCH_DATA_DIR": str(tmp / "data"),
           "GEARWATCH_DATABASE_URL": "", "GEARWATCH_AUTH": "on"}
    env.pop("GEARWATCH_RATE_LIMIT_PER_S", None)  # the default limit stays on
    server = subprocess.Popen([sys.executable, "-m", "app", "serve", "--host", "127.0.0.1",
                               "--port", str(port)], cwd=REPO, env=env,
                              stdout=subprocess.DEVNULL, stderr=open(tmp / "server.log", "wb"),
                              start_new_session=True)
    base = f"http://127.0.0.1:{port}"
    try:
        deadline = time.monotonic() + 90
        while True:
            try:
                if httpx.get(f"{base}/healthz", timeout=1).status_code == 200:
                    break
            except httpx.HTTPError:
                pass
            if time.monotonic() > deadline or server.poll() is not None:
                log = (tmp / "server.log").read_text()[-2000:]
                raise SystemExit(f"server did not start: {log}")
            time.sleep(0.2)
        admin = {"X-API-Key": (tmp / "data" / "admin.key").read_text().strip()}
        keys = [httpx.post(f"{base}/api/v1/apikeys", headers=admin, timeout=10,
                           json={"role": "ingest", "name": f"load-{i}"}).json()["key"]
                for i in range(args.clients)]
        load = Load(base, keys, args.seconds, args.max_requests)
        warm = Load(base, keys[:2], 3.0, 40)
        asyncio.run(warm.run(2))  # warm-up (compile, caches) and a few recordings to read
        load.ids = list(warm.ids)
        load.uploads = warm.uploads + 1
        proc = psutil.Process(server.pid)
        samples: list[tuple[float, float]] = []
        stop = threading.Event()

        def sampler() -> None:
            while not stop.is_set():
                samples.append((time.perf_counter(), rss_mb(proc)))
                stop.wait(1.0)

        th = threading.Thread(target=sampler, daemon=True)
        th.start()
        t0 = asyncio.run(load.run(args.clients))
        elapsed = time.perf_counter() - t0
        stop.set()
        th.join()
        samples.append((time.perf_counter(), rss_mb(proc)))
    finally:
        stop_server(server)
    # nothing lost: every upload the service acknowledged (2xx with an id) is in the database
    acked = set(load.ids)
    with sqlite3.connect(tmp / "data" / "gearwatch.db") as db:
        stored = {row[0] for row in db.execute("SELECT id FROM recordings")}
    lost = sorted(acked - stored)
    print(f"acknowledged uploads {len(acked)}, stored recordings {len(stored)}, acknowledged "
          f"but not stored {len(lost)}{' ' + str(lost[:10]) if lost else ''}")
    n_err = sum(load.errors.values()) + len(lost)
    done = np.array(load.done_at) - t0
    first = int(np.sum(done < 10.0)) / 10.0
    last = int(np.sum(done >= elapsed - 10.0)) / 10.0
    rss = np.array([s[1] for s in samples])
    ts = np.array([s[0] for s in samples]) - t0
    half = ts >= elapsed / 2
    slope = float(np.polyfit(ts[half], rss[half], 1)[0] * 60) if half.sum() >= 3 else float("nan")
    print(f"load: {args.clients} clients, {elapsed:.1f} s, {load.n} requests "
          f"({load.n / elapsed:.1f}/s), {load.uploads} uploads, errors {n_err} "
          f"{dict(load.errors) if n_err else ''}")
    for kind in sorted(load.lat):
        v = np.array(load.lat[kind]) * 1000
        print(f"  {kind:16s} n={v.size:6d}  p50 {np.percentile(v, 50):7.1f} ms  "
              f"p99 {np.percentile(v, 99):7.1f} ms  max {v.max():7.1f} ms")
    print(f"server RSS: start {rss[0]:.1f} MB, end {rss[-1]:.1f} MB, max {rss.max():.1f} MB, "
          f"slope over the second half {slope:+.1f} MB/min")
    marks = [float(rss[int(np.argmin(np.abs(ts - m)))]) for m in np.arange(0, elapsed, 15.0)]
    print("server RSS every 15 s (MB): " + " ".join(f"{m:.0f}" for m in marks))
    print(f"throughput last 10 s / first 10 s: {last:.1f}/{first:.1f} req/s = "
          f"{last / first if first else float('nan'):.2f}x")
    print(json.dumps({"clients": args.clients, "seconds": round(elapsed, 1),
                      "requests": load.n, "uploads": load.uploads, "errors": n_err,
                      "rss_start_mb": round(float(rss[0]), 1),
                      "rss_end_mb": round(float(rss[-1]), 1),
                      "rss_max_mb": round(float(rss.max()), 1),
                      "rss_slope_mb_per_min": round(slope, 2)}))
    return 0 if n_err == 0 else 1


if __name__ == "__main__":
    sys.exit(main())
