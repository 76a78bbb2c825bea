"""What refusals and reads cost the server, against a real uvicorn on loopback:

1. anonymous and bogus-key uploads of 49 MB (bar: 401 within 50 ms). Each is sent over a raw
   socket, the body pushed as fast as the server takes it; the time is from the first byte
   sent to the first byte of the answer, with the body bytes sent by then.
   ``Expect: 100-continue`` shows the same with no body sent at all;
2. ``GET /recordings/{id}/analysis`` of a long recording (``--analysis-mb``, 0 = skip): time
   and the server's peak RSS (``VmHWM``) for the first read, a second read, and six
   concurrent first reads of another recording.

    python bench/bench_refusals.py [--mb 49] [--n 8] [--analysis-mb 46]
"""

from __future__ import annotations

import argparse
import os
import select
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx
from _server import REPO, free_port, start_server, stop_server

BOUNDARY = "gearwatch-bench-refusal"


def start(env: dict[str, str], port: int) -> subprocess.Popen:
    return start_server([sys.executable, "-m", "app", "serve", "--port", str(port)], env, port)


def upload_body(mb: float) -> bytes:
    rows = b"0.000039,1.234567\n" * int(mb * 1e6 / 18)
    return (f"--{BOUNDARY}\r\nContent-Disposition: form-data; name=\"file\"; "
            f"filename=\"big.csv\"\r\nContent-Type: text/csv\r\n\r\n").encode() + \
        b"time_s,accel_m_s2\n" + rows + f"\r\n--{BOUNDARY}--\r\n".encode()


def refused(port: int, body: bytes, key: str | None, expect: bool) -> tuple[float, int, str]:
    """(ms to the first answer byte, body bytes sent by then, status line)."""
    head = (f"POST /api/v1/recordings HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n"
            f"Content-Type: multipart/form-data; boundary={BOUNDARY}\r\n"
            f"Content-Length: {len(body)}\r\n"
            + (f"X-API-Key: {key}\r\n" if key else "")
            + ("Expect: 100-continue\r\n" if expect else "") + "\r\n").encode()
    with socket.create_connection(("127.0.0.1", port)) as s:
        t0 = time.perf_counter()
        s.sendall(head)
        s.setblocking(False)
        view, sent = memoryview(body), 0
        while True:
            want_write = [s] if (sent < len(body) and not expect) else []
            r, w, _ = select.select([s], want_write, [], 30)
            if r:
                ms = (time.perf_counter() - t0) * 1e3
                s.setblocking(True)
                line = s.recv(4096).split(b"\r\n", 1)[0].decode()
                return ms, sent, line
            if w:
                try:
                    sent += s.send(view[sent:sent + (1 << 16)])
                except (BrokenPipeError, ConnectionResetError):
                    continue
            if not r and not w:
                return float("inf"), sent, "timeout"


def gear_csv(mb: float, seed: int) -> bytes:
    """A gear-mesh-like CSV of about ``mb`` MB (2628 Hz mesh at 25.6 kHz, noise)."""
    import numpy as np

    n = int(mb * 1e6 / 19)
    fs, fm = 25600.0, 2628.0
    t = np.arange(n) / fs
    rng = np.random.default_rng(seed)
    x = 10 * np.sin(2 * np.pi * fm * t) + np.sin(2 * np.pi * (fm + 73) * t) + rng.normal(0, 1, n)
    body = "\n".join(f"{a:.6f},{b:.5f}" for a, b in zip(t, x, strict=True))
    return ("time_s,accel_m_s2\n" + body + "\n").encode()


def vm(pid: int, field: str) -> float:
    """A /proc/PID/status figure in MB (VmRSS, VmHWM)."""
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith(field + ":"):
            return int(line.split()[1]) / 1024
    return float("nan")


def upload_long(port: int, pid: int, key: str, mb: float) -> list[int]:
    ids = []
    with httpx.Client(base_url=f"http://127.0.0.1:{port}", timeout=600) as c:
        for seed in (1, 2):
            data = gear_csv(mb, seed)
            r = c.post("/api/v1/recordings", headers={"X-API-Key": key}, data={"rpm": "4380"},
                       files={"file": (f"long{seed}.csv", data, "text/csv")})
            if r.status_code not in (200, 201):
                raise SystemExit(f"analysis  : upload failed {r.status_code} {r.text[:200]}")
            ids.append(r.json()["id"])
    print(f"analysis  : 2 recordings of {len(data) / 1e6:.1f} MB, {r.json()['n_samples']} "
          f"samples uploaded; server peak RSS {vm(pid, 'VmHWM'):.0f} MB (the uploads' own "
          "analysis); server restarted")
    return ids


def analysis_reads(port: int, pid: int, key: str, ids: list[int]) -> None:
    import threading

    url = f"http://127.0.0.1:{port}"
    h = {"X-API-Key": key}
    print(f"analysis  : fresh server RSS {vm(pid, 'VmRSS'):.0f} MB")
    with httpx.Client(base_url=url, timeout=600) as c:
        for label in ("first read", "second read"):
            t0 = time.perf_counter()
            r = c.get(f"/api/v1/recordings/{ids[0]}/analysis", headers=h)
            body = r.json()
            print(f"analysis  : {label:12s} {r.status_code} in {time.perf_counter() - t0:.2f} s, "
                  f"{body.get('samples_analysed')} of {body.get('samples_total')} samples; "
                  f"server peak RSS {vm(pid, 'VmHWM'):.0f} MB")
    Path(f"/proc/{pid}/clear_refs").write_text("5")
    codes: list[int] = []

    def read() -> None:
        with httpx.Client(base_url=url, timeout=600) as c6:
            codes.append(c6.get(f"/api/v1/recordings/{ids[1]}/analysis", headers=h)
                         .status_code)

    t0 = time.perf_counter()
    th = [threading.Thread(target=read) for _ in range(6)]
    for t in th:
        t.start()
    for t in th:
        t.join()
    print(f"analysis  : 6 concurrent first reads {codes} in {time.perf_counter() - t0:.2f} s; "
          f"server peak RSS {vm(pid, 'VmHWM'):.0f} MB")


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--mb", type=float, default=49.0)
    ap.add_argument("--n", type=int, default=8)
    ap.add_argument("--analysis-mb", type=float, default=46.0)
    a = ap.parse_args()
    la = os.getloadavg()
    print(f"load average (1, 5, 15 min): {la[0]:.1f} {la[1]:.1f} {la[2]:.1f} on "
          f"{os.cpu_count()} CPUs (other work on the machine inflates every figure)")
    tmp = Path(tempfile.mkdtemp(prefix="gw-bench-refusal-"))
    env = {**os.environ, "GEARWATCH_DATA_DIR": str(tmp / "data"), "GEARWATCH_DATABASE_URL": "",
           "GEARWATCH_AUTH": "on", "PYTHONPATH": str(REPO)}
    body = upload_body(a.mb)
    port = free_port()
    srv = start(env, port)
    worst = 0.0
    try:
        for label, key, expect in (("anonymous", None, False),
                                   ("bogus key", "gw_0123456789ab_" + "x" * 32, False),
                                   ("anonymous, Expect: 100-continue", None, True)):
            runs = [refused(port, body, key, expect) for _ in range(a.n)]
            ms = [r[0] for r in runs]
            worst = max(worst, *ms)
            print(f"{label:32s}: {runs[0][2]!r}; {len(body) / 1e6:.1f} MB upload answered in "
                  f"p50 {statistics.median(ms):.1f} ms, max {max(ms):.1f} ms over {a.n}; body "
                  f"bytes sent before the answer (into socket buffers): max "
                  f"{max(r[1] for r in runs) / 1e6:.2f} MB")
        if a.analysis_mb > 0:
            key = (tmp / "data" / "admin.key").read_text().strip()
            ids = upload_long(port, srv.pid, key, a.analysis_mb)
            stop_server(srv)
            srv = start(env, port)
            analysis_reads(port, srv.pid, key, ids)
    finally:
        stop_server(srv)
    print(f"verdict: {'PASS' if worst <= 50 else 'FAIL'} (worst {worst:.1f} ms; bar 50 ms)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
