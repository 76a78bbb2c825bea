"""The service with the real diagnostics package behind its adapter (no stand-in)."""

from __future__ import annotations

import os
import subprocess
import sys
from collections.abc import Iterator
from pathlib import Path

import httpx
import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.core.config import Settings
from tests.app.test_e2e import free_port, start_server, stop_server
from tests.conftest import REPO

pytest.importorskip("diagnostics.diagnose", reason="diagnostics.diagnose not merged yet")

FS, RPM, Z1, Z2 = 25600.0, 4380.0, 36, 90


def mesh_csv(seconds: float = 2.0, seed: int = 0) -> bytes:
    """A mesh tone at 36 x 73 Hz = 2628 Hz with a 2x harmonic, pinion sidebands and noise."""
    rng = np.random.default_rng(seed)
    t = np.arange(int(FS * seconds)) / FS
    fp = RPM / 60
    fm = fp * Z1
    x = (10 * np.sin(2 * np.pi * fm * t) + 3 * np.sin(2 * np.pi * 2 * fm * t)
         + np.sin(2 * np.pi * (fm + fp) * t) + np.sin(2 * np.pi * (fm - fp) * t)
         + rng.normal(0, 0.5, t.size))
    return ("time_s,accel_m_s2\n" + "\n".join(f"{a:.7f},{b:.6f}" for a, b in zip(t, x, strict=True))
            + "\n").encode()


@pytest.fixture
def real_client(settings: Settings) -> Iterator[TestClient]:
    from app.main import create_app

    with TestClient(create_app(background=False)) as c:
        yield c


def test_upload_diagnosed_by_the_real_package(real_client: TestClient, keys: dict) -> None:
    h = {"X-API-Key": keys["ingest"]}
    r = real_client.post("/api/v1/recordings", headers=h, data={"rpm": str(RPM), "asset": "R1"},
                         files={"file": ("m.csv", mesh_csv(1.0), "text/csv")})
    assert r.status_code == 201, r.text
    d = r.json()["diagnosis"]
    assert abs(d["mesh_hz"] - 2628.0) < 3.0
    assert d["asset"] == "R1"  # the stored diagnosis names the asset it was uploaded for
    assert {"rms", "kurtosis", "peak_to_peak", "sideband_index", "fm4"} <= set(d["features"])
    s = real_client.get(f"/api/v1/recordings/{r.json()['id']}/spectrum", headers=h).json()
    f, a = np.array(s["freq_hz"]), np.array(s["amplitude"])
    assert abs(f[a.argmax()] - 2628.0) < 5.0 and abs(a.max() - 10.0) < 0.5  # Hann-corrected


def test_reader_refusal_is_422_with_its_message(real_client: TestClient, keys: dict) -> None:
    bad = b"time_s,accel\n" + b"".join(b"%g,1.0\n" % (i / FS) for i in range(100)) + b"0.1,abc\n"
    r = real_client.post("/api/v1/recordings", headers={"X-API-Key": keys["ingest"]},
                         data={"rpm": str(RPM)}, files={"file": ("bad.csv", bad, "text/csv")})
    from diagnostics.io import read_recording

    with pytest.raises(ValueError) as exc:
        read_recording(bad, filename="bad.csv")
    assert r.status_code == 422
    assert r.json()["detail"] == str(exc.value).splitlines()[0]  # the reader's own words
    assert "abc" in r.json()["detail"]
    no_rpm = real_client.post("/api/v1/recordings", headers={"X-API-Key": keys["ingest"]},
                              files={"file": ("m.csv", mesh_csv(1.0, seed=1), "text/csv")})
    assert no_rpm.status_code == 422 and "rpm" in no_rpm.json()["detail"]
    listed = real_client.get("/api/v1/recordings", headers={"X-API-Key": keys["read"]}).json()
    assert listed["items"] == []


def test_real_uvicorn_with_the_real_analysis(tmp_path: Path) -> None:
    data = tmp_path / "data"
    env = {**os.environ, "GEARWATCH_DATA_DIR": str(data), "GEARWATCH_DATABASE_URL": ""}
    port = free_port()
    proc = start_server(env, port, launcher="app")
    try:
        key = (data / "admin.key").read_text().strip()
        r = httpx.post(f"http://127.0.0.1:{port}/api/v1/recordings",
                       headers={"X-API-Key": key}, data={"rpm": str(RPM), "asset": "U1"},
                       files={"file": ("u.csv", mesh_csv(1.0), "text/csv")}, timeout=60)
        assert r.status_code == 201, r.text
        assert r.json()["diagnosis"]["motion"]
        f = tmp_path / "depot.csv"
        f.write_bytes(mesh_csv(1.0, seed=7))
        out = subprocess.run([sys.executable, str(REPO / "examples" / "depot_client.py"), str(f),
                              "--url", f"http://127.0.0.1:{port}", "--key", key, "--rpm",
                              str(RPM), "--asset", "DEPOT-1"], capture_output=True, text=True,
                             timeout=120)
        assert out.returncode == 0, out.stderr
        assert "(stored) asset=DEPOT-1" in out.stdout and "mesh: 2628" in out.stdout
        again = subprocess.run([sys.executable, str(REPO / "examples" / "depot_client.py"),
                                str(f), "--url", f"http://127.0.0.1:{port}", "--key", key,
                                "--asset", "DEPOT-1"], capture_output=True, text=True,
                               timeout=120)
        assert again.returncode == 0 and "(already stored)" in again.stdout
    finally:
        stop_server(proc)


def test_the_real_diagnosis_matches_relative_to_the_baseline(monkeypatch: pytest.MonkeyPatch
                                                             ) -> None:
    """``analysis.diagnose(..., baseline=)`` (what ingest passes for an asset with a recording
    marked healthy) reaches the wear matcher as a ``Baseline`` at the healthy recording's
    operating point, from a matcher derived per call: the shared one is left as it was."""
    import warnings

    from app.services import analysis
    from diagnostics.matching import LibraryMatcher
    from tests.diagnostics import synthetic_library as syn

    shared = LibraryMatcher(syn.make_library())
    seen: list[object] = []
    real_call = LibraryMatcher.__call__
    monkeypatch.setattr(LibraryMatcher, "__call__", lambda self, f, op=None, **kw: (
        seen.append(self.baseline), real_call(self, f, op, **kw))[1])
    monkeypatch.setattr(analysis, "library_matcher", lambda gearbox: shared)
    rec = analysis.read_recording(mesh_csv(1.0), filename="m.csv")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # 73 Hz lies outside the synthetic grid's speeds
        healthy = analysis.diagnose(rec, rpm=4380, torque_nm=100)
        later = analysis.diagnose(rec, rpm=4380, torque_nm=100, baseline={
            "recording_id": 7, "features": healthy["features"], "rpm": healthy["rpm"],
            "torque_nm": 100.0})
    assert "baseline" not in healthy
    assert later["baseline"] == {"recording_id": 7, "used": True}
    assert seen[0] is None and seen[1] is not None
    assert seen[1].operating_point.shaft_hz == pytest.approx(healthy["rpm"] / 60)
    assert seen[1].features["rms"] == pytest.approx(healthy["features"]["rms"])
    assert shared.baseline is None


def test_the_services_matcher_hook_takes_a_baseline(monkeypatch: pytest.MonkeyPatch) -> None:
    """What ``library_matcher`` really returns (a ``MatcherHook``, not a bare matcher) must
    take the asset's baseline too: it once raised AttributeError for every asset with one."""
    import warnings

    from app.services import analysis
    from app.services.library_store import MatcherHook
    from diagnostics.matching import LibraryMatcher
    from tests.diagnostics import synthetic_library as syn

    hook = MatcherHook(LibraryMatcher(syn.make_library()))
    monkeypatch.setattr(analysis, "library_matcher", lambda gearbox: hook)
    rec = analysis.read_recording(mesh_csv(1.0), filename="m.csv")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        healthy = analysis.diagnose(rec, rpm=4380, torque_nm=100)
        later = analysis.diagnose(rec, rpm=4380, torque_nm=100, baseline={
            "recording_id": 3, "features": healthy["features"], "rpm": healthy["rpm"],
            "torque_nm": 100.0})
    assert later["baseline"] == {"recording_id": 3, "used": True}
    assert later["wear_mm"] is not None and hook.matcher.baseline is None


def test_the_analysis_views_of_a_stored_recording(real_client: TestClient, keys: dict) -> None:
    h = {"X-API-Key": keys["ingest"]}
    r = real_client.post("/api/v1/recordings", headers=h, data={"rpm": str(RPM)},
                         files={"file": ("m.csv", mesh_csv(1.0), "text/csv")})
    assert r.status_code == 201, r.text
    a = real_client.get(f"/api/v1/recordings/{r.json()['id']}/analysis", headers=h)
    assert a.status_code == 200, a.text
    d = a.json()
    assert d["shaft_hz"]["pinion"] == pytest.approx(RPM / 60, rel=1e-3)
    assert d["shaft_hz"]["wheel"] == pytest.approx(RPM / 60 * Z1 / Z2, rel=1e-3)
    sg = d["spectrogram"]
    level = np.array(sg["level_db"])  # (frequency, frame)
    assert level.shape == (len(sg["freq_hz"]), len(sg["time_s"])) and len(sg["time_s"]) == 48
    f = np.array(sg["freq_hz"])
    assert f[-1] <= 3.4 * 2628.0 and np.all(np.abs(f[level.argmax(axis=0)] - 2628.0) < 60)
    # the 10 m/s^2 mesh tone: 20 dB within the frame spectra's scalloping and thinning
    assert np.all(np.abs(level.max(axis=0) - 20.0) < 2.0)
    env = d["envelope"]
    assert env["freq_hz"][-1] <= 12 * RPM / 60 and len(env["band_hz"]) == 2
    assert d["tsa"]["pinion"]["revolutions"] >= 20 and len(d["tsa"]["pinion"]["signal"]) > 0
    assert len(d["phase"]["poincare_velocity"]) == len(d["phase"]["poincare_accel"]) > 0


def test_the_model_views(real_client: TestClient, keys: dict) -> None:
    h = {"X-API-Key": keys["read"]}
    s = real_client.get("/api/v1/model/stiffness?wear_mm=0&wear_mm=0.2&points=64", headers=h)
    assert s.status_code == 200, s.text
    c = s.json()["curves"]
    assert c[0]["mean_n_m"] == pytest.approx(1.304e9, rel=0.01)  # docs/architecture.md
    assert c[1]["mean_n_m"] < c[0]["mean_n_m"]  # wear lowers the mesh stiffness
    b = real_client.get("/api/v1/model/backlash?wear_mm=0&points=11", headers=h).json()
    cur = b["curves"][0]
    x, fx = np.array(cur["displacement_m"]), np.array(cur["function_m"])
    half = cur["half_backlash_m"]
    np.testing.assert_allclose(fx, np.where(np.abs(x) > half, x - np.sign(x) * half, 0.0),
                               atol=1e-15)


def tach_csv(seconds: float = 2.0, rpm: float = RPM, ppr: int = 4) -> bytes:
    """``mesh_csv``'s tone at ``rpm`` with a tachometer column: ``ppr`` square pulses (0/5 V)
    per pinion revolution."""
    rng = np.random.default_rng(1)
    t = np.arange(int(FS * seconds)) / FS
    fp = rpm / 60
    x = 10 * np.sin(2 * np.pi * fp * Z1 * t) + rng.normal(0, 0.5, t.size)
    tach = np.where((t * fp * ppr) % 1.0 < 0.5, 5.0, 0.0)
    return ("time_s,accel_m_s2,tach_V\n" + "\n".join(
        f"{a:.7f},{b:.6f},{c:.1f}" for a, b, c in zip(t, x, tach, strict=True)) + "\n").encode()


def test_upload_with_a_tachometer_channel(real_client: TestClient, keys: dict) -> None:
    """The form's tach channel and pulses/rev reach the diagnosis: the speed comes from the
    pulses (no rpm sent); a column that is not in the file is refused in words."""
    h = {"X-API-Key": keys["ingest"]}
    csv = tach_csv(seconds=1.0, rpm=3900.0)  # under the tests' 1 MB upload limit
    r = real_client.post("/api/v1/recordings", headers=h,
                         data={"channel": "accel_m_s2", "tach_channel": "tach_V",
                               "tach_ppr": "4", "torque_nm": "100"},
                         files={"file": ("tach.csv", csv, "text/csv")})
    assert r.status_code == 201, r.text
    d = r.json()["diagnosis"]
    assert d["speed_source"] == "tachometer"
    assert d["rpm"] == pytest.approx(3900.0, rel=2e-3)
    assert d["mesh_hz"] == pytest.approx(3900.0 / 60 * Z1, rel=2e-3)
    r = real_client.post("/api/v1/recordings", headers=h,
                         data={"channel": "accel_m_s2", "tach_channel": "no_such",
                               "tach_ppr": "4", "asset": "GB-T2"},
                         files={"file": ("tach.csv", csv, "text/csv")})
    assert r.status_code == 422 and "no_such" in r.text
    r = real_client.post("/api/v1/recordings", headers=h,
                         data={"channel": "accel_m_s2", "tach_channel": "tach_V",
                               "asset": "GB-T3"},
                         files={"file": ("tach.csv", csv, "text/csv")})
    assert r.status_code == 422 and "tach_ppr" in r.text


def test_batch_sidecar_with_a_tachometer(settings: Settings, tmp_path: Path) -> None:
    """A batch sidecar's `tach_channel` and `tach_ppr` reach the diagnosis as the form's do:
    the speed comes from the pulses (the sidecar gives no rpm); a `tach_ppr` that is no whole
    number rejects the file with the reason."""
    from app.services.batch import run_batch

    inbox = tmp_path / "inbox"
    inbox.mkdir()
    (inbox / "tach.csv").write_bytes(tach_csv(seconds=1.0, rpm=3900.0))
    (inbox / "tach.json").write_text('{"channel": "accel_m_s2", "tach_channel": "tach_V", '
                                     '"tach_ppr": 4, "torque_nm": 100}')
    (inbox / "bad.csv").write_bytes(tach_csv(seconds=1.0, rpm=3000.0))
    (inbox / "bad.json").write_text('{"tach_channel": "tach_V", "tach_ppr": 2.5}')
    report = run_batch(settings=settings, directory=inbox)
    by_file = {f["file"]: f for f in report["files"]}
    assert by_file["tach.csv"]["status"] == "processed", by_file
    assert by_file["bad.csv"]["status"] == "rejected"
    assert "tach_ppr" in by_file["bad.csv"]["reason"]
    from sqlalchemy import select

    from app.db.models import Diagnosis, RecordingRow
    from app.db.session import session_scope
    with session_scope(settings.database_url) as s:
        rec = s.scalar(select(RecordingRow).where(RecordingRow.filename == "tach.csv"))
        assert rec.rpm is None  # no speed was declared: it is the pulses'
        assert "tach_ppr" not in (rec.meta or {})
        d = s.scalar(select(Diagnosis).where(Diagnosis.recording_id == rec.id)).result
    assert d["speed_source"] == "tachometer"
    assert d["rpm"] == pytest.approx(3900.0, rel=2e-3)
