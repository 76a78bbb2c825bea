"""The baseline twin: superposition, target teeth, the twin file, and the fit on a known case."""

from __future__ import annotations

import dataclasses
import tomllib

import numpy as np
import pytest
from numpy.testing import assert_allclose

from diagnostics.calibration import _target, calibrated_gearbox
from diagnostics.train import channels_of
from diagnostics.twin import fit_twin, model_signal
from simulator.params import Twin, gearbox_from_dict, gearbox_toml, load_gearbox
from simulator.train import simulate_train_raw, stage_operating_points
from tests.conftest import REPO

SPUR = REPO / "examples" / "gearboxes" / "phm09-spur.toml"


def test_stage_operating_points_lossless():
    gb = load_gearbox(SPUR)
    (r1, t1), (r2, t2) = stage_operating_points(gb, 1800.0, 20.0)
    assert_allclose([r1, t1, r2, t2], [1800.0, 20.0, 600.0, 60.0])


def test_stages_superpose_with_their_gains():
    a, b = np.sin(np.arange(5000) * 0.1), np.cos(np.arange(5000) * 0.037)
    m = model_signal([a, b], Twin(stage_gains=(1.0, 2.5)), 10000.0, 30.0, 0.4)
    assert_allclose(m, (a + 2.5 * b)[:4000])


def test_target_teeth_of_each_stage():
    gb = load_gearbox(SPUR)
    assert _target(gb, "eccentricity", {"pinion_um": 5.0, "wheel_um": 1.0}, 1, True) == \
        {"stage": "stage2", "target_teeth": 48}
    assert _target(gb, "eccentricity", {"pinion_um": 1.0, "wheel_um": 5.0}, 1, True) == \
        {"stage": "stage2", "target_teeth": 80}
    assert _target(gb, "local_tooth_defect", {}, 0, True)["target_teeth"] == 32
    assert "target_teeth" not in _target(gb, "bearing_defect", {}, 0, True)


def test_twin_file_keeps_effect_stages_and_twin():
    gb = load_gearbox(SPUR).replace(twin=Twin(stage_gains=(1.0, 0.4), noise_rms_m_s2=0.01))
    cal = calibrated_gearbox(gb, {"model": {"effects": {"eccentricity": {"pinion_um": 3.0}},
                                            "effect_stages": {"eccentricity": 1}}})
    back = gearbox_from_dict(tomllib.loads(gearbox_toml(cal)), name=cal.name)
    assert back == cal and back.train().effect_stages == {"eccentricity": 1}
    assert back.twin.stage_gains == (1.0, 0.4)


def test_tach_flags_need_each_other():
    gb = gearbox_from_dict({"gear_pair": {"teeth_pinion": 23, "teeth_wheel": 57}})
    with pytest.raises(ValueError, match="--tach-ppr"):
        channels_of(gb, None, "tach", None)
    with pytest.raises(ValueError, match="--tach-channel"):
        channels_of(gb, None, None, 10)
    assert channels_of(load_gearbox(SPUR), None, None, None) == ("accel_input_V", "tach_V", 10)


def test_fit_twin_halves_the_error_on_a_known_twin():
    """A recording made by the train model with other nominal parameters (stage-2 gain 0.25,
    a housing mode, torque x 2.5, noise): the fit must at least halve the file model's error."""
    gb = load_gearbox(SPUR)
    fs, sec = 20000.0, 1.2
    truth = Twin(stage_gains=(1.0, 0.25), transfer_freq_hz=2500.0, transfer_damping_ratio=0.05,
                 transfer_gain=1.5)
    raw = simulate_train_raw(gb.replace(twin=truth), rpm=1800.0, torque_nm=50.0, seconds=sec,
                             fs_hz=fs, effects={})
    x = model_signal([raw], Twin(transfer_freq_hz=2500.0, transfer_damping_ratio=0.05,
                                 transfer_gain=1.5), fs, 30.0, sec)
    x = x + 0.02 * x.std() * np.random.default_rng(3).standard_normal(x.size)
    res = fit_twin(x, fs, gb=gb, rpm=1800.0)
    assert res["error_after"] <= 0.5 * res["error_before"], res
    assert res["parameters"]["torque_fitted"] is True


def test_sensor_fit_keeps_a_stage_within_the_gain_ratio_of_stage_1():
    """A recording whose second stage is 40 dB down: the fit may not silence it beyond
    STAGE_GAIN_MAX_RATIO (both meshes reach the sensor through one housing)."""
    from diagnostics import residual as rs
    from diagnostics.train import train_lines
    from diagnostics.twin import SENSOR_EVALS, STAGE_GAIN_MAX_RATIO, _Fit, _sensor_fit

    gb = load_gearbox(SPUR)
    fs, sec = 8333.0, 1.0
    f = _Fit(gb=gb, rpm=1800.0, fs=fs, pinion_hz=30.0, h=int(fs * sec), space_fit=None,
             meas_fit=None)
    raws = f.stage_raws(gb, 20.0, sec)
    x = model_signal(raws, Twin(stage_gains=(1.0, 0.01)), fs, 30.0, sec)
    x = x + 0.01 * x.std() * np.random.default_rng(1).standard_normal(x.size)
    lines = train_lines(gb)
    f.space_fit = rs.design(x, fs, pinion_hz=30.0, teeth_pinion=32, teeth_wheel=96, lines=lines)
    f.meas_fit = rs.features(x, f.space_fit)
    twin, _ = _sensor_fit(f, raws, Twin(), SENSOR_EVALS)
    assert twin.stage_gains[1] >= 1.0 / STAGE_GAIN_MAX_RATIO - 1e-9
    assert twin.stage_gains[1] <= STAGE_GAIN_MAX_RATIO + 1e-9


def test_static_te_third_harmonic_and_unchanged_hash():
    """The 3x-mesh static TE harmonic: its amplitude at 3x mesh, phase as given; at its
    default 0 the model (and its hash) is the one before it existed."""
    from simulator.transmission_error import static_te_m

    gb = load_gearbox(SPUR)
    g3 = gb.replace(**{"mesh.static_te_mesh_harmonic_3_um": 0.7,
                       "mesh.static_te_harmonic_3_phase_rad": 0.4})
    ph = np.arange(128) / 128
    spec = np.fft.rfft(static_te_m(g3, ph) - static_te_m(gb, ph)) / 64
    assert_allclose(abs(spec[3]), 0.7e-6, rtol=1e-9)
    assert np.max(np.abs(np.delete(spec, 3))) < 1e-18
    assert_allclose(np.angle(spec[3]), -0.4 - np.pi / 2, atol=1e-9)
    assert g3.model_hash() != gb.model_hash()
    assert "static_te_mesh_harmonic_3_um" not in gb.to_dict()["mesh"]


def test_as_built_modulation_makes_the_gears_sidebands():
    """A twin's as-built load modulation of a stage's pinion: first sidebands of that
    stage's mesh at the pinion's shaft rate, mu / 2 of the mesh line; the file keeps it."""
    gb = load_gearbox(SPUR)
    fs, sec = 8000.0, 2.0
    plain = gb.replace(twin=Twin(stage_gains=(0.0, 1.0)))
    mod = gb.replace(twin=Twin(stage_gains=(0.0, 1.0), stage_pinion_load_depth=(0.0, 0.4),
                               stage_pinion_load_phase_rad=(0.0, 0.3)))
    cache: dict = {}
    a, b = (simulate_train_raw(g, rpm=1800.0, torque_nm=20.0, seconds=sec, fs_hz=fs,
                               cache=cache, effects={})[:int(fs * sec)] for g in (plain, mod))
    assert len(cache) == 1  # the modulation acts after the (shared) stage run

    def line(x, f):
        s = np.abs(np.fft.rfft(x * np.hanning(x.size)))
        return s[int(round(f * sec))]

    fm, fi = 480.0, 10.0  # stage-2 mesh (48 x idler), idler 10 Hz
    assert line(b, fm + fi) / line(b, fm) == pytest.approx(0.2, rel=0.15)
    assert line(a, fm + fi) / line(a, fm) < 0.05
    back = gearbox_from_dict(tomllib.loads(gearbox_toml(mod)), name=mod.name)
    assert back.twin == mod.twin


def test_dynamic_load_increase_scales_the_stage_and_is_off_by_default():
    from simulator import effects as fx

    gb = load_gearbox(SPUR).stage_gearbox(1)
    kw = {"rpm": 600.0, "torque_nm": 60.0, "seconds": 0.3, "fs_hz": 8000.0}
    a, _ = fx.simulate_raw(gb, effects={}, **kw)
    b, _ = fx.simulate_raw(gb, effects={"eccentricity": {"dynamic_load_increase": 1.5}}, **kw)
    c, _ = fx.simulate_raw(gb, effects={"eccentricity": {}}, **kw)
    assert_allclose(b, 2.5 * c, rtol=1e-9)
    assert_allclose(c, a, rtol=1e-6, atol=1e-9 * np.abs(a).max())


def test_as_built_fit_reproduces_a_given_third_harmonic_and_modulation():
    """A recording of the spur train whose stage 2 has a 3x-mesh TE of 2 um and a 48T load
    modulation of 0.4 (the twin's other parameters true): the as-built fit finds both (the
    twin before it had neither: no 3x TE, no sidebands) and lowers the error."""
    from diagnostics import residual as rs
    from diagnostics.train import train_lines
    from diagnostics.twin import _Fit, _fit_as_built
    from simulator.train import stage_shaft_hz

    gb = load_gearbox(SPUR)
    fs, sec = 8333.0, 2.0
    truth = Twin(stage_gains=(1.0, 0.8), stage_te_h3_um=(0.0, 2.0),
                 stage_te_h3_phase_rad=(0.0, 1.0), stage_pinion_load_depth=(0.0, 0.4),
                 stage_pinion_load_phase_rad=(0.0, -0.5))
    raw = simulate_train_raw(gb.replace(twin=truth), rpm=1800.0, torque_nm=20.0,
                             seconds=sec, fs_hz=fs, effects={})
    x = raw[:int(fs * sec)]
    x = x + 0.01 * x.std() * np.random.default_rng(2).standard_normal(x.size)
    h = x.size // 2
    lines = train_lines(gb)
    space = rs.design(x[:h], fs, pinion_hz=30.0, teeth_pinion=32, teeth_wheel=96, lines=lines)
    f = _Fit(gb=gb, rpm=1800.0, fs=fs, pinion_hz=30.0, h=h, space_fit=space,
             meas_fit=rs.features(x[:h], space), shafts=stage_shaft_hz(gb, 1800.0))
    start = Twin(stage_gains=(1.0, 0.8))
    err0 = f.error_fit(model_signal(f.stage_raws(gb, 20.0, h / fs), start, fs, 30.0, h / fs))
    twin, err = _fit_as_built(f, gb, 20.0, start, err0, h / fs, lambda *_: None)
    assert err < err0 - 1.0, (err0, err)
    assert 1.0 <= twin.stage_te_h3_um[1] <= 4.0, twin
    assert 0.2 <= twin.stage_pinion_load_depth[1] <= 0.6, twin


@pytest.mark.slow  # 23 s CPU (77 s wall loaded); the parameter itself: the test above
def test_eccentricity_against_a_twin_raises_its_stage_with_the_twins_own_sidebands():
    """Against a twin whose stage 2 carries an as-built 48T load modulation, a recording with
    that stage's dynamic mesh force 2.2 x (a runout's ``dynamic_load_increase`` 1.2) and the
    48T's load modulation changed: the eccentricity candidate is fitted with the dynamic load
    (before it had only runout and load depth, which cannot raise a mesh line) and names the
    48T of stage 2 (the gear is told by its modulation: the dynamic load alone names none)."""
    from diagnostics.calibration import calibrate

    gb = load_gearbox(SPUR)
    fs, sec = 8333.0, 1.2
    from simulator.train import sensor_chain

    tw = Twin(stage_gains=(1.0, 0.8), stage_pinion_load_depth=(0.0, 0.3),
              stage_pinion_load_phase_rad=(0.0, 0.5))
    kw = {"rpm": 1800.0, "torque_nm": 20.0, "seconds": sec, "fs_hz": fs}
    raw0 = simulate_train_raw(gb.replace(twin=tw), effects={}, **kw)
    tw = dataclasses.replace(tw, noise_rms_m_s2=0.01 * float(raw0.std()))
    twin = gb.replace(twin=tw)
    raw1 = simulate_train_raw(twin, effects={"eccentricity": {
        "dynamic_load_increase": 1.2, "pinion_load_depth": 0.3, "pinion_load_phase_rad": 2.0}},
        effect_stages={"eccentricity": 1}, **kw)
    base, x = (sensor_chain(r, fs, 30.0, {}, sec, tw, seed=s)
               for r, s in ((raw0, 1), (raw1, 2)))  # the twin's own draw is seed 0
    out = calibrate(x, fs, gb=twin, rpm=1800.0, torque_nm=20.0, refine_speed=False,
                    baseline=base, candidates=["eccentricity"])
    assert [e["name"] for e in out["effects_added"]] == ["eccentricity"], out["candidates"]
    e = out["effects_added"][0]
    assert e["stage"] == "stage2" and e["target_teeth"] == 48
    assert 0.3 <= e["parameters"]["dynamic_load_increase"] <= 2.0, e["parameters"]
    assert out["error_after"] <= 0.6 * out["error_before"]
