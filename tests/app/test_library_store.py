"""The library in the service database: round trip, rebuild only on a key change, reuse of
stored points. The physics is replaced by a counting stand-in job so only the storage logic is
under test here (the real simulator runs in tests/diagnostics/test_library*.py)."""

from __future__ import annotations

import numpy as np
import pytest

import diagnostics.library as dlib
from app.core.config import Settings
from app.db.session import session_scope
from app.services import library_store as store
from diagnostics.library import LibraryGrid, Signature, SignatureSettings
from diagnostics.matching import LibraryMatcher
from simulator.params import reference_gearbox
from tests.diagnostics import synthetic_library as syn

GRID = LibraryGrid((0.0, 0.1, 0.2, 0.3), (40.0, 60.0, 80.0), (100.0, 3000.0))


@pytest.fixture
def fake_job(monkeypatch):
    """A stand-in for the simulation worker: synthetic features, and a call counter."""
    calls: list[tuple[float, float, float]] = []

    def job(j: dlib.SignatureJob) -> Signature:
        calls.append((j.wear_mm, j.rpm, j.torque_nm))
        rng = np.random.default_rng(abs(hash((j.wear_mm, j.rpm, j.torque_nm))) % 2**32)
        mu = syn.log_features(j.wear_mm, j.rpm / 60, j.torque_nm)
        vals = np.exp(mu + rng.normal(0, syn.SCATTER, (j.settings.realisations, len(mu))))
        return Signature(j.wear_mm, j.rpm, j.torque_nm,
                         samples={n: vals[:, f].tolist() for f, n in enumerate(syn.NAMES)},
                         features={"rms": float(vals[0, 0]), "spectrum": {"compact": [1, 2]}},
                         motion="period-1", index=j.index)

    monkeypatch.setattr(dlib, "compute_signature", job)
    return calls


def _settings(db_url: str, tmp_path) -> Settings:
    return Settings(DATABASE_URL=db_url, DATA_DIR=tmp_path, DASK_SCHEDULER="serial")


def test_build_store_load_round_trip(db_url, tmp_path, fake_job):
    st = _settings(db_url, tmp_path)
    gb = reference_gearbox()
    lib, built = store.ensure_library(settings=st, gearbox=gb, grid=GRID)
    assert built and len(fake_job) == 24
    store.clear_cache()
    with session_scope(db_url) as s:
        loaded = store.load_library(session=s, key=lib.key, use_cache=False)
        status = store.library_status(session=s, key=lib.key)
    assert loaded is not None and status["status"] == "complete"
    assert loaded.grid == GRID
    np.testing.assert_array_equal(np.isnan(loaded.samples), np.isnan(lib.samples))
    np.testing.assert_allclose(np.nan_to_num(loaded.samples), np.nan_to_num(lib.samples),
                               rtol=1e-12)
    assert (loaded.motion == "period-1").all()
    # the matcher works on the loaded library
    res = LibraryMatcher(loaded)(syn.draw(0.2, 50.0, 100.0, np.random.default_rng(0)),
                                 {"pinion_hz": 50.0, "torque_nm": 100.0})
    assert abs(res["wear_mm"] - 0.2) < 0.08


def test_rebuilt_only_when_the_key_changes(db_url, tmp_path, fake_job):
    st = _settings(db_url, tmp_path)
    gb = reference_gearbox()
    store.ensure_library(settings=st, gearbox=gb, grid=GRID)
    n = len(fake_job)
    store.clear_cache()
    _, built = store.ensure_library(settings=st, gearbox=gb, grid=GRID)
    assert not built and len(fake_job) == n
    # a calibrated effect changes the model hash: a new library is simulated
    calibrated = gb.replace(effects={"eccentricity": {"runout_um": 20.0}})
    lib2, built2 = store.ensure_library(settings=st, gearbox=calibrated, grid=GRID)
    assert built2 and len(fake_job) == 2 * n
    assert lib2.key != dlib.library_key(gb)
    # other signature settings: another key as well
    assert dlib.library_key(gb, SignatureSettings(snr_db=30.0)) != dlib.library_key(gb)


def test_a_larger_grid_simulates_only_the_new_points(db_url, tmp_path, fake_job):
    st = _settings(db_url, tmp_path)
    gb = reference_gearbox()
    store.ensure_library(settings=st, gearbox=gb, grid=GRID)
    fake_job.clear()
    bigger = LibraryGrid(GRID.wear_mm + (0.4,), GRID.shaft_hz, GRID.torque_nm)
    lib, built = store.ensure_library(settings=st, gearbox=gb, grid=bigger)
    assert built and len(fake_job) == 6 and all(w == 0.4 for w, _, _ in fake_job)
    assert lib.samples.shape[:3] == (5, 3, 2)


def test_matcher_for_is_none_until_built(db_url, tmp_path, fake_job):
    st = _settings(db_url, tmp_path)
    gb = reference_gearbox()
    store.clear_cache()
    assert store.matcher_for(settings=st, gearbox=gb) is None
    store.ensure_library(settings=st, gearbox=gb, grid=GRID)
    m = store.matcher_for(settings=st, gearbox=gb)
    assert m is not None
    out = m(syn.draw(0.35, 60.0, 100.0, np.random.default_rng(1)),
            {"rpm": 3600.0, "torque_nm": 100.0})
    assert out["condition"] in ("severe", "worn")


def test_thresholds_come_from_the_settings(tmp_path):
    st = Settings(DATA_DIR=tmp_path, WEAR_HEALTHY_BELOW_MM=0.05, WEAR_EARLY_BELOW_MM=0.1,
                  WEAR_WORN_BELOW_MM=0.15)
    th = store.thresholds_from(st)
    assert th.classify(0.12) == "worn" and th.classify(0.16) == "severe"


def test_library_build_job_through_the_api(client, keys, settings, monkeypatch, fake_job):
    from app.core.config import get_settings
    from app.crud import jobs as jobs_crud
    from app.services.worker import execute_job

    body = {"wear_mm": [0.0, 0.2], "rpm": [2400, 4800], "torque_nm": [100, 3000]}
    assert client.post("/api/v1/library/builds", headers={"X-API-Key": keys["read"]},
                       json=body).status_code == 403
    r = client.post("/api/v1/library/builds", headers={"X-API-Key": keys["admin"]}, json=body)
    assert r.status_code == 202 and r.json()["kind"] == "library_build"
    monkeypatch.setenv("GEARWATCH_DASK_SCHEDULER", "serial")
    get_settings.cache_clear()
    with session_scope(settings.database_url) as s:
        job = jobs_crud.claim_next_job(session=s, owner="test", kinds=["library_build"])
    execute_job(job.id, settings.database_url)  # in this process: the stand-in job applies
    g = client.get(f"/api/v1/jobs/{job.id}", headers={"X-API-Key": keys["read"]}).json()
    assert g["status"] == "done", (g.get("error"), g)
    assert g["progress"] == 1.0 and g["result"]["points"] == 8 and g["result"]["built"]
    assert len(fake_job) == 8
    lib = client.get("/api/v1/library", headers={"X-API-Key": keys["read"]}).json()
    assert lib["count"] == 8 and g["result"]["key"] in lib["model_hashes"]
