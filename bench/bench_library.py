"""Benchmark: build the 9 wear x 5 speed x 3 torque reference library, then load it cached.

Prints, against baselines measured in the same run:
* build time on the local process pool vs the serial build rate (serial time of a sample of
  points, scaled to the full grid) - target <= 60 s;
* cold load time from the sqlite database (in-process cache cleared) vs the time to rebuild the
  same library's arrays from the rows' full JSON - target <= 0.2 s.
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from app.core.config import Settings  # noqa: E402
from app.db.session import migrate, session_scope  # noqa: E402
from app.services import library_store as store  # noqa: E402
from diagnostics.executor import SerialExecutor  # noqa: E402
from diagnostics.library import (  # noqa: E402
    LibraryGrid,
    SignatureSettings,
    build_library,
    default_grid,
)
from simulator.params import WEAR_SHAPES, reference_gearbox  # noqa: E402

BUILD_TARGET_S = 60.0
LOAD_TARGET_S = 0.2


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--shape", choices=WEAR_SHAPES, default=None,
                    help="wear shape (default: the reference gearbox's)")
    args = ap.parse_args()
    gb = reference_gearbox()
    if args.shape:
        gb = gb.replace(**{"wear.shape": args.shape})
    load_before = os.getloadavg()
    grid = default_grid(gb)  # 9 x 5 x 3
    n = grid.shape[0] * grid.shape[1] * grid.shape[2]
    # warm the compiled kernels once in this process (the workers load numba's on-disk cache)
    build_library(gb, LibraryGrid((0.0,), (60.0,), (548.0,)), executor=SerialExecutor())
    # serial baseline: a sample of 6 points spread over the grid
    sample = LibraryGrid((grid.wear_mm[0], grid.wear_mm[-1]), (grid.shaft_hz[0],
                         grid.shaft_hz[2], grid.shaft_hz[-1]), (grid.torque_nm[1],))
    t0, c0 = time.perf_counter(), time.process_time()
    build_library(gb, sample, settings=SignatureSettings(), executor=SerialExecutor())
    per_point = (time.perf_counter() - t0) / 6
    cpu_per_point = (time.process_time() - c0) / 6
    serial_est = per_point * n
    with tempfile.TemporaryDirectory() as tmp:
        url = f"sqlite:///{Path(tmp) / 'bench.db'}"
        migrate(url)
        st = Settings(DATABASE_URL=url, DATA_DIR=Path(tmp), DASK_SCHEDULER=None)
        t0 = time.perf_counter()
        lib, built = store.ensure_library(settings=st, gearbox=gb, grid=grid)
        build_s = time.perf_counter() - t0
        assert built
        loads = []
        for _ in range(5):
            store.clear_cache()
            t0 = time.perf_counter()
            with session_scope(url) as s:
                got = store.load_library(session=s, key=lib.key, use_cache=False)
            loads.append(time.perf_counter() - t0)
            assert got is not None and got.samples.shape == lib.samples.shape
        from sqlalchemy import select

        from app.db.models import LibrarySignature
        t0 = time.perf_counter()
        with session_scope(url) as s:
            rows = s.scalars(select(LibrarySignature).where(
                LibrarySignature.model_hash == lib.key)).all()
            _ = [(r.features, r.spread, r.spectrum) for r in rows]
        full_rows_s = time.perf_counter() - t0
    load_s = min(loads)
    cpus = os.cpu_count()
    print(f"library {grid.shape[0]} wear x {grid.shape[1]} speeds x {grid.shape[2]} torques "
          f"= {n} signatures, {lib.samples.shape[3]} realisations each, {cpus} CPUs, "
          f"wear shape {gb.wear.shape}")
    print(f"load average (1, 5, 15 min) before the build {load_before[0]:.2f} "
          f"{load_before[1]:.2f} {load_before[2]:.2f}, after {os.getloadavg()[0]:.2f} "
          "(shared machine: the build competes with other sessions)")
    print(f"build (local pool): {build_s:6.1f} s   serial estimate {serial_est:6.1f} s "
          f"({per_point:.2f} s/point wall, {cpu_per_point:.2f} s/point CPU)   "
          f"speed-up x{serial_est / build_s:.2f}   "
          f"target <= {BUILD_TARGET_S:.0f} s: {'PASS' if build_s <= BUILD_TARGET_S else 'FAIL'}")
    print(f"cached load: {1000 * load_s:6.1f} ms (best of 5)   all row columns "
          f"{1000 * full_rows_s:6.1f} ms   ratio x{full_rows_s / load_s:.1f}   "
          f"target <= {1000 * LOAD_TARGET_S:.0f} ms: "
          f"{'PASS' if load_s <= LOAD_TARGET_S else 'FAIL'}")


if __name__ == "__main__":
    main()
