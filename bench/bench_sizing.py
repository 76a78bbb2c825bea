"""Sizing figures for docs/deploy.md: what ONE core does, and what a fleet therefore needs.

Measured in one run, every timed part pinned to one CPU (``os.sched_setaffinity`` /
``taskset``):

1. library build time per grid point per core: a sample of the default 9 x 5 x 3 grid (every
   speed and torque of it at ``--library-wear`` wear levels, default the two ends) built in
   this process one point after another (the serial executor = one core);
2. baseline: the analysis alone (read + diagnose against that library) in this process;
3. ``gearwatch batch --workers 1``'s loop (``run_batch``) over ``--n`` new files: recordings/s;
4. ``gearwatch serve --workers 1`` pinned to one core, fed by 4 concurrent HTTP clients on the
   other core: recordings/s through the API;
5. the bytes one recording takes (file, zlib-compressed blob, and the database's growth, with
   ``GEARWATCH_BLOB_COMPRESSION`` none and zlib: PostgreSQL compresses large values itself);

then the arithmetic for ``--trains`` x ``--gearboxes`` x ``--per-day`` recordings a day.
The recording is bench_api.py's 2 s / 25.6 kHz CSV. The machine is shared: the load average is
printed at the start and the end, and each rate is also given as a ratio to the in-process
baseline of the same run.

    .venv/bin/python bench/bench_sizing.py [--n 200] [--postgres] [--cpu 1]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import statistics
import subprocess
import sys
import tempfile
import threading
import time
import uuid
import zlib
from pathlib import Path

import httpx

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))
from bench_api import FS_HZ, RPM, SECONDS, TORQUE, free_port, make_csv, variant  # noqa: E402

REPO = Path(__file__).resolve().parent.parent
DEFAULT_POINTS = 9 * 5 * 3


def load() -> str:
    a, b, c = os.getloadavg()
    return f"load average {a:.2f} {b:.2f} {c:.2f} (1/5/15 min) on {os.cpu_count()} CPUs"


def make_pg_database() -> tuple[str, str, str]:
    import psycopg

    for user in ("postgres", "root"):
        admin = f"postgresql://{user}@127.0.0.1:5432/test"
        try:
            with psycopg.connect(admin, autocommit=True, connect_timeout=3) as c:
                name = f"gw_sizing_{uuid.uuid4().hex[:8]}"
                c.execute(f'CREATE DATABASE "{name}"')
                return admin, name, f"postgresql+psycopg://{user}@127.0.0.1:5432/{name}"
        except Exception:  # noqa: BLE001 - try the next user
            continue
    raise SystemExit("--postgres: no PostgreSQL at 127.0.0.1:5432 lets us CREATE DATABASE")


def db_bytes(url: str) -> int:
    if url.startswith("sqlite"):
        p = Path(url.removeprefix("sqlite:///"))
        return sum(f.stat().st_size for f in p.parent.glob(p.name + "*"))
    import psycopg

    with psycopg.connect(url.replace("+psycopg", ""), autocommit=True) as c:
        return int(c.execute("SELECT pg_database_size(current_database())").fetchone()[0])


def main() -> int:
    ap = argparse.ArgumentParser()
    ap.add_argument("--n", type=int, default=200, help="recordings for the batch and API runs")
    ap.add_argument("--cpu", type=int, default=1, help="the CPU the timed work is pinned to")
    ap.add_argument("--library-wear", type=int, default=2,
                    help="wear levels of the default grid in the library sample")
    ap.add_argument("--postgres", action="store_true",
                    help="store in a fresh PostgreSQL database (default: a sqlite file)")
    ap.add_argument("--trains", type=int, default=1000)
    ap.add_argument("--gearboxes", type=int, default=4, help="per train")
    ap.add_argument("--per-day", type=float, default=1.0, help="recordings per gearbox a day")
    ap.add_argument("--window-h", type=float, default=8.0,
                    help="hours in which a day's recordings arrive (e.g. the night at depot)")
    a = ap.parse_args()
    cpus = sorted(os.sched_getaffinity(0))
    cpu = a.cpu if a.cpu in cpus else cpus[-1]
    other = [c for c in cpus if c != cpu] or [cpu]
    print(f"start: {load()}; the machine is shared with other sessions, which slows every "
          f"figure below; timed work pinned to CPU {cpu}")

    tmp = Path(tempfile.mkdtemp(prefix="gw-sizing-"))
    pg = make_pg_database() if a.postgres else None
    url = pg[2] if pg else f"sqlite:///{tmp / 'data' / 'gearwatch.db'}"
    env = {k: v for k, v in os.environ.items() if not k.startswith("GEARWATCH_")}
    env.update(GEARWATCH_DATA_DIR=str(tmp / "data"), GEARWATCH_DATABASE_URL=url,
               GEARWATCH_AUTH="on", GEARWATCH_DASK_SCHEDULER="serial",
               GEARWATCH_RATE_LIMIT_PER_S="0", PYTHONPATH=str(REPO))
    os.environ.update({k: v for k, v in env.items() if k.startswith("GEARWATCH_")})
    print(f"database: {'PostgreSQL (fresh database)' if pg else 'sqlite file'}")
    srv = None
    try:
        from app.core.config import get_settings
        from app.db.session import migrate
        from app.services import library_store as store
        from diagnostics.library import (
            LibraryGrid,
            SignatureSettings,
            compute_signature,
            default_grid,
            signature_jobs,
        )
        from simulator.params import reference_gearbox

        get_settings.cache_clear()
        settings = get_settings()
        migrate(url)
        os.sched_setaffinity(0, {cpu})

        # 1. library: a sample of the default grid, serial = one core
        gb = reference_gearbox()
        full = default_grid(gb)
        idx = sorted({round(i * (len(full.wear_mm) - 1) / max(a.library_wear - 1, 1))
                      for i in range(a.library_wear)})
        grid = LibraryGrid(tuple(full.wear_mm[i] for i in idx), full.shaft_hz, full.torque_nm)
        compute_signature(signature_jobs(gb, grid, SignatureSettings())[0])  # compile / cache
        t0 = time.perf_counter()
        lib, built = store.ensure_library(settings=settings, gearbox=gb, grid=grid)
        build_s = time.perf_counter() - t0
        n_pts = math.prod(grid.shape)
        per_pt = build_s / n_pts
        print(f"library    : {n_pts} points ({len(idx)} wear x {len(full.shaft_hz)} speeds x "
              f"{len(full.torque_nm)} torques of the default grid) in {build_s:.1f} s on 1 core"
              f" = {per_pt:.2f} s per point per core (built={built}; 3 realisations a point)")
        print(f"             default grid ({DEFAULT_POINTS} points): {DEFAULT_POINTS * per_pt:.0f}"
              f" core-s = {DEFAULT_POINTS * per_pt / 60:.1f} core-min")

        # 2. baseline: analysis alone, in process, one core
        from app.services.ingest import IngestParams, analyse

        base = make_csv()
        params = IngestParams(rpm=RPM, torque_nm=TORQUE)
        analyse(base, filename="w.csv", params=params, geometry=None)
        tin = []
        for i in range(20):
            t1 = time.perf_counter()
            analyse(variant(base, i), filename="w.csv", params=params, geometry=None)
            tin.append(time.perf_counter() - t1)
        inproc = statistics.median(tin)
        print(f"baseline   : read + diagnose in process p50 {inproc * 1e3:.1f} ms = "
              f"{1 / inproc:.1f} recordings/s on 1 core ({len(base) / 1e6:.2f} MB CSV, "
              f"{SECONDS:g} s at {FS_HZ:g} Hz)")

        # 3. batch, one process
        from app.services.batch import run_batch

        inbox = tmp / "inbox"
        inbox.mkdir()
        side = json.dumps({"rpm": RPM, "torque_nm": TORQUE, "asset": "SIZING-B"})
        for i in range(a.n):
            (inbox / f"r{i:05d}.csv").write_bytes(variant(base, 200000 + i))
            (inbox / f"r{i:05d}.csv.json").write_text(side)
        size0 = db_bytes(url)
        t1 = time.perf_counter()
        rep = run_batch(settings=settings, directory=inbox, workers=1)
        batch_s = time.perf_counter() - t1
        size1 = db_bytes(url)
        assert rep["processed"] == a.n, rep
        batch_rate = a.n / batch_s
        print(f"batch      : {a.n} recordings in {batch_s:.1f} s = {batch_rate:.1f} recordings/s"
              f" on 1 core ({batch_rate * inproc:.2f}x the in-process baseline)")

        # the same with zlib blobs (GEARWATCH_BLOB_COMPRESSION=zlib), a quarter as many files
        nz = max(a.n // 4, 1)
        inbox_z = tmp / "inbox-zlib"
        inbox_z.mkdir()
        for i in range(nz):
            (inbox_z / f"z{i:05d}.csv").write_bytes(variant(base, 400000 + i))
            (inbox_z / f"z{i:05d}.csv.json").write_text(side)
        zset = settings.model_copy(update={"BLOB_COMPRESSION": "zlib"})
        t1 = time.perf_counter()
        rep = run_batch(settings=zset, directory=inbox_z, workers=1)
        zbatch_s = time.perf_counter() - t1
        size2 = db_bytes(url)
        assert rep["processed"] == nz, rep
        print(f"batch zlib : {nz} recordings in {zbatch_s:.1f} s = {nz / zbatch_s:.1f} "
              f"recordings/s on 1 core (GEARWATCH_BLOB_COMPRESSION=zlib)")

        # 4. API, one uvicorn worker pinned to one core; clients on the other
        port = free_port()
        srv = subprocess.Popen(["taskset", "-c", str(cpu), sys.executable, "-m", "app.cli",
                                "serve", "--port", str(port), "--workers", "1"], cwd=REPO,
                               env=env, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
                               start_new_session=True)
        api = f"http://127.0.0.1:{port}"
        for _ in range(1200):
            try:
                if httpx.get(f"{api}/healthz", timeout=1).status_code == 200:
                    break
            except httpx.HTTPError:
                time.sleep(0.1)
        else:
            raise SystemExit("the API did not start")
        os.sched_setaffinity(0, set(other))
        key = (tmp / "data" / "admin.key").read_text().strip()
        errors: list[str] = []
        per = max(a.n // 4, 1)

        def client(k: int) -> None:
            with httpx.Client(base_url=api, timeout=120) as c:
                for j in range(per):
                    i = 300000 + k * per + j
                    r = c.post("/api/v1/recordings", headers={"X-API-Key": key},
                               data={"rpm": str(RPM), "torque_nm": str(TORQUE),
                                     "asset": f"SIZING-{k}"},
                               files={"file": (f"a{i}.csv", variant(base, i), "text/csv")})
                    if r.status_code != 201:
                        errors.append(f"{r.status_code} {r.text[:120]}")

        client(99)  # warm up the worker (first request; not timed)
        t1 = time.perf_counter()
        ts = [threading.Thread(target=client, args=(k,)) for k in range(4)]
        for t in ts:
            t.start()
        for t in ts:
            t.join()
        api_s = time.perf_counter() - t1
        api_rate = 4 * per / api_s
        print(f"API        : {4 * per} uploads from 4 clients in {api_s:.1f} s = {api_rate:.1f} "
              f"recordings/s, 1 uvicorn worker on 1 core ({api_rate * inproc:.2f}x the "
              f"in-process baseline), errors {len(errors)}")
        if errors:
            print("             first error:", errors[0])

        # 5. storage
        z = len(zlib.compress(base, 1))
        per_rec_db = (size1 - size0) / a.n
        per_rec_z = (size2 - size1) / nz
        print(f"storage    : file {len(base) / 1e6:.2f} MB, zlib blob {z / 1e6:.2f} MB; database "
              f"growth per recording {per_rec_db / 1e6:.2f} MB (BLOB_COMPRESSION=none), "
              f"{per_rec_z / 1e6:.2f} MB (zlib)")

        # fleet arithmetic
        per_day = a.trains * a.gearboxes * a.per_day
        rate = min(batch_rate, api_rate)
        core_s = per_day / rate
        need = per_day / (a.window_h * 3600)
        print(f"fleet      : {a.trains} trains x {a.gearboxes} gearboxes x {a.per_day:g}/day = "
              f"{per_day:.0f} recordings/day = {per_day / 86400:.3f}/s on average")
        print(f"             at {rate:.1f} recordings/s per core (the slower of batch and API): "
              f"{per_day:.0f} / {rate:.1f} = {core_s:.0f} core-s = {core_s / 3600:.2f} "
              f"core-hours a day")
        print(f"             all within {a.window_h:g} h: {need:.3f} recordings/s = "
              f"{need / rate:.3f} cores busy")
        print(f"             storage: {per_day:.0f} x {per_rec_db / 1e6:.2f} MB = "
              f"{per_day * per_rec_db / 1e9:.1f} GB/day = {365 * per_day * per_rec_db / 1e12:.2f}"
              f" TB/year (zlib: {per_day * per_rec_z / 1e9:.1f} GB/day = "
              f"{365 * per_day * per_rec_z / 1e12:.2f} TB/year)")
        lib_core_s = DEFAULT_POINTS * per_pt
        print(f"             library: {lib_core_s:.0f} core-s per distinct gearbox model; "
              f"{per_day / a.per_day:.0f} individually calibrated models = "
              f"{per_day / a.per_day * lib_core_s / 3600:.0f} core-hours "
              f"(= {per_day / a.per_day * lib_core_s / 3600 / 16:.0f} h on 16 Dask cores)")
    finally:
        if srv is not None:
            os.killpg(srv.pid, signal.SIGTERM)
            try:
                srv.wait(timeout=30)
            except subprocess.TimeoutExpired:
                os.killpg(srv.pid, signal.SIGKILL)
        if pg is not None:
            import psycopg

            from app.db.session import dispose_engines

            dispose_engines()
            with psycopg.connect(pg[0], autocommit=True) as c:
                c.execute(f'DROP DATABASE IF EXISTS "{pg[1]}" WITH (FORCE)')
        print(f"end: {load()}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
