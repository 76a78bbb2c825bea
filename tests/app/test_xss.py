"""No XSS through stored strings (static part): the dashboard never turns data into markup.

The pages are static files that fetch JSON and build the DOM with ``textContent`` and
``createElement``; with the CSP ``script-src 'self'`` (tests/app/test_security.py) an injected
inline script or handler would not run either. This test reads every script of ``frontend/``
for the sinks that parse strings as HTML or code, and checks that the API hands stored strings
back verbatim as JSON data (``application/json``, never ``text/html``). A browser-level test
that renders payloads in each page is the dashboard engineer's (tests/frontend).
"""

from __future__ import annotations

import re

from fastapi.testclient import TestClient

from tests.app.fake_analysis import sine_csv
from tests.conftest import REPO

SINKS = re.compile(r"\.innerHTML\b|\.outerHTML\b|insertAdjacentHTML|document\.write|"
                   r"\beval\s*\(|new\s+Function\s*\(|setTimeout\s*\(\s*['\"`]|"
                   r"\.srcdoc\b|createContextualFragment|DOMParser")
PAYLOAD = "<img src=x onerror=alert(1)><script>alert(2)</script>"


def test_no_html_or_code_sinks_in_dashboard_scripts() -> None:
    scripts = sorted((REPO / "frontend").rglob("*.js"))
    scripts = [p for p in scripts if "vendor" not in p.parts]
    assert len(scripts) >= 5
    hits = [f"{p.relative_to(REPO)}:{i}: {line.strip()[:80]}"
            for p in scripts for i, line in enumerate(p.read_text().splitlines(), 1)
            if SINKS.search(line)]
    assert not hits, hits


def test_sink_pattern_catches_the_usual_mistakes() -> None:
    for bad in ("el.innerHTML = name;", "x.insertAdjacentHTML('beforeend', s)",
                "document.write(s)", "eval(code)", "setTimeout('go()', 1)"):
        assert SINKS.search(bad), bad


def test_stored_strings_come_back_verbatim_as_json(client: TestClient,
                                                   keys: dict[str, str]) -> None:
    body = sine_csv(90.0).replace(b"accel_m_s2", PAYLOAD.replace(",", ";").encode(), 1)
    r = client.post("/api/v1/recordings", headers={"X-API-Key": keys["ingest"]},
                    data={"rpm": "4380"}, files={"file": (PAYLOAD.replace("/", "") + ".csv",
                                                          body, "text/csv")})
    assert r.status_code == 201, r.text
    rid = r.json()["id"]
    got = client.get(f"/api/v1/recordings/{rid}", headers={"X-API-Key": keys["read"]})
    assert got.headers["content-type"].startswith("application/json")
    assert got.json()["filename"] == PAYLOAD.replace("/", "") + ".csv"
    made = client.post("/api/v1/apikeys", headers={"X-API-Key": keys["admin"]},
                       json={"role": "read", "name": PAYLOAD})
    assert made.status_code == 201 and made.json()["name"] == PAYLOAD
    assert made.headers["content-type"].startswith("application/json")
