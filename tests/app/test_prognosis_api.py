"""GET /api/v1/assets/{id}/prognosis, km_to_limit of the fleet list and `gearwatch prognosis`
(the analysis stand-in diagnoses wear = RMS / 100 with a +-0.02 mm interval; the prognosis
itself is the real diagnostics.prognosis)."""

from __future__ import annotations

import datetime as dt
import json

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.cli import main
from tests.app.fake_analysis import amplitude_for_wear, sine_csv

KEYS = {"wear_rate_mm_per_1000km", "wear_coefficient", "limit_mm", "limit_at_km",
        "limit_at_date", "based_on", "left_out"}
T0 = dt.datetime(2025, 3, 1, 8, tzinfo=dt.UTC)


def _upload(client: TestClient, key: str, wear: float, i: int, **form: object):
    data = sine_csv(amplitude_for_wear(wear), phase=0.01 * i)  # distinct files
    return client.post("/api/v1/recordings", headers={"X-API-Key": key},
                       files={"file": (f"r{i}.csv", data, "text/csv")},
                       data={k: str(v) for k, v in form.items()})


def _history(client: TestClient, key: str, asset: str, wears: list[float],
             km: list[float | None] | None = None) -> None:
    km = km if km is not None else list(np.linspace(0, 250_000, len(wears)))
    for i, (w, k) in enumerate(zip(wears, km, strict=True)):
        form: dict[str, object] = {"asset": asset, "rpm": 4380, "torque_nm": 900,
                                   "recorded_at": (T0 + dt.timedelta(days=60 * i)).isoformat()}
        if k is not None:
            form["odometer_km"] = k
        r = _upload(client, key, w, i, **form)
        assert r.status_code == 201, r.text


def test_prognosis_of_a_growing_series(client: TestClient, keys: dict) -> None:
    # 0.05 -> 0.30 mm over 0 -> 250 000 km at one torque: the limit 0.30 mm at 250 000 km
    _history(client, keys["ingest"], "GB1", list(np.linspace(0.05, 0.30, 6)))
    r = client.get("/api/v1/assets/GB1/prognosis", headers={"X-API-Key": keys["read"]})
    assert r.status_code == 200, r.text
    out = r.json()
    assert KEYS <= set(out)
    assert out["limit_mm"] == 0.3 and out["based_on"] == 6 and out["left_out"] == 0
    lo, med, hi = out["limit_at_km"]
    assert lo < 250_000 < hi and abs(med - 250_000) < 5_000
    assert out["wear_rate_mm_per_1000km"] == pytest.approx(0.001, rel=0.02)
    assert 1e-19 < out["wear_coefficient"] < 1e-15
    # 250 000 km in 300 days: the date of the last recording
    assert abs((dt.date.fromisoformat(out["limit_at_date"][1])
                - (T0 + dt.timedelta(days=300)).date()).days) <= 7
    assets = client.get("/api/v1/assets", headers={"X-API-Key": keys["read"]}).json()
    item = next(a for a in assets["items"] if a["asset"] == "GB1")
    assert item["km_to_limit"] == pytest.approx(med - 250_000)


def test_refusals_are_422_with_the_reason(client: TestClient, keys: dict) -> None:
    _history(client, keys["ingest"], "TWO", [0.1, 0.2])
    r = client.get("/api/v1/assets/TWO/prognosis", headers={"X-API-Key": keys["read"]})
    assert r.status_code == 422 and "2 usable wear estimate" in r.json()["detail"]
    _history(client, keys["ingest"], "FLAT", [0.15] * 5)
    r = client.get("/api/v1/assets/FLAT/prognosis", headers={"X-API-Key": keys["read"]})
    assert r.status_code == 422 and "includes zero" in r.json()["detail"]
    r = client.get("/api/v1/assets/NOPE/prognosis", headers={"X-API-Key": keys["read"]})
    assert r.status_code == 404
    r = client.get("/api/v1/assets/TWO/prognosis")
    assert r.status_code == 401
    items = client.get("/api/v1/assets", headers={"X-API-Key": keys["read"]}).json()["items"]
    assert {a["asset"]: a["km_to_limit"] for a in items} == {"FLAT": None, "TWO": None}


def test_without_odometer_the_prognosis_is_against_time(client: TestClient,
                                                        keys: dict) -> None:
    _history(client, keys["ingest"], "GB2", list(np.linspace(0.05, 0.30, 6)), [None] * 6)
    out = client.get("/api/v1/assets/GB2/prognosis", headers={"X-API-Key": keys["read"]}).json()
    assert out["limit_at_km"] == [None, None, None] and out["axis"] == "time"
    assert abs((dt.date.fromisoformat(out["limit_at_date"][1])
                - (T0 + dt.timedelta(days=300)).date()).days) <= 7


def test_cli_prognosis_json_and_refusal(client: TestClient, keys: dict,
                                        capsys: pytest.CaptureFixture) -> None:
    _history(client, keys["ingest"], "GB1", list(np.linspace(0.05, 0.30, 6)))
    _history(client, keys["ingest"], "TWO", [0.1, 0.2])
    api = client.get("/api/v1/assets/GB1/prognosis", headers={"X-API-Key": keys["read"]}).json()
    capsys.readouterr()
    with pytest.raises(SystemExit) as ex:
        main(["prognosis", "GB1", "--json"])
    assert ex.value.code == 0
    out = json.loads(capsys.readouterr().out)
    assert out == api
    with pytest.raises(SystemExit) as ex:
        main(["prognosis", "TWO", "--json"])
    assert ex.value.code == 2
    err = capsys.readouterr()
    assert err.out == "" and "2 usable wear estimate" in err.err
    with pytest.raises(SystemExit) as ex:
        main(["prognosis", "NOPE", "--json"])
    assert ex.value.code == 2 and "no asset `NOPE`" in capsys.readouterr().err
