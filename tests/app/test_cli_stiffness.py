import json

import pytest

from app.cli import main


def test_stiffness_json(capsys):
    with pytest.raises(SystemExit) as ex:
        main(["stiffness", "--points", "32", "--wear-mm", "0.2", "--json"])
    assert ex.value.code == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"angle_deg", "stiffness_n_m", "mean_n_m", "contact_ratio_transverse",
                        "contact_ratio_axial"}
    assert len(out["angle_deg"]) == len(out["stiffness_n_m"]) == 32
    assert out["angle_deg"][0] == 0.0 and out["angle_deg"][-1] < 10.0
    assert 1e9 < out["mean_n_m"] < 1.5e9
    assert out["mean_n_m"] == pytest.approx(sum(out["stiffness_n_m"]) / 32)
    assert 1.5 < out["contact_ratio_transverse"] < 1.51


def test_bad_points_exit_2(capsys):
    with pytest.raises(SystemExit) as ex:
        main(["stiffness", "--points", "1", "--json"])
    assert ex.value.code == 2
    err = capsys.readouterr()
    assert err.out == "" and "`points`" in err.err
