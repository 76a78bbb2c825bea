"""Closed-loop calibration: undeclared effects are named and the error falls (fast set).

The full statistical study (many random cases per effect, the >= 90 % / >= 80 % bars) is marked
``slow`` and reported in docs/validation.md by ``make validate``.
"""

from __future__ import annotations

import numpy as np
import pytest

from diagnostics.calibration import calibrate
from simulator import effects as fx
from simulator.params import reference_gearbox
from tests.diagnostics.calibration_cases import FS, independent_case, random_effect, simulated_case

GB = reference_gearbox()


def _run(x, rpm, torque, candidates=fx.EFFECT_NAMES):
    return calibrate(x, FS, gb=GB, rpm=rpm * 1.001, torque_nm=torque, candidates=candidates)


def test_clean_control_adds_nothing():
    x, rpm, tq = simulated_case({}, np.random.default_rng(11))
    out = _run(x, rpm, tq)
    assert out["effects_added"] == []
    assert out["error_after"] == pytest.approx(out["error_before"])
    assert {c["name"] for c in out["candidates"]} == set(fx.EFFECT_NAMES)


@pytest.mark.parametrize("name", ["eccentricity", "local_tooth_defect", "bearing_defect",
                                  "speed_fluctuation", "transfer_path_resonance"])
def test_undeclared_effect_is_named_and_error_halves(name):
    rng = np.random.default_rng(100 + fx.EFFECT_NAMES.index(name))
    x, rpm, tq = simulated_case({name: random_effect(name, rng)}, rng)
    out = _run(x, rpm, tq)
    names = [e["name"] for e in out["effects_added"]]
    assert names and names[0] == name, out["candidates"]
    assert out["error_after"] <= 0.5 * out["error_before"]


def test_eccentricity_parameters_recovered():
    rng = np.random.default_rng(5)
    x, rpm, tq = simulated_case({"eccentricity": {"pinion_um": 20.0}}, rng)
    out = _run(x, rpm, tq, candidates=("eccentricity",))
    p = out["effects_added"][0]["parameters"]
    assert p["pinion_um"] == pytest.approx(20.0, rel=0.3)
    assert p["wheel_um"] < 5.0


@pytest.mark.xfail(strict=True, reason="known failure: pure AM of the mesh family is fitted "
                   "better by local_tooth_defect than by eccentricity (see docs/validation.md)")
def test_independent_signal_model_am_traced_to_eccentricity():
    x, rpm, tq = independent_case("am", np.random.default_rng(21))
    out = _run(x, rpm, tq)
    assert "eccentricity" in [e["name"] for e in out["effects_added"]]
    grp_b = out["residual_before"]["by_group"]["sideband"]
    grp_a = out["residual_after"]["by_group"]["sideband"]
    assert grp_a < 0.7 * grp_b


def test_independent_signal_model_am_is_traced_to_a_shaft_effect():
    x, rpm, tq = independent_case("am", np.random.default_rng(21))
    out = _run(x, rpm, tq)
    names = [e["name"] for e in out["effects_added"]]
    assert names and names[0] in ("eccentricity", "local_tooth_defect")
    assert out["error_after"] < 0.7 * out["error_before"]


@pytest.mark.xfail(strict=True, reason="known failure: impacts ringing a 6-8 kHz resonance need "
                   "bearing_defect and transfer_path_resonance at once; greedy one-at-a-time "
                   "finds neither (see docs/validation.md)")
def test_independent_signal_model_impacts_traced_to_bearing():
    x, rpm, tq = independent_case("impacts", np.random.default_rng(22))
    out = _run(x, rpm, tq)
    assert "bearing_defect" in [e["name"] for e in out["effects_added"]]


def test_bad_candidate_name_is_refused():
    with pytest.raises(ValueError, match="`candidates`"):
        calibrate(np.zeros(4096), FS, gb=GB, rpm=3000, torque_nm=1000, candidates=("magic",))


def test_carrier_not_a_sideband_under_strong_speed_fluctuation():
    """FM with modulation index 1.6: the first sidebands exceed the carrier (J1 > J0), and the
    refined mesh must still be the carrier (the mean instantaneous frequency)."""
    from diagnostics.calibration import refine_operating_point

    t = np.arange(int(2 * FS)) / FS
    fp, z, fs_mod, beta = 50.0, 36, 10.0, 1.6
    fm = fp * z
    x = np.zeros_like(t)
    for h, a in ((1, 1.0), (2, 0.3)):
        x += a * np.cos(2 * np.pi * h * fm * t + h * beta * np.sin(2 * np.pi * fs_mod * t))
    x += np.random.default_rng(0).normal(scale=0.05 * x.std(), size=x.size)
    spec = np.abs(np.fft.rfft(x * np.hanning(x.size)))
    df = FS / x.size
    assert spec[int(round((fm - fs_mod) / df))] > spec[int(round(fm / df))]  # J1 > J0
    assert refine_operating_point(x, FS, fp * 60 * 1.002, z) * z == pytest.approx(fm, abs=0.05)


def test_bearing_order_between_shaft_harmonics_is_non_synchronous():
    """4.4 x f_p = 4 f_p + f_w for a 36/90 pair: a bearing line, not a gear line."""
    from diagnostics.residual import _synchronous

    fp = 50.0
    fw, fm = fp * 36 / 90, fp * 36
    assert not _synchronous(4.4 * fp, fp, fw, 1.5, fm)
    assert not _synchronous(fm - 10.4, fp, fw, 1.5, fm)  # a 10.4 Hz speed-fluctuation sideband
    assert _synchronous(4 * fp, fp, fw, 1.5, fm)
    assert _synchronous(2 * fm - 3 * fw, fp, fw, 1.5, fm)
    assert _synchronous(fm + fp + fw, fp, fw, 1.5, fm)


def test_fundamental_rate_from_sideband_offsets():
    from diagnostics.calibration import _fundamental

    # strongest offsets of an FM pattern with index ~3: 2 f_s, 3 f_s, f_s, 4 f_s
    assert _fundamental([8.2, 12.3, 4.1, 16.4], 0.5) == pytest.approx(4.1, abs=0.05)
