import numpy as np
import pytest
from numpy.testing import assert_allclose

from diagnostics import tsa as ts
from diagnostics.features import compute_features
from diagnostics.indicators import tsa_metrics
from diagnostics.spectrum import amplitude_spectrum
from tests.diagnostics._signals import FS, PINION_HZ, Z1, Z2, gear_signal


def _metrics(x, pinion_hz=PINION_HZ):
    spec = amplitude_spectrum(x, FS)
    mesh = ts.refine_mesh_hz(spec, pinion_hz * Z1)
    track = ts.track_angle(x, FS, mesh, Z1)
    avg = ts.tsa(x, FS, track)
    return tsa_metrics(avg.signal, avg.order_amplitude, Z1, ts.gear_signals(avg, Z1)), track


def test_impulse_on_one_tooth_raises_fm4_and_na4():
    healthy, _ = _metrics(gear_signal(noise=0.05, seed=3))
    faulty, _ = _metrics(gear_signal(noise=0.05, seed=3, impulse=1.0))
    assert healthy["fm4"] < 4.0 and healthy["na4"] < 4.0  # Gaussian-like difference signal
    assert faulty["fm4"] > 3 * healthy["fm4"]
    assert faulty["na4"] > 3 * healthy["na4"]
    # NA4 against the healthy baseline variance grows further (the fault raises the variance)
    base = {"residual_variance": healthy["residual_variance"]}
    spec_fault = gear_signal(noise=0.05, seed=3, impulse=1.0)
    f = compute_features(spec_fault, FS, pinion_hz=PINION_HZ, teeth_pinion=Z1, teeth_wheel=Z2,
                         baseline=base)
    assert f.na4 > faulty["na4"]


def test_speed_refinement_and_tracking_recover_the_true_speed():
    true = PINION_HZ * 1.013
    x = gear_signal(pinion_hz=true, noise=0.1)
    spec = amplitude_spectrum(x, FS)
    mesh = ts.refine_mesh_hz(spec, PINION_HZ * Z1)  # declared 1.3 % off
    assert abs(mesh / (true * Z1) - 1) < 1e-4
    track = ts.track_angle(x, FS, mesh, Z1)
    assert track.tracked
    assert abs(track.pinion_hz / true - 1) < 1e-5


def test_tracking_follows_a_speed_drift_and_keeps_the_tsa_sharp():
    # speed rises linearly by 2 % over the record: a constant-speed TSA smears the mesh order,
    # the tracked one keeps it
    n = int(3 * FS)
    t = np.arange(n) / FS
    f0, f1 = PINION_HZ, PINION_HZ * 1.02
    rev = f0 * t + 0.5 * (f1 - f0) / t[-1] * t**2
    x = np.sin(2 * np.pi * Z1 * rev) + 0.01 * np.random.default_rng(0).standard_normal(n)
    spec = amplitude_spectrum(x, FS)
    mesh = ts.refine_mesh_hz(spec, PINION_HZ * 1.01 * Z1)
    tracked = ts.track_angle(x, FS, mesh, Z1)
    assert tracked.tracked
    a_tr = ts.tsa(x, FS, tracked).order_amplitude[Z1]
    a_cs = ts.tsa(x, FS, ts._constant_speed(n, FS, mesh / Z1)).order_amplitude[Z1]
    assert a_tr > 0.97
    assert a_cs < 0.5 * a_tr


def test_tsa_averages_out_asynchronous_noise():
    x = gear_signal(noise=1.0, seed=5, sideband=0.0)
    track = ts._constant_speed(x.size, FS, PINION_HZ)
    avg = ts.tsa(x, FS, track)
    sig = ts.gear_signals(avg, Z1)
    # the residual of pure noise has the noise variance reduced by the number of revolutions
    # (1024 samples per revolution = fs / f here, so the resampled noise keeps variance 1)
    half = avg.signal.size // 2
    kept = (half - half // Z1 - 3) / half  # fraction of orders the residual keeps
    assert_allclose(sig["residual"].var(), kept / avg.revolutions, rtol=0.2)
    assert_allclose(avg.order_amplitude[Z1], 1.0, rtol=0.03)
    assert_allclose(avg.order_amplitude[2 * Z1], 0.5, rtol=0.03)


def test_regular_residual_difference_partition():
    x = gear_signal(noise=0.0, sideband=0.2)
    avg = ts.tsa(x, FS, ts._constant_speed(x.size, FS, PINION_HZ))
    sig = ts.gear_signals(avg, Z1)
    # regular holds the mesh harmonics only, the sidebands go to residual, not to difference
    assert_allclose(np.sqrt(np.mean(sig["regular"] ** 2)),
                    np.sqrt((1 + 0.25 + 0.0625) / 2), rtol=0.02)
    assert_allclose(np.sqrt(np.mean(sig["residual"] ** 2)), 0.2, rtol=0.03)
    assert np.sqrt(np.mean(sig["difference"] ** 2)) < 0.01


@pytest.mark.parametrize("fs_shaft", [(25600.0, 25.0), (1.0, 0.002)])
def test_samples_per_rev_is_power_of_two_at_least_fs_over_f(fs_shaft):
    fs, f = fs_shaft
    n = ts.samples_per_rev(fs, f)
    assert n & (n - 1) == 0 and n >= fs / f and n < 2 * fs / f
