"""Spectral kurtosis and the impulsive band (Antoni 2006) against known answers."""

from __future__ import annotations

import numpy as np
import pytest

from diagnostics.kurtogram import impulsive_band, spectral_kurtosis

FS = 25600.0


def _ringing_impacts(n: int, rate_hz: float, ring_hz: float, zeta: float = 0.03) -> np.ndarray:
    t = np.arange(400) / FS
    ring = np.exp(-zeta * 2 * np.pi * ring_hz * t) * np.sin(2 * np.pi * ring_hz * t)
    train = np.zeros(n)
    train[(np.arange(0, n / FS, 1 / rate_hz) * FS).astype(int)] = 1.0
    return np.convolve(train, ring)[:n]


def test_gaussian_noise_has_zero_spectral_kurtosis_and_a_tone_minus_one():
    rng = np.random.default_rng(1)
    n = 51200
    f, sk, frames = spectral_kurtosis(rng.normal(size=n), FS, 128)
    inner = (f > 500) & (f < 12000)
    assert np.median(sk[inner]) == pytest.approx(0.0, abs=3 * np.sqrt(4 / frames))
    tone = np.sin(2 * np.pi * 2000.0 * np.arange(n) / FS) + 1e-3 * rng.normal(size=n)
    f, sk, _ = spectral_kurtosis(tone, FS, 128)
    assert sk[np.argmin(np.abs(f - 2000.0))] == pytest.approx(-1.0, abs=0.05)


def test_impacts_ringing_a_mode_are_found_in_its_band():
    rng = np.random.default_rng(2)
    n = 51200
    x = 0.5 * _ringing_impacts(n, 187.0, 6000.0) + 0.1 * rng.normal(size=n)
    x += np.sin(2 * np.pi * 1800.0 * np.arange(n) / FS)  # a mesh line stronger than the impacts
    b = impulsive_band(x, FS, 1000.0, 0.45 * FS)
    assert b.significant
    assert b.lo_hz <= 6000.0 <= b.hi_hz
    assert b.kurtosis > 1.0


def test_stationary_signals_are_not_impulsive():
    rng = np.random.default_rng(3)
    n = 51200
    t = np.arange(n) / FS
    x = np.sin(2 * np.pi * 1800.0 * t) + 0.3 * np.sin(2 * np.pi * 3600.0 * t)
    x += 0.2 * rng.normal(size=n)
    assert not impulsive_band(x, FS, 1000.0, 0.45 * FS).significant


def test_refuses_a_bad_search_range():
    with pytest.raises(ValueError, match="lo_hz"):
        impulsive_band(np.zeros(4096), FS, 5000.0, 1000.0)
