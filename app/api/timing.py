"""``Server-Timing: app;dur=<ms>`` on every response: time spent inside the application, so a
client (or the bench) can tell server work from queueing and network."""

from __future__ import annotations

import time
from collections.abc import Awaitable, Callable
from typing import Any


class ServerTiming:
    def __init__(self, app: Callable[..., Awaitable[None]]) -> None:
        self.app = app

    async def __call__(self, scope: dict[str, Any], receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        t0 = time.perf_counter()

        async def send_timed(msg: dict[str, Any]) -> None:
            if msg["type"] == "http.response.start":
                ms = (time.perf_counter() - t0) * 1e3
                msg = {**msg, "headers": [*msg.get("headers", []),
                                          (b"server-timing", f"app;dur={ms:.1f}".encode())]}
            await send(msg)

        await self.app(scope, receive, send_timed)
