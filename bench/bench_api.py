"""Load generator on loopback against a real uvicorn: the REST acceptance figures of issue 7.

Diagnoses a 2 s / 25.6 kHz CSV (time_s,accel_m_s2; a mesh tone at 2628 Hz with pinion and wheel
sidebands and noise, written here) through ``POST /api/v1/recordings``:
  1. one client, sequential: p50 latency (bar 40 ms);
  2. 8 concurrent clients: recordings/s (bar 40/s), p99 (bar 300 ms), errors (bar 0);
  3. ``gearwatch batch`` over 1000 files (bar 60 s).
Baselines measured in the same run: the in-process analysis (read + diagnose) of the same file,
and a ``GET /healthz`` round trip, so the printed ratios show what HTTP + storage add. The
refine jobs of the warm-up uploads (local signatures at the bench's operating point, once) are
waited for before measuring: the steady state, where uploads at a known point are refined from
the cache; the jobs the measured uploads queue are counted.

    .venv/bin/python bench/bench_api.py [--n-batch 1000] [--workers 2]
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import httpx
import numpy as np
from _server import REPO, free_port, start_server, stop_server

FS_HZ, SECONDS, RPM, TORQUE = 25600.0, 2.0, 4380.0, 100.0
TEETH_PINION, TEETH_WHEEL = 36, 90


def make_csv(seed: int = 0) -> bytes:
    """A 2 s gear-mesh-like test recording (line of sight: not a physics result)."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(FS_HZ * SECONDS)) / FS_HZ
    fp = RPM / 60
    fm, fw = fp * TEETH_PINION, fp * TEETH_PINION / TEETH_WHEEL
    x = 10 * np.sin(2 * np.pi * fm * t) + 3 * np.sin(2 * np.pi * 2 * fm * t + 0.7)
    for fs_, a in ((fp, 1.0), (fw, 0.6)):
        x += a * (np.sin(2 * np.pi * (fm + fs_) * t) + np.sin(2 * np.pi * (fm - fs_) * t))
    x += rng.normal(0, 1.0, t.size)
    lines = [f"{a:.7f},{b:.6f}" for a, b in zip(t, x, strict=True)]
    return ("time_s,accel_m_s2\n" + "\n".join(lines) + "\n").encode()


def variant(base: bytes, i: int) -> bytes:
    """A distinct file for each ``i`` < 1e6 (another content hash): two samples moved by at
    most 1 mm/s^2, otherwise the same signal."""
    head, first, second, rest = base.split(b"\n", 3)
    lines = []
    for line, k in ((first, i % 1000), (second, i // 1000)):
        t0, a0 = line.split(b",")
        lines.append(t0 + b"," + (b"%.6f" % (float(a0) + k * 1e-6)))
    return b"\n".join([head, *lines, rest])


def pct(xs: list[float], q: float) -> float:
    return float(np.percentile(np.asarray(xs), q))


def start(env: dict[str, str], port: int, workers: int) -> subprocess.Popen:
    return start_server([str(REPO / ".venv/bin/gearwatch"), "serve", "--port", str(port),
                         "--workers", str(workers)], env, port)


SERVER_MS: list[float] = []
REFINE_JOBS: list[str] = []  # the refine jobs the uploads queued (X-Refine-Job)


def wait_jobs(c: httpx.Client, key: str, ids: list[str], timeout_s: float = 300.0) -> str:
    """Wait until the jobs ``ids`` have ended; their statuses, counted, as text."""
    t_end = time.monotonic() + timeout_s
    status: dict[str, str] = {}
    while time.monotonic() < t_end:
        for j in ids:
            if status.get(j) not in ("done", "failed"):
                r = c.get(f"/api/v1/jobs/{j}", headers={"X-API-Key": key})
                status[j] = r.json().get("status", "?") if r.status_code == 200 else "?"
        if all(v in ("done", "failed") for v in status.values()):
            break
        time.sleep(0.5)
    counts: dict[str, int] = {}
    for v in status.values():
        counts[v] = counts.get(v, 0) + 1
    return ", ".join(f"{n} {k}" for k, n in sorted(counts.items()))


BOUNDARY = "gearwatch-bench-3f9a1c"


def multipart(fields: dict[str, str], filename: str, data: bytes) -> bytes:
    """The multipart/form-data body of one upload, encoded with one join: httpx's own
    encoder costs the load generator ~1-2 ms of the 2 shared cores per 1 MB request."""
    head = b"".join(
        f'--{BOUNDARY}\r\nContent-Disposition: form-data; name="{k}"\r\n\r\n{v}\r\n'.encode()
        for k, v in fields.items())
    part = (f'--{BOUNDARY}\r\nContent-Disposition: form-data; name="file"; '
            f'filename="{filename}"\r\nContent-Type: text/csv\r\n\r\n').encode()
    return b"".join((head, part, data, f"\r\n--{BOUNDARY}--\r\n".encode()))


def post(c: httpx.Client, key: str, data: bytes, i: int) -> tuple[float, int, str]:
    t0 = time.perf_counter()
    body = multipart({"rpm": str(RPM), "torque_nm": str(TORQUE), "asset": f"BENCH-{i % 8}"},
                     f"b{i}.csv", data)
    r = c.post("/api/v1/recordings", content=body,
               headers={"X-API-Key": key,
                        "Content-Type": f"multipart/form-data; boundary={BOUNDARY}"})
    dt_ = time.perf_counter() - t0
    if r.headers.get("x-refine-job"):
        REFINE_JOBS.append(r.headers["x-refine-job"])
    st = r.headers.get("server-timing", "")
    if st.startswith("app;dur="):
        SERVER_MS.append(float(st[8:]))
    return dt_, r.status_code, r.text[:200]


def run_clients(url: str, key: str, base: bytes, clients: int, per: int, offset: int
                ) -> tuple[list[float], list[str], float]:
    """``clients`` threads, each on its own connection, each posting ``per`` new variants of
    ``base`` (numbered from ``offset``); their latencies, the texts of the non-201 answers and
    the wall time of the whole."""
    lat: list[float] = []
    errs: list[str] = []
    lock = threading.Lock()

    def client(k: int) -> None:
        with httpx.Client(base_url=url, timeout=60) as c:
            for j in range(per):
                i = offset + k * per + j
                dt_, code, text = post(c, key, variant(base, i), i)
                with lock:
                    lat.append(dt_)
                    if code != 201:
                        errs.append(f"{code} {text}")

    t0 = time.perf_counter()
    ts = [threading.Thread(target=client, args=(k,)) for k in range(clients)]
    for t in ts:
        t.start()
    for t in ts:
        t.join()
    return lat, errs, time.perf_counter() - t0


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n-single", type=int, default=60)
    ap.add_argument("--n-concurrent", type=int, default=240)
    ap.add_argument("--clients", type=int, default=8)
    ap.add_argument("--n-batch", type=int, default=1000)
    ap.add_argument("--workers", type=int, default=2, help="uvicorn workers / batch processes")
    ap.add_argument("--database-url", default="",
                    help="default: a fresh sqlite file; e.g. postgresql+psycopg://...")
    a = ap.parse_args()

    base = make_csv()
    la = os.getloadavg()
    print(f"load average (1, 5, 15 min) at start: {la[0]:.1f} {la[1]:.1f} {la[2]:.1f} "
          f"on {os.cpu_count()} CPUs (other work on the machine inflates every figure)")
    print(f"recording: {SECONDS:g} s at {FS_HZ:g} Hz, {len(base) / 1e6:.2f} MB CSV")
    tmp = Path(tempfile.mkdtemp(prefix="gw-bench-"))
    env = {**os.environ, "GEARWATCH_DATA_DIR": str(tmp / "data"),
           "GEARWATCH_DATABASE_URL": a.database_url,
           "GEARWATCH_AUTH": "on"}
    # the real diagnosis matches wear against the reference library: build it first (as
    # `make run` does), so the server measures that path and not "condition unknown"
    t0 = time.perf_counter()
    lb = subprocess.run([str(REPO / ".venv/bin/gearwatch"), "library", "build"], env=env,
                        cwd=REPO, capture_output=True, text=True)
    if lb.returncode != 0:
        print("library build failed:", lb.stderr[-1000:])
        return 1
    print(f"library   : built for the bench database in {time.perf_counter() - t0:.1f} s")
    # the in-process baseline reads the same (bench) database and library as the server
    os.environ.update({k: env[k] for k in ("GEARWATCH_DATA_DIR", "GEARWATCH_DATABASE_URL")})
    # baseline 1: the analysis alone, in process
    from app.services.analysis import gearbox_for
    from app.services.ingest import IngestParams, analyse

    params, gb = IngestParams(rpm=RPM, torque_nm=TORQUE), None
    warm = analyse(base, filename="w.csv", params=params, geometry=gb)  # warm up (numba)
    tin = []
    for i in range(20):
        t0 = time.perf_counter()
        analyse(variant(base, i), filename="w.csv", params=params, geometry=gb)
        tin.append(time.perf_counter() - t0)
    inproc = statistics.median(tin)
    del gearbox_for
    print(f"baseline  in-process read+diagnose p50 {inproc * 1e3:.1f} ms (wear matched: "
          f"{warm.diagnosis.get('wear_mm') is not None})")

    port = free_port()
    srv = start(env, port, a.workers)
    ok = True
    try:
        key = (tmp / "data" / "admin.key").read_text().strip()
        url = f"http://127.0.0.1:{port}"
        with httpx.Client(base_url=url, timeout=60) as c:
            th = []
            for _ in range(50):
                t0 = time.perf_counter()
                c.get("/healthz")
                th.append(time.perf_counter() - t0)
            hz = statistics.median(th)
            print(f"baseline  GET /healthz p50 {hz * 1e3:.2f} ms")
            for i in range(4):  # warm every worker
                post(c, key, variant(base, 100000 + i), i)
            # the steady state of a depot: the refine jobs of the first uploads simulate the
            # local signatures at the bench's operating point (seconds, once); later uploads
            # there are refined from that cache in the upload and queue no job
            t0 = time.perf_counter()
            ended = wait_jobs(c, key, list(REFINE_JOBS))
            print(f"warm-up   : {len(REFINE_JOBS)} refine job(s) of the warm-up uploads ended in "
                  f"{time.perf_counter() - t0:.1f} s ({ended or 'none queued'})")
            REFINE_JOBS.clear()
            # and every API process's first upload at the point, over fresh connections (a
            # keep-alive client stays on one process): each loads the cached signatures from
            # disk and calibrates its matcher and observability map once
            warm_lat, _, _ = run_clients(url, key, base, 2 * a.workers + 2, 2, 200000)
            print(f"warm-up   : {len(warm_lat)} uploads at the cached point over fresh "
                  f"connections, slowest {max(warm_lat) * 1e3:.0f} ms (each process's first "
                  f"load of the cached signatures); refine jobs they queued: {len(REFINE_JOBS)}")
            wait_jobs(c, key, list(REFINE_JOBS))
            REFINE_JOBS.clear()
            dg = c.get("/api/v1/recordings", headers={"X-API-Key": key},
                       params={"limit": 1}).json()["items"][0]["diagnosis"]
            print(f"server    : wear matched against the library: {dg['wear_mm'] is not None}"
                  f" (wear_mm {dg['wear_mm']}, condition {dg['condition']!r})")
            lat, errs = [], 0
            for i in range(a.n_single):
                dt_, code, _ = post(c, key, variant(base, i), i)
                lat.append(dt_)
                errs += code != 201
        p50 = pct(lat, 50)
        print(f"1 client   : p50 {p50 * 1e3:.1f} ms  p99 {pct(lat, 99) * 1e3:.1f} ms  "
              f"errors {errs}  (bar p50 <= 40 ms: {'PASS' if p50 <= 0.040 else 'FAIL'}; "
              f"{p50 / inproc:.2f}x the in-process analysis)")
        print(f"             refine jobs queued by these uploads: {len(REFINE_JOBS)}")
        REFINE_JOBS.clear()
        ok &= p50 <= 0.040 and errs == 0

        SERVER_MS.clear()
        lat_c, errs_c, wall = run_clients(url, key, base, a.clients,
                                          a.n_concurrent // a.clients, 10000)
        rate, p99 = len(lat_c) / wall, pct(lat_c, 99)
        print(f"{a.clients} clients  : {rate:.1f} recordings/s  p50 {pct(lat_c, 50) * 1e3:.1f} ms"
              f"  p99 {p99 * 1e3:.1f} ms  errors {len(errs_c)}  (bars >= 40/s, p99 <= 300 ms, "
              f"0 errors: {'PASS' if rate >= 40 and p99 <= 0.3 and not errs_c else 'FAIL'}; "
              f"{rate * inproc:.2f}x one in-process analyser)")
        print(f"             time inside the app (Server-Timing): p50 {pct(SERVER_MS, 50):.1f} ms"
              f"  p99 {pct(SERVER_MS, 99):.1f} ms; refine jobs queued: {len(REFINE_JOBS)}")
        if errs_c:
            print("   first error:", errs_c[0])
        ok &= rate >= 40 and p99 <= 0.3 and not errs_c
    finally:
        stop_server(srv)

    inbox = tmp / "inbox"
    inbox.mkdir()
    side = json.dumps({"rpm": RPM, "torque_nm": TORQUE, "asset": "BATCH-1"})
    for i in range(a.n_batch):
        (inbox / f"r{i:05d}.csv").write_bytes(variant(base, 500000 + i))
        (inbox / f"r{i:05d}.csv.json").write_text(side)
    t0 = time.perf_counter()
    out = subprocess.run([str(REPO / ".venv/bin/gearwatch"), "batch", str(inbox), "--json",
                          "--workers", str(a.workers)], env=env, cwd=REPO, capture_output=True,
                         text=True)
    wall = time.perf_counter() - t0
    if out.returncode != 0:
        print("batch failed:", out.stderr[-1000:])
        return 1
    rep = json.loads(out.stdout)
    print(f"batch      : {rep['processed']} of {a.n_batch} recordings in {wall:.1f} s "
          f"({rep['processed'] / wall:.1f}/s; bar <= 60 s for 1000: "
          f"{'PASS' if wall <= 60 and rep['processed'] == a.n_batch else 'FAIL'}; "
          f"{wall / (a.n_batch * inproc):.2f}x the serial in-process analysis time)")
    ok &= wall <= 60 and rep["processed"] == a.n_batch
    la = os.getloadavg()
    print(f"load average at end: {la[0]:.1f} {la[1]:.1f} {la[2]:.1f}")
    print("ALL BARS MET" if ok else "SOME BARS NOT MET")
    return 0


if __name__ == "__main__":
    sys.exit(main())
