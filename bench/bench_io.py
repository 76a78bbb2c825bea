"""CSV reader speed: ``read_recording`` vs ``numpy.loadtxt`` on the same 2 s / 25.6 kHz file.

Target (issue 4): >= 10x faster than numpy.loadtxt. Prints the best-of-N times and the ratio,
both measured in this run on this machine, in alternating rounds.
"""

from __future__ import annotations

import gzip
import tempfile
import time
from pathlib import Path

import numpy as np

from diagnostics.io import read_recording

FS = 25600.0
N = int(2 * FS)


def once(fn) -> float:
    t0 = time.perf_counter()
    fn()
    return time.perf_counter() - t0


def best_pair(ours, base, rounds: int = 8, per_round: int = 4) -> tuple[float, float]:
    """Best-of times of ``ours`` and ``base``, measured in alternating rounds so that a
    slow spell of the machine (a shared VM) falls on both readers alike."""
    t_ours, t_base = [], []
    for _ in range(rounds):
        t_ours += [once(ours) for _ in range(per_round)]
        t_base.append(once(base))
    return min(t_ours), min(t_base)


def main() -> None:
    rng = np.random.default_rng(0)
    t = np.arange(N) / FS
    x = 3.0 * np.sin(2 * np.pi * 900 * t) + rng.standard_normal(N)
    with tempfile.TemporaryDirectory() as d:
        cases = {
            "time_s,accel (%.8f,%.6g)": "\n".join(
                f"{a:.8f},{b:.6g}" for a, b in zip(t, x, strict=True)),
            "time_s,accel (repr, 17 digits)": "\n".join(
                f"{a!r},{b!r}" for a, b in zip(t.tolist(), x.tolist(), strict=True)),
        }
        for label, body in cases.items():
            p = Path(d) / "rec.csv"
            p.write_text("time_s,accel_m_s2\n" + body + "\n")
            read_recording(p)  # compile / warm caches
            ours, base = best_pair(lambda p=p: read_recording(p),
                                   lambda p=p: np.loadtxt(p, delimiter=",", skiprows=1))
            r = read_recording(p)
            ref = np.loadtxt(p, delimiter=",", skiprows=1)
            assert np.allclose(r.signal, ref[:, 1], rtol=1e-15, atol=0)
            print(f"{label:34s} {p.stat().st_size / 1e6:5.2f} MB  read_recording"
                  f" {ours * 1e3:6.2f} ms  numpy.loadtxt {base * 1e3:6.2f} ms"
                  f"  ratio {base / ours:5.1f}x (target >= 10x)")
        gz = Path(d) / "rec.csv.gz"
        gz.write_bytes(gzip.compress(p.read_bytes()))
        ours, base = best_pair(lambda: read_recording(gz),
                               lambda: np.loadtxt(gz, delimiter=",", skiprows=1))
        print(f"{'same, .csv.gz':34s} {gz.stat().st_size / 1e6:5.2f} MB  read_recording"
              f" {ours * 1e3:6.2f} ms  numpy.loadtxt {base * 1e3:6.2f} ms"
              f"  ratio {base / ours:5.1f}x")


if __name__ == "__main__":
    main()
