"""Local refinement: signatures at the recording's operating point (diagnostics.refine)."""

from __future__ import annotations

import json

import numpy as np
import pytest

from diagnostics.diagnose import diagnose
from diagnostics.features import compute_features
from diagnostics.io import Recording
from diagnostics.library import SignatureSettings, add_sensor_noise
from diagnostics.refine import (
    SPEED_TOLERANCE,
    UNKNOWN_TORQUE_LEVELS,
    LocalSignatureCache,
    Refiner,
    unknown_torque_levels,
)
from simulator.dynamics import simulate
from simulator.params import reference_gearbox

# a small, short wear axis: the path, not the accuracy (bench/study_matching.py has that)
SETTINGS = SignatureSettings(seconds=0.2, wheel_revolutions=21.0, realisations=2)
WEAR = (0.0, 0.15, 0.3, 0.45)
HZ, TQ = 80.0, 400.0


@pytest.fixture(scope="module")
def gb():
    return reference_gearbox()


@pytest.fixture(scope="module")
def recording(gb):
    res = simulate(gb, rpm=60 * HZ, torque_nm=TQ, wear_mm=0.3, seconds=0.7, seed=77)
    x = add_sensor_noise(np.asarray(res.accel_m_s2), 20.0, np.random.default_rng(77))
    return Recording(signal=x, fs_hz=res.fs_hz, channel="accel", meta={}, warnings=[])


@pytest.fixture(scope="module")
def refined(gb, recording):
    cache = LocalSignatureCache()
    ref = Refiner(gb, settings=SETTINGS, wear_mm=WEAR,
                  torque_levels_nm=(300.0, 425.0, 600.0), cache=cache)
    out = diagnose(recording, rpm=60 * HZ, torque_nm=TQ, gearbox=gb, refiner=ref)
    return ref, cache, out


def test_refined_diagnosis_reports_a_local_estimate_covering_the_truth(refined):
    _, cache, out = refined
    assert out["estimate"] == "local" and out["wear_shape"] == "archard"
    lo, hi = out["wear_interval_mm"]
    assert lo <= 0.3 <= hi and hi - lo < 0.4  # narrower than the whole axis
    assert abs(out["wear_mm"] - 0.3) <= 0.1
    loc = out["local_signatures"]
    assert loc["cached"] is False and loc["torques_simulated_nm"] == [TQ]
    assert loc["shaft_hz"] == pytest.approx(out["rpm"] / 60, abs=1e-4)
    assert len(cache) == 1
    json.dumps(out, allow_nan=False)


def test_a_nearby_point_reuses_the_cache_a_farther_one_does_not(refined, recording):
    ref, cache, out = refined
    fs = compute_features(recording.signal, recording.fs_hz, pinion_hz=HZ, teeth_pinion=36,
                          teeth_wheel=90)
    hz = out["local_signatures"]["shaft_hz"]
    near = ref(fs, {"pinion_hz": hz * (1 + 0.8 * SPEED_TOLERANCE), "torque_nm": TQ * 1.015})
    assert near["local_signatures"]["cached"] is True
    assert near["wear_interval_mm"] == pytest.approx(out["wear_interval_mm"], abs=0.02)
    assert cache.get(ref.key, hz * (1 + 2 * SPEED_TOLERANCE), TQ) is None
    assert cache.get(ref.key, hz, TQ * 1.03) is None
    assert cache.get(ref.key, hz, None) is None  # unknown torque is another entry


def test_local_signatures_simulated_elsewhere_are_reused(refined, recording, gb):
    ref, _, out = refined
    loc = out["local_signatures"]
    entry = ref.cache.get(ref.key, loc["shaft_hz"], TQ)
    other = Refiner(gb, settings=SETTINGS, wear_mm=WEAR,
                    torque_levels_nm=(300.0, 425.0, 600.0), cache=LocalSignatureCache())
    other.add_local(entry.library, entry.shaft_hz, entry.torque_nm, 1.5)
    fs = compute_features(recording.signal, recording.fs_hz, pinion_hz=HZ, teeth_pinion=36,
                          teeth_wheel=90)
    res = other(fs, {"pinion_hz": loc["shaft_hz"], "torque_nm": TQ})
    assert res["local_signatures"]["cached"] is True
    assert res["local_signatures"]["simulated_s"] == 1.5
    assert res["wear_interval_mm"] == pytest.approx(out["wear_interval_mm"], abs=0.02)


def test_signatures_on_disk_serve_a_refiner_that_only_reads_the_cache(refined, recording, gb,
                                                                      tmp_path):
    ref, _, out = refined
    loc = out["local_signatures"]
    entry = ref.cache.get(ref.key, loc["shaft_hz"], TQ)
    kw = {"settings": SETTINGS, "wear_mm": WEAR, "torque_levels_nm": (300.0, 425.0, 600.0)}
    fs = compute_features(recording.signal, recording.fs_hz, pinion_hz=HZ, teeth_pinion=36,
                          teeth_wheel=90)
    op = {"pinion_hz": loc["shaft_hz"], "torque_nm": TQ}
    reader = Refiner(gb, cache=LocalSignatureCache(directory=tmp_path), simulate=False, **kw)
    assert reader(fs, op) is None  # nobody simulated the point yet: no answer, no simulation
    assert diagnose(recording, rpm=60 * HZ, torque_nm=TQ, gearbox=gb,
                    refiner=reader)["estimate"] is None  # no grid either: nothing refined
    # the job's process simulated it (here: put with the same directory) ...
    writer = Refiner(gb, cache=LocalSignatureCache(directory=tmp_path), **kw)
    writer.add_local(entry.library, entry.shaft_hz, entry.torque_nm, 2.5)
    assert len(list(tmp_path.rglob("*.json"))) == 1
    # ... and a reader in another process (its own memory) finds it on disk
    res = reader(fs, op)
    assert res["estimate"] == "local" and res["local_signatures"]["cached"] is True
    assert res["local_signatures"]["simulated_s"] == 2.5
    assert res["wear_interval_mm"] == pytest.approx(out["wear_interval_mm"], abs=0.02)
    assert reader(fs, {"pinion_hz": loc["shaft_hz"] * 1.02, "torque_nm": TQ}) is None
    (next(tmp_path.rglob("*.json"))).write_text("{damaged")
    fresh = Refiner(gb, cache=LocalSignatureCache(directory=tmp_path), simulate=False, **kw)
    assert fresh(fs, op) is None  # a damaged file counts as absent


def test_unknown_torque_is_marginalised_over_the_torque_levels(refined, recording, gb):
    ref, _, known = refined
    out = diagnose(recording, rpm=60 * HZ, torque_nm=None, gearbox=gb, refiner=ref)
    assert out["estimate"] == "local"
    assert out["local_signatures"]["torques_simulated_nm"] == [300.0, 425.0, 600.0]
    lo, hi = out["wear_interval_mm"]
    assert lo <= 0.3 <= hi
    # the temperature: at least the torque-known one, calibrated on the held-out torque level
    entry = ref.cache.get(ref.key, out["rpm"] / 60, None)
    cal = entry.matcher.unknown_torque_calibration()
    assert cal["held_out"] == len(WEAR) * SETTINGS.realisations
    assert entry.matcher.settings.unknown_torque_temperature == cal["temperature"]


def test_unknown_torque_levels_span_the_grid_torque_range(gb):
    lv = unknown_torque_levels((100.0, 547.723, 3000.0))
    assert len(lv) == UNKNOWN_TORQUE_LEVELS and lv[0] == 100.0 and lv[-1] == 3000.0
    assert np.allclose(np.diff(np.log(lv)), np.log(30.0) / (UNKNOWN_TORQUE_LEVELS - 1))
    assert Refiner(gb).torque_levels_nm == lv


def test_grid_estimate_is_kept_when_a_refiner_answers(recording, gb):
    def grid(features, op):
        return {"wear_mm": 0.2, "wear_interval_mm": [0.0, 0.4], "condition": "unknown"}

    def local(features, op):
        return {"wear_mm": 0.31, "wear_interval_mm": [0.27, 0.35], "condition": "severe"}

    out = diagnose(recording, rpm=60 * HZ, torque_nm=TQ, gearbox=gb, matcher=grid,
                   refiner=local)
    assert out["estimate"] == "local" and out["condition"] == "severe"
    assert out["grid_estimate"] == {"wear_mm": 0.2, "wear_interval_mm": [0.0, 0.4],
                                    "condition": "unknown"}
    only = diagnose(recording, rpm=60 * HZ, torque_nm=TQ, gearbox=gb, matcher=grid)
    assert only["estimate"] == "grid" and "grid_estimate" not in only
    none = diagnose(recording, rpm=60 * HZ, torque_nm=TQ, gearbox=gb)
    assert none["estimate"] is None


def test_refiner_rejects_a_bad_axis(gb):
    with pytest.raises(ValueError, match="`wear_mm`"):
        Refiner(gb, wear_mm=(0.2, 0.1))
    with pytest.raises(ValueError, match="`gearbox`"):
        Refiner("reference")  # type: ignore[arg-type]


@pytest.mark.slow
def test_cli_simulate_then_diagnose_locates_the_wear(tmp_path, capsys):
    """`simulate --wear-mm 0.25` then `diagnose` (refined at the operating point, the default
    library settings; no grid library needed): an interval covering 0.25 and a condition."""
    from app.cli import main

    f = tmp_path / "rec.csv"
    with pytest.raises(SystemExit) as e:
        main(["simulate", "--rpm", "3600", "--torque-nm", "400", "--wear-mm", "0.25",
              "--seconds", "1.0", "--out", str(f)])
    assert e.value.code == 0
    capsys.readouterr()
    with pytest.raises(SystemExit) as e:
        main(["diagnose", str(f), "--rpm", "3600", "--torque-nm", "400", "--json"])
    assert e.value.code == 0
    out = json.loads(capsys.readouterr().out)
    assert out["estimate"] == "local" and out["wear_shape"] == "archard"
    lo, hi = out["wear_interval_mm"]
    assert lo <= 0.25 <= hi
    assert out["condition"] != "unknown"
