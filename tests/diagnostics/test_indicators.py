import numpy as np
import pytest
from numpy.testing import assert_allclose

from diagnostics.indicators import global_stats, iso_zone, velocity_rms_mm_s

FS = 25600.0


def test_sine_rms_kurtosis_crest():
    t = np.arange(25600) / FS
    x = 3.0 * np.sin(2 * np.pi * 100 * t)  # 100 whole periods
    g = global_stats(x)
    assert_allclose(g["rms"], 3 / np.sqrt(2), rtol=1e-9)
    assert_allclose(g["kurtosis"], 1.5, rtol=1e-9)
    assert_allclose(g["crest_factor"], np.sqrt(2), rtol=1e-6)
    assert_allclose(g["peak_to_peak"], 6.0, rtol=1e-6)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_gaussian_noise_kurtosis_three_within_sampling_error(seed):
    n = 200_000
    x = np.random.default_rng(seed).standard_normal(n) * 0.7
    g = global_stats(x)
    se = np.sqrt(24 / n)  # standard error of the sample kurtosis of a Gaussian
    assert abs(g["kurtosis"] - 3) < 4 * se
    assert_allclose(g["rms"], 0.7, rtol=0.01)


def test_velocity_rms_of_a_sine_and_band_limits():
    t = np.arange(2 * 25600) / FS
    a = 10.0  # m/s^2 at 159.155 Hz -> velocity amplitude 10 mm/s
    f = 1000 / (2 * np.pi)
    x = a * np.sin(2 * np.pi * f * t)
    v = velocity_rms_mm_s(x, FS)
    assert_allclose(v, 10 / np.sqrt(2), rtol=0.01)
    # a line above 1000 Hz is outside the ISO band
    y = a * np.sin(2 * np.pi * 1500 * t)
    assert velocity_rms_mm_s(y, FS) < 0.01 * v
    assert velocity_rms_mm_s(x, 1.0) is None


@pytest.mark.parametrize(("v", "zone"), [(0.5, "A"), (1.4, "A"), (2.0, "B"), (4.0, "C"),
                                         (9.0, "D"), (None, None)])
def test_iso_zones(v, zone):
    assert iso_zone(v) == zone
