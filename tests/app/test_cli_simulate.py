"""``gearwatch simulate`` and ``gearwatch bifurcation`` per shared/docs/interfaces.md."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from app.cli import main


def _run(capsys, *argv):
    with pytest.raises(SystemExit) as exc:
        main(list(argv))
    cap = capsys.readouterr()
    return exc.value.code, cap.out, cap.err


def test_simulate_json_reports_the_test_bench_mesh_frequency(capsys):
    code, out, _ = _run(capsys, "simulate", "--rpm", "4380", "--torque-nm", "100", "--seconds",
                        "0.1", "--json")
    assert code == 0
    d = json.loads(out)
    assert abs(d["mesh_hz"] - 2628.0) <= 0.5
    assert set(d) >= {"rms", "kurtosis", "peak_to_peak", "mesh_hz", "motion"}
    assert d["rms"] > 0 and d["peak_to_peak"] > 2 * d["rms"]


def test_simulate_writes_the_csv_recording(capsys, tmp_path):
    f = tmp_path / "rec.csv"
    code, out, _ = _run(capsys, "simulate", "--rpm", "3000", "--torque-nm", "500", "--seconds",
                        "0.01", "--fs", "20000", "--out", str(f))
    assert code == 0 and out == ""
    lines = f.read_text().splitlines()
    assert lines[0] == "time_s,accel_m_s2"
    data = np.loadtxt(f, delimiter=",", skiprows=1)
    assert data.shape == (200, 2)
    np.testing.assert_allclose(np.diff(data[:, 0]), 1 / 20000, rtol=1e-6)


def test_simulate_bad_input_exits_2_with_a_reason(capsys):
    code, out, err = _run(capsys, "simulate", "--rpm", "-5", "--torque-nm", "100", "--json")
    assert code == 2 and out == "" and "`rpm`" in err and len(err.strip().splitlines()) == 1


def test_bifurcation_json_has_poincare_samples_and_classes(capsys):
    code, out, _ = _run(capsys, "bifurcation", "--over", "shaft_hz", "--start", "45", "--stop",
                        "75", "--points", "2", "--periods", "20", "--json")
    assert code == 0
    d = json.loads(out)
    assert d["over"] == "shaft_hz" and len(d["points"]) == 2
    assert [p["value"] for p in d["points"]] == [45.0, 75.0]
    assert all(len(p["poincare_m"]) == 20 for p in d["points"])
    assert all(p["motion"] in ("period-1", "period-2", "period-n", "quasi-periodic", "chaotic")
               for p in d["points"])


def test_bifurcation_over_wear_needs_rpm(capsys):
    code, _, err = _run(capsys, "bifurcation", "--over", "wear_mm", "--start", "0", "--stop",
                        "0.2", "--points", "2")
    assert code == 2 and "`rpm`" in err


def test_simulate_honours_the_gearbox_files_effects(capsys, tmp_path):
    """An eccentric gearbox file simulates as ``simulator.effects.simulate`` does, not as the
    plain reference gearbox."""
    from simulator.effects import simulate as simulate_with_effects
    from simulator.params import load_gearbox

    ref = (Path(__file__).resolve().parents[2] / "simulator" / "data"
           / "reference_gearbox.toml").read_text()
    f = tmp_path / "eccentric.toml"
    f.write_text(ref + "\n[effects.eccentricity]\npinion_um = 40.0\n")
    argv = ("simulate", "--rpm", "4380", "--torque-nm", "100", "--seconds", "0.05", "--json")
    code, out, _ = _run(capsys, *argv, "--gearbox", str(f))
    assert code == 0
    code, plain, _ = _run(capsys, *argv)
    assert code == 0
    ecc, ref_rms = json.loads(out)["rms"], json.loads(plain)["rms"]
    want = simulate_with_effects(load_gearbox(f), rpm=4380, torque_nm=100, seconds=0.05)
    np.testing.assert_allclose(ecc, np.sqrt(np.mean(want.accel_m_s2 ** 2)), rtol=1e-6)
    assert abs(ecc / ref_rms - 1) > 0.05
