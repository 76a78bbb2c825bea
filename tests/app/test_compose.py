"""docker-compose.yml cannot run here (no Docker engine), so it is kept from rotting by reading it:
every service's command, port and GEARWATCH_ variable must exist in the code."""

from __future__ import annotations

import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
import typer
import yaml

from app.cli import cli
from app.core.config import Settings
from tests.conftest import REPO

COMPOSE = yaml.safe_load((REPO / "docker-compose.yml").read_text())
SERVICES = COMPOSE["services"]
EXPECTED = {"api", "scheduler", "dask-scheduler", "dask-worker", "postgres"}


def _click_root():
    return typer.main.get_command(cli)


def _env(service: dict) -> dict[str, str]:
    env = service.get("environment", {})
    if isinstance(env, list):
        env = dict(item.split("=", 1) for item in env)
    return {k: str(v) for k, v in env.items()}


def test_all_services_present():
    assert EXPECTED <= set(SERVICES), f"missing: {EXPECTED - set(SERVICES)}"


def test_named_volumes_declared():
    declared = set(COMPOSE.get("volumes", {}))
    for name, svc in SERVICES.items():
        for vol in svc.get("volumes", []):
            src = vol.split(":", 1)[0]
            if not src.startswith((".", "/")):
                assert src in declared, f"service {name} uses undeclared volume {src}"
    assert any("postgresql" in v.split(":", 1)[1] for v in SERVICES["postgres"]["volumes"])


@pytest.mark.parametrize("name", sorted(n for n in EXPECTED if n != "postgres"))
def test_gearwatch_variables_are_settings(name):
    fields = set(Settings.model_fields)
    env = _env(SERVICES[name])
    assert env, f"{name} sets no environment"
    for var in env:
        if var.startswith("GEARWATCH_"):
            assert var.removeprefix("GEARWATCH_") in fields, f"{name}: {var} is not a setting"
    # values must validate as settings too
    Settings(**{k.removeprefix("GEARWATCH_"): v for k, v in env.items()
                if k.startswith("GEARWATCH_")})


def test_env_files_have_committed_examples_and_no_secrets():
    for name, svc in SERVICES.items():
        for f in svc.get("env_file", []):
            assert (REPO / f"{f}.example").is_file(), f"{name}: {f}.example missing"
    tracked = subprocess.run(["git", "ls-files", "deploy"], cwd=REPO, capture_output=True,
                             text=True).stdout.split()
    assert not [t for t in tracked if t.endswith(".env")], "an env file with secrets is committed"


@pytest.mark.parametrize("name", ["api", "scheduler"])
def test_gearwatch_commands_and_flags_exist(name):
    argv = SERVICES[name]["command"]
    assert argv[0] == "gearwatch"
    root = _click_root()
    cmd = root.commands.get(argv[1])
    assert cmd is not None, f"{name}: `gearwatch {argv[1]}` is not a command"
    known = {opt for p in cmd.params for opt in getattr(p, "opts", [])}
    for tok in argv[2:]:
        if tok.startswith("--"):
            assert tok in known, f"{name}: `gearwatch {argv[1]}` has no option {tok}"


def test_api_port_and_healthcheck_match_the_code():
    api = SERVICES["api"]
    argv = api["command"]
    port = argv[argv.index("--port") + 1]
    assert port in [str(p) for p in api["expose"]]  # to the proxy only (not published)
    assert int(argv[argv.index("--workers") + 1]) >= 2
    from app.main import create_app

    paths = set(create_app(background=False).openapi()["paths"])
    health = " ".join(api["healthcheck"]["test"])
    assert f":{port}/healthz" in health and "/healthz" in paths
    dockerfile = (REPO / "Dockerfile").read_text()
    assert "USER " in dockerfile and "/healthz" in dockerfile


@pytest.mark.parametrize("name", ["dask-scheduler", "dask-worker"])
def test_dask_commands_accept_their_flags(name):
    argv = SERVICES[name]["command"]
    assert argv[0] == "dask"
    exe = shutil.which("dask", path=str(Path(sys.executable).parent))
    assert exe, "the dask CLI (dask[distributed]) is not installed"
    helptext = subprocess.run([exe, argv[1], "--help"], capture_output=True, text=True,
                              timeout=60).stdout
    for tok in argv[2:]:
        if tok.startswith("--"):
            assert re.search(rf"{re.escape(tok)}\b", helptext), f"{name}: no flag {tok}"
    if name == "dask-scheduler":
        port = argv[argv.index("--port") + 1]
        assert any(p.split(":")[-1] == port for p in SERVICES[name]["ports"])
    else:
        sched = SERVICES["dask-scheduler"]["command"]
        assert argv[2].endswith(":" + sched[sched.index("--port") + 1])
        assert _env(SERVICES["api"])["GEARWATCH_DASK_SCHEDULER"] == argv[2]


@pytest.mark.parametrize("name", sorted(n for n in EXPECTED if n != "postgres"))
def test_healthchecks_probe_a_port_the_service_listens_on(name):
    """Every service runs the image, whose HEALTHCHECK probes the API's port: a service that
    is not the API must disable it or probe one of its own ports, else it is never healthy."""
    svc = SERVICES[name]
    for dep, cond in svc.get("depends_on", {}).items():
        if cond.get("condition") == "service_healthy":
            dhc = SERVICES[dep].get("healthcheck", {})
            assert dhc and not dhc.get("disable"), f"{name} waits for {dep} to be healthy"
    hc = svc.get("healthcheck")
    assert hc is not None, f"{name}: inherits the image's /healthz check on the API port"
    if hc.get("disable"):
        assert name not in {"api", "dask-scheduler"}, f"{name}: others wait for it to be healthy"
        return
    probe = " ".join(hc["test"])
    m = re.search(r"http://127\.0\.0\.1:(\d+)(/\S*)", probe)
    assert m, f"{name}: healthcheck {probe!r} probes no local HTTP port"
    argv = svc["command"]
    listens = {argv[i + 1].rsplit(":", 1)[-1] for i, tok in enumerate(argv[:-1])
               if tok in ("--port", "--dashboard-address")}
    assert m.group(1) in listens, f"{name}: probes port {m.group(1)}, listens on {listens}"


def test_dask_ports_are_not_published_beyond_loopback():
    """The Dask protocol is unauthenticated (a client runs arbitrary code on the workers)."""
    for name in ("dask-scheduler", "dask-worker"):
        for p in SERVICES[name].get("ports", []):
            assert str(p).startswith("127.0.0.1:"), f"{name} publishes {p} on every interface"


# --- TLS: only the reverse proxy is reachable from outside ---------------------------------


def _published_beyond_loopback(svc: dict) -> list[str]:
    return [str(p) for p in svc.get("ports", []) if not str(p).startswith("127.0.0.1:")]


def _networks(svc: dict) -> set[str]:
    nets = svc.get("networks", [])
    return set(nets if isinstance(nets, list) else nets.keys())


def test_only_the_tls_proxy_is_published():
    proxy = SERVICES["proxy"]
    assert proxy["image"].split(":")[0] == "caddy"
    published = _published_beyond_loopback(proxy)
    assert any(p.split(":")[-1].split("/")[0] == "443" for p in published), published
    for name, svc in SERVICES.items():
        if name != "proxy":
            assert not _published_beyond_loopback(svc), f"{name} is published: bypasses TLS"
    assert "ports" not in SERVICES["api"]


def test_the_api_lives_on_the_internal_network_only():
    nets = COMPOSE["networks"]
    internal = {n for n, spec in nets.items() if (spec or {}).get("internal")}
    assert _networks(SERVICES["api"]) and _networks(SERVICES["api"]) <= internal
    for name in ("postgres", "scheduler", "dask-worker"):
        assert _networks(SERVICES[name]) <= internal, f"{name} is on an outside network"
    assert _networks(SERVICES["proxy"]) & internal, "the proxy cannot reach the API"
    assert _networks(SERVICES["proxy"]) - internal, "the proxy is not reachable from outside"
    # per-address rate limits see the client behind the proxy, not the proxy
    assert _env(SERVICES["api"]).get("FORWARDED_ALLOW_IPS")


def test_the_caddyfile_proxies_to_the_api_with_tls():
    proxy = SERVICES["proxy"]
    mount = next(v for v in proxy["volumes"] if v.endswith(":/etc/caddy/Caddyfile:ro"))
    caddyfile = (REPO / mount.split(":", 1)[0]).read_text()
    body = "\n".join(ln.split("#", 1)[0] for ln in caddyfile.splitlines())
    api = SERVICES["api"]["command"]
    port = api[api.index("--port") + 1]
    assert re.search(rf"reverse_proxy\s+api:{port}\b", body), "the proxy does not reach the API"
    site = re.search(r"^(\S+)\s*\{\s*$", body, re.M)
    assert site and not site.group(1).startswith("http://"), "the site is served without TLS"
    assert "auto_https off" not in body and "tls off" not in body
    limit = re.search(r"max_size\s+(\d+)MB", body)
    assert limit and int(limit.group(1)) >= float(
        _env(SERVICES["api"])["GEARWATCH_MAX_UPLOAD_MB"]), "the proxy refuses valid uploads"
    assert "caddy-data" in COMPOSE["volumes"]  # certificates survive a restart
