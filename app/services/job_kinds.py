"""The registry of background job kinds: kind -> ``fn(params, progress) -> result``.

A module that defines a kind registers its function with :func:`job_kind`;
:mod:`app.services.worker` imports every such module (``worker.JOB_MODULES``), so the runner
and its worker processes know every kind.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

ProgressFn = Callable[[float], None]
JobFn = Callable[[dict[str, Any], ProgressFn], dict[str, Any]]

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
