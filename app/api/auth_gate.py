"""The API key checked before the request body is read (ASGI middleware).

FastAPI reads and parses a route's body (a multipart upload is spooled in full) before it
solves the route's dependencies, so a key checked only in :func:`app.api.deps.require_role`
came after the work: an anonymous 49 MB upload was read, parsed and spooled, then refused.
This middleware finds the route a request is for, and when that route needs a role (the
``require_role`` dependency, which carries it as ``gearwatch_role``) verifies the
``X-API-Key`` header first: 401 or 403 is answered without a byte of the body read
(``Connection: close`` when a body was announced, so the client stops sending it). A verified
caller is left in the request state, where the dependency and the rate limiter find it.

Failed authentications are rate-limited per client address (the ``fail:<address>`` bucket of
:mod:`app.api.ratelimit`, same rate and burst): rotating bogus keys does not escape the limit,
and a failing neighbour behind the same address never blocks a valid key.
"""

from __future__ import annotations

import json
import math
from collections.abc import Awaitable, Callable
from typing import Any

from fastapi.routing import APIRoute
from starlette.concurrency import run_in_threadpool
from starlette.routing import Match

from app.api import ratelimit
from app.core.config import get_settings
from app.crud import apikeys
from app.db.session import session_factory

PRINCIPAL = ratelimit.PRINCIPAL  # request-state key of the verified caller: (role, prefix)
MISSING = ("missing API key: send it in the X-API-Key header "
           "(create one with `gearwatch apikey create --role read`)")
INVALID = "invalid or revoked API key"


def required_role(route: Any) -> str | None:
    """The role a route's dependencies require (None: an open route or not an API route)."""
    if not isinstance(route, APIRoute):
        return None
    stack = list(route.dependant.dependencies)
    while stack:
        dep = stack.pop()
        role = getattr(dep.call, "gearwatch_role", None)
        if role is not None:
            return role
        stack.extend(dep.dependencies)
    return None


def api_routes(routes: list[Any]) -> list[APIRoute]:
    """Every APIRoute in routing order, also inside FastAPI's included routers."""
    out: list[APIRoute] = []
    for r in routes:
        if isinstance(r, APIRoute):
            out.append(r)
        elif hasattr(r, "original_router"):
            out.extend(api_routes(r.original_router.routes))
    return out


def verify(url: str, presented: str) -> tuple[str, str] | None:
    """``(role, prefix)`` of the live key ``presented``, else None."""
    with session_factory(url)() as s:
        row = apikeys.verify_api_key(session=s, presented=presented)
        return (row.role, row.prefix) if row is not None else None


class AuthGate:
    """ASGI middleware: the key of a role-protected route verified before its body."""

    def __init__(self, app: Callable[..., Awaitable[None]]) -> None:
        self.app = app
        self._routes: tuple[int, list[tuple[APIRoute, str | None]]] | None = None

    def _role_for(self, scope: dict[str, Any]) -> str | None:
        routes = getattr(scope.get("app"), "routes", [])
        if self._routes is None or self._routes[0] != len(routes):
            self._routes = (len(routes), [(r, required_role(r)) for r in api_routes(routes)])
        for route, role in self._routes[1]:
            match, _ = route.matches(scope)
            if match is Match.FULL:
                return role
        return None

    async def __call__(self, scope: dict[str, Any], receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        settings = get_settings()
        required = self._role_for(scope) if settings.auth_enabled else None
        if required is None:
            await self.app(scope, receive, send)
            return
        presented = None
        for name, value in scope.get("headers", []):
            if name == b"x-api-key":
                presented = value.decode("latin-1")
                break
        found = (await run_in_threadpool(verify, settings.database_url, presented)
                 if presented else None)
        buckets = ratelimit.buckets_for(scope.get("app"))
        if found is None:
            wait = (buckets.take(ratelimit.failure_identity(scope)) if buckets is not None
                    else 0.0)
            if wait > 0:
                await _refuse(scope, send, 429, ratelimit.limit_message(wait),
                              [(b"retry-after", str(max(1, math.ceil(wait))).encode())])
                return
            await _refuse(scope, send, 401, INVALID if presented else MISSING,
                          [(b"www-authenticate", b"X-API-Key")])
            return
        role, prefix = found
        scope.setdefault("state", {})[PRINCIPAL] = (role, prefix)
        if not apikeys.role_allows(role, required):
            await _refuse(scope, send, 403, f"this route needs a key with role `{required}` "
                          f"(or higher); yours has role `{role}`", [])
            return
        await self.app(scope, receive, send)


def _has_body(scope: dict[str, Any]) -> bool:
    for name, value in scope.get("headers", []):
        if name == b"transfer-encoding" or (name == b"content-length" and value.strip() != b"0"):
            return True
    return False


async def _refuse(scope: dict[str, Any], send: Any, status: int, detail: str,
                  extra: list[tuple[bytes, bytes]]) -> None:
    body = json.dumps({"detail": detail}).encode()
    headers = [(b"content-type", b"application/json"),
               (b"content-length", str(len(body)).encode()), *extra]
    if _has_body(scope):  # the body is not read: the client should stop sending it
        headers.append((b"connection", b"close"))
    await send({"type": "http.response.start", "status": status, "headers": headers})
    await send({"type": "http.response.body", "body": body})
