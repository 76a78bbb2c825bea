"""One sqlite writer at a time across threads and processes, handed over without sleeping.

sqlite lets one transaction write at a time. A writer that finds the write lock taken sleeps
in sqlite's busy handler and tries again after 1, 2, 5, 10 ... up to 100 ms, so under a steady
stream of uploads a wait of a few milliseconds often became one of a hundred or more (the
waits measured: docs/reliability.md). The gate queues the writers of one process on a lock
and the processes on an ``flock`` of ``DATABASE.write-gate`` polled every half millisecond, so
the next writer starts within about half a millisecond of the last commit; sqlite's own lock
stays in force underneath (a process without the gate, such as an old CLI, is still safe).

Only writing transactions pass the gate (``begin_write``, see :data:`app.db.session.WRITE`);
readers never wait. The gate is let go when the transaction commits or rolls back, or at the
latest when its connection goes back to the pool or is closed.
"""

from __future__ import annotations

import fcntl
import os
import sqlite3
import threading
import time
import weakref
from typing import Any

from sqlalchemy import event
from sqlalchemy.exc import OperationalError

POLL_S = 0.0005  # a waiting process tries the flock this often


class WriteGate:
    """The writers' queue of one sqlite database file (one instance per process and file)."""

    def __init__(self, path: str, timeout_s: float) -> None:
        self.path, self.timeout_s = path, timeout_s
        self._lock = threading.Lock()
        self._fd: int | None = None
        self._owner: Any = None  # the DBAPI connection of the transaction holding the gate
        ref = weakref.ref(self)  # the fork hook must not keep a disposed engine's gate alive
        os.register_at_fork(after_in_child=lambda: (g := ref()) is not None and g._forget())

    def close(self) -> None:
        """Close the lock file (engine disposed); a gate still held keeps it until released."""
        if self._fd is not None and self._owner is None:
            os.close(self._fd)
            self._fd = None

    def _forget(self) -> None:
        # a forked child shares the parent's open file (and so its flock): it opens its own
        if self._fd is not None:
            os.close(self._fd)
        self._lock, self._fd, self._owner = threading.Lock(), None, None

    def acquire(self, owner: Any) -> None:
        """Wait for the gate (at most ``timeout_s``, then the 503 of a locked database)."""
        deadline = time.monotonic() + self.timeout_s
        if not self._lock.acquire(timeout=self.timeout_s):
            raise _locked(self.timeout_s)
        try:
            if self._fd is None:
                self._fd = os.open(self.path, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC, 0o600)
            while True:
                try:
                    fcntl.flock(self._fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
                    break
                except BlockingIOError:
                    if time.monotonic() > deadline:
                        raise _locked(self.timeout_s) from None
                    time.sleep(POLL_S)
        except BaseException:
            self._lock.release()
            raise
        self._owner = owner

    def release(self, owner: Any) -> None:
        """Let the gate go if ``owner``'s transaction holds it (else nothing)."""
        if owner is None or self._owner is not owner:
            return
        self._owner = None
        if self._fd is not None:
            fcntl.flock(self._fd, fcntl.LOCK_UN)
        self._lock.release()

    @property
    def held(self) -> bool:
        return self._owner is not None


def _locked(timeout_s: float) -> OperationalError:
    return OperationalError("BEGIN IMMEDIATE", None, sqlite3.OperationalError(
        f"database is locked: another writer held it for more than {timeout_s:g} s"))


def install(engine: Any, gate: WriteGate) -> None:
    """Release ``gate`` after every commit and rollback of ``engine``'s connections, and when
    a connection is checked in, reset, invalidated or closed (the acquiring side is
    ``app.db.session._sqlite_begin``)."""
    dialect = engine.dialect
    commit, rollback = dialect.do_commit, dialect.do_rollback

    def do_commit(conn: Any) -> None:
        try:
            commit(conn)
        finally:
            gate.release(_raw(conn))

    def do_rollback(conn: Any) -> None:
        try:
            rollback(conn)
        finally:
            gate.release(_raw(conn))

    dialect.do_commit, dialect.do_rollback = do_commit, do_rollback
    for name in ("checkin", "reset", "invalidate", "close", "close_detached"):
        event.listen(engine, name, lambda raw, *_a: gate.release(raw))


def _raw(conn: Any) -> Any:
    """The sqlite3 connection behind a pool proxy (or the connection itself)."""
    return getattr(conn, "dbapi_connection", conn)
