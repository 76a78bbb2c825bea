"""A synthetic reference library with a known answer, for testing the matching math alone.

Four features depend on wear ``h`` through ``g(T) = exp(-ln(T / 100 N m))``: strongly at light
load, hardly at 3000 N m (g = 0.033), as uniform wear does in the gear model. Each realisation
adds Gaussian scatter of known size on the log scale; fm4 is non-monotone in wear.
"""

from __future__ import annotations

import numpy as np

from diagnostics.library import Library, LibraryGrid

NAMES = ("rms", "kurtosis", "peak_to_peak", "fm4")
SCATTER = np.array([0.04, 0.05, 0.05, 0.06])  # log-scale standard deviation per feature


def sensitivity(torque_nm: float) -> float:
    return float(np.exp(-np.log(torque_nm / 100.0)))


def log_features(h: float, shaft_hz: float, torque_nm: float) -> np.ndarray:
    """Noise-free log features at one point."""
    g = sensitivity(torque_nm)
    s = shaft_hz / 10.0
    return np.array([
        0.5 + 0.8 * np.log(torque_nm / 100) * 0.3 + 4.0 * h * g + 0.2 * np.sin(s),
        1.1 + 3.0 * h * g + 0.05 * np.cos(s),
        1.7 + 0.24 * np.log(torque_nm / 100) + 3.5 * h * g + 0.15 * np.sin(s + 0.4),
        1.2 + 6.0 * g * h * (0.45 - h) + 0.1 * np.cos(0.5 * s),
    ])


def draw(h: float, shaft_hz: float, torque_nm: float, rng: np.random.Generator,
         gain: float = 1.0) -> dict[str, float]:
    """One noisy 'measured' feature dict; ``gain`` scales the amplitude features (rms, p2p)."""
    v = np.exp(log_features(h, shaft_hz, torque_nm) + rng.normal(0, SCATTER))
    d = dict(zip(NAMES, v.tolist(), strict=True))
    d["rms"] *= gain
    d["peak_to_peak"] *= gain
    return d


def make_library(grid: LibraryGrid | None = None, realisations: int = 4,
                 seed: int = 1) -> Library:
    grid = grid or LibraryGrid(wear_mm=tuple(np.linspace(0, 0.4, 9)),
                               shaft_hz=(40.0, 50.0, 60.0, 70.0, 80.0),
                               torque_nm=(100.0, 300.0, 1000.0, 3000.0))
    rng = np.random.default_rng(seed)
    nw, ns, nt = grid.shape
    samples = np.empty((nw, ns, nt, realisations, len(NAMES)))
    for i, j, k in grid.points():
        mu = log_features(grid.wear_mm[i], grid.shaft_hz[j], grid.torque_nm[k])
        samples[i, j, k] = np.exp(mu + rng.normal(0, SCATTER, size=(realisations, len(NAMES))))
    motion = np.full(grid.shape, "period-1", dtype=object)
    motion[grid.shape[0] // 2:, 0, 0] = "period-2"
    return Library(key="synthetic", grid=grid, feature_names=NAMES, samples=samples,
                   motion=motion.astype(str), features=[{} for _ in grid.points()], meta={})
