"""Acceptance of the prognosis on a simulated service history through the product's path
(slow: builds an archard reference library and simulates eight recordings; the same run as
``bench/bench_prognosis.py``, which prints the figures)."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from app.core.config import get_settings

BENCH = Path(__file__).resolve().parents[2] / "bench" / "bench_prognosis.py"


def _bench():  # noqa: ANN202 - the bench module
    spec = importlib.util.spec_from_file_location("bench_prognosis", BENCH)
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.slow
def test_simulated_history_reaches_the_limit_where_the_truth_does(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("GEARWATCH_AUTH", "on")
    bench = _bench()
    try:
        out = bench.run((9, 5, 3), seed=0, data_dir=tmp_path, log=lambda *_: None)
    finally:
        get_settings.cache_clear()
    true_km = out["true_limit_km"]
    for asset, n_left_out in (("GB-P6", 0), ("GB-P8", 2)):
        case = out["cases"][asset]
        p = case["prognosis"]
        assert "refused" not in p, p
        lo, med, hi = p["limit_at_km"]
        assert abs(med - true_km) <= 0.15 * true_km, (asset, p["limit_at_km"])
        assert lo <= true_km <= hi, (asset, p["limit_at_km"])
        assert p["left_out"] >= n_left_out, (asset, p["left_out_reasons"])
    # the two unobservable recordings are among those left out
    extra = [r for r in out["cases"]["GB-P8"]["recordings"] if r["torque_nm"] == 100.0]
    assert len(extra) == 2
