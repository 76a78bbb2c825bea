"""Browser-test fixtures: a real uvicorn on 127.0.0.1 (random port, temporary sqlite and data
dir), an admin API key, Debian's chromium through Playwright, and a page that records every
request and console error so tests can assert nothing leaves 127.0.0.1."""

from __future__ import annotations

import contextlib
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from urllib.parse import urlsplit

import httpx
import pytest

REPO = Path(__file__).resolve().parents[2]
CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking"]
PAGES = ("/", "/signin.html", "/recording.html", "/context.html", "/fleet.html", "/model.html",
         "/calibration.html", "/gearbox.html", "/batch.html")


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@dataclass
class LiveServer:
    url: str
    admin_key: str
    env: dict[str, str]

    def client(self) -> httpx.Client:
        return httpx.Client(base_url=self.url, headers={"X-API-Key": self.admin_key}, timeout=60)

    def has_route(self, method: str, path: str) -> bool:
        spec = httpx.get(f"{self.url}/openapi.json", timeout=10).json()
        return method.lower() in spec.get("paths", {}).get(path, {})


@contextlib.contextmanager
def serve(data: Path) -> Iterator[LiveServer]:
    """A real uvicorn with its own sqlite and data dir under ``data`` and an admin key."""
    env = dict(os.environ, GEARWATCH_DATA_DIR=str(data),
               GEARWATCH_DATABASE_URL=f"sqlite:///{data / 'test.db'}", GEARWATCH_AUTH="on",
               GEARWATCH_INBOX_DIR="")
    created = subprocess.run([sys.executable, "-m", "app", "apikey", "create", "--role", "admin",
                              "--json"], env=env, cwd=REPO, capture_output=True, text=True,
                             timeout=120, check=True)
    key = json.loads(created.stdout)["key"]
    port = _free_port()
    log = open(data / "uvicorn.log", "w")  # noqa: SIM115 - closed below
    proc = subprocess.Popen([sys.executable, "-m", "uvicorn", "app.main:create_app", "--factory",
                             "--host", "127.0.0.1", "--port", str(port), "--log-level", "warning"],
                            env=env, cwd=REPO, stdout=log, stderr=subprocess.STDOUT,
                            start_new_session=True)  # its job pool goes with it (killpg below)
    url = f"http://127.0.0.1:{port}"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline:
        if proc.poll() is not None:
            raise RuntimeError(f"uvicorn exited: {(data / 'uvicorn.log').read_text()[-2000:]}")
        try:
            if httpx.get(f"{url}/healthz", timeout=1).status_code == 200:
                break
        except httpx.HTTPError:
            time.sleep(0.2)
    else:
        proc.kill()
        raise RuntimeError("uvicorn did not answer /healthz within 60 s")
    try:
        yield LiveServer(url=url, admin_key=key, env=env)
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
        with contextlib.suppress(ProcessLookupError):  # a job's worker processes still running
            os.killpg(proc.pid, signal.SIGKILL)
        log.close()


@pytest.fixture(scope="session")
def live_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    with serve(tmp_path_factory.mktemp("gw-data")) as server:
        yield server


@pytest.fixture
def own_server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LiveServer]:
    """A service of the test's own, for a test whose jobs would hold up the shared one's."""
    with serve(tmp_path_factory.mktemp("gw-own")) as server:
        yield server


@pytest.fixture(scope="session")
def browser() -> Iterator[object]:
    if not CHROMIUM.exists() and shutil.which("chromium") is None:
        pytest.skip("Debian's chromium is not installed (make test installs it with apt-get)")
    from playwright.sync_api import sync_playwright

    with sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            yield b
        finally:
            b.close()


@dataclass
class Watched:
    """A Playwright page with everything it requested and every console error / dialog."""

    page: object
    requests: list[str] = field(default_factory=list)
    console_errors: list[str] = field(default_factory=list)
    page_errors: list[str] = field(default_factory=list)
    dialogs: list[str] = field(default_factory=list)
    failed: list[str] = field(default_factory=list)
    aborted: list[str] = field(default_factory=list)  # requests that tried to leave 127.0.0.1

    def foreign_requests(self) -> list[str]:
        """Requests whose host is not 127.0.0.1 (data: and blob: URLs never leave the page)."""
        out = []
        for u in self.requests:
            parts = urlsplit(u)
            if parts.scheme in ("data", "blob", "about"):
                continue
            if parts.hostname != "127.0.0.1":
                out.append(u)
        return out


def open_watched(browser, server: LiveServer, *, width: int = 1280, height: int = 800,
                 signed_in: bool = True) -> Watched:
    ctx = browser.new_context(viewport={"width": width, "height": height})
    if signed_in:
        ctx.add_init_script(
            f"sessionStorage.setItem('gearwatch.apiKey', {json.dumps(server.admin_key)});")
    ctx.set_default_timeout(30_000)  # the machine may be shared
    page = ctx.new_page()
    w = Watched(page=page)

    def only_loopback(route) -> None:
        """Requests to 127.0.0.1 go through; anything else is aborted (and noted), as on a
        depot machine with no internet. A request the page's CSP refused never gets here."""
        parts = urlsplit(route.request.url)
        if parts.scheme in ("data", "blob") or parts.hostname == "127.0.0.1":
            route.continue_()
        else:
            w.aborted.append(route.request.url)
            route.abort("internetdisconnected")

    ctx.route("**/*", only_loopback)
    page.on("request", lambda r: w.requests.append(r.url))
    page.on("console", lambda m: w.console_errors.append(m.text) if m.type == "error" else None)
    page.on("response",
            lambda r: w.failed.append(f"{r.status} {r.url}") if r.status >= 400 else None)
    page.on("pageerror", lambda e: w.page_errors.append(str(e)))

    def on_dialog(d) -> None:
        w.dialogs.append(d.message)
        d.dismiss()

    page.on("dialog", on_dialog)
    return w


@pytest.fixture
def watched(browser, live_server) -> Iterator[Watched]:
    w = open_watched(browser, live_server)
    try:
        yield w
    finally:
        w.page.context.close()
