"""The key is checked before the body is read: a refused upload consumes none of its body;
failed authentications are rate-limited per client address, whatever key they rotate."""

from __future__ import annotations

import secrets
from collections.abc import Iterator

import pytest
from fastapi.testclient import TestClient
from sqlalchemy import func, select

from app.api.ratelimit import caller_identity
from app.core.config import Settings, get_settings
from app.db.models import RecordingRow
from app.db.session import session_scope
from tests.app.fake_analysis import sine_csv

BOUNDARY = "gwboundary"
CHUNK = 64 * 1024


class Body:
    """A multipart upload streamed in chunks, counting how many the server pulled."""

    def __init__(self, payload: bytes) -> None:
        self.payload, self.chunks_read = payload, 0

    def __iter__(self) -> Iterator[bytes]:
        head = (f"--{BOUNDARY}\r\nContent-Disposition: form-data; name=\"file\"; "
                f"filename=\"big.csv\"\r\nContent-Type: text/csv\r\n\r\n").encode()
        tail = f"\r\n--{BOUNDARY}--\r\n".encode()
        whole = head + self.payload + tail
        for i in range(0, len(whole), CHUNK):
            self.chunks_read += 1
            yield whole[i:i + CHUNK]


def _post(client: TestClient, body: Body, key: str | None) -> int:
    headers = {"content-type": f"multipart/form-data; boundary={BOUNDARY}"}
    if key is not None:
        headers["X-API-Key"] = key
    return client.post("/api/v1/recordings", content=iter(body), headers=headers).status_code


def _recordings(settings: Settings) -> int:
    with session_scope(settings.database_url) as s:
        return int(s.scalar(select(func.count()).select_from(RecordingRow)))


@pytest.mark.parametrize("who", ["anonymous", "bogus", "read-role"])
def test_a_refused_upload_reads_none_of_its_body(client: TestClient, keys: dict[str, str],
                                                 settings: Settings, who: str) -> None:
    key = {"anonymous": None, "bogus": "gw_0123456789ab_" + "x" * 32,
           "read-role": keys["read"]}[who]
    body = Body(b"0," * 200_000)  # 400 kB of payload
    code = _post(client, body, key)
    assert code == (403 if who == "read-role" else 401)
    assert body.chunks_read == 0
    assert _recordings(settings) == 0


def test_an_accepted_upload_is_read(client: TestClient, keys: dict[str, str],
                                    settings: Settings) -> None:
    body = Body(sine_csv(1.0))
    assert _post(client, body, keys["ingest"]) == 201
    assert body.chunks_read > 0 and _recordings(settings) == 1


def test_refusals_carry_www_authenticate_and_close(client: TestClient) -> None:
    r = client.post("/api/v1/recordings", content=b"x" * 1000,
                    headers={"content-type": f"multipart/form-data; boundary={BOUNDARY}"})
    assert r.status_code == 401 and r.headers["www-authenticate"] == "X-API-Key"
    assert r.headers["connection"] == "close"
    assert "X-API-Key" in r.json()["detail"]


def test_rotating_bogus_keys_are_rate_limited_per_address(
        client: TestClient, keys: dict[str, str], monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("GEARWATCH_RATE_LIMIT_PER_S", "0.01")  # no refill during the test
    monkeypatch.setenv("GEARWATCH_RATE_LIMIT_BURST", "3")
    get_settings.cache_clear()
    codes = [client.get("/api/v1/assets", headers={
        "X-API-Key": f"gw_{secrets.token_hex(6)}_{secrets.token_urlsafe(24)}"}).status_code
        for _ in range(5)]
    assert codes == [401, 401, 401, 429, 429]
    # a valid key from the same address is its own caller, not blocked by the failures
    assert client.get("/api/v1/assets", headers={"X-API-Key": keys["read"]}).status_code == 200


def test_an_unverified_key_is_not_a_rate_limit_identity() -> None:
    scope = {"headers": [(b"x-api-key", b"gw_abc_secret")], "client": ("10.0.0.1", 5)}
    assert caller_identity(scope) == "addr:10.0.0.1"
    verified = {**scope, "state": {"gearwatch_principal": ("read", "abc")}}
    assert caller_identity(verified).startswith("key:")
