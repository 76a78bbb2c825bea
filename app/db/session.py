"""Engine and session factory; migrations applied at start-up.

sqlite runs in WAL mode (readers never block the one writer) with a busy timeout, so the API,
the batch runner and job workers can share one file; PostgreSQL is reached through
``postgresql+psycopg://`` with the very same code.
"""

from __future__ import annotations

import contextlib
import fcntl
import functools
import logging
import os
import threading
from collections.abc import Iterator
from pathlib import Path

from alembic import command
from alembic.config import Config
from sqlalchemy import Engine, create_engine, event, text
from sqlalchemy.engine import make_url
from sqlalchemy.orm import Session, sessionmaker

from app.core.config import get_settings
from app.db import writegate
from app.db.writegate import WriteGate

MIGRATIONS_DIR = Path(__file__).resolve().parent / "migrations"
SQLITE_BUSY_TIMEOUT_MS = 30_000  # writers queue for up to 30 s instead of failing at once
# A request's commit checkpoints the WAL (copies it into the database file and fsyncs) once
# the WAL passes this many pages. The service checkpoints in the background instead
# (:class:`Checkpointer`); the threshold stays as the safety net of processes without one
# (CLI batch) and of a stalled checkpointer. 1 MB uploads made SQLite's default (1000 pages)
# checkpoint inside every fourth upload request (commit times: docs/reliability.md).
SQLITE_AUTOCHECKPOINT_PAGES = 16_000  # 64 MB at 4 KiB pages
# every 2 s let the WAL pass the 64 MB above under 8 clients' 1 MB uploads, so commits
# checkpointed again; every 0.5 s it stays below (commit times: docs/reliability.md)
CHECKPOINT_INTERVAL_S = 0.5
_PG_MIGRATION_LOCK = 7_031_977  # arbitrary application-wide pg_advisory_lock key

_engines: dict[str, Engine] = {}
_gates: dict[str, WriteGate] = {}
_factories: dict[str, sessionmaker[Session]] = {}
_lock = threading.Lock()


DB_FILE_MODE = 0o600  # the database (and sqlite's -wal/-shm, which copy its mode)


def _sqlite_pragmas(dbapi_conn, _record) -> None:  # noqa: ANN001 - DBAPI hook
    cur = dbapi_conn.cursor()
    cur.execute("PRAGMA journal_mode=WAL")
    # FULL (default): the WAL is fsynced at every commit, so an acknowledged upload survives
    # a power cut; NORMAL syncs at checkpoints only (docs/reliability.md has the cost)
    cur.execute(f"PRAGMA synchronous={get_settings().SQLITE_SYNCHRONOUS}")
    cur.execute("PRAGMA foreign_keys=ON")
    cur.execute(f"PRAGMA busy_timeout={SQLITE_BUSY_TIMEOUT_MS}")
    cur.execute(f"PRAGMA wal_autocheckpoint={SQLITE_AUTOCHECKPOINT_PAGES}")
    cur.close()


class Checkpointer:
    """Background WAL checkpoints of one sqlite database (no-op for other backends).

    Every ``interval_s`` a PASSIVE checkpoint (never blocks readers or the writer; it copies
    what it can) runs on its own connection, so the fsync of the database file happens
    outside request latency. Several processes may each run one: sqlite lets one checkpoint
    at a time and the others return at once.
    """

    def __init__(self, url: str, interval_s: float = CHECKPOINT_INTERVAL_S) -> None:
        self.url, self.interval_s = url, interval_s
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None

    def start(self) -> None:
        if make_url(self.url).get_backend_name() != "sqlite" or self._thread is not None:
            return
        self._thread = threading.Thread(target=self._run, name="sqlite-checkpoint",
                                        daemon=True)
        self._thread.start()

    def _run(self) -> None:
        log = logging.getLogger("gearwatch.db")
        while not self._stop.wait(self.interval_s):
            try:
                raw = get_engine(self.url).raw_connection()  # autocommit: no BEGIN first
                try:
                    cur = raw.cursor()
                    cur.execute("PRAGMA wal_checkpoint(PASSIVE)")
                    cur.close()
                finally:
                    raw.close()
            except Exception as exc:  # a failed checkpoint is retried; the WAL keeps the data
                log.warning("sqlite checkpoint failed (retried in %.0f s): %s",
                            self.interval_s, exc)

    def stop(self) -> None:
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=10)
            self._thread = None


# Execution option marking a transaction that will write. On sqlite it starts with BEGIN
# IMMEDIATE: the write lock is taken (waiting up to the busy timeout) before the first read, so
# a read-then-write transaction can never fail with SQLITE_BUSY_SNAPSHOT when another process
# committed in between. WAL readers are never blocked by it. PostgreSQL ignores the option.
WRITE = {"gearwatch_write": True}


def _sqlite_begin(gate: WriteGate | None, conn) -> None:  # noqa: ANN001
    if not conn.get_execution_options().get("gearwatch_write", False):
        conn.exec_driver_sql("BEGIN")
        return
    raw = conn.connection.dbapi_connection
    if gate is not None:
        gate.acquire(raw)  # the writers' queue: see app.db.writegate
    try:
        conn.exec_driver_sql("BEGIN IMMEDIATE")
    except BaseException:
        if gate is not None:
            gate.release(raw)
        raise


_FLUSHED = "gearwatch_flushed"  # session.info key: the open transaction has written rows


@event.listens_for(Session, "after_flush")
def _mark_flushed(session: Session, _ctx) -> None:  # noqa: ANN001 - SQLAlchemy hook
    session.info[_FLUSHED] = True


@event.listens_for(Session, "after_transaction_end")
def _clear_flushed(session: Session, transaction) -> None:  # noqa: ANN001 - SQLAlchemy hook
    if transaction.parent is None:  # the outermost one (a savepoint's end keeps the rows)
        session.info.pop(_FLUSHED, None)


def end_read(session: Session) -> None:
    """End ``session``'s read-only transaction (releases its sqlite snapshot).

    A transaction that has written (pending or already flushed rows) is an error, not a
    rollback: ending it here would silently undo those writes.
    """
    if session.new or session.dirty or session.deleted or session.info.get(_FLUSHED):
        raise RuntimeError("end_read() with uncommitted changes; commit or roll back first")
    if session.in_transaction():
        session.rollback()


def begin_write(session: Session) -> None:
    """Start ``session``'s next transaction as a writing one (see :data:`WRITE`); an open
    read-only transaction is ended first, pending changes are an error."""
    end_read(session)
    session.connection(execution_options=WRITE)


def get_engine(url: str) -> Engine:
    """One pooled engine per URL (created on first use)."""
    with _lock:
        eng = _engines.get(url)
        if eng is None:
            u = make_url(url)
            if u.get_backend_name() == "sqlite":
                if u.database and u.database != ":memory:":
                    Path(u.database).parent.mkdir(parents=True, exist_ok=True)
                    _create_private(Path(u.database))
                eng = create_engine(url, connect_args={"check_same_thread": False,
                                                       "timeout": SQLITE_BUSY_TIMEOUT_MS / 1000})
                event.listen(eng, "connect", _sqlite_pragmas)
                # let SQLAlchemy, not pysqlite, issue BEGIN so transactions are real
                event.listen(eng, "connect",
                             lambda c, _r: setattr(c, "isolation_level", None))
                gate = None
                if u.database and u.database != ":memory:" and "mode=memory" not in url:
                    gate = WriteGate(f"{u.database}.write-gate", SQLITE_BUSY_TIMEOUT_MS / 1000)
                    writegate.install(eng, gate)
                    _gates[url] = gate
                event.listen(eng, "begin", functools.partial(_sqlite_begin, gate))
            else:
                eng = create_engine(url, pool_pre_ping=True, pool_size=10, max_overflow=10)
            _engines[url] = eng
        return eng


def _create_private(path: Path) -> None:
    """Create an empty database file readable by its owner only (sqlite would create it with
    the umask's 0644; its -wal and -shm files take the database file's mode)."""
    try:
        os.close(os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_CLOEXEC,
                         DB_FILE_MODE))
    except FileExistsError:
        pass


def write_gate(url: str) -> WriteGate | None:
    """The writers' gate of a sqlite file's engine (None for other databases)."""
    get_engine(url)
    return _gates.get(url)


def _forget_pools_after_fork() -> None:
    """In a forked child, drop the inherited connection pools without closing them: their
    sockets belong to the parent (a PostgreSQL connection used by two processes corrupts both
    sessions: "server closed the connection unexpectedly"); the child opens its own."""
    global _lock
    _lock = threading.Lock()  # another thread may have held it at fork time
    for eng in _engines.values():
        eng.dispose(close=False)


os.register_at_fork(after_in_child=_forget_pools_after_fork)


def session_factory(url: str) -> sessionmaker[Session]:
    with _lock:
        f = _factories.get(url)
    if f is None:
        f = sessionmaker(bind=get_engine(url), expire_on_commit=False)
        with _lock:
            _factories[url] = f
    return f


@contextlib.contextmanager
def session_scope(url: str, *, write: bool = True) -> Iterator[Session]:
    """A session committed on success and rolled back on any error (one transaction);
    ``write`` (default) starts it as a writing transaction (:func:`begin_write`)."""
    session = session_factory(url)()
    try:
        if write:
            session.connection(execution_options=WRITE)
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
        for gate in _gates.values():
            gate.close()
        _gates.clear()


def migrate(url: str, *, lock_dir: Path | None = None) -> None:
    """Apply the Alembic migrations up to head, safely when several processes start at once.

    PostgreSQL serialises concurrent starters with an advisory lock, sqlite with a file lock
    next to the database (or in ``lock_dir``).
    """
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
