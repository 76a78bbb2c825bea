"""``GET /api/v1/library``: one library's signatures, chosen by asset or as the reference, the
same library the asset's diagnoses match against (used by the dashboard's context page)."""

from __future__ import annotations

from fastapi.testclient import TestClient

from app.core.config import Settings
from app.crud import assets as assets_crud
from app.crud import library as lib_crud
from app.db.session import session_scope
from app.services.analysis import gearbox_for
from app.services.library_store import library_state


def _sig(wear: float) -> dict:
    return {"wear_mm": wear, "rpm": 4380.0, "torque_nm": 100.0, "features": {"rms": 1 + wear},
            "spread": {"rms": 0.1}}


def test_library_of_an_asset_and_the_reference(client: TestClient, keys: dict,
                                               settings: Settings) -> None:
    ref_key = library_state(settings=settings, gearbox=gearbox_for(None))["key"]
    with session_scope(settings.database_url) as s:
        lib_crud.replace_signatures(session=s, model_hash=ref_key,
                                    signatures=[_sig(0.0), _sig(0.2)])
        lib_crud.replace_signatures(session=s, model_hash="another-model",
                                    signatures=[_sig(0.1)])
    h = {"X-API-Key": keys["read"]}
    every = client.get("/api/v1/library", headers=h).json()
    assert every["count"] == 3 and set(every["model_hashes"]) == {ref_key, "another-model"}
    ref = client.get("/api/v1/library", headers=h, params={"reference": "true"}).json()
    assert ref["count"] == 2 and ref["model_hashes"] == [ref_key]
    assert {x["model_hash"] for x in ref["items"]} == {ref_key}
    assert client.post("/api/v1/assets", headers={"X-API-Key": keys["admin"]},
                       json={"asset": "GB-L"}).status_code in (200, 201)
    # an asset without geometry or calibration matches against the reference library
    mine = client.get("/api/v1/library", headers=h, params={"asset": "GB-L"}).json()
    assert mine["model_hashes"] == [ref_key] and mine["count"] == 2
    # calibrated, but its library not built yet: its diagnoses (and so this) use the
    # uncalibrated one
    with session_scope(settings.database_url) as s:
        gb = assets_crud.get_gearbox(session=s, asset="GB-L")
        assets_crud.set_calibrated_model(session=s, gb=gb, effects={
            "eccentricity": {"pinion_um": 10.0}}, calibration_id=None)
    mine = client.get("/api/v1/library", headers=h, params={"asset": "GB-L"}).json()
    assert mine["model_hashes"] == [ref_key]
    assert client.get("/api/v1/library", headers=h,
                      params={"asset": "NOPE"}).status_code == 404
    r = client.get("/api/v1/library", headers=h, params={"asset": "GB-L", "reference": "true"})
    assert r.status_code == 422 and "at most one" in r.json()["detail"]
