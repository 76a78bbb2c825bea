"""CSV reader speed: ``read_recording`` vs ``numpy.loadtxt`` on the same 2 s / 25.6 kHz file.

Target (issue 4): >= 10x faster than numpy.loadtxt. Prints the best-of-N times and the ratio,
both measured in this run on this machine, in alternating rounds, for four layouts: time and
one channel with short (8-9 digit) cells, the same with 17-digit cells, six channels under a
header without a time column (the measured Gear0 recording's layout), and time plus six
channels. With a header only the time column and the analysed channel are converted.

The ratio depends on the CPU, not only on its speed: ``numpy.loadtxt`` converts each cell
through CPython's ``PyOS_string_to_double`` (branchy, per-cell C-API work), ours in one
compiled loop, and the two scale differently from one machine to the next (seen: loadtxt
5.2 ms on an Intel Sapphire Rapids VM, 20 ms on an AMD EPYC Zen 3 VM, for the typical file;
ours 0.8 and 1.0 ms). So the bench prints the CPU it ran on, both times per cell of the
file, and a last line that names every layout below the bar.
"""

from __future__ import annotations

import gzip
import os
import platform
import sys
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


def cpu_name() -> str:
    """The CPU's model name (``/proc/cpuinfo`` where there is one)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def report(label: str, p: Path, kwargs: dict, col: int) -> float:
    """Time ``read_recording`` against ``numpy.loadtxt`` on ``p``; check they agree; print
    and return the ratio."""
    read_recording(p, **kwargs)  # compile / warm caches
    ours, base = best_pair(lambda: read_recording(p, **kwargs),
                           lambda: np.loadtxt(p, delimiter=",", skiprows=1))
    r = read_recording(p, **kwargs)
    ref = np.loadtxt(p, delimiter=",", skiprows=1)
    assert np.allclose(r.signal, ref[:, col], rtol=1e-15, atol=0)
    print(f"{label:34s} {p.stat().st_size / 1e6:5.2f} MB  read_recording"
          f" {ours * 1e3:6.2f} ms  numpy.loadtxt {base * 1e3:6.2f} ms"
          f"  ratio {base / ours:5.1f}x (target >= 10x)"
          f"  [{ours / ref.size * 1e9:4.1f} vs {base / ref.size * 1e9:5.1f} ns"
          " per cell of the file]")
    return base / ours


def main() -> None:
    print(f"{cpu_name()}, {platform.machine()}, {os.cpu_count()} CPUs; Python "
          f"{sys.version.split()[0]}, numpy {np.__version__}")
    ratios: dict[str, float] = {}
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
            ratios[label] = report(label, p, {}, 1)
        # the layout of the measured Gear0 recording: six channels under a header, no time
        # column (fs given), %.6g cells; channel 1 is analysed, the other five only checked
        chans = [rng.standard_normal(N) * 10.0 ** rng.uniform(-1, 1.3) for _ in range(6)]
        p = Path(d) / "six.csv"
        p.write_text("chan1,chan13,chan14,chan15,chan20,chan28\n" + "\n".join(
            ",".join(f"{c[i]:.6g}" for c in chans) for i in range(N)) + "\n")
        label = "6 channels, no time (Gear0 layout)"
        ratios[label] = report(label, p, {"fs_hz": FS}, 0)
        p = Path(d) / "seven.csv"
        p.write_text("time_s,a1,a2,a3,a4,a5,a6\n" + "\n".join(
            f"{t[i]:.8f}," + ",".join(f"{c[i]:.6g}" for c in chans) for i in range(N)) + "\n")
        label = "time + 6 channels"
        ratios[label] = report(label, p, {}, 1)
        gz = Path(d) / "rec.csv.gz"
        gz.write_bytes(gzip.compress((Path(d) / "rec.csv").read_bytes()))
        ours, base = best_pair(lambda: read_recording(gz),
                               lambda: np.loadtxt(gz, delimiter=",", skiprows=1))
        print(f"{'the repr file, .csv.gz':34s} {gz.stat().st_size / 1e6:5.2f} MB  read_recording"
              f" {ours * 1e3:6.2f} ms  numpy.loadtxt {base * 1e3:6.2f} ms"
              f"  ratio {base / ours:5.1f}x (no target: gzip's inflate is shared)")
    below = [k for k, v in ratios.items() if v < 10.0]
    print("bar met on every layout (>= 10x)" if not below else
          f"BAR NOT MET on: {', '.join(below)}")


if __name__ == "__main__":
    main()
