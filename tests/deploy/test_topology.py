"""The docker-compose topology without Docker (issue 9): the processes the compose file starts,
as real subprocesses on 127.0.0.1, against the machine's PostgreSQL.

Every service command is read from ``docker-compose.yml`` and run as it stands there, with only
what differs between containers and one host replaced: ``gearwatch`` is this interpreter's
``-m app.cli`` (so this checkout's code runs), ``0.0.0.0`` is ``127.0.0.1``, fixed ports are free
ones, the dask worker is told to listen on 127.0.0.1, ``/inbox`` and ``/data`` are temporary
folders and ``tcp://dask-scheduler:8786`` is the local scheduler. The environment is each
service's compose ``environment`` with those same substitutions, plus ``GEARWATCH_DATABASE_URL``
(in compose it comes from ``deploy/gearwatch.env``) pointing at a database created for this
test and dropped after it.

Then: a small reference library is built through the API's job runner on the Dask cluster (the
tasks must show up on both Dask workers), a recording is ingested through the HTTP API, files
dropped into the inbox are picked up by the batch scheduler, and PostgreSQL must hold the
recordings, diagnoses (matched against that library), batch ledger and library rows.
"""

from __future__ import annotations

import contextlib
import json
import os
import signal
import socket
import subprocess
import sys
import time
import uuid
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest
import yaml

from tests.conftest import REPO

pytestmark = [pytest.mark.postgres, pytest.mark.dask, pytest.mark.timeout(300)]

COMPOSE = yaml.safe_load((REPO / "docker-compose.yml").read_text())
SERVICES = COMPOSE["services"]
BIN = Path(sys.executable).parent
PG_HOSTPORT, PG_DB, PG_USERS = "127.0.0.1:5432", "test", ("postgres", "root")

# a small grid around the recordings' operating point (73 Hz, 200 N m): 2 x 2 x 2 = 8 points
GRID = {"wear_mm": [0.0, 0.3], "rpm": [4200.0, 4560.0], "torque_nm": [100.0, 300.0]}
N_POINTS = 8
RPM, TORQUE_NM, FS_HZ = 4380.0, 200.0, 25600.0
TEETH_PINION, TEETH_WHEEL = 36, 90  # the reference gearbox (shared/gearbox/reference-gearbox.toml)


# -- PostgreSQL -----------------------------------------------------------------------------

def _pg_admin() -> str | None:
    """A libpq URL of the ``test`` database as a user that answers, or None."""
    import psycopg

    for user in PG_USERS:
        try:
            with psycopg.connect(f"postgresql://{user}@{PG_HOSTPORT}/{PG_DB}",
                                 connect_timeout=3):
                return f"postgresql://{user}@{PG_HOSTPORT}/{PG_DB}"
        except Exception:  # noqa: BLE001 - any failure: no usable server
            continue
    return None


@pytest.fixture
def pg_database() -> Iterator[str]:
    """A fresh PostgreSQL database (or, without CREATEDB, a fresh schema); its SQLAlchemy URL."""
    import psycopg

    admin = _pg_admin()
    if admin is None:
        pytest.skip(f"no PostgreSQL answers at {PG_HOSTPORT}/{PG_DB} (trust auth) as "
                    f"{' or '.join(PG_USERS)}")
    name = f"gw_topology_{uuid.uuid4().hex[:10]}"
    base = admin.rsplit("/", 1)[0]
    with psycopg.connect(admin, autocommit=True) as c:
        try:
            c.execute(f'CREATE DATABASE "{name}"')
            kind, url = "database", f"{base}/{name}"
        except psycopg.errors.InsufficientPrivilege:
            c.execute(f'CREATE SCHEMA "{name}"')
            kind, url = "schema", f"{admin}?options=-csearch_path%3D{name}"
    try:
        yield url.replace("postgresql://", "postgresql+psycopg://", 1)
    finally:
        with psycopg.connect(admin, autocommit=True) as c:
            if kind == "database":
                c.execute(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)')
            else:
                c.execute(f'DROP SCHEMA IF EXISTS "{name}" CASCADE')


def _sql(url: str, query: str, *args: Any) -> list[tuple[Any, ...]]:
    import psycopg

    with psycopg.connect(url.replace("+psycopg", ""), autocommit=True) as c:
        return c.execute(query, args).fetchall()


# -- processes ------------------------------------------------------------------------------

def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class Topology:
    """Subprocesses, each in its own process group with its output in a log file."""

    def __init__(self, logs: Path) -> None:
        self.logs = logs
        logs.mkdir(parents=True, exist_ok=True)
        self.procs: dict[str, subprocess.Popen] = {}

    def start(self, name: str, argv: list[str], env: dict[str, str]) -> subprocess.Popen:
        out = open(self.logs / f"{name}.log", "wb")  # noqa: SIM115 - closed by the child's end
        p = subprocess.Popen(argv, cwd=REPO, env=env, stdout=out, stderr=subprocess.STDOUT,
                             stdin=subprocess.DEVNULL, start_new_session=True)
        out.close()
        self.procs[name] = p
        return p

    def log(self, name: str, tail: int = 3000) -> str:
        p = self.logs / f"{name}.log"
        return p.read_text(errors="replace")[-tail:] if p.exists() else ""

    def all_logs(self) -> str:
        return "\n".join(f"---- {n} (exit {p.poll()}) ----\n{self.log(n)}"
                         for n, p in self.procs.items())

    def check_alive(self) -> None:
        dead = [n for n, p in self.procs.items() if p.poll() is not None]
        if dead:
            pytest.fail(f"{', '.join(dead)} exited early\n{self.all_logs()}")

    def wait_for(self, what: str, cond: Callable[[], Any], timeout_s: float) -> Any:
        deadline = time.monotonic() + timeout_s
        while True:
            self.check_alive()
            with contextlib.suppress(Exception):
                got = cond()
                if got:
                    return got
            if time.monotonic() > deadline:
                pytest.fail(f"{what}: not within {timeout_s:g} s\n{self.all_logs()}")
            time.sleep(0.25)

    def stop(self) -> None:
        """SIGTERM every process group, then SIGKILL what is left (uvicorn's and dask's
        children are in the same group)."""
        for p in self.procs.values():
            with contextlib.suppress(ProcessLookupError):
                os.killpg(p.pid, signal.SIGTERM)
        deadline = time.monotonic() + 15
        for p in self.procs.values():
            with contextlib.suppress(subprocess.TimeoutExpired):
                p.wait(timeout=max(0.1, deadline - time.monotonic()))
        for p in self.procs.values():  # the group too: a child may outlive its leader
            with contextlib.suppress(ProcessLookupError):
                os.killpg(p.pid, signal.SIGKILL)
            with contextlib.suppress(subprocess.TimeoutExpired):
                p.wait(timeout=5)


@pytest.fixture
def topology(tmp_path: Path) -> Iterator[Topology]:
    topo = Topology(tmp_path / "logs")
    try:
        yield topo
    finally:
        topo.stop()


def _argv(service: str, subs: dict[str, str]) -> list[str]:
    """The compose service's command for this host: see the module docstring."""
    argv = [subs.get(tok, tok) for tok in SERVICES[service]["command"]]
    if argv[0] == "gearwatch":
        return [sys.executable, "-m", "app.cli", *argv[1:]]
    if argv[0] == "dask":
        return [str(BIN / "dask") if (BIN / "dask").exists() else "dask", *argv[1:]]
    raise AssertionError(f"{service}: unexpected command {argv[0]!r}")


def _env(service: str, subs: dict[str, str], extra: dict[str, str]) -> dict[str, str]:
    env = {k: v for k, v in os.environ.items() if not k.startswith("GEARWATCH_")}
    compose_env = {k: str(v) for k, v in SERVICES[service].get("environment", {}).items()}
    env.update({k: subs.get(v, v) for k, v in compose_env.items()})
    env.update(extra)
    env.update(PYTHONPATH=str(REPO), PYTHONUNBUFFERED="1")
    return env


# -- data -----------------------------------------------------------------------------------

def gear_csv(seed: int, seconds: float = 1.0) -> bytes:
    """A mesh-tone test recording (mesh harmonics, pinion and wheel sidebands, noise) at the
    operating point RPM: a signal shaped like a gearbox's, not a physics result."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(FS_HZ * seconds)) / FS_HZ
    fp = RPM / 60
    fm, fw = fp * TEETH_PINION, fp * TEETH_PINION / TEETH_WHEEL
    x = 10 * np.sin(2 * np.pi * fm * t) + 3 * np.sin(2 * np.pi * 2 * fm * t + 0.7)
    for fs_, a in ((fp, 1.0), (fw, 0.6)):
        x += a * (np.sin(2 * np.pi * (fm + fs_) * t) + np.sin(2 * np.pi * (fm - fs_) * t))
    x += rng.normal(0, 1.0, t.size)
    return ("time_s,accel_m_s2\n" + "".join(f"{a:.7f},{b:.6f}\n" for a, b in zip(t, x, strict=True))
            ).encode()


def _drop(inbox: Path, name: str, data: bytes, sidecar: dict[str, Any] | None) -> None:
    """Write as the depot's copy job should: a .part file renamed into place."""
    if sidecar is not None:
        (inbox / f"{name}.json").write_text(json.dumps(sidecar))
    part = inbox / f"{name}.part"
    part.write_bytes(data)
    part.rename(inbox / name)


def _tasks_per_worker(address: str) -> dict[str, list[str]]:
    """Keys of the tasks each Dask worker has executed (from the worker's transition log)."""
    from distributed import Client

    def executed(dask_worker: Any) -> list[str]:
        return sorted({str(ev[0]) for ev in dask_worker.state.log
                       if len(ev) > 2 and ev[1] in ("executing", "long-running")
                       and ev[2] == "memory"})

    with Client(address, timeout=30, set_as_default=False) as c:
        return c.run(executed)


# -- the test -------------------------------------------------------------------------------

def test_compose_topology_on_loopback(pg_database: str, topology: Topology,
                                      tmp_path: Path) -> None:
    t_start = time.monotonic()
    url = pg_database
    data_dir, inbox = tmp_path / "data", tmp_path / "inbox"
    inbox.mkdir()
    api_port, dask_port, dash_port = _free_port(), _free_port(), _free_port()
    dask_addr = f"tcp://127.0.0.1:{dask_port}"
    subs = {"0.0.0.0": "127.0.0.1", "8000": str(api_port), "8786": str(dask_port),
            ":8787": f"127.0.0.1:{dash_port}", "tcp://dask-scheduler:8786": dask_addr,
            "/inbox": str(inbox), "/data": str(data_dir)}
    extra = {"GEARWATCH_DATABASE_URL": url, "GEARWATCH_BATCH_INTERVAL_S": "1"}

    # dask-scheduler, then dask-worker twice (`--scale dask-worker=2`)
    topology.start("dask-scheduler", _argv("dask-scheduler", subs),
                   _env("dask-scheduler", subs, extra))
    worker_argv = _argv("dask-worker", subs)
    worker_argv = [a for i, a in enumerate(worker_argv) if a != "--dashboard-address"
                   and worker_argv[i - 1] != "--dashboard-address"]
    worker_argv += ["--host", "127.0.0.1", "--no-dashboard"]  # two on one host: no fixed port
    for i in (1, 2):
        topology.start(f"dask-worker-{i}", worker_argv, _env("dask-worker", subs, extra))

    # api (uvicorn, 2 workers) and the batch scheduler; both migrate the fresh database
    api = _argv("api", subs)
    assert api[api.index("--workers") + 1] == "2"
    topology.start("api", api, _env("api", subs, extra))
    topology.start("scheduler", _argv("scheduler", subs), _env("scheduler", subs, extra))

    from distributed import Client

    def two_workers() -> bool:
        with Client(dask_addr, timeout=5, set_as_default=False) as c:
            return len(c.scheduler_info()["workers"]) == 2

    topology.wait_for("two dask workers registered", two_workers, 90)
    base = f"http://127.0.0.1:{api_port}"
    topology.wait_for("GET /healthz answers 200",
                      lambda: httpx.get(f"{base}/healthz", timeout=2).status_code == 200, 120)
    t_up = time.monotonic()
    print(f"\nup {t_up - t_start:.1f} s", flush=True)

    # keys: the admin key `serve` created on first start, an ingest key from the CLI
    admin = (data_dir / "admin.key").read_text().strip()
    cli = subprocess.run([sys.executable, "-m", "app.cli", "apikey", "create", "--role",
                          "ingest", "--name", "topology test", "--json"], cwd=REPO,
                         env=_env("api", subs, extra), capture_output=True, text=True,
                         timeout=120)
    assert cli.returncode == 0, cli.stderr
    ingest_key = json.loads(cli.stdout)["key"]

    with httpx.Client(base_url=base, timeout=60) as http:
        # 1. the reference library, as a job the API's runner hands to the Dask cluster
        r = http.post("/api/v1/library/builds", headers={"X-API-Key": admin}, json=GRID)
        assert r.status_code == 202, r.text
        job_id = r.json()["id"]

        def job_finished() -> dict[str, Any] | None:
            j = http.get(f"/api/v1/jobs/{job_id}", headers={"X-API-Key": admin}).json()
            return j if j["status"] in ("done", "failed") else None

        job = topology.wait_for("the library_build job", job_finished, 150)
        assert job["status"] == "done", f"{job['error']}\n{topology.all_logs()}"
        assert job["result"]["points"] == N_POINTS and job["result"]["built"] is True
        t_lib = time.monotonic()
        print(f"library {t_lib - t_up:.1f} s", flush=True)
        ran = _tasks_per_worker(dask_addr)
        assert len(ran) == 2
        sig_tasks = {w: [k for k in keys if k.startswith("compute_signature-")]
                     for w, keys in ran.items()}
        assert sum(len(v) for v in sig_tasks.values()) == N_POINTS, ran
        assert all(sig_tasks.values()), f"a Dask worker ran no signature: {sig_tasks}"
        assert sum(k.startswith("execute_job-") for v in ran.values() for k in v) == 1, ran

        # 2. one recording through the HTTP API (the ingest role)
        r = http.post("/api/v1/recordings", headers={"X-API-Key": ingest_key},
                      data={"asset": "TOPO-API", "rpm": str(RPM), "torque_nm": str(TORQUE_NM)},
                      files={"file": ("api.csv", gear_csv(0), "text/csv")})
        assert r.status_code == 201, r.text
        api_rec = r.json()
        r = http.post("/api/v1/recordings", headers={"X-API-Key": "gw_not_a_key"},
                      data={"rpm": str(RPM)}, files={"file": ("x.csv", b"t,a\n", "text/csv")})
        assert r.status_code == 401

    # 3. the inbox: three recordings with sidecars and one unreadable file
    for i in (1, 2, 3):
        _drop(inbox, f"inbox-{i}.csv", gear_csv(i),
              {"asset": f"TOPO-{i}", "rpm": RPM, "torque_nm": TORQUE_NM})
    _drop(inbox, "broken.csv", b"this is not a recording\n", None)

    def batch_done() -> bool:
        reports = [json.loads(line) for line in topology.log("scheduler", 10**7).splitlines()
                   if line.startswith("{")]
        return (sum(r["processed"] for r in reports) == 3
                and sum(r["rejected"] for r in reports) == 1)

    topology.wait_for("the batch scheduler processed the inbox", batch_done, 90)
    t_batch = time.monotonic()

    # 4. what PostgreSQL holds
    (lib_key, status, grid), = _sql(url, "SELECT key, status, grid FROM reference_libraries")
    assert status == "complete" and len(grid["wear_mm"]) == 2
    assert _sql(url, "SELECT count(*) FROM library_signatures WHERE model_hash = %s",
                lib_key) == [(N_POINTS,)]
    recs = _sql(url, "SELECT r.asset_code, r.source, d.condition, d.result "
                     "FROM recordings r JOIN diagnoses d ON d.id = (SELECT max(id) FROM "
                     "diagnoses WHERE recording_id = r.id) "  # the newest: refined or not
                     "ORDER BY r.asset_code")
    assert [(a, s) for a, s, _, _ in recs] == [("TOPO-1", "batch"), ("TOPO-2", "batch"),
                                               ("TOPO-3", "batch"), ("TOPO-API", "api")]
    for asset, _, condition, result in recs:
        # matched against the library the Dask cluster built: without one the wear and its
        # interval are null (the condition may still be "unknown": a synthetic tone is not a
        # gearbox, and the matcher names no class below its confidence level)
        assert result["condition"] == condition, asset
        assert result["wear_mm"] is not None, (asset, result)
        lo, hi = result["wear_interval_mm"]
        assert lo <= result["wear_mm"] <= hi, (asset, result["wear_interval_mm"])
    assert _sql(url, "SELECT id FROM recordings WHERE asset_code = 'TOPO-API'") == \
        [(api_rec["id"],)]
    ledger = _sql(url, "SELECT l.filename, l.status, r.asset_code FROM batch_ledger l "
                       "LEFT JOIN recordings r ON r.id = l.recording_id ORDER BY l.filename")
    assert ledger == [("broken.csv", "rejected", None), ("inbox-1.csv", "done", "TOPO-1"),
                      ("inbox-2.csv", "done", "TOPO-2"), ("inbox-3.csv", "done", "TOPO-3")]
    assert _sql(url, "SELECT count(*) FROM batch_runs WHERE finished_at IS NOT NULL")[0][0] >= 1
    jobs = _sql(url, "SELECT kind, status, error FROM jobs")
    assert [(k, st) for k, st, _ in jobs if k == "library_build"] == [("library_build", "done")]
    assert not [j for j in jobs if j[1] == "failed"], jobs  # the uploads' refine jobs too
    topology.check_alive()
    print(f"\ntopology: up {t_up - t_start:.1f} s, library {t_lib - t_up:.1f} s, "
          f"ingest + batch {t_batch - t_lib:.1f} s, total {time.monotonic() - t_start:.1f} s "
          f"(load average {os.getloadavg()[0]:.2f})")
