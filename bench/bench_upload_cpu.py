"""Server CPU per upload: CPU-seconds the service's processes spend on each upload.

Latency on a shared 2-core machine moves with whatever else runs; the CPU time the server's
processes use for a fixed number of uploads does not (much). This starts the service as
``bench/bench_api.py`` does (``gearwatch serve --workers 2``, sqlite, auth on), sends
``--n`` uploads of the bench_api recording from ``--clients`` clients, waits until the
background jobs they queued (the ``refine`` job) are done or ``--job-wait`` passes, and
prints the CPU (user + system, from ``/proc``) per upload of the uvicorn workers and of the
job processes, separately, with the load average. ``--strace`` counts the workers' fsync /
fdatasync calls per upload instead (strace slows the run: its CPU figures are not comparable).

The reference library must exist for the server to match wear (what bench_api measures):
``--template DIR`` copies a data directory that has it (``gearwatch library build`` run into
it once, ~10 min on 2 cores); without one it is built here first.

    .venv/bin/python bench/bench_upload_cpu.py --template /tmp/gw-tpl [--n 60] [--clients 1]
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx

sys.path.insert(0, str(Path(__file__).resolve().parent))
from bench_api import REPO, free_port, make_csv, post, run_clients, start, variant  # noqa: E402

TICK = os.sysconf("SC_CLK_TCK")


def _proc(pid: int) -> tuple[int, int, float] | None:
    """(ppid, session id, CPU seconds user+system) of a live process."""
    try:
        raw = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    f = raw[raw.rindex(")") + 2:].split()
    return int(f[1]), int(f[3]), (int(f[11]) + int(f[12])) / TICK


def tree_cpu(root: int) -> dict[str, float]:
    """CPU seconds by role of every process in ``root``'s session: ``master`` (root),
    ``workers`` (its children: uvicorn workers), ``jobs`` (deeper: job processes)."""
    procs = {}
    for d in os.listdir("/proc"):
        if d.isdigit() and (p := _proc(int(d))) is not None and p[1] == root:
            procs[int(d)] = p
    out = {"master": 0.0, "workers": 0.0, "jobs": 0.0}
    for pid, (ppid, _sid, cpu) in procs.items():
        role = "master" if pid == root else "workers" if ppid == root else "jobs"
        out[role] += cpu
    return out


def role_pids(root: int) -> dict[str, list[int]]:
    """The pids of the uvicorn workers and of the job processes (as :func:`tree_cpu`)."""
    out: dict[str, list[int]] = {"workers": [], "jobs": []}
    for d in os.listdir("/proc"):
        if d.isdigit() and (p := _proc(int(d))) is not None and p[1] == root \
                and int(d) != root:
            out["workers" if p[0] == root else "jobs"].append(int(d))
    return out


def pending_jobs(url: str, key: str) -> int:
    jobs = httpx.get(f"{url}/api/v1/jobs", headers={"X-API-Key": key},
                     params={"limit": 1000}, timeout=30).json()
    return sum(j["status"] in ("queued", "running") for j in jobs)


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=60)
    ap.add_argument("--clients", type=int, default=1)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--template", type=Path, default=None,
                    help="data directory with the reference library built (copied)")
    ap.add_argument("--job-wait", type=float, default=120.0,
                    help="seconds to wait for the queued jobs after the uploads")
    ap.add_argument("--strace", action="store_true", help="count fsyncs instead of CPU")
    ap.add_argument("--py-spy", type=Path, default=None, metavar="DIR",
                    help="also record py-spy profiles (raw) of the threads holding the GIL")
    ap.add_argument("--py-spy-idle", action="store_true",
                    help="with --py-spy: every thread, waiting ones too (wall time)")
    ap.add_argument("--env", action="append", default=[], help="KEY=VALUE for the server")
    a = ap.parse_args()

    tmp = Path(tempfile.mkdtemp(prefix="gw-cpu-"))
    data = tmp / "data"
    env = {**os.environ, "GEARWATCH_DATA_DIR": str(data), "GEARWATCH_DATABASE_URL": "",
           "GEARWATCH_AUTH": "on", **dict(kv.split("=", 1) for kv in a.env)}
    if a.template is not None:
        shutil.copytree(a.template, data)
    else:
        subprocess.run([str(REPO / ".venv/bin/gearwatch"), "library", "build"], env=env,
                       cwd=REPO, check=True, capture_output=True)
    base = make_csv()
    la0 = os.getloadavg()
    port = free_port()
    srv = start(env, port, a.workers)
    url = f"http://127.0.0.1:{port}"
    try:
        key = (data / "admin.key").read_text().strip()
        with httpx.Client(base_url=url, timeout=60) as c:
            for i in range(2 * a.workers):  # warm every worker
                post(c, key, variant(base, 900000 + i), i)
        t_w, cpu_w = time.monotonic(), tree_cpu(srv.pid)
        while pending_jobs(url, key) and time.monotonic() - t_w < a.job_wait:
            time.sleep(0.5)  # the warm-up's refinements (the first simulates its point)
        warm = (time.monotonic() - t_w, tree_cpu(srv.pid)["jobs"] - cpu_w["jobs"])
        tracers = []
        if a.strace:
            for role, pids in role_pids(srv.pid).items():
                cmd = ["strace", "-f", "-c", "-o", str(tmp / f"strace-{role}.txt"),
                       "-e", "trace=fsync,fdatasync,rename,openat,pwrite64"]
                for pid in pids:
                    cmd += ["-p", str(pid)]
                tracers.append(subprocess.Popen(cmd, stderr=subprocess.DEVNULL))
            time.sleep(1.0)
        if a.py_spy is not None:
            a.py_spy.mkdir(parents=True, exist_ok=True)
            for role, pids in role_pids(srv.pid).items():
                for pid in pids:
                    tracers.append(subprocess.Popen(
                        [str(Path(sys.executable).parent / "py-spy"), "record", "--nonblocking",
                         "--idle" if a.py_spy_idle else "--gil", "-r", "200", "-f", "raw",
                         "-o", str(a.py_spy / f"{role}-{pid}.txt"), "-p", str(pid)],
                        stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL))
            time.sleep(2.0)
        cpu0 = tree_cpu(srv.pid)
        lat, errs, wall = run_clients(url, key, base, a.clients, a.n // a.clients, 0)
        cpu1 = tree_cpu(srv.pid)
        t_w = time.monotonic()
        while (left := pending_jobs(url, key)) and time.monotonic() - t_w < a.job_wait:
            time.sleep(0.5)
        cpu2 = tree_cpu(srv.pid)
        for tracer in tracers:
            tracer.send_signal(signal.SIGINT)
            tracer.wait(timeout=30)
    finally:
        os.killpg(srv.pid, signal.SIGTERM)
        srv.wait(timeout=30)
    n = len(lat)
    la1 = os.getloadavg()
    lat.sort()
    print(f"load average at start {la0[0]:.1f}, at end {la1[0]:.1f}; {n} uploads from "
          f"{a.clients} client(s) in {wall:.1f} s ({n / wall:.1f}/s), p50 "
          f"{lat[n // 2] * 1e3:.1f} ms, errors {len(errs)} {errs[:1]}")
    print(f"warm-up: its {2 * a.workers} refine jobs took {warm[0]:.1f} s and {warm[1]:.1f} "
          "CPU-s in the job processes (the first job of each simulates the operating point)")
    if a.strace:
        for role in ("workers", "jobs"):
            print(f"--- {role}:", (tmp / f"strace-{role}.txt").read_text())
        print(f"(calls above are for {n} uploads)")
    else:
        w = (cpu1["workers"] - cpu0["workers"]) / n * 1e3
        m = (cpu1["master"] - cpu0["master"]) / n * 1e3
        jd = (cpu1["jobs"] - cpu0["jobs"]) / n * 1e3
        jt = (cpu2["jobs"] - cpu0["jobs"]) / n * 1e3
        print(f"server CPU per upload: uvicorn workers {w:.1f} ms, master {m:.1f} ms; "
              f"job processes {jd:.1f} ms during the uploads, {jt:.1f} ms until the queue "
              f"was empty ({left} jobs still pending)")
    shutil.rmtree(tmp, ignore_errors=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
