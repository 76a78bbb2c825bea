"""Acceptance of the prognosis on a simulated service history through the product's path
(slow: builds the archard reference library 9 x 5 x 3, simulates eight recordings and refines
each at its operating point as the upload's refine job does; the same run as
``bench/bench_prognosis.py``, which prints the figures).

Measured (docs/prognosis.md): with the refined diagnoses the intervals are 0.03-0.07 mm wide
at 548 N m and 0.07-0.20 mm at 3000 N m; the specified leave-out rule keeps 5 of the 6
recordings and the answer holds. The two extra recordings sit where the observability map
predicts the widest interval (50 Hz, 3000 N m); they come out ``unknown`` and are left out.
(With the grid estimates alone 7 of 8 were ``unknown`` and the service refused.)
"""

from __future__ import annotations

import importlib.util
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import pytest

from app.core.config import get_settings

BENCH = Path(__file__).resolve().parents[2] / "bench" / "bench_prognosis.py"
TRUE_KM = 250_000.0


@pytest.fixture(scope="module")
def figures(tmp_path_factory: pytest.TempPathFactory) -> Iterator[dict[str, Any]]:
    spec = importlib.util.spec_from_file_location("bench_prognosis", BENCH)
    assert spec is not None and spec.loader is not None
    bench = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(bench)
    data = tmp_path_factory.mktemp("prognosis")
    mp = pytest.MonkeyPatch()  # the run points the settings at its database: restored after
    mp.setenv("GEARWATCH_DATA_DIR", str(data))
    mp.setenv("GEARWATCH_DATABASE_URL", f"sqlite:///{data / 'gw.db'}")
    try:
        yield bench.run((9, 5, 3), seed=0, data_dir=data, log=lambda *_: None)
    finally:
        mp.undo()
        get_settings.cache_clear()


def _holds(limit_at_km: list[float | None]) -> bool:
    lo, med, hi = limit_at_km
    return (med is not None and abs(med - TRUE_KM) <= 0.15 * TRUE_KM and lo is not None
            and hi is not None and lo <= TRUE_KM <= hi)


@pytest.mark.slow
def test_acceptance_as_specified(figures: dict[str, Any]) -> None:
    for asset in ("GB-P6", "GB-P8"):
        p = figures["cases"][asset]["prognosis"]
        assert "refused" not in p, p
        assert _holds(p["limit_at_km"]), (asset, p["limit_at_km"])
    assert (figures["cases"]["GB-P8"]["prognosis"]["left_out"]
            == figures["cases"]["GB-P6"]["prognosis"]["left_out"] + 2)
    rows = figures["cases"]["GB-P8"]["recordings"]
    assert all(r["estimate"] == "local" for r in rows)  # the refine job's diagnoses
    for r in (r for r in rows if r["extra"]):  # the unobservable ones are the left-out ones
        assert r["condition"] == "unknown" or r["interval_mm"][1] - r["interval_mm"][0] > 0.1


@pytest.mark.slow
def test_acceptance_with_every_estimate_weighted(figures: dict[str, Any]) -> None:
    for asset in ("GB-P6", "GB-P8"):
        case = figures["cases"][asset]
        w = case["weights_only"]
        assert "refused" not in w, w
        assert _holds(w["limit_at_km"]), (asset, w["limit_at_km"])
        # the real estimates track the truth within their intervals
        inside = [r["interval_mm"][0] <= r["true_mm"] <= r["interval_mm"][1]
                  for r in case["recordings"]]
        assert sum(inside) >= len(inside) - 1
    # the two unobservable recordings have the widest intervals of the history
    rows = figures["cases"]["GB-P8"]["recordings"]
    width = {r["km"]: r["interval_mm"][1] - r["interval_mm"][0] for r in rows}
    extra = [r["km"] for r in rows if r["extra"]]
    assert sorted(width, key=width.get)[-2:] == sorted(extra, key=width.get)
