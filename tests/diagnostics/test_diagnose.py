import json

import numpy as np
import pytest

from app.cli import main
from diagnostics.diagnose import diagnose
from diagnostics.io import read_recording
from simulator.params import reference_gearbox
from tests.diagnostics._signals import FS, PINION_HZ, gear_signal

KEYS = {"wear_mm", "wear_interval_mm", "condition", "motion", "mesh_hz", "features",
        "model_version"}


@pytest.fixture
def rec_file(tmp_path):
    x = gear_signal(seconds=2.5, noise=0.1)
    t = np.arange(x.size) / FS
    p = tmp_path / "rec.csv"
    rows = (f"{a:.8f},{b:.6g}" for a, b in zip(t, x, strict=True))
    p.write_text("time_s,accel_m_s2\n" + "\n".join(rows))
    return p


def test_diagnose_object_keys_and_defaults(rec_file):
    out = diagnose(read_recording(rec_file), rpm=PINION_HZ * 60)
    assert KEYS <= set(out)
    assert out["wear_mm"] is None and out["condition"] == "unknown"
    assert out["model_version"] == reference_gearbox().model_hash()
    assert out["mesh_hz"] == pytest.approx(900.0, rel=1e-4)
    json.dumps(out, allow_nan=False)


def test_matcher_fills_the_wear_state(rec_file):
    seen = {}

    def matcher(features, op):
        seen.update(op)
        return {"wear_mm": 0.2, "wear_interval_mm": [0.1, 0.3], "condition": "early_wear"}

    out = diagnose(read_recording(rec_file), rpm=1500, torque_nm=200, matcher=matcher)
    assert out["wear_mm"] == 0.2 and out["condition"] == "early_wear"
    assert seen["torque_nm"] == 200 and seen["rpm"] == pytest.approx(1500, rel=1e-4)
    assert "condition_probabilities" not in out and "torque_posterior" not in out


def test_condition_probabilities_and_torque_posterior_are_passed_on(rec_file):
    probs = {"healthy": 0.0, "early_wear": 0.3, "worn": 0.6, "severe": 0.1}
    post = {"torque_nm": [100.0, 3000.0], "probability": [0.2, 0.8], "most_probable_nm": 3000.0}

    def matcher(features, op):
        return {"wear_mm": 0.25, "wear_interval_mm": [0.18, 0.32], "condition": "worn",
                "condition_probabilities": probs, "torque_posterior": post, "other": 1}

    out = diagnose(read_recording(rec_file), rpm=1500, matcher=matcher)
    assert out["condition_probabilities"] == probs and out["torque_posterior"] == post
    assert "other" not in out


def test_rpm_from_sidecar_and_missing_rpm_refused(rec_file):
    (rec_file.parent / "rec.csv.json").write_text(json.dumps({"rpm": 1500, "asset": "EMU-7"}))
    out = diagnose(read_recording(rec_file))
    assert out["asset"] == "EMU-7" and out["rpm_declared"] == 1500
    (rec_file.parent / "rec.csv.json").unlink()
    with pytest.raises(ValueError) as e:
        diagnose(read_recording(rec_file))
    assert str(e.value) == ("no operating point: pass --rpm (pinion r/min) or add `rpm` to the"
                            " sidecar FILE.json")


def test_cli_json_and_exit_2(rec_file, tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        main(["diagnose", str(rec_file), "--rpm", "1500", "--json", "--no-refine"])
    assert e.value.code == 0
    out = json.loads(capsys.readouterr().out)
    assert KEYS <= set(out) and out["teeth_pinion"] == 36
    bad = tmp_path / "bad.csv"
    bad.write_text("t,a\n0,1\n0.1,abc\n")
    with pytest.raises(SystemExit) as e:
        main(["diagnose", str(bad), "--rpm", "1500", "--json", "--no-refine"])
    assert e.value.code == 2
    err = capsys.readouterr()
    assert err.out == ""
    assert err.err.strip() == ("error: line 3, column `a`: cell `abc` is not a number: the file"
                               " must hold only numeric cells below the header")


def test_cli_teeth_override_and_unknown_wheel(rec_file, capsys):
    with pytest.raises(SystemExit) as e:
        main(["diagnose", str(rec_file), "--rpm", "1500", "--teeth-pinion", "36",
              "--teeth-wheel", "0", "--json", "--no-refine"])
    assert e.value.code == 0
    out = json.loads(capsys.readouterr().out)
    assert out["teeth_wheel"] is None
    assert {s["shaft"] for s in out["features"]["sidebands"]} == {"pinion"}
