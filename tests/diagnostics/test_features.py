import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.testing import assert_allclose

from diagnostics.features import FEATURE_KEYS, compute_features
from diagnostics.phase import motion_class
from diagnostics.validate import RecordingError, check_signal, signal_extremes
from tests.diagnostics._signals import FS, PINION_HZ, Z1, Z2, gear_signal

X = gear_signal(seconds=2.5, noise=0.1, impulse=0.3)


def _f(x, **kw):
    args = {"pinion_hz": PINION_HZ, "teeth_pinion": Z1, "teeth_wheel": Z2} | kw
    return compute_features(x, FS, **args)


def test_features_block_has_the_interface_keys_and_is_json_ready():
    import json

    f = _f(X)
    block = f.features_block()
    for k in ("rms", "kurtosis", "peak_to_peak", "crest_factor", "sideband_index",
              "sideband_level_factor", "fm0", "fm4", "na4", "m6a", "m8a", "er", "sidebands"):
        assert k in block
    sb = block["sidebands"][0]
    assert set(sb) >= {"harmonic", "order", "hz", "amplitude"}
    d = f.to_dict()
    json.dumps(d, allow_nan=False)
    assert d["mesh_hz"] == pytest.approx(PINION_HZ * Z1, rel=1e-5)
    assert {z["harmonic"] for z in d["spectrum"]["zoom"]} == {1, 2}
    assert "pinion" in d["tsa"] and "wheel" in d["tsa"]


def test_sidebands_of_both_shafts_are_found_at_the_predicted_lines():
    f = _f(X)
    pin = {s["order"]: s for s in f.sidebands if s["harmonic"] == 1 and s["shaft"] == "pinion"}
    assert_allclose(pin[-1]["amplitude"], 0.1, rtol=0.01)
    assert_allclose(pin[1]["hz"], PINION_HZ * (Z1 + 1), atol=0.05)
    assert {s["shaft"] for s in f.sidebands} == {"pinion", "wheel"}
    assert f.sideband_index == pytest.approx(0.1, rel=0.03)


def test_unknown_wheel_count_gives_pinion_only():
    f = _f(X, teeth_wheel=None)
    assert {s["shaft"] for s in f.sidebands} == {"pinion"}
    assert f.wheel_hz is None and "wheel" not in f.tsa
    assert np.isfinite(f.fm4)


DIMENSIONLESS = ("kurtosis", "crest_factor", "fm4", "na4", "nb4", "m6a", "m8a", "er", "fm0",
                 "sideband_level_factor")
SCALING = ("rms", "peak_to_peak", "sideband_index", "velocity_rms_mm_s")
REF = _f(X[:60000])


@settings(max_examples=10)
@given(scale=st.floats(1e-3, 1e3))
def test_invariance_to_scaling(scale):
    f = _f(scale * X[:60000])
    for k in DIMENSIONLESS:
        assert_allclose(getattr(f, k), getattr(REF, k), rtol=1e-6, err_msg=k)
    for k in SCALING:
        assert_allclose(getattr(f, k), scale * getattr(REF, k), rtol=1e-6, err_msg=k)
    assert f.mesh_hz == pytest.approx(REF.mesh_hz, rel=1e-9) and f.motion == REF.motion


@settings(max_examples=10)
@given(shift=st.integers(1, 2000))
def test_invariance_to_time_shift(shift):
    # a later start averages a slightly different set of revolutions: statistics agree within
    # a few per cent (the high moments M6A, M8A within 15 %)
    f = _f(X[shift:shift + 60000])
    for k in (*DIMENSIONLESS, *SCALING):
        tol = 0.15 if k in ("m6a", "m8a") else 0.05
        assert_allclose(getattr(f, k), getattr(REF, k), rtol=tol, err_msg=k)
    assert_allclose(f.mesh_hz, REF.mesh_hz, rtol=1e-5)


def test_declared_speed_off_by_more_than_2_percent_warns_and_uses_the_refined():
    f = _f(X, pinion_hz=PINION_HZ * 1.04)
    assert f.refined_pinion_hz == pytest.approx(PINION_HZ, rel=1e-5)
    assert ("declared pinion speed 1560 r/min disagrees with the mesh line by -3.8 %: using the"
            " refined 1500 r/min") in f.warnings
    f = _f(X, pinion_hz=PINION_HZ * 1.01)
    assert not any("disagrees" in w for w in f.warnings)


@pytest.mark.parametrize(("x", "kw", "msg"), [
    (np.full(60000, 2.5), {},
     "channel `signal` is constant (2.5): the sensor is disconnected or the wrong column was"
     " chosen"),
    (np.where((np.arange(X.size) % 20000) < 4, 10.0, X), {},
     "channel `signal` is clipped: 4 flat runs of >= 3 samples at 10; lower the gain or use a"
     " sensor with a larger range"),
    (X[:int(1.9 * FS)], {},
     "recording too short: 19.0 revolutions of the slower shaft (wheel, 10 Hz), at least 20"
     " needed: record at least 2 s"),
    (X, {"pinion_hz": 150.0},
     "sampling rate 25600 Hz is too low for 3x mesh (16200 Hz): record at more than 32400 Hz"),
    (np.where(np.arange(X.size) == 77, np.nan, X), {},
     "channel `signal` holds 1 non-finite value(s) (first: NaN at sample 77): remove or repair"
     " them before analysis"),
    (np.array([]), {}, "the recording holds no samples: give a file with at least one data row"),
])
def test_refusals_exact_messages(x, kw, msg):
    with pytest.raises(RecordingError) as e:
        _f(x, **kw)
    assert str(e.value) == msg


def test_envelope_spectrum_shows_the_once_per_rev_impacts():
    # the impulse of X is a 4 kHz burst once per pinion revolution: demodulating 3-5 kHz shows
    # the pinion order in the envelope spectrum
    f = _f(X, envelope_band_hz=(3000.0, 5000.0))
    lines = {(ln["shaft"], ln["order"]): ln for ln in f.envelope["lines"]}
    assert lines["pinion", 1]["is_peak"]
    assert abs(lines["pinion", 1]["hz"] - PINION_HZ) < 0.1
    assert lines["pinion", 1]["amplitude"] > 3 * lines["wheel", 1]["amplitude"]
    pp = f.to_dict()["poincare"]["phase_plane"]
    assert len(pp["velocity_m_s"]) == len(pp["accel_m_s2"]) > 100


def test_a_sampled_sine_peak_is_not_clipping():
    # a tone at fs/4 repeats its peak value exactly every 4 samples: not a flat top
    t = np.arange(60000)
    x = np.sin(np.pi / 2 * t + np.pi / 4) + np.sin(2 * np.pi * 900 / FS * t)
    compute_features(x, FS, pinion_hz=PINION_HZ, teeth_pinion=Z1, teeth_wheel=Z2)


@pytest.mark.parametrize("bad", [{"fs_hz": -1.0}, {"teeth_pinion": 2.5}, {"pinion_hz": np.nan}])
def test_arguments_are_named_in_value_errors(bad):
    kw = {"pinion_hz": PINION_HZ, "teeth_pinion": Z1, "teeth_wheel": Z2} | bad
    fs = kw.pop("fs_hz", FS)
    with pytest.raises(ValueError, match=f"`{next(iter(bad))}`"):
        compute_features(X, fs, **kw)


def _mesh_periodic(n_mesh, period=1, jitter=0.0, seed=0, quasi=False):
    rng = np.random.default_rng(seed)
    mesh = PINION_HZ * Z1
    t = np.arange(int(2.5 * FS)) / FS
    x = np.sin(2 * np.pi * mesh * t) + 0.3 * np.sin(2 * np.pi * 2 * mesh * t + 0.5)
    if period == 2:
        x += 0.4 * np.sin(2 * np.pi * mesh / 2 * t + 0.2)
    if quasi:
        x += 0.4 * np.sin(2 * np.pi * mesh * (np.sqrt(5) - 1) / 2 * t)
    return x + jitter * rng.standard_normal(t.size)


@pytest.mark.parametrize(("x", "motion"), [
    (_mesh_periodic(1), "period-1"),
    (_mesh_periodic(1, period=2), "period-2"),
    (_mesh_periodic(1, quasi=True), "quasi-periodic"),
    (_mesh_periodic(1, jitter=1.5), "chaotic"),
])
def test_motion_class_of_known_orbits(x, motion):
    f = _f(x, refine_speed=False)
    assert f.motion == motion


def test_motion_class_of_a_random_cloud_is_chaotic():
    rng = np.random.default_rng(4)
    v, a = rng.standard_normal(500), rng.standard_normal(500)
    assert motion_class(v, a, 1.0, 1.0)[0] == "chaotic"


def test_feature_keys_are_all_numbers():
    d = _f(X).to_dict()
    for k in FEATURE_KEYS:
        assert isinstance(d[k], float), k


@given(st.lists(st.floats(allow_nan=False, width=64), min_size=1, max_size=64))
def test_signal_extremes_match_numpy(vals):
    # the integer image of the bit patterns orders every float as numpy does (-0.0 below +0.0
    # is the one difference, and == counts both zeros alike)
    x = np.array(vals)
    lo, hi, n_lo, n_hi = signal_extremes(x)
    assert lo == x.min() and hi == x.max()
    assert (n_lo, n_hi) == ((x == x.min()).sum(), (x == x.max()).sum())


@pytest.mark.parametrize("bad", [np.nan, -np.nan])
def test_signal_extremes_a_nan_is_never_hidden(bad):
    lo, hi, _, _ = signal_extremes(np.array([1.0, bad, -2.0]))
    assert np.isnan(lo) or np.isnan(hi)


def test_clipping_needs_two_runs_at_the_extreme():
    # 3 + 2 samples at the peak (one run of 3): not clipped; 3 + 3 (two runs): clipped
    x = np.sin(np.arange(60000) * 0.01)
    one = x.copy()
    one[[100, 101, 102, 5000, 9000]] = 1.5
    check_signal(one)
    two = one.copy()
    two[[5001, 5002]] = 1.5
    with pytest.raises(RecordingError, match="2 flat runs of >= 3 samples at 1.5"):
        check_signal(two)
