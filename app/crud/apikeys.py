"""API keys: random secrets of which only a SHA-256 digest is stored.

A key reads ``gw_<prefix>_<secret>``; the prefix finds the row, the digest of the whole key is
compared with :func:`hmac.compare_digest` (constant time). Keys carry 192 bits of randomness,
so a plain SHA-256 (no slow KDF) is enough: there is nothing to brute-force.
"""

from __future__ import annotations

import datetime as dt
import hashlib
import hmac
import secrets

from sqlalchemy import select
from sqlalchemy.orm import Session

from app.db.models import ApiKey

ROLES = ("read", "ingest", "admin")
_RANK = {r: i for i, r in enumerate(ROLES)}  # admin may do what ingest may, ingest what read may
_DUMMY_HASH = hashlib.sha256(b"no such key").hexdigest()


def role_allows(role: str, required: str) -> bool:
    """Whether a key of ``role`` may call a route that requires ``required``."""
    return _RANK.get(role, -1) >= _RANK[required]


def _digest(key: str) -> str:
    return hashlib.sha256(key.encode("utf-8")).hexdigest()


def create_api_key(*, session: Session, role: str, name: str = "") -> tuple[ApiKey, str]:
    """Create a key; returns the row and the clear key (shown once, never stored)."""
    if role not in ROLES:
        raise ValueError(f"`role` must be one of {', '.join(ROLES)}, got {role!r}")
    prefix = secrets.token_hex(6)
    clear = f"gw_{prefix}_{secrets.token_urlsafe(24)}"
    row = ApiKey(prefix=prefix, key_hash=_digest(clear), role=role, name=name[:100])
    session.add(row)
    session.flush()
    return row, clear


def verify_api_key(*, session: Session, presented: str) -> ApiKey | None:
    """The live key matching ``presented``, else None (same work whether the prefix exists)."""
    parts = presented.split("_", 2)
    prefix = parts[1] if len(parts) == 3 and parts[0] == "gw" else ""
    row = session.scalar(select(ApiKey).where(ApiKey.prefix == prefix)) if prefix else None
    ok = hmac.compare_digest(_digest(presented), row.key_hash if row else _DUMMY_HASH)
    if row is None or not ok or row.revoked_at is not None:
        return None
    return row


def has_admin_key(*, session: Session) -> bool:
    return session.scalar(select(ApiKey.id).where(ApiKey.role == "admin",
                                                  ApiKey.revoked_at.is_(None))) is not None


def revoke_api_key(*, session: Session, prefix: str) -> bool:
    row = session.scalar(select(ApiKey).where(ApiKey.prefix == prefix))
    if row is None or row.revoked_at is not None:
        return False
    row.revoked_at = dt.datetime.now(dt.UTC)
    return True
