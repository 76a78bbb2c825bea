"""Browser tests of the dashboard against a real uvicorn (see conftest): every page opens with no
console error and no request leaving 127.0.0.1, stored strings render as text, an upload shows
the diagnosis and the spectrum with its mesh marker, and the layout fits 1280x800 and 390 px."""

from __future__ import annotations

import io
import os
from pathlib import Path

import numpy as np
import pytest

from tests.frontend.conftest import PAGES, REPO, LiveServer, Watched, open_watched

pytestmark = pytest.mark.browser
XSS = "<img src=x onerror=alert(1)>"
# Chromium logs every non-2xx response as a console error: any failed request and any console
# error fails the test (every analysis piece is in the build).
# pages that load no plotly.js on their first load: they draw no plot then (upload and
# calibration load plotly.js with their first plot), or draw theirs as inline SVG (fleet)
NO_PLOTS = ("signin.html", "gearbox.html", "batch.html", "/", "calibration.html", "upload",
            "calibration", "fleet.html", "fleet")
RPM, FS, MESH = 4380.0, 25600.0, 4380.0 / 60 * 36  # seed Section 4 test bench: 2628 Hz mesh


def synthetic_csv(seconds: float = 1.0) -> bytes:
    """Mesh tone at 2628 Hz with +-1 pinion-order sidebands and noise, as `time_s,accel_m_s2`."""
    t = np.arange(int(seconds * FS)) / FS
    fp = RPM / 60
    x = (np.sin(2 * np.pi * MESH * t) * (1 + 0.3 * np.cos(2 * np.pi * fp * t))
         + 0.4 * np.sin(2 * np.pi * 2 * MESH * t + 0.7)
         + 0.05 * np.random.default_rng(0).standard_normal(t.size))
    buf = io.StringIO()
    buf.write("time_s,accel_m_s2\n")
    np.savetxt(buf, np.column_stack([t, x]), fmt="%.8g", delimiter=",")
    return buf.getvalue().encode()


def headerless_csv(seconds: float = 1.0) -> bytes:
    """`synthetic_csv` without its header line: the reader warns that column 1 is taken as
    time, and that warning is both the recording's and its diagnosis's."""
    return synthetic_csv(seconds).split(b"\n", 1)[1]


@pytest.fixture(scope="module")
def seeded(live_server: LiveServer) -> dict:
    """An asset whose train and car names are hostile markup, and a recording when ingest works."""
    out: dict = {"recording_id": None}
    with live_server.client() as c:
        r = c.post("/api/v1/assets", json={"asset": "GB-1", "train": XSS,
                                           "car": "<script>alert(2)</script>"})
        assert r.status_code in (200, 201), r.text
        upload = {"file": (f"{XSS}.csv", synthetic_csv(), "text/csv")}
        r = c.post("/api/v1/recordings", files=upload,
                   data={"rpm": str(RPM), "torque_nm": "100", "asset": "GB-1"})
        assert r.status_code == 201, r.text  # the hostile file name is a legal one
        out["recording_id"] = r.json()["id"]
    return out


def page_url(server: LiveServer, path: str, seeded: dict) -> str:
    rid = seeded["recording_id"]
    if rid is not None and path in ("/recording.html", "/context.html", "/calibration.html"):
        return f"{server.url}{path}?id={rid}"
    return server.url + path


def settle(w: Watched) -> None:
    w.page.wait_for_load_state("networkidle")
    w.page.wait_for_timeout(300)


def assert_clean(w: Watched, where: str) -> None:
    assert not w.page_errors, f"{where}: uncaught script errors {w.page_errors}"
    assert not w.console_errors, f"{where}: console errors {w.console_errors}; failed " \
        f"requests {w.failed}"
    assert not w.failed, f"{where}: failed requests {w.failed}"
    assert not w.foreign_requests(), f"{where}: requests leaving 127.0.0.1: {w.foreign_requests()}"
    assert not w.dialogs, f"{where}: a dialog fired: {w.dialogs}"
    plotly = any(u.endswith("/static/vendor/plotly-gearwatch.min.js") for u in w.requests)
    assert plotly or where.split("@")[0].endswith(NO_PLOTS), \
        f"{where}: plotly.js not loaded from this origin"


@pytest.mark.parametrize("path", PAGES)
def test_page_opens_clean(browser, live_server, seeded, path) -> None:
    w = open_watched(browser, live_server)
    try:
        w.page.goto(page_url(live_server, path, seeded))
        settle(w)
        assert w.page.locator("header.top .brand").inner_text() == "GearWatch"
        assert w.page.locator("main h1").count() == 1
        assert_clean(w, path)
        for u in w.requests:  # the first assertion of the brief, spelled out
            assert u.startswith(live_server.url) or u.startswith(("data:", "blob:")), u
    finally:
        w.page.context.close()


def test_hostile_asset_names_render_as_text(browser, live_server, seeded) -> None:
    w = open_watched(browser, live_server)
    try:
        w.page.goto(live_server.url + "/fleet.html")
        settle(w)
        tree = w.page.locator("#fleet-table")
        text = tree.inner_text()
        assert XSS in text, text
        assert "<script>alert(2)</script>" in text
        # no element was created from the stored strings, no handler ran
        assert w.page.locator("#fleet-table img").count() == 0
        assert w.page.locator("main script").count() == 0
        assert w.page.evaluate("document.querySelectorAll('img[src=\"x\"]').length") == 0
        assert not w.dialogs
        assert_clean(w, "fleet")
        # the file name, stored from the upload, on every page that shows it
        for page in ("recording.html", "context.html"):
            w.page.goto(f"{live_server.url}/{page}?id={seeded['recording_id']}")
            settle(w)
            if page == "recording.html":
                assert w.page.locator("[data-testid=filename]").inner_text() == f"{XSS}.csv"
            assert w.page.evaluate("document.querySelectorAll('img[src=\"x\"]').length") == 0
            assert not w.dialogs
            assert_clean(w, page)
    finally:
        w.page.context.close()


def test_sign_in_with_a_key(browser, live_server) -> None:
    w = open_watched(browser, live_server, signed_in=False)
    try:
        w.page.goto(live_server.url + "/fleet.html")
        w.page.wait_for_url("**/signin.html?next=*")
        w.page.fill("#api-key", "gw_wrong_key")
        w.page.click("#signin button[type=submit]")
        w.page.locator(".note.error").wait_for()
        assert "not valid" in w.page.locator(".note.error").inner_text()
        assert w.page.evaluate("sessionStorage.getItem('gearwatch.apiKey')") is None
        w.page.fill("#api-key", live_server.admin_key)
        w.page.click("#signin button[type=submit]")
        w.page.wait_for_url("**/fleet.html")
        stored = w.page.evaluate("sessionStorage.getItem('gearwatch.apiKey')")
        assert stored == live_server.admin_key
        w.page.locator("#fleet-table").wait_for()
        # the key lives in sessionStorage only, never in localStorage or a cookie
        assert w.page.evaluate("localStorage.length") == 0
        assert w.page.context.cookies() == []
    finally:
        w.page.context.close()


def test_upload_shows_diagnosis_and_spectrum_with_mesh_marker(browser, live_server, seeded,
                                                              tmp_path) -> None:
    csv = tmp_path / "bench_4380rpm.csv"
    csv.write_bytes(synthetic_csv(1.2))
    sidecar = tmp_path / "bench_4380rpm.csv.json"
    sidecar.write_text('{"rpm": 4380, "torque_nm": 100, "asset": "GB-1"}')
    w = open_watched(browser, live_server)
    try:
        w.page.goto(live_server.url + "/")
        settle(w)
        w.page.set_input_files("#file", [str(csv), str(sidecar)])
        # prefilled from the sidecar (read asynchronously by the page)
        w.page.wait_for_function("document.querySelector('#f-rpm').value !== ''", timeout=10_000)
        assert w.page.input_value("#f-rpm") == "4380"
        assert w.page.input_value("#f-asset") == "GB-1"
        w.page.click("#send")
        card = w.page.locator("[data-testid=diagnosis]")
        card.wait_for(timeout=60_000)
        assert w.page.locator("[data-testid=diagnosis] .badge").get_attribute("data-condition") in (
            "healthy", "early_wear", "worn", "severe", "unknown")
        w.page.locator("#spectrum .main-svg").first.wait_for(timeout=30_000)
        mesh = w.page.evaluate("""() => {
            const lay = document.querySelector('#spectrum').layout;
            const a = lay.annotations.find((x) => x.text === '1× mesh');
            return a ? a.x : null; }""")
        assert mesh == pytest.approx(MESH, abs=2.0)
        assert "1× mesh" in w.page.locator("#spectrum").inner_text()
        assert_clean(w, "upload")
    finally:
        w.page.context.close()


def test_each_warning_is_shown_once_on_upload_and_recording_pages(browser, live_server,
                                                                  tmp_path) -> None:
    csv = tmp_path / "headerless.csv"
    csv.write_bytes(headerless_csv(1.0))
    w = open_watched(browser, live_server)
    try:
        w.page.goto(live_server.url + "/")
        settle(w)
        w.page.set_input_files("#file", [str(csv)])
        w.page.fill("#f-rpm", str(int(RPM)))
        w.page.click("#send")
        items = w.page.locator("[data-testid=warnings] li")
        items.first.wait_for(timeout=60_000)
        shown = items.all_inner_texts()
        assert any(x.startswith("no header: column 1 taken as time") for x in shown), shown
        assert len(shown) == len(set(shown)), shown
        w.page.click("#open-recording")
        items = w.page.locator("[data-testid=warnings] li")
        items.first.wait_for(timeout=30_000)
        assert sorted(items.all_inner_texts()) == sorted(shown)
        assert_clean(w, "warnings")
    finally:
        w.page.context.close()


@pytest.mark.parametrize("width,height", [(1280, 800), (390, 844)])
def test_layout_fits_and_screenshots(browser, live_server, seeded, width, height) -> None:
    """No page scrolls sideways at 1280x800 nor on a 390-px phone; a screenshot of each page is
    saved (under var/screenshots/ with ``make screenshots``, else a temporary folder)."""
    out = Path(os.environ.get("GEARWATCH_SCREENSHOT_DIR", REPO / "var" / "test-screenshots"))
    out.mkdir(parents=True, exist_ok=True)
    for path in PAGES:
        w = open_watched(browser, live_server, width=width, height=height)
        try:
            w.page.goto(page_url(live_server, path, seeded))
            settle(w)
            overflow = w.page.evaluate("document.documentElement.scrollWidth - window.innerWidth")
            assert overflow <= 1, f"{path} at {width} px scrolls sideways by {overflow} px"
            name = (path.strip("/").removesuffix(".html") or "upload")
            w.page.screenshot(path=str(out / f"{name}-{width}.png"), full_page=True)
            assert_clean(w, f"{path}@{width}")
        finally:
            w.page.context.close()


def test_model_page_runs_bifurcation_and_response_jobs(browser, live_server) -> None:
    """The model explorer queues a real ``bifurcation`` and a real ``response`` job, follows
    their progress and draws the results (small sizes: a few seconds of simulation)."""
    w = open_watched(browser, live_server)
    try:
        w.page.goto(live_server.url + "/model.html")
        settle(w)
        w.page.fill("#bif-form [name=points]", "3")
        w.page.click("#bif-form button[type=submit]")
        w.page.locator("#bif-classes").wait_for(timeout=90_000)
        classes = set(w.page.locator("#bif-classes").inner_text().split(", "))
        assert classes <= {"period-1", "period-2", "period-n", "quasi-periodic", "chaotic"}
        n = w.page.evaluate("document.querySelector('#bifurcation').data[0].x.length")
        assert n == 3 * 200  # 3 speeds x the default 200 Poincaré samples
        w.page.fill("#pt-form [name=shaft_hz]", "45")
        w.page.click("#pt-form button[type=submit]")
        w.page.wait_for_function(
            "() => { const m = document.querySelector('#pt-motion');"
            " return m && m.textContent !== '–'; }", timeout=90_000)
        motion = w.page.locator("#pt-motion").inner_text()
        assert motion in ("period-1", "period-2", "period-n", "quasi-periodic", "chaotic")
        traces = w.page.evaluate(
            "document.querySelector('#phase').data.map((t) => t.x.length)")
        assert traces[0] > 100 and traces[1] > 100  # trajectory and Poincaré points
        assert_clean(w, "model jobs")
    finally:
        w.page.context.close()


def test_context_page_interpolates_the_library_to_the_operating_point(browser, live_server,
                                                                      seeded) -> None:
    """The library curves are those of the recording's own operating point (4380 r/min,
    100 N m), interpolated between grid levels as the matcher does, not the nearest level."""
    import math

    from app.crud import library as lib_crud
    from app.db.session import dispose_engines, session_scope
    from app.services.analysis import gearbox_for
    from diagnostics.library import library_key

    def rms(w: float, rpm: float, t: float) -> float:  # linear in speed and in log torque
        return 1.0 + w + rpm / 3000.0 + 0.5 * math.log(t / 100.0)

    sigs = [{"wear_mm": w, "rpm": r, "torque_nm": t, "features": {
        "rms": rms(w, r, t), "kurtosis": 3.0, "peak_to_peak": 5.0, "sideband_index": 0.1},
        "spread": {"rms": 0.05}} for w in (0.0, 0.2, 0.4) for r in (3000.0, 6000.0)
        for t in (100.0, 1000.0)]
    url = live_server.env["GEARWATCH_DATABASE_URL"]
    with session_scope(url) as s:  # signatures only: no complete library, diagnoses unchanged
        lib_crud.replace_signatures(session=s, model_hash=library_key(gearbox_for(None)),
                                    signatures=sigs)
    dispose_engines()
    w = open_watched(browser, live_server)
    try:
        w.page.goto(f"{live_server.url}/context.html?id={seeded['recording_id']}")
        settle(w)
        assert "interpolated to 4380 r/min, 100 N m" in w.page.locator("#op-point").inner_text()
        y = w.page.evaluate("document.getElementById('ctx-rms').data[1].y")
        assert y == pytest.approx([rms(x, RPM, 100.0) for x in (0.0, 0.2, 0.4)], rel=1e-9)
        assert_clean(w, "context.html")
    finally:
        w.page.context.close()
