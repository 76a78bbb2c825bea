"""First load of every dashboard page in Debian's chromium against a real uvicorn on loopback.

A 2 s / 25.6 kHz recording (mesh tone at 2628 Hz with pinion sidebands and noise, written here)
is uploaded to a fresh service (temporary sqlite); then each page is opened in a new browser
context (empty cache, signed in) and timed from navigation until the network is idle and every
plot the page draws is on screen. Prints one line per page (median of ``--runs``) and whether it
meets the 1.5 s bar. (That no page requests anything off 127.0.0.1 is the browser tests' job.)

It cannot hang: the service runs in its own process group with its output in a log file (a job
process it left behind once held this script's stdout open, so a caller reading that pipe
waited for a refine job nobody needed), the group is ended at the close, every step has a
deadline, and a load that misses it is reported as such and the run goes on.

    .venv/bin/python bench/bench_pages.py [--runs 3]
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import os
import signal
import socket
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from urllib.parse import urlsplit

import httpx
import numpy as np

REPO = Path(__file__).resolve().parent.parent
CHROMIUM = "/usr/bin/chromium"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking"]
FS_HZ, SECONDS, RPM = 25600.0, 2.0, 4380.0
BAR_S = 1.5  # first load of a page, issue acceptance
STEP_S = 120.0  # start-up, the upload: longer than this is a failure, not a figure
LOAD_S = 60.0  # one page load (each Playwright step)
# page -> what says it is drawn (CSS selector that must exist)
PAGES = {
    "/fleet.html": "#trend-features svg.svgplot",  # the last of its two trends (inline SVG)
    "/": "#fields",
    "/recording.html?id={rid}": "main[data-plots=drawn] #phase .main-svg",  # all 8 drawn
    "/context.html?id={rid}": "#head .note, #ctx-rms .main-svg",
    "/gearbox.html": "#gearbox-form",
    "/batch.html": "#runs .note, #runs section",
    "/calibration.html?id={rid}": "#cal-form",
    "/model.html": "#backlash .main-svg",
    "/signin.html": "#signin",
    "/docs": ".opblock-summary-path",
}


def make_csv() -> bytes:
    t = np.arange(int(FS_HZ * SECONDS)) / FS_HZ
    fm, fp = RPM / 60 * 36, RPM / 60
    x = (np.sin(2 * np.pi * fm * t) * (1 + 0.3 * np.cos(2 * np.pi * fp * t))
         + 0.05 * np.random.default_rng(0).standard_normal(t.size))
    buf = io.StringIO()
    buf.write("time_s,accel_m_s2\n")
    np.savetxt(buf, np.column_stack([t, x]), fmt="%.8g", delimiter=",")
    return buf.getvalue().encode()


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def start_service(data: Path) -> tuple[subprocess.Popen, str, str]:
    """A uvicorn on a free loopback port over a fresh sqlite; (process, url, admin key)."""
    env = dict(os.environ, GEARWATCH_DATA_DIR=str(data), GEARWATCH_AUTH="on",
               GEARWATCH_DATABASE_URL=f"sqlite:///{data / 'bench.db'}",
               GEARWATCH_INBOX_DIR="")
    key = json.loads(subprocess.run(
        [sys.executable, "-m", "app", "apikey", "create", "--role", "admin", "--json"],
        env=env, cwd=REPO, capture_output=True, text=True, check=True,
        timeout=STEP_S).stdout)["key"]
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    log = open(data / "uvicorn.log", "wb")  # noqa: SIM115 - the child holds it; closed by exit
    proc = subprocess.Popen([sys.executable, "-m", "uvicorn", "app.main:create_app",
                             "--factory", "--host", "127.0.0.1", "--port", str(port),
                             "--log-level", "warning"], env=env, cwd=REPO,
                            stdin=subprocess.DEVNULL, stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True)
    deadline = time.monotonic() + STEP_S
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError("the service exited at start-up:\n"
                               + (data / "uvicorn.log").read_text()[-2000:])
        with contextlib.suppress(httpx.HTTPError):
            if httpx.get(f"{url}/healthz", timeout=1).status_code == 200:
                return proc, url, key
        time.sleep(0.2)
    stop_service(proc)
    raise RuntimeError(f"the service did not answer /healthz within {STEP_S:g} s:\n"
                       + (data / "uvicorn.log").read_text()[-2000:])


def stop_service(proc: subprocess.Popen) -> None:
    """End the service and every process it started (its job workers) by process group."""
    for sig, wait_s in ((signal.SIGTERM, 15), (signal.SIGKILL, 5)):
        with contextlib.suppress(ProcessLookupError):
            os.killpg(proc.pid, sig)
        try:
            proc.wait(timeout=wait_s)
            break
        except subprocess.TimeoutExpired:
            continue
    with contextlib.suppress(ProcessLookupError):
        os.killpg(proc.pid, signal.SIGKILL)  # workers that outlived the service


def first_load(browser, url: str, key: str, ready: str, block: bool) -> float:
    """Seconds from navigation to the later of: what the page draws is there, its last
    response ended (a fresh context: cold cache, signed in)."""
    ctx = browser.new_context(viewport={"width": 1280, "height": 800})
    ctx.set_default_timeout(LOAD_S * 1000)
    try:
        ctx.add_init_script(f"sessionStorage.setItem('gearwatch.apiKey', {json.dumps(key)});")
        if block:
            ctx.route("**/*", lambda rt: rt.continue_()
                      if urlsplit(rt.request.url).hostname == "127.0.0.1"
                      or rt.request.url.startswith(("data:", "blob:")) else rt.abort())
        page = ctx.new_page()
        page.goto(url, wait_until="load")
        page.locator(ready).first.wait_for()
        ready_ms = page.evaluate("performance.now()")
        page.wait_for_load_state("networkidle")
        last_ms = page.evaluate("Math.max(0, ...performance.getEntriesByType('resource')"
                                ".map((e) => e.responseEnd))")
        return max(ready_ms, last_ms) / 1000.0
    finally:
        ctx.close()


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--runs", type=int, default=3, help="loads per page (median printed)")
    ap.add_argument("--block", action="store_true",
                    help="route every request through Playwright, aborting those off 127.0.0.1 "
                         "(the browser tests do; it adds Playwright's own copying to each load)")
    args = ap.parse_args()
    from playwright.sync_api import Error as PlaywrightError
    from playwright.sync_api import sync_playwright

    with tempfile.TemporaryDirectory() as tmp:
        proc, url, key = start_service(Path(tmp))
        try:
            with httpx.Client(base_url=url, headers={"X-API-Key": key}, timeout=STEP_S) as c:
                c.post("/api/v1/assets", json={"asset": "GB-BENCH", "train": "T1", "car": "C1"})
                r = c.post("/api/v1/recordings", files={"file": ("bench.csv", make_csv(),
                                                                 "text/csv")},
                           data={"rpm": str(RPM), "torque_nm": "100", "asset": "GB-BENCH"})
                r.raise_for_status()
                rid = r.json()["id"]
            print(f"service at {url}; recording {rid}: {SECONDS:g} s at {FS_HZ:g} Hz; "
                  f"median of {args.runs} first loads per page (cold cache)", flush=True)
            worst, failed = 0.0, []
            with sync_playwright() as pw:
                browser = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
                for path, ready in PAGES.items():
                    times = []
                    for _ in range(args.runs):
                        try:
                            times.append(first_load(browser, url + path.format(rid=rid), key,
                                                    ready, args.block))
                        except PlaywrightError as exc:  # a timeout: say so, go on
                            failed.append(path)
                            print(f"{path.format(rid=rid):28s} did not finish loading within "
                                  f"{LOAD_S:g} s: {str(exc).splitlines()[0]}", flush=True)
                            break
                    if len(times) < args.runs:
                        continue
                    med = statistics.median(times)
                    worst = max(worst, med)
                    print(f"{path.format(rid=rid):28s} first load {med:6.2f} s "
                          f"(min {min(times):.2f} s)  "
                          f"{'ok' if med <= BAR_S else 'OVER the 1.5 s bar'}", flush=True)
                browser.close()
            print(f"worst page {worst:.2f} s (bar {BAR_S} s)"
                  + (f"; NOT LOADED: {', '.join(failed)}" if failed else "")
                  + f"; load average {os.getloadavg()[0]:.1f}: figures include whatever else "
                  "the machine was running")
        finally:
            stop_service(proc)
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
