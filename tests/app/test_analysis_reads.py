"""The dashboard analysis of a long recording reads a bounded number of samples, runs on the
analysis threads (the uploads' gate), and is computed once: a second read is the stored one."""

from __future__ import annotations

import hashlib
import threading

import numpy as np
import pytest
from fastapi.testclient import TestClient
from sqlalchemy import func, select

from app.api.routes import analysis as analysis_route
from app.core.config import Settings, get_settings
from app.crud import recordings as rec_crud
from app.db.models import RecordingAnalysis
from app.db.session import session_scope
from app.services import analysis as adapter

FS_HZ, MESH_HZ = 25600.0, 2628.0  # 36-tooth pinion at 4380 rpm


def _gear_csv(n: int) -> bytes:
    rng = np.random.default_rng(3)
    t = np.arange(n) / FS_HZ
    fp = MESH_HZ / 36
    x = 10 * np.sin(2 * np.pi * MESH_HZ * t) + np.sin(2 * np.pi * (MESH_HZ + fp) * t)
    x += rng.normal(0, 0.5, n)
    return ("time_s,accel_m_s2\n" + "\n".join(f"{a:.7f},{b:.5f}" for a, b in zip(t, x, strict=True))
            + "\n").encode()


@pytest.fixture
def long_recording(settings: Settings) -> int:
    data = _gear_csv(120_000)
    with session_scope(settings.database_url) as s:
        rec = rec_crud.create_recording(
            session=s, content_hash=hashlib.sha256(data).hexdigest(),
            data=data, asset=None, gearbox_id=None, filename="long.csv", fs_hz=FS_HZ,
            n_samples=120_000, channel="accel_m_s2", units="m/s2", rpm=4380.0,
            torque_nm=100.0, recorded_at=None, source="api", warnings=[], meta={},
            diagnosis={"mesh_hz": MESH_HZ, "motion": "period-1", "condition": "unknown",
                       "model_version": "test"})
        return rec.id


def test_analysis_is_bounded_gated_and_computed_once(settings: Settings, keys: dict[str, str],
                                                     long_recording: int,
                                                     monkeypatch: pytest.MonkeyPatch) -> None:
    from app.main import create_app

    monkeypatch.setenv("GEARWATCH_ANALYSIS_MAX_SAMPLES", "30000")
    monkeypatch.setenv("GEARWATCH_MAX_UPLOAD_MB", "5")  # the file is 2.2 MB
    get_settings.cache_clear()
    seen: list[tuple[int, str]] = []
    real_track, real_compute = adapter.tsa.track_angle, analysis_route._compute
    computed = []
    monkeypatch.setattr(adapter.tsa, "track_angle", lambda x, *a, **kw: (
        seen.append((x.size, threading.current_thread().name)), real_track(x, *a, **kw))[1])
    monkeypatch.setattr(analysis_route, "_compute", lambda *a, **kw: (
        computed.append(1), real_compute(*a, **kw))[1])
    h = {"X-API-Key": keys["read"]}
    url = f"/api/v1/recordings/{long_recording}/analysis"
    with TestClient(create_app(background=False)) as c:
        first = c.get(url, headers=h)
        assert first.status_code == 200, first.text
        body = first.json()
        assert (body["samples_total"], body["samples_analysed"]) == (120_000, 30_000)
        assert len(seen) == 1 and seen[0][0] == 30_000
        assert seen[0][1].startswith("analysis")  # on the uploads' analysis threads
        second = c.get(url, headers=h)
        assert second.status_code == 200 and second.json() == body
        assert len(computed) == 1 and len(seen) == 1  # the stored analysis, not recomputed
        other = c.get(url + "?fmax_hz=1000", headers=h)  # a variant: computed, not kept
        assert other.status_code == 200 and other.json()["spectrogram"]["freq_hz"][-1] <= 1000
        assert len(computed) == 2
    with session_scope(settings.database_url) as s:
        assert s.scalar(select(func.count()).select_from(RecordingAnalysis)) == 1


def test_spectrum_is_computed_once_on_the_analysis_threads(settings: Settings,
                                                          keys: dict[str, str],
                                                          long_recording: int,
                                                          monkeypatch: pytest.MonkeyPatch) -> None:
    """``GET /recordings/{id}/spectrum`` parses the file and runs the features once: a second
    read is the stored answer (the same JSON); another ``max_points`` is computed, not kept."""
    from app.main import create_app

    monkeypatch.setenv("GEARWATCH_MAX_UPLOAD_MB", "5")  # the file is 2.2 MB
    get_settings.cache_clear()
    real_spectrum = adapter.spectrum
    threads: list[str] = []
    monkeypatch.setattr(adapter, "spectrum", lambda *a, **kw: (
        threads.append(threading.current_thread().name), real_spectrum(*a, **kw))[1])
    h = {"X-API-Key": keys["read"]}
    url = f"/api/v1/recordings/{long_recording}/spectrum"
    with TestClient(create_app(background=False)) as c:
        first = c.get(url, headers=h)
        assert first.status_code == 200, first.text
        body = first.json()
        assert body["recording_id"] == long_recording and len(body["freq_hz"]) > 100
        assert len(threads) == 1 and threads[0].startswith("analysis")
        second = c.get(url, headers=h)
        assert second.status_code == 200 and second.json() == body
        assert len(threads) == 1  # the stored spectrum, not recomputed
        assert c.get(url + "?max_points=64", headers=h).status_code == 200
        assert len(threads) == 2
    with session_scope(settings.database_url) as s:
        assert s.scalar(select(func.count()).select_from(RecordingAnalysis)) == 1
