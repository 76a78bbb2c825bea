"""Feature speed: ``compute_features`` on a 2 s / 25.6 kHz recording.

Target (issue 4): all features in <= 20 ms. Prints the best-of-N time, its ratio to the 20 ms
budget, and the ratio to a baseline measured in this run (one ``numpy.fft.rfft`` plus
``scipy.stats.kurtosis`` of the same signal, a machine-speed yardstick).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np
import scipy.stats

from diagnostics.features import compute_features

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))  # for tests.conftest.MEASURED

FS = 25600.0
N = int(2 * FS)
BUDGET_S = 0.020


def best(fn, repeat: int = 20) -> float:
    ts = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return min(ts)


def synthetic() -> np.ndarray:
    rng = np.random.default_rng(0)
    t = np.arange(N) / FS
    pin = 73.0  # the seed paper's test bench: 4380 r/min, mesh 2628 Hz
    mesh = 36 * pin
    x = (np.sin(2 * np.pi * mesh * t) + 0.4 * np.sin(4 * np.pi * mesh * t)
         + 0.1 * np.sin(2 * np.pi * (mesh - pin) * t) + 0.1 * np.sin(2 * np.pi * (mesh + pin) * t))
    return x + 0.2 * rng.standard_normal(N), pin


def main() -> None:
    cases = {"synthetic 36/90, 4380 r/min": synthetic()}
    try:
        from diagnostics.io import read_recording
        from tests.conftest import MEASURED

        p = MEASURED / "gear0-penway" / "gear0_2000rpm_first4s.csv.gz"
        if p.exists():
            cases["Gear0 chan1 (first 2 s)"] = (read_recording(p, fs_hz=FS).signal[:N], 2000 / 60)
    except ImportError:
        pass
    for label, (x, pin) in cases.items():
        z1, z2 = (36, 90) if label.startswith("synthetic") else (23, None)

        def run(x=x, pin=pin, z1=z1, z2=z2):
            return compute_features(x, FS, pinion_hz=pin, teeth_pinion=z1, teeth_wheel=z2)

        run()
        t = best(run)
        base = best(lambda x=x: (np.fft.rfft(x), scipy.stats.kurtosis(x)))
        print(f"{label:30s} compute_features {t * 1e3:6.2f} ms  ({t / BUDGET_S:4.2f} of the 20 ms"
              f" budget)  baseline rfft+kurtosis {base * 1e3:5.2f} ms  ratio {t / base:5.1f}x")


if __name__ == "__main__":
    main()
