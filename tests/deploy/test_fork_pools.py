"""A forked worker (the batch runner's analysis pool) must not reuse the parent's pooled
PostgreSQL connection: two processes on one socket corrupt both sessions."""

from __future__ import annotations

import multiprocessing as mp
from concurrent.futures import ProcessPoolExecutor

import pytest
from sqlalchemy import text

from app.db.session import dispose_engines, session_scope
from tests.app.conftest import postgres_base_url

pytestmark = pytest.mark.postgres


def _backend_pid(url: str) -> int:
    with session_scope(url, write=False) as s:
        return int(s.execute(text("SELECT pg_backend_pid()")).scalar_one())


def test_forked_child_opens_its_own_connection():
    url = postgres_base_url()
    if url is None:
        pytest.skip("no PostgreSQL answers at 127.0.0.1:5432/test")
    try:
        parent = _backend_pid(url)  # the connection is now checked in to the pool
        with ProcessPoolExecutor(1, mp_context=mp.get_context("fork")) as pool:
            child = pool.submit(_backend_pid, url).result(timeout=60)
        assert child != parent, "the forked child used the parent's pooled connection"
        # and the parent's connection survived the child's exit
        assert _backend_pid(url) == parent
    finally:
        dispose_engines()
