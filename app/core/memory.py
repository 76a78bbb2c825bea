"""glibc malloc settings for a long-running service process.

Seen under load (``bench/bench_load.py``, 50 clients; figures in docs/reliability.md): with
the analysis run by whichever of the request threads held the gate, the RSS grew steadily
while traced Python memory stayed flat: every thread that ever ran an analysis got its own
malloc arena, and numpy's ~0.4 MB arrays, once glibc had raised its dynamic mmap threshold
past them, were carved from all of those arenas and fragmented them. The service therefore
(a) runs analyses on a fixed set of threads (:func:`app.services.ingest.analysis_pool`),
(b) caps the arenas at 2 here, and (c) trims free heap pages back to the OS now and then
(:func:`trim`).

The mmap threshold is left dynamic on purpose: fixing it at 256 KiB (every large numpy
temporary mapped and unmapped whole, with fresh zeroed pages each time) made one analysis
markedly slower (measured in-process back to back); the arena cap alone cost nothing
measurable.

On other C libraries every function here is a no-op.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import logging
import threading

log = logging.getLogger("gearwatch.memory")

M_ARENA_MAX = -8  # mallopt parameter number (glibc malloc.h)
ARENA_MAX = 2

_libc: ctypes.CDLL | None = None
_tuned = False
_lock = threading.Lock()


def _glibc() -> ctypes.CDLL | None:
    global _libc
    if _libc is None:
        name = ctypes.util.find_library("c")
        try:
            lib = ctypes.CDLL(name or "libc.so.6")
            lib.mallopt  # noqa: B018 - glibc only
            lib.malloc_trim  # noqa: B018
        except (OSError, AttributeError):
            return None
        _libc = lib
    return _libc


def tune_malloc() -> bool:
    """Cap the malloc arenas (once per process); True if applied."""
    global _tuned
    with _lock:
        if _tuned:
            return True
        lib = _glibc()
        if lib is None:
            return False
        ok = bool(lib.mallopt(M_ARENA_MAX, ARENA_MAX))
        if not ok:
            log.warning("mallopt refused the arena cap; memory may grow under load")
        _tuned = ok
        return ok


def trim() -> None:
    """Give free heap pages back to the OS (``malloc_trim(0)``); cheap, safe at any time."""
    lib = _glibc()
    if lib is not None:
        lib.malloc_trim(0)
