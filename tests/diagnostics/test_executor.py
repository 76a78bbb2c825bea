"""Executors: same results in the same order, progress 0..1."""

from __future__ import annotations

import pytest

from diagnostics.executor import LocalExecutor, SerialExecutor, make_executor


def _square_plus_pid_free(x: int) -> int:
    return x * x + 1


def test_serial_and_local_pool_agree_in_order_with_progress():
    items = list(range(23))
    seen: list[float] = []
    with SerialExecutor() as ex:
        a = ex.map(_square_plus_pid_free, items, progress=lambda f, m: seen.append(f))
    with LocalExecutor(max_workers=2) as ex:
        fr: list[float] = []
        b = ex.map(_square_plus_pid_free, items, progress=lambda f, m: fr.append(f))
    assert a == b == [x * x + 1 for x in items]
    for p in (seen, fr):
        assert p[0] == 0.0 and p[-1] == 1.0 and p == sorted(p) and len(p) == len(items) + 1


def test_make_executor_choices():
    assert isinstance(make_executor(None), LocalExecutor)
    assert isinstance(make_executor("  "), LocalExecutor)
    assert isinstance(make_executor("serial"), SerialExecutor)
    with pytest.raises(ValueError, match="`max_workers`"):
        LocalExecutor(max_workers=0)


def test_unreachable_dask_scheduler_is_a_clear_input_error():
    with pytest.raises(ValueError, match="GEARWATCH_DASK_SCHEDULER"):
        from diagnostics.executor import DaskExecutor

        DaskExecutor("tcp://127.0.0.1:9", timeout_s=1.0)
