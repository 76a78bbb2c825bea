"""Security: keys and roles on every route, key storage, upload and rate limits, security
headers, and no secret in the repository or in the logs (issue 10)."""

from __future__ import annotations

import hashlib
import inspect
import logging
import os
import re
import subprocess
import sys
from pathlib import Path

import pytest
from fastapi.routing import APIRoute
from fastapi.testclient import TestClient
from sqlalchemy import func, select

from app.api import deps
from app.api.auth_gate import api_routes
from app.api.ratelimit import TokenBuckets, caller_identity
from app.api.routes.pages import PAGES
from app.core.config import Settings, get_settings
from app.crud import apikeys
from app.db import models
from app.db.session import session_scope
from tests.app.fake_analysis import sine_csv
from tests.conftest import REPO

PUBLIC = {("GET", "/healthz")}  # the only API operation open without a key
WRITE_METHODS = {"POST", "PUT", "PATCH", "DELETE"}
ADMIN_PREFIXES = ("/api/v1/apikeys",)  # key management is for admins only


def _required_role(route: APIRoute) -> str | None:
    """The role a route's dependencies demand, read from the code (``require_<role>``)."""
    found = []
    stack = [route.dependant]
    while stack:
        d = stack.pop()
        name = getattr(d.call, "__name__", "")
        if name.startswith("require_"):
            found.append(name.removeprefix("require_"))
        stack.extend(d.dependencies)
    assert len(set(found)) <= 1, (route.path, found)
    return found[0] if found else None


def _operations(client: TestClient) -> list[tuple[str, str, str | None]]:
    """(method, path, required role) of every operation of the OpenAPI schema."""
    spec = client.get("/openapi.json").json()
    by_key = {(m, r.path): r for r in api_routes(client.app.routes) for m in r.methods}
    ops = []
    for path, methods in spec["paths"].items():
        for m in methods:
            ops.append((m.upper(), path, _required_role(by_key[(m.upper(), path)])))
    return sorted(ops)


def _url(path: str) -> str:
    return re.sub(r"\{[^}]+\}", "1", path)


def _stored(url: str) -> dict[str, int]:
    tables = (models.RecordingRow, models.Job, models.ApiKey, models.GearboxRow, models.Calibration)
    with session_scope(url) as s:
        return {t.__tablename__: int(s.scalar(select(func.count()).select_from(t)))
                for t in tables}


@pytest.fixture
def revoked_key(settings: Settings) -> str:
    with session_scope(settings.database_url) as s:
        row, clear = apikeys.create_api_key(session=s, role="admin")
        apikeys.revoke_api_key(session=s, prefix=row.prefix)
    return clear


def test_policy_every_operation_needs_a_key_and_writes_need_ingest(client: TestClient) -> None:
    ops = _operations(client)
    assert len(ops) >= 15
    for method, path, role in ops:
        if (method, path) in PUBLIC:
            assert role is None
            continue
        assert role in apikeys.ROLES, f"{method} {path} is open without a key"
        if method in WRITE_METHODS:
            assert role in ("ingest", "admin"), f"{method} {path} lets a read key write"
        if path.startswith(ADMIN_PREFIXES):
            assert role == "admin", f"{method} {path} manages keys without admin"


def test_walk_every_operation_with_each_role(client: TestClient, keys: dict[str, str],
                                             revoked_key: str, settings: Settings) -> None:
    """No key, forged, revoked, each role: 401 / 403 / admitted exactly as the policy says."""
    real = keys["admin"]
    forged = {"none": None, "garbage": "hello", "wrong-secret": real[:-4] + "AAAA",
              "unknown-prefix": "gw_ffffffffffff_" + real.split("_", 2)[2],
              "revoked": revoked_key, "empty": ""}
    before = _stored(settings.database_url)
    walked = 0
    for method, path, role in _operations(client):
        if role is None:
            continue
        for label, k in forged.items():
            h = {"X-API-Key": k} if k is not None else {}
            r = client.request(method, _url(path), headers=h)
            assert r.status_code == 401, (method, path, label, r.status_code)
            assert r.headers.get("www-authenticate") == "X-API-Key"
        need = apikeys.ROLES.index(role)
        for i, have in enumerate(apikeys.ROLES):
            r = client.request(method, _url(path), headers={"X-API-Key": keys[have]})
            if i < need:
                assert r.status_code == 403, (method, path, have, r.status_code)
                assert f"`{role}`" in r.json()["detail"]
            else:
                assert r.status_code not in (401, 403), (method, path, have, r.status_code)
            walked += 1
    assert walked >= 3 * 15
    after = _stored(settings.database_url)
    assert after == before, "a walk with empty bodies stored something"


def test_unauthorised_writes_store_nothing(client: TestClient, keys: dict[str, str],
                                           settings: Settings) -> None:
    before = _stored(settings.database_url)
    body = sine_csv(100.0)
    for k in (None, "bogus", keys["read"]):
        h = {"X-API-Key": k} if k else {}
        r = client.post("/api/v1/recordings", headers=h, data={"rpm": "4380"},
                        files={"file": ("a.csv", body, "text/csv")})
        assert r.status_code in (401, 403)
        r = client.post("/api/v1/simulations", headers=h, json={"rpm": 4380, "torque_nm": 100})
        assert r.status_code in (401, 403)
        r = client.post("/api/v1/apikeys", headers=h if k != keys["read"] else
                        {"X-API-Key": keys["ingest"]}, json={"role": "admin"})
        assert r.status_code in (401, 403)
    assert _stored(settings.database_url) == before


def test_keys_stored_as_sha256_only(settings: Settings) -> None:
    with session_scope(settings.database_url) as s:
        row, clear = apikeys.create_api_key(session=s, role="ingest", name="depot")
        prefix = row.prefix
    db_file = Path(settings.database_url.removeprefix("sqlite:///"))
    raw = b"".join(p.read_bytes() for p in db_file.parent.glob(db_file.name + "*"))
    secret = clear.split("_", 2)[2]
    assert clear.encode() not in raw and secret.encode() not in raw
    with session_scope(settings.database_url) as s:
        stored = s.scalar(select(models.ApiKey).where(models.ApiKey.prefix == prefix))
        assert stored.key_hash == hashlib.sha256(clear.encode()).hexdigest()
        assert len(secret) >= 32  # 24 random bytes, url-safe base64


def test_key_comparison_is_constant_time(settings: Settings,
                                         monkeypatch: pytest.MonkeyPatch) -> None:
    """Read the code path (deps -> crud.verify_api_key -> hmac.compare_digest) and check it
    runs: the digest comparison happens whether or not the prefix exists."""
    dep_src = inspect.getsource(deps.require_role)
    assert "apikeys.verify_api_key(" in dep_src and "key_hash" not in dep_src
    src = inspect.getsource(apikeys.verify_api_key)
    assert "hmac.compare_digest(" in src
    module_src = inspect.getsource(apikeys)
    assert not re.search(r"key_hash\s*(==|!=)|(==|!=)\s*\w*\.key_hash", module_src)
    calls: list[tuple[str, str]] = []
    real = apikeys.hmac.compare_digest

    def spy(a, b):  # noqa: ANN001, ANN202
        calls.append((a, b))
        return real(a, b)

    monkeypatch.setattr(apikeys.hmac, "compare_digest", spy)
    with session_scope(settings.database_url) as s:
        _, clear = apikeys.create_api_key(session=s, role="read")
        assert apikeys.verify_api_key(session=s, presented=clear) is not None
        assert apikeys.verify_api_key(session=s, presented="gw_ffffffffffff_x") is None
        assert apikeys.verify_api_key(session=s, presented="nonsense") is None
    assert len(calls) == 3 and all(len(a) == len(b) == 64 for a, b in calls)


def test_upload_size_limit(client: TestClient, keys: dict[str, str],
                           settings: Settings) -> None:
    h = {"X-API-Key": keys["ingest"]}
    limit = settings.max_upload_bytes
    over = b"0.0,0.0\n" * (limit // 8 + 20_000)
    r = client.post("/api/v1/recordings", headers=h, files={"file": ("big.csv", over)})
    assert r.status_code == 413 and "GEARWATCH_MAX_UPLOAD_MB" in r.json()["detail"]

    def chunks():  # no Content-Length: the limit is enforced while streaming
        yield (b'--b\r\nContent-Disposition: form-data; name="file"; filename="a.csv"\r\n'
               b"\r\n")
        for _ in range(40):
            yield b"0.0,0.0\n" * 8192
        yield b"\r\n--b--\r\n"

    r = client.post("/api/v1/recordings",
                    headers={**h, "content-type": "multipart/form-data; boundary=b"},
                    content=chunks())
    assert r.status_code == 413
    r = client.post("/api/v1/recordings", headers={**h, "content-length": str(10 ** 12),
                                                   "content-type": "text/csv"}, content=b"x")
    assert r.status_code == 413
    assert _stored(settings.database_url)["recordings"] == 0
    ok = client.post("/api/v1/recordings", headers=h, data={"rpm": "4380"},
                     files={"file": ("ok.csv", sine_csv(100.0), "text/csv")})
    assert ok.status_code == 201, ok.text


def test_windows_path_names_are_reduced_to_the_bare_name(client: TestClient,
                                                         keys: dict[str, str]) -> None:
    """The multipart parser keeps only the last part of a full Windows path (IE behaviour):
    what is stored is a plain name."""
    for name in ("C:\\Windows\\system32\\a1.csv", "\\\\server\\share\\a2.csv"):
        r = client.post("/api/v1/recordings", headers={"X-API-Key": keys["ingest"]},
                        data={"rpm": "4380"},
                        files={"file": (name, sine_csv(90.0, phase=len(name)), "text/csv")})
        assert r.status_code == 201, r.text
        assert r.json()["filename"] in ("a1.csv", "a2.csv")


# --- rate limit -----------------------------------------------------------------------------

class FakeClock:
    def __init__(self) -> None:
        self.t = 1000.0

    def __call__(self) -> float:
        return self.t


def test_token_bucket_burst_refill_and_retry_after() -> None:
    clock = FakeClock()
    tb = TokenBuckets(rate_per_s=2.0, burst=3, clock=clock)
    assert [tb.take("a") for _ in range(3)] == [0.0, 0.0, 0.0]
    assert tb.take("a") == pytest.approx(0.5)  # one token per 0.5 s
    assert tb.take("b") == 0.0  # another caller has its own bucket
    clock.t += 0.5
    assert tb.take("a") == 0.0 and tb.take("a") == pytest.approx(0.5)
    clock.t += 100.0  # refill caps at the burst
    assert [tb.take("a") for _ in range(4)][-1] == pytest.approx(0.5)
    with pytest.raises(ValueError, match="`rate_per_s`"):
        TokenBuckets(rate_per_s=0.0, burst=1)
    with pytest.raises(ValueError, match="`burst`"):
        TokenBuckets(rate_per_s=1.0, burst=0)


def test_token_buckets_are_bounded_in_memory() -> None:
    tb = TokenBuckets(rate_per_s=1.0, burst=1, clock=FakeClock(), max_buckets=100)
    for i in range(5000):
        tb.take(f"k{i}")
    assert len(tb) == 100


def test_caller_identity_never_keeps_the_clear_key() -> None:
    ident = caller_identity({"headers": [(b"x-api-key", b"gw_abc_secret")],
                             "client": ("10.0.0.1", 5),
                             "state": {"gearwatch_principal": ("read", "abc")}})  # verified
    assert ident.startswith("key:") and "secret" not in ident and "abc" not in ident
    assert caller_identity({"headers": [], "client": ("10.0.0.1", 5)}) == "addr:10.0.0.1"


def test_rate_limit_per_key(client: TestClient, keys: dict[str, str],
                            monkeypatch: pytest.MonkeyPatch) -> None:
    # one token per 100 s: no refill during the test, however slow the machine
    monkeypatch.setenv("GEARWATCH_RATE_LIMIT_PER_S", "0.01")
    monkeypatch.setenv("GEARWATCH_RATE_LIMIT_BURST", "3")
    get_settings.cache_clear()
    a = {"X-API-Key": keys["read"]}
    codes = [client.get("/api/v1/assets", headers=a).status_code for _ in range(4)]
    assert codes == [200, 200, 200, 429]
    r = client.get("/api/v1/assets", headers=a)
    assert r.status_code == 429 and 90 <= int(r.headers["retry-after"]) <= 100
    assert "GEARWATCH_RATE_LIMIT_PER_S" in r.json()["detail"]
    assert r.headers["x-frame-options"] == "DENY"  # security headers on refusals too
    assert client.get("/api/v1/assets", headers={"X-API-Key": keys["admin"]}).status_code == 200
    assert all(client.get("/healthz").status_code == 200 for _ in range(10))  # probes exempt
    # without a key the client address is the caller
    anon = [client.get("/api/v1/assets").status_code for _ in range(4)]
    assert anon == [401, 401, 401, 429]
    monkeypatch.setenv("GEARWATCH_RATE_LIMIT_PER_S", "0")
    get_settings.cache_clear()
    assert all(client.get("/api/v1/assets", headers=a).status_code == 200 for _ in range(20))


def test_default_rate_limit_is_on_and_generous() -> None:
    s = Settings()
    assert s.RATE_LIMIT_PER_S == 100.0 and s.RATE_LIMIT_BURST == 200


# --- headers ----------------------------------------------------------------------------------

def _pages() -> list[str]:
    """Every dashboard page's address (the table of app/api/routes/pages.py)."""
    return [f"{name}.html" for name in PAGES]


def test_security_headers_on_every_dashboard_page(client: TestClient) -> None:
    pages = _pages()
    assert "index.html" in pages and "fleet.html" in pages
    for url in ["/", *[f"/{p}" for p in pages], "/static/vendor/plotly.min.js", "/healthz",
                "/api/v1/assets", "/no-such-page.html"]:
        r = client.get(url)
        csp = r.headers.get("content-security-policy", "")
        assert "default-src 'self'" in csp and "frame-ancestors 'none'" in csp, url
        script_src = re.search(r"script-src ([^;]*)", csp).group(1)
        assert "'unsafe-inline'" not in script_src and "'unsafe-eval'" not in script_src
        assert "object-src 'none'" in csp and "base-uri 'none'" in csp
        assert r.headers["x-content-type-options"] == "nosniff", url
        assert r.headers["x-frame-options"] == "DENY", url
        assert r.headers["referrer-policy"] == "no-referrer", url


def test_dashboard_pages_have_no_inline_script(client: TestClient) -> None:
    """With ``script-src 'self'`` an inline script would be blocked: none may be relied on."""
    for p in ["", *_pages()]:
        r = client.get(f"/{p}")
        assert r.status_code == 200 and r.headers["content-type"].startswith("text/html"), p
        html = r.text
        assert "<header" in html and 'href="/fleet.html"' in html, p  # the shared frame
        for src in re.findall(r'<(?:script|link)\b[^>]*(?:src|href)="([^"]+)"', html):
            assert src.startswith("/") or src.startswith("data:"), (p, src)  # no CDN
            if src.startswith("/static/"):
                assert client.get(src).status_code == 200, (p, src)
        for m in re.finditer(r"<script\b([^>]*)>(.*?)</script>", html, re.S | re.I):
            assert "src=" in m.group(1) and not m.group(2).strip(), (p, m.group(0)[:80])
        assert not re.search(r"\son[a-z]+\s*=", html, re.I), f"inline event handler in {p}"


# --- secrets ----------------------------------------------------------------------------------

SECRET_PATTERNS = {
    "GearWatch API key": re.compile(r"gw_[0-9a-f]{12}_[A-Za-z0-9_-]{32}"),
    "private key": re.compile(r"-----BEGIN (?:RSA |EC |OPENSSH |DSA )?PRIVATE KEY-----"),
    "AWS access key": re.compile(r"AKIA[0-9A-Z]{16}"),
    "GitHub token": re.compile(r"gh[pousr]_[A-Za-z0-9]{36}"),
    "password in a URL": re.compile(r"[a-z+]+://[^/\s:@'\"]+:(?!\$\{|<|\*|(?i:change-?me)|password)"
                                    r"[^@\s'\"/]{6,}@"),
}


def test_no_secret_in_tracked_files() -> None:
    files = subprocess.run(["git", "ls-files"], cwd=REPO, capture_output=True, text=True,
                           check=True).stdout.split()
    assert len(files) > 50
    for forbidden in ("admin.key", ".env", "gearwatch.db"):
        assert not [f for f in files if Path(f).name == forbidden], forbidden
    hits = []
    for f in files:
        p = REPO / f
        if not p.is_file() or p.stat().st_size > 2_000_000:
            continue
        text = p.read_bytes().decode("utf-8", "ignore")
        for what, rx in SECRET_PATTERNS.items():
            for m in rx.finditer(text):
                hits.append(f"{f}: {what}: {m.group(0)[:24]}...")
    assert not hits, hits
    for example in sorted((REPO / "deploy").glob("*.env.example")):
        for line in example.read_text().splitlines():
            m = re.match(r"\s*([A-Z_]*(?:PASSWORD|SECRET|TOKEN|KEY)[A-Z_]*)\s*=\s*(\S*)", line)
            if m and m.group(2):
                assert re.fullmatch(r"(change-?me.*|<.*>|\$\{.*\}|example.*|CHANGE.*)",
                                    m.group(2), re.I), f"{example.name}: {line}"


def test_secret_patterns_catch_a_real_key(settings: Settings) -> None:
    with session_scope(settings.database_url) as s:
        _, clear = apikeys.create_api_key(session=s, role="read")
    assert SECRET_PATTERNS["GearWatch API key"].search(f"key = '{clear}'")


def test_clear_key_never_logged(client: TestClient, settings: Settings,
                                caplog: pytest.LogCaptureFixture, tmp_path: Path) -> None:
    caplog.set_level(logging.DEBUG)
    with session_scope(settings.database_url) as s:
        _, admin = apikeys.create_api_key(session=s, role="admin")
    made = client.post("/api/v1/apikeys", headers={"X-API-Key": admin},
                       json={"role": "ingest", "name": "depot"})
    assert made.status_code == 201
    new = made.json()["key"]
    for k in (admin, new, new[:-3] + "xyz"):
        client.get("/api/v1/assets", headers={"X-API-Key": k})
        client.post("/api/v1/recordings", headers={"X-API-Key": k}, data={"rpm": "1"},
                    files={"file": ("a.csv", b"bad")})
    env = {**os.environ, "PYTHONPATH": str(REPO), "GEARWATCH_LOG_LEVEL": "DEBUG"}
    out = subprocess.run([sys.executable, "-m", "app", "apikey", "create", "--role", "read"],
                         cwd=REPO, env=env, capture_output=True, text=True, timeout=120)
    assert out.returncode == 0, out.stderr
    cli_key = out.stdout.strip().splitlines()[0]
    assert SECRET_PATTERNS["GearWatch API key"].fullmatch(cli_key)
    assert cli_key not in out.stderr
    secrets_ = [admin, new, cli_key] + [k.split("_", 2)[2] for k in (admin, new, cli_key)]
    logged = caplog.text + "\n".join(str(r.args) for r in caplog.records)
    assert caplog.records, "nothing was logged: the check would be empty"
    for s in secrets_:
        assert s not in logged
