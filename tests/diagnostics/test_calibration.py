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
from tests.diagnostics.calibration_cases import (
    FS,
    family_case,
    independent_case,
    random_effect,
    simulated_case,
)

GB = reference_gearbox()


def _run(x, rpm, torque, candidates=fx.EFFECT_NAMES):
    return calibrate(x, FS, gb=GB, rpm=rpm * 1.001, torque_nm=torque, candidates=candidates)


def test_clean_control_adds_nothing():
    x, rpm, tq = simulated_case({}, np.random.default_rng(11))
    out = _run(x, rpm, tq)
    assert out["effects_added"] == []
    assert out["error_after"] == pytest.approx(out["error_before"])
    assert {c["name"] for c in out["candidates"]} == set(fx.EFFECT_NAMES)


@pytest.mark.parametrize("name", [
    "eccentricity",
    # 85 s in a fresh clone (the slowest of the suite's calibrations); its family is a row of
    # `make validate`, and the scan that finds it has its fast tests below
    pytest.param("local_tooth_defect", marks=pytest.mark.slow),
    "bearing_defect", "speed_fluctuation", "transfer_path_resonance"])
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


def test_independent_signal_model_am_traced_to_eccentricity():
    """5-15 % AM of the mesh family at f_p with no 1x line: a runout's load modulation (it
    was a strict xfail while eccentricity was only a once-per-turn TE term, whose 1x line
    stands ~14 dB above its own sidebands)."""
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


@pytest.mark.slow  # 34 s; the independent generator's bearing case (test_independent_generator)
def test_independent_signal_model_impacts_traced_to_bearing():
    """Impacts ringing a 6-8 kHz resonance: the ringing (sensor-side) form of the bearing
    defect, found in the kurtogram's band, explains them."""
    x, rpm, tq = independent_case("impacts", np.random.default_rng(22))
    out = _run(x, rpm, tq)
    assert "bearing_defect" in [e["name"] for e in out["effects_added"]]


def test_independent_signal_model_resonance_traced_to_housing_mode():
    """A sensor-mount mode written as a causal IIR filter (not GearWatch's housing mode)."""
    x, rpm, tq = independent_case("resonance", np.random.default_rng(501))
    out = _run(x, rpm, tq)
    assert [e["name"] for e in out["effects_added"]] == ["transfer_path_resonance"]
    assert out["error_after"] <= 0.5 * out["error_before"]


def test_non_periodic_wear_profile_found_by_the_scan_not_taken_by_a_bearing():
    """Case 2 of the wear family (836 N m, 37.5 um): the contact opens and the response is
    non-periodic, so the error against depth is a well about 1.5 um wide that the surrogate and
    the coarse grid miss; a bearing defect then took the non-synchronous lines (16.2 -> 3.6 dB).
    No candidate comes below SCAN_MIN_DB, so the wear fit scans, and finds the depth."""
    x, rpm, tq = family_case(("wear_profile",), 1)
    out = _run(x, rpm, tq, candidates=("bearing_defect", "wear_profile"))
    assert [e["name"] for e in out["effects_added"]] == ["wear_profile"], out["candidates"]
    assert out["effects_added"][0]["parameters"]["max_depth_um"] == pytest.approx(37.5, abs=0.5)
    assert out["error_after"] < 0.2 * out["error_before"]


def test_no_scan_when_a_candidate_already_fits():
    """The scan (some 40 half-length simulations) runs only when no candidate of the round
    comes below SCAN_MIN_DB: a bearing-defect recording costs what it did before it."""
    x, rpm, tq = family_case(("bearing_defect",), 0)
    out = _run(x, rpm, tq, candidates=("bearing_defect", "wear_profile"))
    assert [e["name"] for e in out["effects_added"]] == ["bearing_defect"]
    assert out["simulations"] < 25  # 9 here; 53 with the gate removed


def test_baseline_equal_to_the_recording_leaves_nothing_to_explain():
    x, rpm, tq = simulated_case({"eccentricity": {"pinion_um": 20.0}}, np.random.default_rng(7))
    out = calibrate(x, FS, gb=GB, rpm=rpm, torque_nm=tq, baseline=x,
                    candidates=("eccentricity", "transfer_path_resonance"))
    assert out["baseline"] is True
    assert out["error_before"] < 0.05 and out["effects_added"] == []
    with pytest.raises(ValueError, match="`baseline`"):
        calibrate(x, FS, gb=GB, rpm=rpm, torque_nm=tq, baseline=x[:100],
                  candidates=("eccentricity",))


def test_bearing_variant_leaves_the_runout_1x_line_to_eccentricity():
    """Outer-race defect plus pinion runout. The inner-race variant (pulses modulated once per
    revolution) makes a 1x force line of its own and so fits the recording's lines better than
    the outer race; it also predicts sidebands ``k f_d +- f_p`` that the recording lacks, and
    judged with those the outer race is chosen, leaving the 1x line to eccentricity."""
    rpm, tq = 2620.0, 1460.0
    eff = {"eccentricity": {"pinion_um": 16.0, "pinion_phase_rad": -1.46},
           "bearing_defect": {"order": 4.17, "force_n": 780.0, "race": 0.0}}
    r = fx.simulate(GB, rpm=rpm, torque_nm=tq, seconds=2.0, fs_hz=FS, effects=eff)
    x = r.accel_m_s2 + np.random.default_rng(8).normal(scale=0.05 * r.accel_m_s2.std(),
                                                       size=r.accel_m_s2.size)
    out = _run(x, rpm, tq, candidates=("bearing_defect", "eccentricity"))
    names = [e["name"] for e in out["effects_added"]]
    assert names == ["bearing_defect", "eccentricity"], out["candidates"]
    bearing = out["effects_added"][0]["parameters"]
    assert bearing["race"] == 0.0
    assert bearing["order"] == pytest.approx(4.17, abs=0.02)
    assert out["effects_added"][1]["parameters"]["pinion_um"] == pytest.approx(16.0, rel=0.4)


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


def test_carrier_under_a_slow_wide_speed_wander():
    """A 1.5 % wander at 1.3 Hz sweeps a 1800 Hz mesh line by +- 27 Hz (beta ~ 21): the
    strongest line is a Bessel sideband far from the carrier and a 2 s record holds 2.6 cycles
    of the wander; the refined mesh must still be the mean speed's (within 0.02 %)."""
    from diagnostics.calibration import refine_operating_point

    t = np.arange(int(2 * FS)) / FS
    fp, z, fw, d = 50.0, 36, 1.3, 0.015
    rev = fp * (t + d / (2 * np.pi * fw) * np.sin(2 * np.pi * fw * t + 0.7))
    x = np.cos(2 * np.pi * z * rev) + 0.3 * np.cos(4 * np.pi * z * rev)
    x += np.random.default_rng(1).normal(scale=0.1 * x.std(), size=x.size)
    assert refine_operating_point(x, FS, fp * 60 * 1.001, z) == pytest.approx(fp, rel=2e-4)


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


def _space_and_residuals(diffs_before: dict, diffs_after: dict):
    """A real feature space (from a synthetic tone) and two residuals with chosen differences
    on top of a control-level misfit (RMS 1.4 dB)."""
    from diagnostics import residual as rs

    t = np.arange(int(FS)) / FS
    x = np.cos(2 * np.pi * 1800 * t) + 0.01 * np.random.default_rng(1).normal(size=t.size)
    sp = rs.design(x, FS, pinion_hz=50.0, teeth_pinion=36, teeth_wheel=90)
    meas = rs.features(x, sp)

    background = 2.0 * np.sin(1.7 * np.arange(meas.size))  # a control-level misfit, median 0

    def res(diffs):
        model = meas - background
        for name, d in diffs.items():
            model[sp.names.index(name)] = meas[sp.names.index(name)] - d
        return rs.compare(meas, model, sp)

    return res(diffs_before), res(diffs_after)


def test_accepts_a_local_held_out_signature_but_not_diffuse_gains():
    from diagnostics.calibration import accepts

    before = {"sb_h1_pinion-1": 6.5, "sb_h1_pinion+1": 4.4, "pinion_x1": 4.2}
    after = {"sb_h1_pinion-1": 1.7, "sb_h1_pinion+1": 0.1, "pinion_x1": 0.9}
    rb0, rb1 = _space_and_residuals(before, after)
    assert rb1.error < rb0.error - 0.1
    why = accepts(rb0.error, rb1.error, rb0, rb1)
    assert why and why.startswith("held-out lines (3 features")
    # the same error gain spread thinly over many features is not a signature
    from diagnostics import residual as rs

    names = [n for n in rb0.space.names if n.startswith("sb_")][:30]
    rb2, rb3 = _space_and_residuals(dict.fromkeys(names, 2.0), dict.fromkeys(names, 1.0))
    assert rb3.error < rb2.error - 0.1
    assert accepts(rb2.error, rb3.error, rb2, rb3) is None
    # and a signature bought by breaking other lines is refused
    rb4, rb5 = _space_and_residuals(before, dict(after, **{"mesh_h2": 4.0, "mesh_h3": 4.0,
                                                           "pinion_x2": 4.0}))
    assert accepts(rb4.error, rb5.error, rb4, rb5) is None
    assert rs.GROUPS  # the residual module is the one the calibration uses


def test_scan_against_a_baseline_when_no_candidate_earns_its_place():
    """Against a baseline the error is a change's (1.4-3 dB for a visible wear of the
    independent generator, its healthy repeatability 1-1.5 dB): the wear scan may not wait for
    3 dB, it runs when no candidate of the round is accepted. Without a baseline the 3 dB gate
    stands (GearWatch's own families, and what a calibration costs there)."""
    from types import SimpleNamespace

    from diagnostics.calibration import SCAN_MIN_DB, _scan_due

    rb0, rb1 = _space_and_residuals({"mesh_h2": 3.0}, {"mesh_h2": 2.8})
    assert rb0.error < SCAN_MIN_DB  # a change below the absolute gate
    weak = [(rb1.error, "transfer_path_resonance", {}, None, None, rb1.error, rb1)]
    with_base, without = SimpleNamespace(base=np.zeros(4)), SimpleNamespace(base=None)
    assert _scan_due(with_base, weak, rb0.error, rb0)
    assert not _scan_due(without, weak, rb0.error, rb0)
    # a candidate that earns its place (a local signature) leaves the scan for later
    rb2, rb3 = _space_and_residuals(
        {"sb_h1_pinion-1": 6.5, "sb_h1_pinion+1": 4.4, "pinion_x1": 4.2},
        {"sb_h1_pinion-1": 1.7, "sb_h1_pinion+1": 0.1, "pinion_x1": 0.9})
    good = [(rb3.error, "eccentricity", {}, None, None, rb3.error, rb3)]
    assert not _scan_due(with_base, good, rb2.error, rb2)
    # nor once an effect has been added by the calibration (the 3 dB gate stands then)
    assert not _scan_due(with_base, weak, rb0.error, rb0, nothing_added=False)
    # and above the absolute gate the scan is due with or without a baseline
    assert _scan_due(without, [(SCAN_MIN_DB + 0.1, "x", {}, None, None, 4.0, rb1)],
                     rb0.error, rb0)


# ----------------------------------------------------------------------------- full families
FAMILY_CASES = 10  # the seeds of bench/validate.py, so the test and docs/validation.md agree


def _family_rates(row: tuple) -> tuple[float, float]:
    """(named rate, error-halved rate) over FAMILY_CASES random cases of ``row``."""
    named = halved = 0
    for i in range(FAMILY_CASES):
        x, rpm, tq = family_case(row, i)
        out = _run(x, rpm, tq)
        got = [e["name"] for e in out["effects_added"]]
        named += all(n in got for n in row) if row else not got
        halved += out["error_after"] <= 0.5 * out["error_before"]
    return named / FAMILY_CASES, halved / FAMILY_CASES


@pytest.mark.slow
def test_family_speed_fluctuation_meets_the_bar():
    named, halved = _family_rates(("speed_fluctuation",))
    assert named >= 0.9 and halved >= 0.9


@pytest.mark.slow
def test_family_control_adds_nothing():
    named, _ = _family_rates(())
    assert named >= 0.9


@pytest.mark.slow
def test_family_eccentricity_plus_bearing_both_found():
    named, halved = _family_rates(("eccentricity", "bearing_defect"))
    assert named >= 0.8 and halved >= 0.9


@pytest.mark.slow
def test_family_wear_profile_meets_the_bar():
    named, halved = _family_rates(("wear_profile",))
    assert named >= 0.9 and halved >= 0.9


def _line_far_off_mesh():
    """A recording with a strong non-synchronous line 1170 Hz above the mesh line: an offset
    beyond the speed-fluctuation rate's bound (1 kHz) but inside half the mesh frequency."""
    rpm, tq = 4380.0, 1500.0
    r = fx.simulate(GB, rpm=rpm, torque_nm=tq, seconds=1.0, fs_hz=FS)
    t = np.arange(r.accel_m_s2.size) / FS
    fm = rpm / 60.0 * GB.gear_pair.teeth_pinion
    x = r.accel_m_s2 + 0.5 * r.accel_m_s2.std() * np.sin(2 * np.pi * (fm + 1170.0) * t)
    x = x + np.random.default_rng(3).normal(scale=0.05 * x.std(), size=x.size)
    return x, rpm, tq


def test_guess_beyond_a_bound_drops_nothing_but_that_candidate():
    x, rpm, tq = _line_far_off_mesh()
    out = calibrate(x, FS, gb=GB, rpm=rpm, torque_nm=tq, candidates=("speed_fluctuation",))
    (cand,) = out["candidates"]
    assert cand["name"] == "speed_fluctuation" and not cand["accepted"]
    assert cand["note"]
    assert out["effects_added"] == []


def test_candidate_that_fails_to_fit_is_dropped_with_a_note(monkeypatch):
    from diagnostics import calibration as cal

    def out_of_bounds(st, res, **kw):  # a fitter whose own guess breaks the effect's bounds
        st.signal(st.raw, cal._with(st.effects, "speed_fluctuation",
                                    {"depth": 0.01, "freq_hz": 1170.0, "phase_rad": 0.0}))
        return {"depth": 0.01, "freq_hz": 1170.0, "phase_rad": 0.0}

    monkeypatch.setitem(cal.FITTERS, "speed_fluctuation", out_of_bounds)
    x, rpm, tq = _line_far_off_mesh()
    out = calibrate(x, FS, gb=GB, rpm=rpm, torque_nm=tq,
                    candidates=("speed_fluctuation", "eccentricity"))
    sf = next(c for c in out["candidates"] if c["name"] == "speed_fluctuation")
    assert not sf["accepted"] and sf["note"].startswith("could not be fitted")
    assert "freq_hz" in sf["note"]
    assert {c["name"] for c in out["candidates"]} == {"speed_fluctuation", "eccentricity"}
