"""Fixtures of the service tests: settings on a temporary database (sqlite, and PostgreSQL
when a server answers), a TestClient, and one API key per role."""

from __future__ import annotations

import uuid
from collections.abc import Iterator
from pathlib import Path

import pytest
from fastapi.testclient import TestClient

from app.core.config import Settings, get_settings
from app.db.session import dispose_engines, migrate, session_scope
from tests.app import fake_analysis

PG_USERS = ("postgres", "root")
PG_HOSTPORT = "127.0.0.1:5432"
PG_DB = "test"


def postgres_base_url() -> str | None:
    """A URL of the machine's PostgreSQL ``test`` database, or None when none answers."""
    try:
        import psycopg
    except ImportError:
        return None
    for user in PG_USERS:
        try:
            with psycopg.connect(f"postgresql://{user}@{PG_HOSTPORT}/{PG_DB}",
                                 connect_timeout=3):
                return f"postgresql+psycopg://{user}@{PG_HOSTPORT}/{PG_DB}"
        except Exception:  # noqa: BLE001 - any failure means: no usable server
            continue
    return None


@pytest.fixture(scope="session")
def pg_url() -> str:
    url = postgres_base_url()
    if url is None:
        pytest.skip(f"no PostgreSQL answers at {PG_HOSTPORT}/{PG_DB} as {' or '.join(PG_USERS)}")
    return url


def _pg_schema_url(base: str) -> tuple[str, str]:
    import psycopg

    schema = f"gw_test_{uuid.uuid4().hex[:12]}"
    with psycopg.connect(base.replace("+psycopg", ""), autocommit=True) as c:
        c.execute(f'CREATE SCHEMA "{schema}"')
    return f"{base}?options=-csearch_path%3D{schema}", schema


def _pg_drop(base: str, schema: str) -> None:
    import psycopg

    with psycopg.connect(base.replace("+psycopg", ""), autocommit=True) as c:
        c.execute(f'DROP SCHEMA IF EXISTS "{schema}" CASCADE')


@pytest.fixture(params=["sqlite", pytest.param("postgres", marks=pytest.mark.postgres)])
def db_url(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[str]:
    """A fresh, migrated database: a sqlite file, or a unique schema on PostgreSQL."""
    if request.param == "sqlite":
        url = f"sqlite:///{tmp_path / 'gw.db'}"
        migrate(url)
        yield url
        dispose_engines()
        return
    base = request.getfixturevalue("pg_url")
    url, schema = _pg_schema_url(base)
    migrate(url)
    try:
        yield url
    finally:
        dispose_engines()
        _pg_drop(base, schema)


@pytest.fixture
def sqlite_url(tmp_path: Path) -> Iterator[str]:
    url = f"sqlite:///{tmp_path / 'gw.db'}"
    migrate(url)
    yield url
    dispose_engines()


@pytest.fixture
def db_settings(tmp_path: Path, db_url: str, monkeypatch: pytest.MonkeyPatch
                ) -> Iterator[Settings]:
    """Settings on each storage backend in turn (sqlite, PostgreSQL)."""
    yield from _settings(tmp_path, db_url, monkeypatch)


@pytest.fixture
def settings(tmp_path: Path, sqlite_url: str, monkeypatch: pytest.MonkeyPatch
             ) -> Iterator[Settings]:
    """Settings on a fresh sqlite database (API tests)."""
    yield from _settings(tmp_path, sqlite_url, monkeypatch)


def _settings(tmp_path: Path, db_url: str, monkeypatch: pytest.MonkeyPatch
              ) -> Iterator[Settings]:
    monkeypatch.setenv("GEARWATCH_DATA_DIR", str(tmp_path / "data"))
    monkeypatch.setenv("GEARWATCH_DATABASE_URL", db_url)
    monkeypatch.setenv("GEARWATCH_AUTH", "on")
    monkeypatch.setenv("GEARWATCH_MAX_UPLOAD_MB", "1")
    monkeypatch.delenv("GEARWATCH_INBOX_DIR", raising=False)
    get_settings.cache_clear()
    yield get_settings()
    get_settings.cache_clear()


@pytest.fixture
def fake(monkeypatch: pytest.MonkeyPatch) -> None:
    fake_analysis.install(monkeypatch)


@pytest.fixture
def client(settings: Settings, fake: None) -> Iterator[TestClient]:
    from app.main import create_app

    with TestClient(create_app(background=False)) as c:
        yield c


@pytest.fixture
def keys(settings: Settings) -> dict[str, str]:
    """One fresh clear key per role."""
    from app.crud import apikeys

    out = {}
    with session_scope(settings.database_url) as s:
        for role in apikeys.ROLES:
            _, out[role] = apikeys.create_api_key(session=s, role=role)
    return out


@pytest.fixture
def progress_seen(monkeypatch: pytest.MonkeyPatch) -> list[float]:
    """Every progress value a job stores (``app.crud.jobs.set_progress``), in order."""
    from app.crud import jobs as jobs_crud

    seen: list[float] = []
    real = jobs_crud.set_progress
    monkeypatch.setattr(jobs_crud, "set_progress",
                        lambda **kw: (seen.append(kw["progress"]), real(**kw)))
    return seen
