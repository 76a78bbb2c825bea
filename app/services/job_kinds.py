"""The registry of background job kinds: kind -> ``fn(params, progress) -> result``.

A module that defines a kind registers its function with :func:`job_kind`;
:mod:`app.services.worker` imports every such module (``worker.JOB_MODULES``), so the runner
and its worker processes know every kind.

A job function returns its result (a JSON-able dict), or a :class:`JobOutcome` whose
``store`` writes the job's own rows in the transaction that marks the job done: one commit
(one fsync on sqlite) instead of two, and never a stored row without its job done or the
other way round.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from sqlalchemy.orm import Session

ProgressFn = Callable[[float], None]


@dataclass(frozen=True)
class JobOutcome:
    """A job's result and the rows it stores, written with the job's ``done`` status."""

    result: dict[str, Any]
    store: Callable[[Session], None]


JobFn = Callable[[dict[str, Any], ProgressFn], "dict[str, Any] | JobOutcome"]

JOB_KINDS: dict[str, JobFn] = {}


def job_kind(kind: str) -> Callable[[JobFn], JobFn]:
    """Register the decorated function as the job kind ``kind`` (``ValueError`` when another
    function has that kind already)."""

    def register(fn: JobFn) -> JobFn:
        if JOB_KINDS.get(kind, fn) is not fn:
            raise ValueError(f"job kind `{kind}` is registered twice")
        JOB_KINDS[kind] = fn
        return fn

    return register
