"""schemathesis 4 over the whole OpenAPI schema, in process, with an admin key: 0 server errors.

Every operation of ``/openapi.json`` gets ``MAX_EXAMPLES`` generated requests (valid and
invalid bodies, parameters and files) against the real app with the real readers. A 5xx fails
the test. Long work (calibrations, simulations, sweeps) is only queued as jobs: the app runs
with ``background=False``, so no job runner picks them up. The responses are tallied in
``TALLY`` and printed at the end (``-s``).
"""

from __future__ import annotations

import collections
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

import pytest
import schemathesis
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from schemathesis import GenerationMode

from app.core.config import get_settings
from app.db.session import dispose_engines, migrate, session_scope

MAX_EXAMPLES = 120  # per operation (18 operations): well under a minute on this machine
TALLY: collections.Counter = collections.Counter()
ENV = ("GEARWATCH_DATA_DIR", "GEARWATCH_DATABASE_URL", "GEARWATCH_AUTH",
       "GEARWATCH_MAX_UPLOAD_MB", "GEARWATCH_RATE_LIMIT_PER_S", "GEARWATCH_INBOX_DIR")


@pytest.fixture(scope="module")
def admin_app() -> Iterator[tuple[object, str]]:
    """The real app on a fresh sqlite database, and an admin key (environment restored)."""
    from app.crud import apikeys
    from app.main import create_app

    saved = {k: os.environ.get(k) for k in ENV}
    with tempfile.TemporaryDirectory() as tmp:
        url = f"sqlite:///{Path(tmp) / 'gw.db'}"
        os.environ.update(GEARWATCH_DATA_DIR=str(Path(tmp) / "data"), GEARWATCH_DATABASE_URL=url,
                          GEARWATCH_AUTH="on", GEARWATCH_MAX_UPLOAD_MB="1",
                          GEARWATCH_RATE_LIMIT_PER_S="0")
        os.environ.pop("GEARWATCH_INBOX_DIR", None)
        get_settings.cache_clear()
        migrate(url)
        with session_scope(url) as s:
            _, key = apikeys.create_api_key(session=s, role="admin", name="schemathesis")
        try:
            yield create_app(background=False), key
        finally:
            for k, v in saved.items():
                if v is None:
                    os.environ.pop(k, None)
                else:
                    os.environ[k] = v
            get_settings.cache_clear()
            dispose_engines()
    print(f"\nschemathesis responses by (method, path, status): {sum(TALLY.values())} calls")
    for k in sorted(TALLY):
        print(f"  {k}: {TALLY[k]}")


def _operations(app: object) -> dict[str, object]:
    schema = schemathesis.openapi.from_asgi("/openapi.json", app)
    return {r.ok().label: r.ok() for r in schema.get_all_operations()}


def _labels() -> list[str]:
    from app.main import create_app

    return sorted(_operations(create_app(background=False)))  # the schema needs no settings


@pytest.fixture(scope="module")
def operations(admin_app: tuple[object, str]) -> dict[str, object]:
    return _operations(admin_app[0])


@pytest.mark.parametrize("label", _labels())
def test_no_server_error(label: str, operations: dict[str, object],
                         admin_app: tuple[object, str]) -> None:
    """Positive and negative examples of one operation: no 5xx."""
    _, key = admin_app
    op = operations[label]
    strategies = [op.as_strategy(GenerationMode.POSITIVE)]
    try:
        strategies.append(op.as_strategy(GenerationMode.NEGATIVE))
    except Exception:  # noqa: BLE001 - an operation with nothing to negate
        pass

    @given(case=st.one_of(strategies))
    @settings(max_examples=MAX_EXAMPLES, deadline=None, database=None,
              suppress_health_check=list(HealthCheck))
    def run(case) -> None:  # noqa: ANN001
        # Prefer: calibrations are queued, not run (a real one takes 30 s); the synchronous
        # path is tested in test_calibration_jobs
        resp = case.call(headers={"X-API-Key": key, "Prefer": "respond-async"})
        key_ = (case.method.upper(), case.operation.path)
        TALLY[(*key_, resp.status_code)] += 1
        assert resp.status_code < 500, (
            f"{key_} -> {resp.status_code}: {resp.text[:300]}\n{case.as_curl_command()}")

    run()
