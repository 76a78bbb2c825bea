"""CSV reader speed against the diagnosis it feeds and against ``numpy.loadtxt``.

The file: 2 s at 25.6 kHz, a time column and one acceleration channel (``%.8f,%.6g``, the
layout of the simulator's and most loggers' exports). Budget: ``read_recording`` of the file
takes at most 15 % of ``diagnostics.diagnose.diagnose()`` on the recording it gives, and is at
least 3x as fast as ``numpy.loadtxt`` on the same file. All three are timed in the same run,
in alternating rounds (best of N each), so a slow spell of a shared machine falls on all
alike; the same ratios in CPU time follow (a shared machine moves them less). Three more
layouts are printed for information (17-digit cells, six channels without a time column, the
.csv.gz of the main file), and the well-kept library readers (``pyarrow.csv``, ``pandas``) on
the main file where they are installed. The CPU and the load average are printed too.

Run: ``python bench/bench_io.py`` (``--rounds N`` for more rounds on a noisy machine).
"""

from __future__ import annotations

import argparse
import gzip
import os
import platform
import sys
import tempfile
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np

from diagnostics.diagnose import diagnose
from diagnostics.io import Recording, read_recording

FS = 25600.0  # sampling rate, Hz
N = int(2 * FS)  # 2 s of samples
RPM = 1500.0  # pinion speed given to the diagnosis, r/min
SHARE_BAR = 0.15  # reading <= 15 % of a diagnosis
LOADTXT_BAR = 3.0  # reading >= 3x as fast as numpy.loadtxt


def once(fn: Callable[[], object], clock: Callable[[], float] = time.perf_counter) -> float:
    t0 = clock()
    fn()
    return clock() - t0


def best_of(fns: dict[str, Callable[[], object]], rounds: int,
            clock: Callable[[], float] = time.perf_counter) -> dict[str, float]:
    """Best time of each of ``fns``, s, measured in ``rounds`` alternating rounds."""
    times: dict[str, list[float]] = {k: [] for k in fns}
    for _ in range(rounds):
        for k, fn in fns.items():
            times[k].append(once(fn, clock))
    return {k: min(v) for k, v in times.items()}


def cpu_name() -> str:
    """The CPU's model name (``/proc/cpuinfo`` where there is one)."""
    try:
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    except OSError:
        pass
    return platform.processor() or platform.machine()


def signal(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """A gear-like test signal: mesh tone of the reference gearbox at RPM plus noise."""
    t = np.arange(N) / FS
    mesh_hz = RPM / 60 * 36
    x = (np.sin(2 * np.pi * mesh_hz * t) * (1 + 0.1 * np.sin(2 * np.pi * RPM / 60 * t))
         + 0.3 * np.sin(2 * np.pi * 2 * mesh_hz * t) + 0.2 * rng.standard_normal(N))
    return t, x


def info_line(label: str, p: Path, kwargs: dict, rounds: int) -> None:
    read_recording(p, **kwargs)
    b = best_of({"read": lambda: read_recording(p, **kwargs),
                 "loadtxt": lambda: np.loadtxt(p, delimiter=",", skiprows=1)}, rounds)
    print(f"  {label:34s} {p.stat().st_size / 1e6:5.2f} MB  read_recording"
          f" {b['read'] * 1e3:6.2f} ms  numpy.loadtxt {b['loadtxt'] * 1e3:6.2f} ms"
          f"  ({b['loadtxt'] / b['read']:.1f}x)")


def library_readers() -> dict[str, Callable[[Path], np.ndarray]]:
    """The well-kept CSV readers that are installed (neither is a dependency), each giving the
    file's columns as a float64 array of shape (rows, columns)."""
    out: dict[str, Callable[[Path], np.ndarray]] = {}
    try:  # optional: compared only where installed
        import pyarrow.csv as pacsv
    except ImportError:
        pass
    else:
        out["pyarrow.csv.read_csv"] = lambda p: np.column_stack(
            [c.to_numpy() for c in pacsv.read_csv(p).columns])
    try:  # optional, as above
        import pandas as pd
    except ImportError:
        pass
    else:
        out["pandas.read_csv (C engine)"] = lambda p: pd.read_csv(
            p, engine="c", dtype=np.float64).to_numpy()
    return out


def library_lines(p: Path, ref: np.ndarray, rec: Recording, rounds: int) -> None:
    """Each installed library reader against ``read_recording`` and ``diagnose()``, CPU time,
    alternating rounds; whether it gives the doubles ``float()`` gives."""
    libs = library_readers()
    if not libs:
        print("  no library CSV reader installed (pyarrow, pandas): none compared")
    for label, fn in libs.items():
        same = np.array_equal(fn(p).view(np.int64), ref.view(np.int64))
        b = best_of({"lib": lambda fn=fn: fn(p), "read": lambda: read_recording(p),
                     "diagnose": lambda: diagnose(rec, rpm=RPM)}, rounds, clock=time.process_time)
        print(f"  {label:34s} CPU {b['lib'] * 1e3:6.2f} ms = {b['lib'] / b['diagnose'] * 100:5.1f}"
              f" % of diagnose() (read_recording {b['read'] * 1e3:.2f} ms ="
              f" {b['read'] / b['diagnose'] * 100:.1f} %); the doubles of float():"
              f" {'yes' if same else 'NO'}")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=30, help="alternating rounds (best of N)")
    args = ap.parse_args()
    print(f"CPU: {cpu_name()}, {platform.machine()}, {os.cpu_count()} CPUs; Python"
          f" {sys.version.split()[0]}, numpy {np.__version__}; load average"
          f" {' '.join(f'{v:.2f}' for v in os.getloadavg())}")
    rng = np.random.default_rng(0)
    t, x = signal(rng)
    with tempfile.TemporaryDirectory() as d:
        p = Path(d) / "rec.csv"
        p.write_text("time_s,accel_m_s2\n" + "\n".join(
            f"{a:.8f},{b:.6g}" for a, b in zip(t.tolist(), x.tolist(), strict=True)) + "\n")
        rec = read_recording(p)
        ref = np.loadtxt(p, delimiter=",", skiprows=1)
        assert np.array_equal(rec.signal, ref[:, 1]), "the reader's doubles differ from float()"
        diagnose(rec, rpm=RPM)  # compile / warm caches
        b = best_of({"read": lambda: read_recording(p),
                     "diagnose": lambda: diagnose(rec, rpm=RPM),
                     "loadtxt": lambda: np.loadtxt(p, delimiter=",", skiprows=1)}, args.rounds)
        diag = b["diagnose"]
        share = b["read"] / diag
        speedup = b["loadtxt"] / b["read"]
        print(f"file: 2 s at 25.6 kHz, time + 1 channel (%.8f,%.6g), "
              f"{p.stat().st_size / 1e6:.2f} MB; best of {args.rounds} alternating rounds")
        print(f"  read_recording {b['read'] * 1e3:6.2f} ms   diagnose() {diag * 1e3:6.2f} ms"
              f"   numpy.loadtxt {b['loadtxt'] * 1e3:6.2f} ms")
        ok_share, ok_speed = share <= SHARE_BAR, speedup >= LOADTXT_BAR
        print(f"  reading / diagnose(): {share * 100:5.1f} %  (bar <= {SHARE_BAR * 100:.0f} %):"
              f" {'met' if ok_share else 'NOT MET'}")
        print(f"  numpy.loadtxt / reading: {speedup:5.1f}x  (bar >= {LOADTXT_BAR:.0f}x):"
              f" {'met' if ok_speed else 'NOT MET'}")
        cpu = best_of({"read": lambda: read_recording(p),
                       "diagnose": lambda: diagnose(rec, rpm=RPM),
                       "loadtxt": lambda: np.loadtxt(p, delimiter=",", skiprows=1)},
                      args.rounds, clock=time.process_time)
        cpu_share, cpu_speed = cpu["read"] / cpu["diagnose"], cpu["loadtxt"] / cpu["read"]
        print(f"  the same in CPU time (time.process_time, less moved by other jobs): reading"
              f" {cpu['read'] * 1e3:.2f} ms = {cpu_share * 100:.1f} % of diagnose()"
              f" {cpu['diagnose'] * 1e3:.2f} ms: {'met' if cpu_share <= SHARE_BAR else 'NOT MET'};"
              f" loadtxt {cpu_speed:.1f}x: {'met' if cpu_speed >= LOADTXT_BAR else 'NOT MET'}")
        print("for information:")
        p17 = Path(d) / "rec17.csv"
        p17.write_text("time_s,accel_m_s2\n" + "\n".join(
            f"{a!r},{b!r}" for a, b in zip(t.tolist(), x.tolist(), strict=True)) + "\n")
        info_line("time + 1 channel, 17-digit cells", p17, {}, args.rounds // 3 + 1)
        chans = [rng.standard_normal(N) * 10.0 ** rng.uniform(-1, 1.3) for _ in range(6)]
        p6 = Path(d) / "six.csv"
        p6.write_text("chan1,chan13,chan14,chan15,chan20,chan28\n" + "\n".join(
            ",".join(f"{c[i]:.6g}" for c in chans) for i in range(N)) + "\n")
        info_line("6 channels, no time column", p6, {"fs_hz": FS}, args.rounds // 3 + 1)
        gz = Path(d) / "rec.csv.gz"
        gz.write_bytes(gzip.compress(p.read_bytes()))
        info_line("the main file as .csv.gz", gz, {}, args.rounds // 3 + 1)
        library_lines(p, ref, rec, args.rounds // 3 + 1)
    def word(ok: bool) -> str:
        return "met" if ok else "NOT MET"

    print(f"verdict (wall clock / CPU time): share bar {word(ok_share)} /"
          f" {word(cpu_share <= SHARE_BAR)}, loadtxt bar {word(ok_speed)} /"
          f" {word(cpu_speed >= LOADTXT_BAR)}")


if __name__ == "__main__":
    main()
