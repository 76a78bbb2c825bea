"""Per-client request rate limit: an in-memory token bucket per API key (or client address).

Each caller owns a bucket of ``GEARWATCH_RATE_LIMIT_BURST`` tokens refilled at
``GEARWATCH_RATE_LIMIT_PER_S`` tokens per second; a request takes one token, and a request that
finds the bucket empty gets 429 with ``Retry-After`` (seconds until the next token). The caller
is the presented ``X-API-Key`` (digested, never kept in clear), else the client address, so one
misbehaving depot system cannot starve the others. ``/healthz`` is never limited (orchestrator
probes). ``GEARWATCH_RATE_LIMIT_PER_S=0`` turns the limit off.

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


def caller_identity(scope: dict[str, Any]) -> str:
    """``key:<digest>`` of the presented X-API-Key, else ``addr:<client host>``."""
    for name, value in scope.get("headers", []):
        if name == b"x-api-key" and value:
            return "key:" + hashlib.sha256(value).hexdigest()[:32]
    client = scope.get("client")
    return f"addr:{client[0] if client else 'unknown'}"


class RateLimit:
    """ASGI middleware applying :class:`TokenBuckets` with the service settings."""

    def __init__(self, app: Callable[..., Awaitable[None]]) -> None:
        self.app = app
        self._buckets: TokenBuckets | None = None
        self._conf: tuple[float, int] | None = None

    def _bucket_set(self) -> TokenBuckets | None:
        s = get_settings()
        conf = (float(s.RATE_LIMIT_PER_S), int(s.RATE_LIMIT_BURST))
        if conf[0] <= 0:
            return None
        if self._buckets is None or conf != self._conf:  # settings changed (tests): start anew
            self._buckets, self._conf = TokenBuckets(conf[0], conf[1]), conf
        return self._buckets

    async def __call__(self, scope: dict[str, Any], receive: Any, send: Any) -> None:
        if scope["type"] != "http" or scope.get("path", "") in EXEMPT_PATHS:
            await self.app(scope, receive, send)
            return
        buckets = self._bucket_set()
        wait = buckets.take(caller_identity(scope)) if buckets is not None else 0.0
        if wait <= 0.0:
            await self.app(scope, receive, send)
            return
        retry = max(1, math.ceil(wait))
        assert self._conf is not None
        body = json.dumps({"detail": (
            f"rate limit exceeded: at most {self._conf[0]:g} requests/s (burst "
            f"{self._conf[1]}) per API key (GEARWATCH_RATE_LIMIT_PER_S); retry in {retry} s")}
        ).encode()
        await send({"type": "http.response.start", "status": 429,
                    "headers": [(b"content-type", b"application/json"),
                                (b"content-length", str(len(body)).encode()),
                                (b"retry-after", str(retry).encode())]})
        await send({"type": "http.response.body", "body": body})
