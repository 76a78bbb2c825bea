import numpy as np
import pytest
from numpy.testing import assert_allclose

from diagnostics.indicators import band_rms
from diagnostics.sidebands import find_sidebands
from diagnostics.spectrum import amplitude_spectrum, peak_near, spectrogram

FS = 25600.0


@pytest.mark.parametrize("f0", [1000.0, 1000.25, 1003.37, 2628.9])
@pytest.mark.parametrize("amp", [0.1, 3.0])
def test_pure_tone_amplitude_within_half_percent(f0, amp):
    n = 51200  # 0.5 Hz bins: 1000.25 is half a bin off, the worst scalloping case
    t = np.arange(n) / FS
    x = amp * np.cos(2 * np.pi * f0 * t + 0.4)
    spec = amplitude_spectrum(x, FS)
    f, a, ok = peak_near(spec, f0, 2.0)
    assert ok
    assert abs(a / amp - 1) < 0.005
    assert abs(f - f0) < 0.01 * spec.df


def test_raw_bin_scalloping_is_what_the_interpolation_corrects():
    # without interpolation a half-bin tone reads 0.637/... of its amplitude: the test above
    # would fail on the raw bin, so the interpolation is what makes it pass
    n = 51200
    x = np.cos(2 * np.pi * 1000.25 * np.arange(n) / FS)
    spec = amplitude_spectrum(x, FS)
    assert spec.amplitude.max() < 0.9


@pytest.mark.parametrize("m", [0.1, 0.3, 0.8])
def test_am_carrier_sidebands_are_m_over_2(m):
    n = 3 * 25600
    t = np.arange(n) / FS
    fc, fm = 2628.3, 73.1
    x = 2.0 * (1 + m * np.cos(2 * np.pi * fm * t)) * np.cos(2 * np.pi * fc * t)
    spec = amplitude_spectrum(x, FS)
    _, carrier, _ = peak_near(spec, fc, 1.0)
    sbs = find_sidebands(spec, fc, {"pinion": fm})
    first = {s["order"]: s for s in sbs if s["harmonic"] == 1 and abs(s["order"]) == 1}
    for o in (-1, 1):
        assert abs(first[o]["amplitude"] / carrier / (m / 2) - 1) < 0.01
        assert abs(first[o]["hz"] - (fc + o * fm)) < 0.05


def test_parseval_band_rms_equals_std():
    rng = np.random.default_rng(1)
    x = rng.standard_normal(10001) * 2 + 5
    assert_allclose(band_rms(x, FS, 0, FS / 2), x.std(), rtol=1e-12)


def test_parseval_hann_spectrum_power_of_white_noise():
    # sum of A^2/2 over bins, divided by the Hann noise bandwidth (1.5 bins), is the variance
    rng = np.random.default_rng(2)
    x = rng.standard_normal(2**16)
    spec = amplitude_spectrum(x, FS)
    power = np.sum(spec.amplitude[1:-1] ** 2 / 2) / 1.5
    assert_allclose(power, x.var(), rtol=0.03)


def test_spectrogram_frames_a_tone_that_moves() -> None:
    """A 200 Hz tone of amplitude 2 for the first half, 300 Hz after: each frame's peak sits on
    its tone at 20 log10(2) dB (bin-centred tones), frames at their centre times."""
    fs, n = 1024.0, 8192
    t = np.arange(n) / fs
    x = np.where(t < 4.0, 2 * np.sin(2 * np.pi * 200 * t), 2 * np.sin(2 * np.pi * 300 * t))
    sg = spectrogram(x, fs, frames=8, f_max_hz=400.0)
    assert sg.level_db.shape == (8, sg.hz.size) and sg.hz[-1] <= 400.0
    np.testing.assert_allclose(sg.time_s, (np.arange(8) + 0.5) * 1.0)
    peaks = sg.hz[sg.level_db.argmax(axis=1)]
    np.testing.assert_array_equal(peaks, [200.0] * 4 + [300.0] * 4)
    np.testing.assert_allclose(sg.level_db.max(axis=1), 20 * np.log10(2.0), atol=1e-9)
    with pytest.raises(ValueError, match="`x`"):
        spectrogram(np.zeros(100), fs)
