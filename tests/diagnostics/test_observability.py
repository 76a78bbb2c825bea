"""Observability map and the advice of an `unknown` diagnosis (diagnostics.observability)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from app.cli import main
from diagnostics.library import LibraryGrid
from diagnostics.observability import advice, interval_width_map
from tests.diagnostics.synthetic_library import make_library

GRID = LibraryGrid(tuple(np.round(np.linspace(0, 0.4, 9), 4)), (40.0, 60.0, 80.0),
                   (100.0, 548.0, 3000.0))


@pytest.fixture(scope="module")
def lib():
    return make_library(GRID, realisations=4)


def test_map_is_narrow_where_wear_moves_the_features_wide_where_it_does_not(lib):
    obs = interval_width_map(lib, 0.2)
    w = np.asarray(obs.interval_width_mm)
    assert w.shape == (3, 3) and obs.wear_mm == 0.2
    assert np.all(w[0] < 0.15)  # 100 N m: sensitivity 1
    assert np.all(w[2] > 0.25)  # 3000 N m: sensitivity 0.033, nearly the whole range
    rpm, tq, width = obs.narrowest()
    assert tq == 100.0 and width == pytest.approx(w.min())
    assert obs.to_dict()["advice"].startswith(f"record at {rpm:.0f} r/min and 100 N m")
    # the nearest narrow point to a heavy-load recording lies at lighter load, same speed
    near = obs.nearest_below(3600.0, 3000.0, 0.15)
    assert near is not None and near[0] == 3600.0 and near[1] < 3000.0
    assert obs.nearest_below(3600.0, 3000.0, 1e-6) is None


def test_advice_names_the_dominant_cause(lib):
    obs = interval_width_map(lib, 0.2)
    base = {"wear_interval_mm": [0.0, 0.4], "fit_reduced_chi2": 1.0, "extrapolated": False}
    a = advice(base, {"rpm": 3600.0, "torque_nm": 3000.0}, obs)
    assert "change little with wear" in a and "Nearest operating point" in a
    assert "torque is not given" in advice(base, {"rpm": 3600.0, "torque_nm": None})
    assert "does not explain" in advice(base | {"fit_reduced_chi2": 9.0},
                                        {"rpm": 3600.0, "torque_nm": 500.0})
    assert "outside" in advice(base | {"extrapolated": True}, {"rpm": 9000.0, "torque_nm": 5.0})


def test_cli_observability_json(lib, tmp_path, capsys):
    f = tmp_path / "lib.json"
    f.write_text(json.dumps(lib.to_dict()))
    with pytest.raises(SystemExit) as e:
        main(["observability", "--library", str(f), "--wear-mm", "0.2", "--json"])
    assert e.value.code == 0
    d = json.loads(capsys.readouterr().out)
    assert d["rpm"] == [2400.0, 3600.0, 4800.0] and d["torque_nm"] == [100.0, 548.0, 3000.0]
    assert len(d["interval_width_mm"]) == 3 and all(len(r) == 3 for r in d["interval_width_mm"])
    assert "record at" in d["advice"]
    bad = tmp_path / "bad.json"
    bad.write_text("{}")
    with pytest.raises(SystemExit) as e:
        main(["observability", "--library", str(bad), "--json"])
    assert e.value.code == 2 and "`--library`" in capsys.readouterr().err
