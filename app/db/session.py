"""Engine and session factory; migrations applied at start-up.

sqlite runs in WAL mode (readers never block the one writer) with a busy timeout, so the API,
the batch runner and job workers can share one file; PostgreSQL is reached through
``postgresql+psycopg://`` with the very same code.
"""

from __future__ import annotations

import contextlib
import fcntl
import threading
from collections.abc import Iterator
from pathlib import Path

from sqlalchemy import Engine, create_engine, event, text
from sqlalchemy.engine import make_url
from sqlalchemy.orm import Session, sessionmaker

MIGRATIONS_DIR = Path(__file__).resolve().parent / "migrations"
SQLITE_BUSY_TIMEOUT_MS = 30_000  # writers queue for up to 30 s instead of failing at once
_PG_MIGRATION_LOCK = 7_031_977  # arbitrary application-wide pg_advisory_lock key

_engines: dict[str, Engine] = {}
_factories: dict[str, sessionmaker[Session]] = {}
_lock = threading.Lock()


def _sqlite_pragmas(dbapi_conn, _record) -> None:  # noqa: ANN001 - DBAPI hook
    cur = dbapi_conn.cursor()
    cur.execute("PRAGMA journal_mode=WAL")
    cur.execute("PRAGMA synchronous=NORMAL")  # durable at each checkpoint; safe in WAL
    cur.execute("PRAGMA foreign_keys=ON")
    cur.execute(f"PRAGMA busy_timeout={SQLITE_BUSY_TIMEOUT_MS}")
    cur.close()


def _sqlite_begin(conn) -> None:  # noqa: ANN001
    # Readers: plain BEGIN. A read-then-write transaction (ingest, batch ledger) must take the
    # write lock at BEGIN (IMMEDIATE): upgrading a read snapshot that another writer has
    # overtaken fails at once with "database is locked", without waiting the busy timeout.
    immediate = conn.get_execution_options().get(WRITE_OPTION)
    conn.exec_driver_sql("BEGIN IMMEDIATE" if immediate else "BEGIN")


WRITE_OPTION = "gearwatch_write_transaction"


def write_transaction(session: Session) -> None:
    """Declare the session's (not yet begun) transaction a writer: on sqlite it begins with
    ``BEGIN IMMEDIATE`` and so queues behind other writers (busy timeout) instead of failing;
    elsewhere a no-op."""
    session.connection(execution_options={WRITE_OPTION: True})


def get_engine(url: str) -> Engine:
    """One pooled engine per URL (created on first use)."""
    with _lock:
        eng = _engines.get(url)
        if eng is None:
            u = make_url(url)
            if u.get_backend_name() == "sqlite":
                if u.database and u.database != ":memory:":
                    Path(u.database).parent.mkdir(parents=True, exist_ok=True)
                eng = create_engine(url, connect_args={"check_same_thread": False,
                                                       "timeout": SQLITE_BUSY_TIMEOUT_MS / 1000})
                event.listen(eng, "connect", _sqlite_pragmas)
                # let SQLAlchemy, not pysqlite, issue BEGIN so transactions are real
                event.listen(eng, "connect",
                             lambda c, _r: setattr(c, "isolation_level", None))
                event.listen(eng, "begin", _sqlite_begin)
            else:
                eng = create_engine(url, pool_pre_ping=True, pool_size=10, max_overflow=10)
            _engines[url] = eng
        return eng


def session_factory(url: str) -> sessionmaker[Session]:
    with _lock:
        f = _factories.get(url)
    if f is None:
        f = sessionmaker(bind=get_engine(url), expire_on_commit=False)
        with _lock:
            _factories[url] = f
    return f


@contextlib.contextmanager
def session_scope(url: str) -> Iterator[Session]:
    """A session committed on success and rolled back on any error (one transaction)."""
    session = session_factory(url)()
    try:
        yield session
        session.commit()
    except BaseException:
        session.rollback()
        raise
    finally:
        session.close()


def dispose_engines() -> None:
    """Close every pooled connection (tests, and after fork in worker processes)."""
    with _lock:
        for eng in _engines.values():
            eng.dispose()
        _engines.clear()
        _factories.clear()


def migrate(url: str, *, lock_dir: Path | None = None) -> None:
    """Apply the Alembic migrations up to head, safely when several processes start at once.

    PostgreSQL serialises concurrent starters with an advisory lock, sqlite with a file lock
    next to the database (or in ``lock_dir``).
    """
    from alembic import command
    from alembic.config import Config

    cfg = Config()
    cfg.set_main_option("script_location", str(MIGRATIONS_DIR))
    cfg.set_main_option("sqlalchemy.url", url.replace("%", "%%"))
    eng = get_engine(url)
    u = make_url(url)
    if u.get_backend_name() == "sqlite":
        db = u.database if u.database and u.database != ":memory:" else None
        lock_path = (Path(db).with_suffix(".migrate.lock") if db
                     else (lock_dir or Path(".")) / ".gearwatch-migrate.lock")
        lock_path.parent.mkdir(parents=True, exist_ok=True)
        with open(lock_path, "a") as fh:
            fcntl.flock(fh, fcntl.LOCK_EX)
            try:
                with eng.begin() as conn:
                    cfg.attributes["connection"] = conn
                    command.upgrade(cfg, "head")
            finally:
                fcntl.flock(fh, fcntl.LOCK_UN)
    else:
        with eng.connect() as conn:
            conn.execute(text("SELECT pg_advisory_lock(:k)"), {"k": _PG_MIGRATION_LOCK})
            conn.commit()
            try:
                with conn.begin():
                    cfg.attributes["connection"] = conn
                    command.upgrade(cfg, "head")
            finally:
                conn.execute(text("SELECT pg_advisory_unlock(:k)"), {"k": _PG_MIGRATION_LOCK})
                conn.commit()
