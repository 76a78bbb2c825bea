"""Synthetic gear signals with known content, built on the fly for the diagnostics tests."""

from __future__ import annotations

import numpy as np

FS = 25600.0
Z1, Z2 = 36, 90
PINION_HZ = 25.0  # 1500 r/min: mesh 900 Hz, wheel 10 Hz


def gear_signal(seconds: float = 3.0, *, fs: float = FS, pinion_hz: float = PINION_HZ,
                z1: int = Z1, noise: float = 0.05, seed: int = 0,
                sideband: float = 0.1, impulse: float = 0.0) -> np.ndarray:
    """Mesh harmonics 1-3x (amplitudes 1, 0.5, 0.25), pinion sidebands +-1 of the 1x line, white
    noise; ``impulse`` adds a short burst once per pinion revolution (one damaged tooth)."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(seconds * fs)) / fs
    mesh = pinion_hz * z1
    x = (np.sin(2 * np.pi * mesh * t) + 0.5 * np.sin(2 * np.pi * 2 * mesh * t + 0.3)
         + 0.25 * np.sin(2 * np.pi * 3 * mesh * t + 1.1))
    x += sideband * (np.sin(2 * np.pi * (mesh - pinion_hz) * t)
                     + np.sin(2 * np.pi * (mesh + pinion_hz) * t))
    if impulse:
        phase = (t * pinion_hz) % 1.0  # revolutions
        tooth = phase < 1.0 / z1 / 4  # a quarter of one tooth's mesh
        x += impulse * tooth * np.sin(2 * np.pi * 4000 * t)
    return x + noise * rng.standard_normal(t.size)
