"""Per-client request rate limit: an in-memory token bucket per API key (or client address).

Each caller owns a bucket of ``GEARWATCH_RATE_LIMIT_BURST`` tokens refilled at
``GEARWATCH_RATE_LIMIT_PER_S`` tokens per second; a request takes one token, and a request that
finds the bucket empty gets 429 with ``Retry-After`` (seconds until the next token). The caller
is the verified API key (its digest, never kept in clear; verified by
:mod:`app.api.auth_gate` before this runs), else the client address, so one misbehaving depot
system cannot starve the others. Failed authentications take from a bucket of their client
address (``fail:<address>``), so rotating bogus keys is limited like any caller.
``/healthz`` is never limited (orchestrator probes). ``GEARWATCH_RATE_LIMIT_PER_S=0`` turns
the limit off.

The buckets live in this process only (one uvicorn worker = one limiter); at most
``MAX_BUCKETS`` are kept (least recently used evicted), so a flood of random keys cannot grow
memory without bound.
"""

from __future__ import annotations

import hashlib
import json
import math
import threading
import time
from collections import OrderedDict
from collections.abc import Awaitable, Callable
from typing import Any

from app.core.config import get_settings

MAX_BUCKETS = 10_000  # distinct callers remembered; the oldest is forgotten first
EXEMPT_PATHS = ("/healthz",)


class TokenBuckets:
    """Token buckets keyed by caller identity (thread-safe).

    Parameters
    ----------
    rate_per_s : float
        Refill rate, tokens per second (> 0).
    burst : int
        Bucket capacity, tokens (>= 1).
    clock : callable, optional
        Monotonic time source in seconds (tests pass a fake one).
    """

    def __init__(self, rate_per_s: float, burst: int,
                 clock: Callable[[], float] = time.monotonic,
                 max_buckets: int = MAX_BUCKETS) -> None:
        if not (rate_per_s > 0 and math.isfinite(rate_per_s)):
            raise ValueError(f"`rate_per_s` must be a positive finite number, got {rate_per_s!r}")
        if burst < 1:
            raise ValueError(f"`burst` must be at least 1, got {burst!r}")
        self.rate, self.burst, self.clock, self.max_buckets = rate_per_s, burst, clock, max_buckets
        self._b: OrderedDict[str, tuple[float, float]] = OrderedDict()  # id -> (tokens, t)
        self._lock = threading.Lock()

    def take(self, ident: str) -> float:
        """Take one token for ``ident``: 0.0 when granted, else seconds until one is free."""
        now = self.clock()
        with self._lock:
            tokens, last = self._b.pop(ident, (float(self.burst), now))
            tokens = min(float(self.burst), tokens + (now - last) * self.rate)
            wait = 0.0
            if tokens >= 1.0:
                tokens -= 1.0
            else:
                wait = (1.0 - tokens) / self.rate
            self._b[ident] = (tokens, now)
            while len(self._b) > self.max_buckets:
                self._b.popitem(last=False)
            return wait

    def __len__(self) -> int:
        return len(self._b)


PRINCIPAL = "gearwatch_principal"  # request-state key: (role, prefix) of the verified key


def caller_identity(scope: dict[str, Any]) -> str:
    """``key:<digest>`` of the verified key's prefix (set by :mod:`app.api.auth_gate`),
    else ``addr:<client host>``: an unverified X-API-Key header is not an identity."""
    principal = (scope.get("state") or {}).get(PRINCIPAL)
    if principal:
        return "key:" + hashlib.sha256(principal[1].encode()).hexdigest()[:32]
    return f"addr:{_address(scope)}"


def failure_identity(scope: dict[str, Any]) -> str:
    """The bucket a failed authentication from this client address takes from."""
    return f"fail:{_address(scope)}"


def _address(scope: dict[str, Any]) -> str:
    client = scope.get("client")
    return str(client[0]) if client else "unknown"


def buckets_for(app: Any) -> TokenBuckets | None:
    """The token buckets of ``app`` under the current settings (None: limit off); kept on the
    app's state, so every middleware of one app shares them."""
    s = get_settings()
    conf = (float(s.RATE_LIMIT_PER_S), int(s.RATE_LIMIT_BURST))
    if conf[0] <= 0:
        return None
    holder = getattr(app, "state", None) if app is not None else None
    if holder is None:
        holder = _DEFAULT
    current = getattr(holder, "gearwatch_buckets", None)
    if current is None or current[0] != conf:  # settings changed (tests): start anew
        current = (conf, TokenBuckets(conf[0], conf[1]))
        holder.gearwatch_buckets = current
    return current[1]


class _Holder:
    gearwatch_buckets: tuple[tuple[float, int], TokenBuckets] | None = None


_DEFAULT = _Holder()


def limit_message(wait_s: float) -> str:
    """The 429 reason (says which setting sets the limit)."""
    s = get_settings()
    retry = max(1, math.ceil(wait_s))
    return (f"rate limit exceeded: at most {s.RATE_LIMIT_PER_S:g} requests/s (burst "
            f"{s.RATE_LIMIT_BURST}) per API key or client address "
            f"(GEARWATCH_RATE_LIMIT_PER_S); retry in {retry} s")


class RateLimit:
    """ASGI middleware applying :class:`TokenBuckets` with the service settings."""

    def __init__(self, app: Callable[..., Awaitable[None]]) -> None:
        self.app = app

    async def __call__(self, scope: dict[str, Any], receive: Any, send: Any) -> None:
        if scope["type"] != "http" or scope.get("path", "") in EXEMPT_PATHS:
            await self.app(scope, receive, send)
            return
        buckets = buckets_for(scope.get("app"))
        wait = buckets.take(caller_identity(scope)) if buckets is not None else 0.0
        if wait <= 0.0:
            await self.app(scope, receive, send)
            return
        retry = max(1, math.ceil(wait))
        body = json.dumps({"detail": limit_message(wait)}).encode()
        await send({"type": "http.response.start", "status": 429,
                    "headers": [(b"content-type", b"application/json"),
                                (b"content-length", str(len(body)).encode()),
                                (b"retry-after", str(retry).encode())]})
        await send({"type": "http.response.body", "body": body})
