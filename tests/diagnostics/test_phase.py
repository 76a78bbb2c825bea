"""Motion class of measured signals with sensor noise: Poincaré section of the
band-limited signal, white-noise floor from the spectrum above the dynamics, noise-aware tests.

The noisy recordings go through :func:`diagnostics.diagnose.diagnose`, the entry the CLI, API
and batch use; the simulated ones come from the simulator (reference gearbox, and the
chaotic light-load / high-speed backlash case of tests/simulator/test_motion.py).
"""

from __future__ import annotations

import numpy as np
import pytest

from diagnostics import phase as ph
from diagnostics import tsa as ts
from diagnostics.diagnose import diagnose
from diagnostics.io import Recording
from diagnostics.library import add_sensor_noise
from diagnostics.spectrum import amplitude_spectrum
from simulator import dynamics, excitation
from simulator.params import reference_gearbox
from tests.diagnostics._signals import FS, PINION_HZ, Z1
from tests.diagnostics.test_features import _f, _mesh_periodic
from tests.simulator import synthetic as syn

SNRS = (20.0, 10.0)  # noise std 0.1 and 0.32 x the signal's


def _noisy(x, snr_db, seed=1):
    return add_sensor_noise(np.asarray(x, dtype=float), snr_db, np.random.default_rng(seed))


def _motion(x, pinion_hz, fs_hz=FS):
    rec = Recording(signal=x, fs_hz=fs_hz, channel="accel")
    return diagnose(rec, rpm=60.0 * pinion_hz, torque_nm=100.0)["motion"]


_SIM: dict = {}


def _gearbox_response(pinion_hz, torque_nm, seconds=2.5, fs_hz=FS):
    """Housing acceleration of the reference gearbox, unworn (cached per module run)."""
    key = (pinion_hz, torque_nm, seconds, fs_hz)
    if key not in _SIM:
        m = excitation.build(reference_gearbox(), rpm=60.0 * pinion_hz, torque_nm=torque_nm)
        _SIM[key] = dynamics.run(m, seconds=seconds, fs_hz=fs_hz, seed=0,
                                 classify=False).accel_m_s2
    return _SIM[key]


@pytest.fixture(scope="module")
def chaotic_response():
    # tests/simulator/test_motion.py: 75 Hz, light load, TE larger than the static deflection;
    # the simulator finds a positive Lyapunov exponent there (1 s: 30 wheel revolutions)
    r = dynamics.run(syn.model(pinion_hz=75.0), seconds=1.0, fs_hz=FS)
    assert r.motion == "chaotic"
    return r.accel_m_s2


def test_noise_floor_of_white_noise_is_its_psd_and_ignores_lines():
    rng = np.random.default_rng(0)
    sigma, n = 0.3, 64000
    x = sigma * rng.standard_normal(n)
    t = np.arange(n) / FS
    x += sum(np.sin(2 * np.pi * f * t) for f in (9000.0, 10000.0, 11000.0))  # 10x the noise
    psd = ph.noise_floor(amplitude_spectrum(x, FS), 8000.0, 11500.0)
    # one-sided PSD of white noise: sigma^2 / (fs / 2); the lowest of 4 sub-band medians
    # reads a few per cent low
    assert psd == pytest.approx(sigma**2 / (FS / 2), rel=0.06)
    # 100 bins (fewer than 4 x 32): read whole, one median
    assert ph.noise_floor(amplitude_spectrum(x, FS), 8000.0, 8040.0) == pytest.approx(
        sigma**2 / (FS / 2), rel=0.3)
    assert ph.noise_floor(amplitude_spectrum(x, FS), 8000.0, 8012.0) == 0.0  # 30: too narrow


def test_section_noise_variance_is_that_of_the_band_limited_noise():
    # pure white noise: the variances of the band-limited acceleration and velocity are the
    # noise the section predicts (brick-wall band, N0 df per bin, / (2 pi f)^2 for velocity)
    x = np.random.default_rng(1).standard_normal(64000)
    track = ts._constant_speed(x.size, FS, PINION_HZ)
    s = ph.section(x, FS, track, Z1)
    assert s.band_hz[0] == pytest.approx(PINION_HZ * Z1 / 16, abs=FS / x.size)
    assert s.band_hz[1] == pytest.approx(3 * PINION_HZ * Z1, abs=FS / x.size)
    np.testing.assert_allclose(s.noise_var, (s.a_std**2, s.v_std**2), rtol=0.08)
    np.testing.assert_allclose(s.a_std**2, (s.band_hz[1] - s.band_hz[0]) / (FS / 2), rtol=0.05)


@pytest.mark.parametrize("snr_db", SNRS)
@pytest.mark.parametrize(("pinion_hz", "torque_nm"), [(40.0, 548.0), (50.0, 3000.0),
                                                      (60.0, 300.0), (70.0, 1000.0)])
def test_simulated_period_1_with_sensor_noise_is_period_1(pinion_hz, torque_nm, snr_db):
    x = _gearbox_response(pinion_hz, torque_nm)
    assert _motion(x, pinion_hz) == "period-1"  # the noise-free reading
    assert _motion(_noisy(x, snr_db), pinion_hz) == "period-1"


@pytest.mark.parametrize("snr_db", SNRS)
def test_simulated_period_2_with_sensor_noise_is_period_2(snr_db):
    x = _gearbox_response(73.0, 548.0)  # the simulator: period-2 at 73 Hz, 548 N m
    assert _motion(_noisy(x, snr_db), 73.0) == "period-2"


@pytest.mark.parametrize("snr_db", (None, *SNRS))
def test_chaotic_backlash_case_with_sensor_noise_stays_chaotic(chaotic_response, snr_db):
    x = chaotic_response if snr_db is None else _noisy(chaotic_response, snr_db)
    assert _motion(x, 75.0) == "chaotic"


@pytest.mark.parametrize("snr_db", (None, *SNRS))
def test_simulated_quasi_periodic_with_sensor_noise_stays_quasi_periodic(snr_db):
    # 50 Hz, 300 N m: no period up to 16 and no positive Lyapunov exponent in the simulator
    x = _gearbox_response(50.0, 300.0)
    assert _motion(x if snr_db is None else _noisy(x, snr_db), 50.0) == "quasi-periodic"


@pytest.mark.parametrize("snr_db", SNRS)
@pytest.mark.parametrize(("kw", "motion"), [({}, "period-1"), ({"period": 2}, "period-2"),
                                            ({"quasi": True}, "quasi-periodic")])
def test_known_orbits_with_sensor_noise_keep_their_class(kw, motion, snr_db):
    x = _noisy(_mesh_periodic(1, **kw), snr_db)
    assert _f(x, refine_speed=False).motion == motion
    assert _motion(x, PINION_HZ) == motion  # tacho-less: the angle tracked through the noise


def test_white_noise_alone_is_chaotic_not_a_noisy_orbit():
    # all of the band is noise: the allowance is capped, the cloud is no point and no ring
    x = np.random.default_rng(3).standard_normal(64000)
    assert _f(x, refine_speed=False).motion == "chaotic"
    assert _motion(x, PINION_HZ) == "chaotic"


def test_random_cloud_with_a_declared_noise_level_is_chaotic():
    rng = np.random.default_rng(4)
    v, a = rng.standard_normal(2000), rng.standard_normal(2000)
    for eta in (0.0, 0.1, 0.3, 1.0):  # declared noise variance, a fraction of the cloud's
        assert ph.motion_class(v, a, 1.0, 1.0, noise_var=(eta, eta))[0] == "chaotic", eta


def test_noise_allowance_is_what_makes_a_noisy_point_period_1():
    # one fixed point plus scatter of variance 0.04 per coordinate: chaotic without the
    # noise level, period-1 when that scatter is declared as sensor noise; the same scatter
    # declared at a quarter of its size is not explained away
    rng = np.random.default_rng(5)
    a = 1.0 + 0.2 * rng.standard_normal(3000)
    v = -0.5 + 0.2 * rng.standard_normal(3000)
    assert ph.motion_class(v, a, 1.0, 1.0)[0] != "period-1"
    assert ph.motion_class(v, a, 1.0, 1.0, noise_var=(0.04, 0.04)) == ("period-1", 1)
    assert ph.motion_class(v, a, 1.0, 1.0, noise_var=(0.01, 0.01))[0] != "period-1"


# 80 Hz pinion sampled at 19.2 kHz: 3x mesh (8640 Hz) is 0.9 Nyquist, so no band is left
# above the dynamics to read the noise floor from; 22 wheel revolutions
LOW_FS, LOW_FS_HZ, LOW_FS_SECONDS = 19200.0, 80.0, 0.6875


def test_noise_floor_is_read_below_the_dynamics_when_none_is_left_above():
    x = np.random.default_rng(6).standard_normal(int(LOW_FS * LOW_FS_SECONDS))
    track = ts._constant_speed(x.size, LOW_FS, LOW_FS_HZ)
    s = ph.section(x, LOW_FS, track, Z1)
    assert s.band_hz[1] == pytest.approx(0.9 * LOW_FS / 2, abs=LOW_FS / x.size)
    # the white noise's variance in the band, as with a floor read above it
    # (one median of ~120 bins: +-15 %)
    np.testing.assert_allclose(s.noise_var, (s.a_std**2, s.v_std**2), rtol=0.3)


@pytest.mark.parametrize(("torque_nm", "motion"), [(1500.0, "period-1"), (100.0, "chaotic")])
def test_motion_with_sensor_noise_when_3x_mesh_is_near_nyquist(torque_nm, motion):
    # the simulator: period-1 at 1500 N m, chaotic at 100 N m (positive Lyapunov exponent)
    x = _gearbox_response(LOW_FS_HZ, torque_nm, LOW_FS_SECONDS, LOW_FS)
    assert _motion(x, LOW_FS_HZ, LOW_FS) == motion
    assert _motion(_noisy(x, 20.0), LOW_FS_HZ, LOW_FS) == motion
