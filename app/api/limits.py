"""Request-body size limit, enforced while the body streams in (before it is parsed).

A declared ``Content-Length`` over the limit is refused at once; a chunked or lying body is
cut off as soon as the running count passes the limit. Either way: 413 with a JSON reason.
"""

from __future__ import annotations

import json
from collections.abc import Awaitable, Callable
from typing import Any

from starlette.formparsers import MultiPartParser

from app.core.config import get_settings

MULTIPART_OVERHEAD_BYTES = 64 * 1024  # form fields and part headers around the file itself
# Uploads up to this size are parsed in memory instead of a temporary file (Starlette's default
# of 1 MiB sends a 2 s / 25.6 kHz CSV, ~1 MB, to disk and doubles the parse time).
UPLOAD_SPOOL_BYTES = 8 * 1024 * 1024
MultiPartParser.spool_max_size = UPLOAD_SPOOL_BYTES


class _TooLarge(Exception):
    pass


class BodySizeLimit:
    """ASGI middleware applying ``GEARWATCH_MAX_UPLOAD_MB`` to every request body."""

    def __init__(self, app: Callable[..., Awaitable[None]]) -> None:
        self.app = app

    async def __call__(self, scope: dict[str, Any], receive: Callable[..., Awaitable[Any]],
                       send: Callable[..., Awaitable[None]]) -> None:
        if scope["type"] != "http" or scope["method"] in ("GET", "HEAD", "OPTIONS"):
            await self.app(scope, receive, send)
            return
        mb = get_settings().MAX_UPLOAD_MB
        limit = get_settings().max_upload_bytes + MULTIPART_OVERHEAD_BYTES
        reason = (f"upload too large: the limit is {mb:g} MB (GEARWATCH_MAX_UPLOAD_MB); "
                  "split the recording or raise the limit")
        for name, value in scope.get("headers", []):
            if name == b"content-length":
                try:
                    declared = int(value)
                except ValueError:
                    declared = -1
                if declared > limit:
                    await _send_413(send, reason)
                    return
        seen = 0
        started = False
        too_large = False

        async def limited_receive() -> Any:
            nonlocal seen, too_large
            msg = await receive()
            if msg["type"] == "http.request":
                seen += len(msg.get("body", b""))
                if seen > limit:
                    too_large = True
                    raise _TooLarge
            return msg

        async def tracking_send(msg: dict[str, Any]) -> None:
            nonlocal started
            if too_large:  # the body parser swallowed _TooLarge (FastAPI answers 400): say 413
                if not started:
                    started = True
                    await _send_413(send, reason)
                return
            if msg["type"] == "http.response.start":
                started = True
            await send(msg)

        try:
            await self.app(scope, limited_receive, tracking_send)
        except _TooLarge:
            if not started:
                await _send_413(send, reason)


async def _send_413(send: Callable[..., Awaitable[None]], reason: str) -> None:
    body = json.dumps({"detail": reason}).encode()
    await send({"type": "http.response.start", "status": 413,
                "headers": [(b"content-type", b"application/json"),
                            (b"content-length", str(len(body)).encode()),
                            (b"connection", b"close")]})
    await send({"type": "http.response.body", "body": body})
