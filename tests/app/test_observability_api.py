"""``GET /api/v1/observability``: the map needs a built library; unknown assets are 404."""

from __future__ import annotations

from fastapi.testclient import TestClient


def test_observability_without_a_library_says_how_to_build_it(client: TestClient,
                                                               keys: dict) -> None:
    r = client.get("/api/v1/observability", headers={"X-API-Key": keys["read"]})
    assert r.status_code == 409, r.text
    assert "library/builds" in r.text


def test_observability_of_an_unknown_asset_is_404(client: TestClient, keys: dict) -> None:
    r = client.get("/api/v1/observability?asset=NOPE-1", headers={"X-API-Key": keys["read"]})
    assert r.status_code == 404 and "NOPE-1" in r.text
    bad = client.get("/api/v1/observability?wear_mm=-1", headers={"X-API-Key": keys["read"]})
    assert bad.status_code == 422


def test_observability_needs_a_key(client: TestClient) -> None:
    assert client.get("/api/v1/observability").status_code == 401
