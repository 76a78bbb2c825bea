"""Reports (PDF, CSV) and the fleet's alarm handling (thresholds with hysteresis, acknowledged
alarms in the audit trail), on the service's stand-in analysis (wear = RMS / 100)."""

from __future__ import annotations

import csv
import io

import pytest
from fastapi.testclient import TestClient
from pypdf import PdfReader

from app.services import reports, trends
from tests.app.fake_analysis import amplitude_for_wear, sine_csv


def _upload(client: TestClient, key: str, wear: float, asset: str, phase: float = 0.0,
            **form: object) -> dict:
    data = sine_csv(amplitude_for_wear(wear), phase=phase)
    r = client.post("/api/v1/recordings", headers={"X-API-Key": key},
                    files={"file": (f"{asset}-{wear}.csv", data, "text/csv")},
                    data={"asset": asset, "rpm": "4380", "torque_nm": "100",
                          **{k: str(v) for k, v in form.items()}})
    assert r.status_code == 201, r.text
    return r.json()


def test_report_pdf_is_a_pdf_with_the_wear_in_its_text(client: TestClient, keys: dict) -> None:
    _upload(client, keys["ingest"], 0.12, "GB-R")
    rec = _upload(client, keys["ingest"], 0.234, "GB-R", phase=0.5)
    r = client.get(f"/api/v1/recordings/{rec['id']}/report.pdf",
                   headers={"X-API-Key": keys["read"]})
    assert r.status_code == 200, r.text
    assert r.headers["content-type"] == "application/pdf"
    assert r.content.startswith(b"%PDF-")
    reader = PdfReader(io.BytesIO(r.content))
    text = "\n".join(p.extract_text() for p in reader.pages)
    wear = rec["diagnosis"]["wear_mm"]
    assert f"wear {wear:.2g} mm" in text, text[:500]
    assert "worn" in text  # the condition of 0.23 mm
    assert "Wear trend of asset GB-R" in text
    assert client.get("/api/v1/recordings/999/report.pdf",
                      headers={"X-API-Key": keys["read"]}).status_code == 404
    assert client.get(f"/api/v1/recordings/{rec['id']}/report.pdf").status_code == 401


def test_trend_csv_columns_and_rows(client: TestClient, keys: dict) -> None:
    for i, w in enumerate((0.05, 0.25, 0.35)):
        _upload(client, keys["ingest"], w, "GB-C", phase=0.1 * i)
    r = client.get("/api/v1/assets/GB-C/trend.csv", headers={"X-API-Key": keys["read"]})
    assert r.status_code == 200, r.text
    assert r.headers["content-type"].startswith("text/csv")
    rows = list(csv.DictReader(io.StringIO(r.text)))
    assert tuple(rows[0]) == reports.CSV_COLUMNS
    assert [float(x["wear_mm"]) for x in rows] == pytest.approx([0.05, 0.25, 0.35], abs=1e-4)
    assert [x["alarm"] for x in rows] == ["normal", "warning", "alarm"]
    assert float(rows[1]["wear_lo_mm"]) == pytest.approx(0.23, abs=1e-4)
    assert rows[0]["recorded_at"].endswith("Z")
    assert client.get("/api/v1/assets/NOPE/trend.csv",
                      headers={"X-API-Key": keys["read"]}).status_code == 404


def test_alarm_levels_take_an_assets_thresholds() -> None:
    th = {"warning_rise_mm": 0.1, "warning_fall_mm": 0.08, "alarm_rise_mm": 0.15,
          "alarm_fall_mm": 0.12}
    wear = [0.05, 0.11, 0.09, 0.16, 0.13, 0.11, 0.07]
    assert trends.alarm_levels(wear, thresholds=th) == [
        "normal", "warning", "warning", "alarm", "alarm", "warning", "normal"]
    assert trends.alarm_levels(wear) == ["normal"] * 7


def test_fleet_orders_by_severity_and_alarms_are_acknowledged(client: TestClient,
                                                              keys: dict) -> None:
    admin = {"X-API-Key": keys["admin"]}
    _upload(client, keys["ingest"], 0.05, "A-OK")
    _upload(client, keys["ingest"], 0.35, "Z-ALARM")
    _upload(client, keys["ingest"], 0.22, "M-WARN")
    client.post("/api/v1/assets", headers=admin, json={"asset": "NEW"})
    items = client.get("/api/v1/fleet", headers=admin).json()["items"]
    assert [i["asset"] for i in items] == ["Z-ALARM", "M-WARN", "A-OK", "NEW"]
    assert [i["severity"] for i in items] == ["alarm", "warning", "ok", "unknown"]
    assert items[0]["spark_wear_mm"] == pytest.approx([0.35], abs=1e-4)
    assert items[0]["acknowledged"] is None

    # lower thresholds on A-OK: its 0.05 mm is now an alarm
    bad = {"warning_rise_mm": 0.03, "warning_fall_mm": 0.04, "alarm_rise_mm": 0.05,
           "alarm_fall_mm": 0.045, "by": "Ana"}
    r = client.put("/api/v1/assets/A-OK/thresholds", headers=admin, json=bad)
    assert r.status_code == 422 and "warning_fall_mm below warning_rise_mm" in r.text
    good = {**bad, "warning_fall_mm": 0.02}
    r = client.put("/api/v1/assets/A-OK/thresholds", headers={"X-API-Key": keys["ingest"]},
                   json=good)
    assert r.status_code == 403
    r = client.put("/api/v1/assets/A-OK/thresholds", headers=admin, json=good)
    assert r.status_code == 200, r.text
    assert r.json()["severity"] == "alarm" and r.json()["own_thresholds"]
    tr = client.get("/api/v1/assets/A-OK/trend", headers=admin).json()
    assert tr["alarm"] == "alarm" and tr["thresholds_mm"]["alarm_rise_mm"] == 0.05

    r = client.post("/api/v1/assets/Z-ALARM/acknowledge", headers={"X-API-Key": keys["ingest"]},
                    json={"by": "Ben", "note": "inspection booked"})
    assert r.status_code == 201, r.text
    assert r.json()["actor"].startswith("Ben (key ")
    z = next(i for i in client.get("/api/v1/fleet", headers=admin).json()["items"]
             if i["asset"] == "Z-ALARM")
    assert z["acknowledged"]["level"] == "alarm" and z["acknowledged"]["note"] == \
        "inspection booked"
    r = client.post("/api/v1/assets/NEW/acknowledge", headers=admin, json={"by": "Ben"})
    assert r.status_code == 409
    trail = client.get("/api/v1/assets/A-OK/audit", headers=admin).json()["items"]
    assert [t["action"] for t in trail] == ["thresholds"]
    assert trail[0]["detail"]["after"]["alarm_rise_mm"] == 0.05 and trail[0]["actor"].startswith(
        "Ana")
    r = client.delete("/api/v1/assets/A-OK/thresholds?by=Ana", headers=admin)
    assert r.status_code == 200 and r.json()["severity"] == "ok"


def test_gearbox_is_checked_stored_and_its_history_kept(client: TestClient, keys: dict) -> None:
    admin = {"X-API-Key": keys["admin"]}
    client.post("/api/v1/assets", headers=admin, json={"asset": "GB-G", "train": "T1"})
    g = client.get("/api/v1/assets/GB-G/gearbox", headers=admin).json()
    assert g["values"]["gear_pair.teeth_pinion"] == 36 and g["history"] == []
    r = client.put("/api/v1/assets/GB-G/gearbox", headers=admin,
                   json={"geometry": {"gear_pair.teeth_pinion": 23.5}})
    assert r.status_code == 422 and "whole number" in r.json()["detail"]
    r = client.put("/api/v1/assets/GB-G/gearbox", headers=admin,
                   json={"geometry": {"gear_pair.teeth_pinion": 3}})
    assert r.status_code == 422 and "between 8 and 200" in r.json()["detail"]
    r = client.put("/api/v1/assets/GB-G/gearbox", headers={"X-API-Key": keys["ingest"]},
                   json={"geometry": {"gear_pair.teeth_pinion": 23}})
    assert r.status_code == 403
    r = client.put("/api/v1/assets/GB-G/gearbox", headers=admin,
                   json={"geometry": {"gear_pair.teeth_pinion": 23,
                                      "gear_pair.teeth_wheel": 37}, "by": "Cem"})
    assert r.status_code == 200, r.text
    g = r.json()
    assert g["values"]["gear_pair.teeth_pinion"] == 23
    assert g["overrides"] == {"gear_pair.teeth_pinion": 23, "gear_pair.teeth_wheel": 37}
    assert len(g["history"]) == 1 and g["history"][0]["actor"].startswith("Cem")
    assert g["history"][0]["detail"] == {"before": {}, "after": g["overrides"]}
    a = client.get("/api/v1/assets/GB-G", headers=admin).json()
    assert a["geometry"]["gear_pair.teeth_pinion"] == 23 and a["train"] == "T1"


def test_gearbox_train_bearings_and_tachometer(client: TestClient, keys: dict) -> None:
    """The page's gear train: the reference's one stage, a bearing with its defect orders
    (Harris: BPFO = n/2 (1 - d/D cos a)), a tachometer on a shaft of the train, the sensor
    direction as a field; a bearing on an unknown shaft is refused in words."""
    admin = {"X-API-Key": keys["admin"]}
    client.post("/api/v1/assets", headers=admin, json={"asset": "GB-L"})
    g = client.get("/api/v1/assets/GB-L/gearbox", headers=admin).json()
    assert [(s["teeth_pinion"], s["teeth_wheel"]) for s in g["stages"]] == [(36, 90)]
    assert g["bearings"] == [] and g["tachometer"] is None and g["sensor"]["direction_deg"] == 0
    bearing = {"name": "pinion-DE", "shaft": "pinion", "rolling_elements": 12,
               "element_diameter_mm": 20.0, "pitch_diameter_mm": 110.0, "contact_angle_deg": 0}
    r = client.put("/api/v1/assets/GB-L/gearbox", headers=admin, json={
        "geometry": {"measurement.sensor_direction_deg": 30},
        "layout": {"bearings": [{**bearing, "shaft": "motor"}]}})
    assert r.status_code == 422 and "motor" in r.json()["detail"]
    r = client.put("/api/v1/assets/GB-L/gearbox", headers=admin, json={
        "geometry": {"measurement.sensor_direction_deg": 30}, "by": "Cem",
        "layout": {"bearings": [bearing],
                   "tachometer": {"shaft": "wheel", "pulses_per_rev": 60, "channel": "tach"}}})
    assert r.status_code == 200, r.text
    g = r.json()
    assert g["sensor"]["direction_deg"] == 30 and g["values"][
        "measurement.sensor_direction_deg"] == 30
    (b,) = g["bearings"]
    assert b["orders"]["bpfo"] == pytest.approx(6 * (1 - 20 / 110))
    assert b["orders"]["bpfi"] == pytest.approx(6 * (1 + 20 / 110))
    assert g["tachometer"] == {"shaft": "wheel", "pulses_per_rev": 60, "channel": "tach"}
    assert "layout" not in g["overrides"]
    r = client.put("/api/v1/assets/GB-L/gearbox", headers=admin, json={"layout": {}})
    assert r.status_code == 200 and r.json()["bearings"] == [] and r.json()["tachometer"] is None
    assert r.json()["sensor"]["direction_deg"] == 30  # the geometry kept


def test_whoami_names_the_keys_role(client: TestClient, keys: dict) -> None:
    for role in ("read", "ingest", "admin"):
        r = client.get("/api/v1/whoami", headers={"X-API-Key": keys[role]})
        assert r.status_code == 200 and r.json()["role"] == role
    assert client.get("/api/v1/whoami").status_code == 401


def test_gearbox_page_sets_a_two_stage_train(client: TestClient, keys: dict) -> None:
    """The gear train is editable: two stages on named shafts give every shaft its speed and
    stage 2 its mesh order; the first stage must be the geometry's pair; a train that leaves
    a shaft unconnected, or a bearing on a shaft the new train lacks, is refused in words; a
    later change of the pair's teeth carries into the stored first stage."""
    admin = {"X-API-Key": keys["admin"]}
    client.post("/api/v1/assets", headers=admin, json={"asset": "GB-2S"})
    stages = [{"name": "s1", "pinion_shaft": "input", "wheel_shaft": "idler",
               "teeth_pinion": 32, "teeth_wheel": 96},
              {"name": "s2", "pinion_shaft": "idler", "wheel_shaft": "output",
               "teeth_pinion": 48, "teeth_wheel": 80}]
    geometry = {"gear_pair.teeth_pinion": 32, "gear_pair.teeth_wheel": 96,
                "gear_pair.helix_angle_deg": 0}
    put = lambda body: client.put("/api/v1/assets/GB-2S/gearbox", headers=admin, json=body)  # noqa: E731
    r = put({"geometry": geometry, "layout": {"stages": stages}})
    assert r.status_code == 200, r.text
    g = r.json()
    assert g["input_shaft"] == "input"
    assert g["shaft_ratios"] == pytest.approx({"input": 1.0, "idler": 1 / 3, "output": 0.2})
    assert [s["mesh_order"] for s in g["stages"]] == pytest.approx([32.0, 16.0])
    r = put({"geometry": geometry, "layout": {"stages": [{**stages[0], "teeth_pinion": 30},
                                                         stages[1]]}})
    assert r.status_code == 422 and "first stage" in r.json()["detail"]
    r = put({"geometry": geometry, "layout": {"stages": [stages[0], {
        **stages[1], "pinion_shaft": "motor"}]}})
    assert r.status_code == 422 and "not connected" in r.json()["detail"]
    bearing = {"name": "out-DE", "shaft": "output", "rolling_elements": 8,
               "element_diameter_mm": 8.0, "pitch_diameter_mm": 33.5}
    assert put({"geometry": geometry, "layout": {"stages": stages,
                                                 "bearings": [bearing]}}).status_code == 200
    r = put({"geometry": geometry, "layout": {"bearings": [bearing]}})  # back to one pair
    assert r.status_code == 422 and "output" in r.json()["detail"]
    r = put({"geometry": {**geometry, "gear_pair.teeth_pinion": 31}})
    assert r.status_code == 200, r.text
    assert [(s["teeth_pinion"], s["teeth_wheel"]) for s in r.json()["stages"]] == [(31, 96),
                                                                                  (48, 80)]
