"""Every route of the OpenAPI schema: 401 without a key, 403 with too low a role, allowed with
the right one; and auth off lets a local single user in."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from app.crud.apikeys import ROLES

# the role each route needs; a new route must be added here (the test below checks that)
REQUIRED = {
    ("GET", "/api/v1/recordings"): "read",
    ("POST", "/api/v1/recordings"): "ingest",
    ("GET", "/api/v1/recordings/{recording_id}"): "read",
    ("GET", "/api/v1/recordings/{recording_id}/spectrum"): "read",
    ("GET", "/api/v1/recordings/{recording_id}/analysis"): "read",
    ("GET", "/api/v1/model/stiffness"): "read",
    ("GET", "/api/v1/model/backlash"): "read",
    ("GET", "/api/v1/observability"): "read",
    ("GET", "/api/v1/assets"): "read",
    ("POST", "/api/v1/assets"): "admin",
    ("GET", "/api/v1/assets/{asset}"): "read",
    ("GET", "/api/v1/assets/{asset}/trend"): "read",
    ("GET", "/api/v1/assets/{asset}/prognosis"): "read",
    ("GET", "/api/v1/assets/{asset}/trend.csv"): "read",
    ("GET", "/api/v1/assets/{asset}/gearbox"): "read",
    ("PUT", "/api/v1/assets/{asset}/gearbox"): "admin",
    ("PUT", "/api/v1/assets/{asset}/thresholds"): "admin",
    ("DELETE", "/api/v1/assets/{asset}/thresholds"): "admin",
    ("POST", "/api/v1/assets/{asset}/acknowledge"): "ingest",
    ("GET", "/api/v1/assets/{asset}/audit"): "read",
    ("GET", "/api/v1/fleet"): "read",
    ("GET", "/api/v1/whoami"): "read",
    ("GET", "/api/v1/recordings/{recording_id}/report.pdf"): "read",
    ("DELETE", "/api/v1/assets/{asset}/calibration"): "admin",
    ("PUT", "/api/v1/assets/{asset}/baseline"): "admin",
    ("DELETE", "/api/v1/assets/{asset}/baseline"): "admin",
    ("POST", "/api/v1/assets/{asset}/baseline"): "ingest",
    ("GET", "/api/v1/assets/{asset}/twins"): "read",
    ("GET", "/api/v1/assets/{asset}/twins/{version}"): "read",
    ("POST", "/api/v1/calibrations"): "ingest",
    ("GET", "/api/v1/calibrations"): "read",
    ("GET", "/api/v1/calibrations/{calibration_id}"): "read",
    ("POST", "/api/v1/simulations"): "ingest",
    ("POST", "/api/v1/simulations/responses"): "ingest",
    ("POST", "/api/v1/simulations/bifurcations"): "ingest",
    ("GET", "/api/v1/jobs"): "read",
    ("GET", "/api/v1/jobs/{job_id}"): "read",
    ("GET", "/api/v1/library"): "read",
    ("POST", "/api/v1/library/builds"): "admin",
    ("GET", "/api/v1/batch/runs"): "read",
    ("POST", "/api/v1/apikeys"): "admin",
    ("DELETE", "/api/v1/apikeys/{prefix}"): "admin",
}
PUBLIC = {("GET", "/healthz")}


def _routes(client: TestClient) -> set[tuple[str, str]]:
    spec = client.get("/openapi.json").json()
    return {(m.upper(), p) for p, ops in spec["paths"].items() for m in ops}


def _call(client: TestClient, method: str, path: str, key: str | None):
    url = (path.replace("{recording_id}", "1").replace("{asset}", "A1")
           .replace("{job_id}", "j").replace("{calibration_id}", "1").replace("{prefix}", "p")
           .replace("{version}", "1"))
    headers = {"X-API-Key": key} if key else {}
    return client.request(method, url, headers=headers)


def test_every_route_is_classified(client: TestClient) -> None:
    assert _routes(client) == set(REQUIRED) | PUBLIC


@pytest.mark.parametrize("route", sorted(REQUIRED))
def test_roles_on_every_route(client: TestClient, keys: dict, route: tuple[str, str]) -> None:
    method, path = route
    r = _call(client, method, path, None)
    assert r.status_code == 401, r.text
    assert _call(client, method, path, "gw_0000_forged").status_code == 401
    need = ROLES.index(REQUIRED[route])
    for i, role in enumerate(ROLES):
        code = _call(client, method, path, keys[role]).status_code
        if i < need:
            assert code == 403, (role, code)
        else:  # authorised: the route itself answers (404/422 for the dummy ids and bodies)
            assert code not in (401, 403), (role, code)


def test_auth_off_admits_everyone(client: TestClient, monkeypatch: pytest.MonkeyPatch) -> None:
    from app.core.config import get_settings

    monkeypatch.setenv("GEARWATCH_AUTH", "off")
    get_settings.cache_clear()
    assert client.get("/api/v1/assets").status_code == 200
