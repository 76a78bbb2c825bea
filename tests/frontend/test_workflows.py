"""Browser tests of a depot engineer's jobs (network to anything but 127.0.0.1 aborted, see
conftest): set a gearbox and see the mesh where its teeth put it, the fleet ordered by severity,
alarms acknowledged, the batch inbox's accepted and rejected files, the key kept across tabs,
the sign-in hint naming the role, calibration asking before it applies."""

from __future__ import annotations

import io
import json
import os
import re
import subprocess
import sys

import numpy as np
import pytest
from sqlalchemy import text

from tests.frontend.conftest import REPO, LiveServer, open_watched
from tests.frontend.test_dashboard import assert_clean, settle, synthetic_csv

pytestmark = pytest.mark.browser
FS = 25600.0
GEAR0_RPM, GEAR0_TEETH = 2000.0, 23
GEAR0_MESH = GEAR0_RPM / 60 * GEAR0_TEETH  # 766.67 Hz, as the Gear0 rig's README gives


def gear0_like_csv(seconds: float = 2.0) -> bytes:
    """Like the Gear0 rig's export: header `chan1,chan13`, no time column, 25.6 kHz; chan1 has a
    766.7 Hz mesh line with +-1 pinion-order sidebands (33.3 Hz), chan13 only noise."""
    t = np.arange(int(seconds * FS)) / FS
    fp = GEAR0_RPM / 60
    rng = np.random.default_rng(1)
    c1 = (3.0 * np.sin(2 * np.pi * GEAR0_MESH * t) * (1 + 0.3 * np.cos(2 * np.pi * fp * t))
          + 0.3 * rng.standard_normal(t.size))
    c13 = 0.5 * rng.standard_normal(t.size)
    buf = io.StringIO()
    buf.write("chan1,chan13\n")
    np.savetxt(buf, np.column_stack([c1, c13]), fmt="%.6g", delimiter=",")
    return buf.getvalue().encode()


def shot(w, name: str) -> None:
    """A full-page screenshot of a page in use, with ``make screenshots`` only."""
    out = os.environ.get("GEARWATCH_SCREENSHOT_DIR")
    if out:
        os.makedirs(out, exist_ok=True)
        w.page.screenshot(path=os.path.join(out, f"{name}.png"), full_page=True)




def register_in_gearbox_page(w, server: LiveServer, asset: str) -> None:
    """Register ``asset`` on the gearbox page and wait for its gearbox form."""
    w.page.goto(server.url + "/gearbox.html")
    settle(w)
    w.page.fill("#gb-new", asset)
    w.page.click("#gb-create")
    w.page.locator(f"#gb-body[data-asset='{asset}'] #gearbox-form").wait_for()

def tach_csv(seconds: float = 1.0, rpm: float = 3900.0, ppr: int = 4) -> bytes:
    """`time_s,accel_m_s2,tach_V`: a 36-tooth mesh tone at ``rpm`` and ``ppr`` square pulses per
    pinion revolution."""
    t = np.arange(int(seconds * FS)) / FS
    fp = rpm / 60
    noise = np.random.default_rng(2).standard_normal(t.size)
    x = 3.0 * np.sin(2 * np.pi * fp * 36 * t) + 0.2 * noise
    tach = np.where((t * fp * ppr) % 1.0 < 0.5, 5.0, 0.0)
    buf = io.StringIO()
    buf.write("time_s,accel_m_s2,tach_V\n")
    np.savetxt(buf, np.column_stack([t, x, tach]), fmt="%.7g", delimiter=",")
    return buf.getvalue().encode()


def test_gearbox_page_sets_sensor_bearings_and_tachometer_and_the_upload_uses_it(
        browser, live_server, tmp_path) -> None:
    """The gearbox page shows the gear train, takes the sensor direction, a bearing (its defect
    orders come back from the service) and a tachometer; the upload form then offers the
    file's pulse column with the gearbox's pulses per revolution, and the speed comes from it."""
    csv = tmp_path / "tach.csv"
    csv.write_bytes(tach_csv())
    w = open_watched(browser, live_server)
    try:
        register_in_gearbox_page(w, live_server, "GB-TACH")
        rows = w.page.locator("#gb-stages tbody tr")
        assert rows.count() == 1
        assert [rows.first.locator(f"[name={k}]").input_value() for k in (
            "pinion_shaft", "teeth_pinion", "wheel_shaft", "teeth_wheel")] == [
            "pinion", "36", "wheel", "90"]
        assert w.page.input_value("#gb-measurement-sensor_direction_deg") == "0"
        w.page.fill("#gb-measurement-sensor_direction_deg", "30")
        w.page.click("#gb-add-bearing")
        row = w.page.locator("#gb-bearings tbody tr").first
        row.locator("[name=name]").fill("pinion-DE")
        row.locator("[name=rolling_elements]").fill("12")
        row.locator("[name=element_diameter_mm]").fill("20")
        row.locator("[name=pitch_diameter_mm]").fill("10")  # smaller than the element: refused
        w.page.click("#gb-save")
        assert "pitch diameter" in w.page.locator("#gb-saved .note.error").inner_text()
        row.locator("[name=pitch_diameter_mm]").fill("110")
        w.page.select_option("#gb-tach-shaft", "pinion")
        w.page.fill("#gb-tach-ppr", "4")
        w.page.fill("#gb-tach-channel", "tach_V")
        w.page.click("#gb-save")
        w.page.locator("#gb-saved .note.info").wait_for()
        bpfo = w.page.locator("#gb-bearings tbody tr [data-order=bpfo]").inner_text()
        assert float(bpfo) == pytest.approx(6 * (1 - 20 / 110), rel=1e-3)  # n/2 (1 - d/D)
        assert w.page.input_value("#gb-measurement-sensor_direction_deg") == "30"
        assert w.page.input_value("#gb-tach-ppr") == "4"
        assert "gear train, bearings or tachometer changed" in w.page.locator(
            "#gb-history-table").inner_text()
        shot(w, "gearbox-train-1280")

        w.page.goto(live_server.url + "/?asset=GB-TACH")
        settle(w)
        w.page.set_input_files("#file", [str(csv)])
        w.page.locator("#preview-table").wait_for()
        # the asset's gearbox line comes with its own request: wait for it
        w.page.locator("#gearbox-line", has_text="tachometer on shaft pinion").wait_for()
        opts = w.page.locator("#f-tach_channel option").all_inner_texts()
        assert "tach_V" in opts, opts
        w.page.select_option("#f-channel", "accel_m_s2")
        assert w.page.input_value("#f-tach_channel") == "tach_V"  # the gearbox's pulse column
        assert w.page.input_value("#f-tach_ppr") == "4"
        w.page.fill("#f-torque_nm", "100")
        w.page.click("#send")  # no speed typed: it comes from the pulses
        speed = w.page.locator("[data-testid=speed]")
        speed.wait_for(timeout=90_000)
        assert "from the tachometer" in speed.inner_text()
        mesh = float(w.page.locator("[data-testid=mesh-hz]").inner_text().split()[0])
        assert mesh == pytest.approx(3900.0 / 60 * 36, rel=2e-3)
        assert_clean(w, "gearbox train and tach upload")
    finally:
        w.page.context.close()

def test_gearbox_page_edits_a_two_stage_train(browser, live_server) -> None:
    """The gear train is edited in the page: the first stage's teeth follow the pair's fields,
    an added stage on a new shaft is offered to the bearings, a stage on one shaft is refused
    in words, and once saved the service's mesh order and shaft speeds are shown."""
    w = open_watched(browser, live_server)
    try:
        register_in_gearbox_page(w, live_server, "GB-2STAGE")
        w.page.fill("#gb-gear_pair-teeth_pinion", "32")
        w.page.fill("#gb-gear_pair-teeth_wheel", "96")
        first = w.page.locator("#gb-stages tbody tr").first
        assert first.locator("[name=teeth_pinion]").input_value() == "32"  # mirrored
        first.locator("[name=pinion_shaft]").fill("input")
        first.locator("[name=wheel_shaft]").fill("idler")
        w.page.click("#gb-add-stage")
        second = w.page.locator("#gb-stages tbody tr").nth(1)
        assert second.locator("[name=pinion_shaft]").input_value() == "idler"
        second.locator("[name=wheel_shaft]").fill("idler")
        w.page.click("#gb-save")
        assert "two different shafts" in w.page.locator("#gb-saved .note.error").inner_text()
        second.locator("[name=wheel_shaft]").fill("output")
        second.locator("[name=teeth_pinion]").fill("48")
        second.locator("[name=teeth_wheel]").fill("80")
        w.page.click("#gb-add-bearing")
        assert "output" in w.page.locator("#gb-bearings select[name=shaft]").first.locator(
            "option").all_inner_texts()
        w.page.locator("#gb-bearings tbody tr").first.locator("[name=name]").fill("out-DE")
        w.page.select_option("#gb-bearings select[name=shaft]", "output")
        row = w.page.locator("#gb-bearings tbody tr").first
        row.locator("[name=rolling_elements]").fill("8")
        row.locator("[name=element_diameter_mm]").fill("8")
        row.locator("[name=pitch_diameter_mm]").fill("33.5")
        w.page.click("#gb-save")
        w.page.locator("#gb-saved .note").wait_for()
        assert w.page.locator("#gb-saved .note.info").count(), w.page.locator(
            "#gb-saved").inner_text()
        orders = w.page.locator("#gb-stages [data-mesh-order]").all_inner_texts()
        assert [float(o.split()[0]) for o in orders] == pytest.approx([32.0, 16.0])
        ratios = w.page.locator("#gb-ratios").inner_text()
        assert "output 0.2" in ratios and "idler 0.3333" in ratios, ratios
        assert w.page.input_value("#gb-input-shaft") == "input"
        assert_clean(w, "two-stage train on gearbox.html")
        shot(w, "gearbox-two-stage-1280")
    finally:
        w.page.context.close()


def _ask_for_a_twin(w, server: LiveServer, asset: str, csv) -> None:
    """Register ``asset``, upload a healthy recording of it, and ask for its twin on the
    gearbox page: the card says there is none, asks first (cancel leaves the asset as it
    is), then the twin job is sent and its progress shown."""
    register_in_gearbox_page(w, server, asset)
    assert "No twin yet" in w.page.locator("#gb-twin").inner_text()
    w.page.goto(server.url + f"/?asset={asset}")
    settle(w)
    w.page.set_input_files("#file", [str(csv)])
    w.page.locator("#preview-table").wait_for()
    w.page.select_option("#f-channel", "accel_m_s2")
    w.page.fill("#f-rpm", "3900")
    w.page.fill("#f-torque_nm", "1000")
    w.page.click("#send")
    w.page.locator("[data-testid=mesh-hz]").wait_for(timeout=90_000)
    w.page.goto(server.url + f"/gearbox.html?asset={asset}")
    w.page.locator("#gb-twin-make").wait_for()
    w.page.click("#gb-twin-make")
    assert f"becomes the model of asset {asset}" in w.page.locator("#gb-twin-confirm").inner_text()
    w.page.click("#gb-twin-cancel")
    assert w.page.locator("#gb-twin-confirm").inner_text() == ""
    w.page.fill("#gb-twin-torque", "1000")
    w.page.click("#gb-twin-make")
    with w.page.expect_response(lambda r: r.url.endswith(f"/api/v1/assets/{asset}/baseline")
                                and r.request.method == "POST") as resp:
        w.page.click("#gb-twin-go")
    assert resp.value.status == 202
    w.page.locator("#gb-twin .progress").wait_for()


def test_gearbox_page_asks_before_it_makes_the_twin(browser, own_server, tmp_path) -> None:
    """The twin card asks before it sends the twin job, and shows the job's progress (the
    fit itself runs in the slow test below)."""
    csv = tmp_path / "healthy.csv"
    csv.write_bytes(tach_csv(seconds=1.0, rpm=3900.0))
    w = open_watched(browser, own_server)  # its twin job must not hold up the shared service
    try:
        _ask_for_a_twin(w, own_server, "GB-TWIN-ASK", csv)
        assert_clean(w, "twin asked on gearbox.html")
    finally:
        w.page.context.close()


@pytest.mark.slow
def test_gearbox_page_makes_the_twin(browser, own_server, tmp_path) -> None:
    """The whole twin flow in the page: once the job is done the new version is listed as in
    use, with the error of the gearbox file and of the twin on the healthy recording (the job
    waits for the upload's refine job and fits for real: minutes on a loaded machine)."""
    csv = tmp_path / "healthy.csv"
    csv.write_bytes(tach_csv(seconds=1.0, rpm=3900.0))
    w = open_watched(browser, own_server)
    try:
        _ask_for_a_twin(w, own_server, "GB-TWIN", csv)
        w.page.locator("#gb-saved .note.info, #gb-twin-msg .note").first.wait_for(timeout=900_000)
        assert w.page.locator("#gb-saved .note.info", has_text="Twin made").count(), \
            w.page.locator("#gb-twin").inner_text()
        row = w.page.locator("#gb-twins tbody tr").first
        assert row.get_attribute("data-version") == "1" and "in use" in row.inner_text()
        before, after = (float(c.split()[0]) for c in row.locator("td.num").all_inner_texts()[1:3])
        assert after < before  # the fit lowered the error on its own recording
        assert_clean(w, "twin made on gearbox.html")
        shot(w, "gearbox-twin-1280")
    finally:
        w.page.context.close()


def _set_wear(server: LiveServer, recording_id: int, wear: float) -> None:
    """Store a known wear on a recording's diagnosis (the browser tests' service has no reference
    library, so its own diagnoses say `unknown`)."""
    from app.db.session import dispose_engines, session_scope

    with session_scope(server.env["GEARWATCH_DATABASE_URL"]) as s:
        s.execute(text("UPDATE diagnoses SET wear_mm = :w, condition = 'worn' "
                       "WHERE recording_id = :r"), {"w": wear, "r": recording_id})
    dispose_engines()


def test_gearbox_set_in_the_page_puts_the_mesh_marker_at_its_teeth(browser, live_server,
                                                                   tmp_path) -> None:
    csv = tmp_path / "gear0_like.csv"
    csv.write_bytes(gear0_like_csv())
    w = open_watched(browser, live_server)
    try:
        register_in_gearbox_page(w, live_server, "GEAR0-RIG")
        assert w.page.input_value("#gb-gear_pair-teeth_pinion") == "36"  # the reference
        w.page.fill("#gb-gear_pair-teeth_pinion", "23.5")
        w.page.click("#gb-save")
        assert "whole number" in w.page.locator("#gb-saved .note.error").inner_text()
        w.page.fill("#gb-gear_pair-teeth_pinion", str(GEAR0_TEETH))
        w.page.fill("#gb-gear_pair-teeth_wheel", "47")
        w.page.fill("#gb-by", "Dana")
        w.page.click("#gb-save")
        w.page.locator("#gb-saved .note.info").wait_for()
        hist = w.page.locator("#gb-history-table").inner_text()
        assert "Dana" in hist and "teeth_pinion: reference → 23" in hist, hist

        w.page.goto(live_server.url + "/?asset=GEAR0-RIG")
        settle(w)
        w.page.set_input_files("#file", [str(csv)])
        w.page.locator("#preview-table").wait_for()
        heads = w.page.locator("#preview-table th").all_inner_texts()
        assert heads == ["chan1", "chan13"]
        assert w.page.locator("#preview-table tbody tr").count() == 5
        assert w.page.locator("#f-channel option").all_inner_texts() == ["chan1", "chan13"]
        assert "23-tooth pinion" in w.page.locator("#gearbox-line").inner_text()
        w.page.select_option("#f-channel", "chan1")
        w.page.fill("#f-fs_hz", str(int(FS)))
        w.page.fill("#f-rpm", str(int(GEAR0_RPM)))
        w.page.click("#send")
        w.page.locator("#spectrum .main-svg").first.wait_for(timeout=90_000)
        lay = w.page.evaluate("""() => { const l = document.querySelector('#spectrum').layout;
            return {mesh: (l.annotations.find((a) => a.text === '1× mesh') || {}).x,
                    lines: l.shapes.filter((s) => s.name === 'sideband').map((s) => s.x0)}; }""")
        assert lay["mesh"] == pytest.approx(GEAR0_MESH, abs=2.0)
        # sidebands at mesh -+ the 33.3 Hz pinion shaft of the 23-tooth pinion, not of 36 teeth
        assert any(abs(x - (GEAR0_MESH - GEAR0_RPM / 60)) < 1.0 for x in lay["lines"]), lay
        assert not any(abs(x - (GEAR0_MESH - GEAR0_MESH / 36)) < 1.0 for x in lay["lines"]), lay
        # the wear card says unknown in words (no reference library in this service)
        why = w.page.locator("[data-testid=why-unknown]").inner_text()
        assert "no reference library" in why
        assert w.page.locator("[data-testid=mesh-hz]").inner_text().startswith("766")
        shot(w, "upload-result-1280")
        assert_clean(w, "gearbox and upload")
    finally:
        w.page.context.close()


def test_fleet_orders_an_alarm_asset_above_an_ok_one_and_acknowledges(browser,
                                                                      live_server) -> None:
    with live_server.client() as c:
        ids = {}
        for asset, seconds in (("AAA-OK", 1.01), ("ZZZ-ALARM", 1.02)):
            c.post("/api/v1/assets", json={"asset": asset, "train": "T7"})
            r = c.post("/api/v1/recordings", files={"file": (f"{asset}.csv",
                                                              synthetic_csv(seconds), "text/csv")},
                       data={"rpm": "4380", "torque_nm": "100", "asset": asset})
            assert r.status_code == 201, r.text
            ids[asset] = r.json()["id"]
    _set_wear(live_server, ids["AAA-OK"], 0.05)
    _set_wear(live_server, ids["ZZZ-ALARM"], 0.35)
    w = open_watched(browser, live_server)
    try:
        w.page.goto(live_server.url + "/fleet.html")
        settle(w)
        order = w.page.locator("#fleet-table tbody tr[data-asset]").evaluate_all(
            "(rows) => rows.map((r) => [r.dataset.asset, r.dataset.severity])")
        names = [a for a, _ in order]
        assert names.index("ZZZ-ALARM") < names.index("AAA-OK"), order
        assert dict(order)["ZZZ-ALARM"] == "alarm" and dict(order)["AAA-OK"] == "ok"
        row = w.page.locator("#fleet-table tr[data-asset='ZZZ-ALARM']")
        assert "0.35 mm" in row.inner_text() and "not acknowledged" in row.inner_text()
        # km to limit: the service's prognosis, or a dash where it has none
        km = row.locator("[data-testid=km-to-limit]").inner_text()
        assert km == "—" or km.endswith(" km"), km
        # grouping shows the train only where one is given
        w.page.check("#group")
        groups = w.page.locator("#fleet-table tr.group").all_inner_texts()
        assert "train T7" in groups and not any("no train" in g for g in groups), groups
        w.page.uncheck("#group")
        w.page.locator("#fleet-table tr[data-asset='ZZZ-ALARM'] a.asset-name").click()
        w.page.fill("#ack-by", "Eli")
        w.page.fill("#ack-note", "inspection booked")
        w.page.click("#ack-send")
        w.page.locator("#ack-box .note.info").wait_for()
        assert "acknowledged by Eli" in w.page.locator("#ack-box").inner_text()
        w.page.locator("#audit-table").wait_for()
        assert "acknowledged the alarm: inspection booked" in w.page.locator(
            "#audit-table").inner_text()
        # the trend (inline SVG, no plotly on this page) has a date axis and labelled thresholds
        w.page.locator("#trend-features svg.svgplot").wait_for()
        assert not any("plotly" in u for u in w.requests), w.requests
        ticks = w.page.locator("#trend-wear svg .xtick").all_text_contents()
        assert len(ticks) >= 2 and all(re.fullmatch(
            r"\d\d:\d\d\d\d [A-Z][a-z]{2}|\d\d [A-Z][a-z]{2}\d{4}", t) for t in ticks), ticks
        labels = w.page.locator("#trend-wear svg .hline-label").all_text_contents()
        assert {"alarm 0.30 mm", "alarm clears 0.27 mm", "warning 0.20 mm",
                "warning clears 0.17 mm"} <= set(labels), labels
        assert w.page.locator("#trend-wear svg .series circle").count() >= 1
        shot(w, "fleet-alarm-1280")
        w.page.set_viewport_size({"width": 390, "height": 844})
        w.page.wait_for_timeout(500)
        shot(w, "fleet-alarm-390")
        assert_clean(w, "fleet")
    finally:
        w.page.context.close()


def test_batch_page_lists_accepted_and_rejected_files(browser, live_server, tmp_path) -> None:
    inbox = tmp_path / "inbox"
    inbox.mkdir()
    (inbox / "good.csv").write_bytes(synthetic_csv(1.03))
    (inbox / "good.json").write_text(json.dumps({"rpm": 4380, "asset": "GB-BATCH"}))
    (inbox / "broken.csv").write_bytes(b"time_s,accel\n0,1\n")
    done = subprocess.run([sys.executable, "-m", "app", "batch", str(inbox), "--json"],
                          env=live_server.env, cwd=REPO, capture_output=True, text=True,
                          timeout=300)
    assert done.returncode in (0, 2), done.stderr
    w = open_watched(browser, live_server)
    try:
        w.page.goto(live_server.url + "/batch.html")
        settle(w)
        run = w.page.locator("section.run").first
        text_ = run.inner_text()
        assert "1 accepted" in text_ and "1 rejected" in text_, text_
        rows = run.locator("table.run-files tbody tr").all_inner_texts()
        assert any(r.startswith("good.csv\taccepted") for r in rows), rows
        assert any(r.startswith("broken.csv\trejected") for r in rows), rows
        shot(w, "batch-run-1280")
        assert_clean(w, "batch.html")
    finally:
        w.page.context.close()


def test_key_is_kept_across_tabs_and_sign_in_names_the_role(browser, live_server) -> None:
    ctx = browser.new_context(viewport={"width": 1280, "height": 800})
    ctx.set_default_timeout(30_000)
    try:
        page = ctx.new_page()
        page.goto(live_server.url + "/")  # the upload page needs an ingest key
        page.wait_for_url("**/signin.html?*")
        assert "role ingest" in page.locator("#role-hint").inner_text()
        page.fill("#api-key", live_server.admin_key)
        page.click("#signin button[type=submit]")
        page.wait_for_url(live_server.url + "/")
        other = ctx.new_page()  # a new tab: its sessionStorage starts empty
        other.goto(live_server.url + "/fleet.html")
        other.locator("#fleet-box").wait_for()
        assert "signin" not in other.url
        assert other.evaluate("sessionStorage.getItem('gearwatch.apiKey')") == live_server.admin_key
        assert other.evaluate("localStorage.length") == 0 and ctx.cookies() == []
        other.click("#who button")  # signing out in one tab signs out the others
        other.wait_for_url("**/signin.html?*")
        page.wait_for_function("sessionStorage.getItem('gearwatch.apiKey') === null")
    finally:
        ctx.close()


def test_calibration_asks_before_applying_to_an_asset(browser, live_server, tmp_path) -> None:
    csv = tmp_path / "cal.csv"
    csv.write_bytes(synthetic_csv(1.0))
    w = open_watched(browser, live_server)
    try:
        w.page.goto(live_server.url + "/calibration.html")
        settle(w)
        w.page.set_input_files("#c-file", [str(csv)])
        w.page.fill("#c-asset", "GB-CAL")
        w.page.fill("#c-rpm", "4380")
        w.page.click("#cal-form button[type=submit]")
        w.page.locator("#cal-apply").wait_for()
        assert "will become the model of asset GB-CAL" in w.page.locator(
            "#cal-confirm").inner_text()
        w.page.click("#cal-cancel")
        assert w.page.locator("#cal-apply").count() == 0
        assert not any("/api/v1/calibrations" in u for u in w.requests), w.requests
        assert_clean(w, "calibration")
    finally:
        w.page.context.close()
