"""Storage of reference-library signatures (built by ``diagnostics.library``)."""

from __future__ import annotations

from collections.abc import Iterable, Mapping
from typing import Any

from sqlalchemy import delete, func, select
from sqlalchemy.orm import Session

from app.db.models import LibrarySignature


def replace_signatures(*, session: Session, model_hash: str,
                       signatures: Iterable[Mapping[str, Any]]) -> int:
    """Replace every signature of ``model_hash`` with ``signatures`` (each with ``wear_mm``,
    ``rpm``, ``torque_nm``, ``features`` and optional ``spread``, ``spectrum``)."""
    session.execute(delete(LibrarySignature).where(LibrarySignature.model_hash == model_hash))
    n = 0
    for s in signatures:
        session.add(LibrarySignature(model_hash=model_hash, wear_mm=float(s["wear_mm"]),
                                     rpm=float(s["rpm"]), torque_nm=float(s["torque_nm"]),
                                     features=dict(s["features"]),
                                     spread=dict(s.get("spread", {})),
                                     spectrum=dict(s.get("spectrum", {}))))
        n += 1
    session.flush()
    return n


def list_signatures(*, session: Session, model_hash: str | None = None, limit: int = 1000,
                    offset: int = 0) -> tuple[int, list[str], list[LibrarySignature]]:
    """(total count, distinct model hashes, one page of signatures)."""
    q = select(LibrarySignature)
    if model_hash:
        q = q.where(LibrarySignature.model_hash == model_hash)
    hashes = list(session.scalars(select(LibrarySignature.model_hash).distinct()
                                  .order_by(LibrarySignature.model_hash)))
    rows = list(session.scalars(q.order_by(LibrarySignature.model_hash, LibrarySignature.rpm,
                                           LibrarySignature.torque_nm, LibrarySignature.wear_mm)
                                .limit(limit).offset(offset)))
    total = session.scalar(select(func.count()).select_from(q.subquery())) or 0
    return int(total), hashes, rows
