"""glibc malloc settings for a long-running service process.

Measured (``bench/bench_load.py``, 50 clients): with the analysis run by whichever of the
request threads held the gate, the RSS grew by about 20 MB/min while traced Python memory
stayed flat: every thread that ever ran an analysis got its own malloc arena, and numpy's
~0.4 MB arrays, once glibc had raised its dynamic mmap threshold past them, were carved from
all of those arenas and fragmented them. The service therefore (a) runs analyses on a fixed
set of threads (:func:`app.services.ingest.analysis_pool`), (b) caps the arenas and fixes the
mmap threshold here, so large arrays are mapped and unmapped whole, and (c) trims free heap
pages back to the OS now and then (:func:`trim`).

On other C libraries every function here is a no-op.
"""

from __future__ import annotations

import ctypes
import ctypes.util
import logging
import threading

log = logging.getLogger("gearwatch.memory")

M_MMAP_THRESHOLD = -3  # mallopt parameter numbers (glibc malloc.h)
M_ARENA_MAX = -8
ARENA_MAX = 2
MMAP_THRESHOLD_BYTES = 256 * 1024  # arrays above this are mmapped (not kept in an arena)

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
    """Cap the malloc arenas and fix the mmap threshold (once per process); True if applied."""
    global _tuned
    with _lock:
        if _tuned:
            return True
        lib = _glibc()
        if lib is None:
            return False
        ok = bool(lib.mallopt(M_ARENA_MAX, ARENA_MAX)) & bool(
            lib.mallopt(M_MMAP_THRESHOLD, MMAP_THRESHOLD_BYTES))
        if not ok:
            log.warning("mallopt refused the arena / mmap settings; memory may grow under load")
        _tuned = ok
        return ok


def trim() -> None:
    """Give free heap pages back to the OS (``malloc_trim(0)``); cheap, safe at any time."""
    lib = _glibc()
    if lib is not None:
        lib.malloc_trim(0)
