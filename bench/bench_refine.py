"""Timing of the local refinement: a diagnosis at a new operating point (local signatures
simulated) and at a cached one. Budgets: <= 10 s wall at a new point on a 2-core machine,
<= 50 ms in-process at a cached point.

Usage: python bench/bench_refine.py [--workers 0|2] [--repeats 3]

``--workers 0`` simulates in the diagnosing process (the CLI's default), ``2`` on a pool of two
worker processes (started once, outside the timing).
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT))

from diagnostics.diagnose import diagnose  # noqa: E402
from diagnostics.executor import LocalExecutor, SerialExecutor  # noqa: E402
from diagnostics.features import compute_features  # noqa: E402
from diagnostics.io import Recording  # noqa: E402
from diagnostics.library import add_sensor_noise  # noqa: E402
from diagnostics.refine import LocalSignatureCache, Refiner  # noqa: E402
from simulator.dynamics import simulate  # noqa: E402
from simulator.params import reference_gearbox  # noqa: E402


def rec(gb, hz, tq, w, seed):  # noqa: ANN001, ANN201
    res = simulate(gb, rpm=60 * hz, torque_nm=tq, wear_mm=w, seconds=1.3, seed=seed)
    x = add_sensor_noise(np.asarray(res.accel_m_s2), 20.0, np.random.default_rng(seed))
    return Recording(signal=x, fs_hz=res.fs_hz, channel="accel", meta={}, warnings=[])


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--workers", type=int, default=0)
    ap.add_argument("--repeats", type=int, default=3)
    args = ap.parse_args()
    gb = reference_gearbox()
    ex = LocalExecutor(max_workers=args.workers) if args.workers else SerialExecutor()
    cache = LocalSignatureCache()
    ref = Refiner(gb, executor=ex, cache=cache)
    points = [(47.0 + 7.3 * i, 350.0 + 400.0 * i, 0.12 + 0.05 * i) for i in range(args.repeats)]
    recs = [rec(gb, hz, tq, w, 100 + i) for i, (hz, tq, w) in enumerate(points)]
    # warm the process (numba kernels, the Archard history) outside the timing
    warm = rec(gb, 79.0, 2900.0, 0.2, 99)
    t0 = time.perf_counter()
    diagnose(warm, rpm=60 * 79.0, torque_nm=2900.0, gearbox=gb, refiner=ref)
    first = time.perf_counter() - t0
    load0 = os.getloadavg()[0]
    new, new_cpu, cached, cached_cpu, match_only, feats, feats_cpu = [], [], [], [], [], [], []
    for r, (hz, tq, _) in zip(recs, points, strict=True):
        t0, c0 = time.perf_counter(), time.process_time()
        diagnose(r, rpm=60 * hz, torque_nm=tq, gearbox=gb, refiner=ref)
        new.append(time.perf_counter() - t0)
        new_cpu.append(time.process_time() - c0)
        fs = compute_features(r.signal, r.fs_hz, pinion_hz=hz, teeth_pinion=36, teeth_wheel=90)
        for _ in range(5):
            t0, c0 = time.perf_counter(), time.process_time()
            out = diagnose(r, rpm=60 * hz * 1.002, torque_nm=tq * 1.01, gearbox=gb, refiner=ref)
            cached.append(time.perf_counter() - t0)
            cached_cpu.append(time.process_time() - c0)
            assert out["local_signatures"]["cached"]
            t0, c0 = time.perf_counter(), time.process_time()
            compute_features(r.signal, r.fs_hz, pinion_hz=hz, teeth_pinion=36, teeth_wheel=90)
            feats.append(time.perf_counter() - t0)
            feats_cpu.append(time.process_time() - c0)
            t0 = time.perf_counter()
            ref(fs, {"pinion_hz": fs.refined_pinion_hz * 1.002, "torque_nm": tq * 1.01})
            match_only.append(time.perf_counter() - t0)
    ex.close()
    load1 = os.getloadavg()[0]
    print(f"workers {args.workers or 'in-process'}; load average {load0:.1f} at the start, "
          f"{load1:.1f} at the end on {os.cpu_count()} cores (shared machine: wall times "
          "inflated" + ("; with the simulations in this process its CPU time is about the "
                        "wall time on a quiet machine)" if not args.workers else ")"))
    print(f"first diagnosis in a fresh process (incl. compile/caches): {first:.2f} s")
    print(f"new operating point, diagnosis incl. local signatures: median {np.median(new):.2f} s,"
          f" max {np.max(new):.2f} s over {len(new)} (budget 10 s); CPU of this process "
          f"median {np.median(new_cpu):.2f} s" + (" (the simulations run here)"
                                                  if not args.workers else ""))
    print(f"cached operating point, diagnosis in-process: median {1e3 * np.median(cached):.1f} ms,"
          f" max {1e3 * np.max(cached):.1f} ms over {len(cached)} (budget 50 ms), CPU median "
          f"{1e3 * np.median(cached_cpu):.1f} ms; of which features median "
          f"{1e3 * np.median(feats):.1f} ms (CPU {1e3 * np.median(feats_cpu):.1f} ms), cached "
          f"local match median {1e3 * np.median(match_only):.1f} ms")


if __name__ == "__main__":
    main()
