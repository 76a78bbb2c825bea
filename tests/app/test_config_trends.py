"""Settings names of interfaces.md, and the alarm hysteresis against hand-worked sequences."""

from __future__ import annotations

from pathlib import Path

import pytest

from app.core.config import Settings
from app.services.trends import alarm_levels


def test_settings_names_and_defaults(monkeypatch: pytest.MonkeyPatch, tmp_path: Path) -> None:
    for k in ("DATABASE_URL", "DATA_DIR", "DASK_SCHEDULER", "AUTH", "INBOX_DIR",
              "BATCH_INTERVAL_S", "MAX_UPLOAD_MB"):
        monkeypatch.delenv(f"GEARWATCH_{k}", raising=False)
    monkeypatch.chdir(tmp_path)  # no .env here
    s = Settings()
    assert s.database_url.startswith("sqlite:///") and s.database_url.endswith("var/gearwatch.db")
    assert (s.AUTH, s.INBOX_DIR, s.DASK_SCHEDULER) == ("on", None, None)
    assert (s.BATCH_INTERVAL_S, s.MAX_UPLOAD_MB) == (300.0, 50.0)
    monkeypatch.setenv("GEARWATCH_DATABASE_URL", "postgresql+psycopg://u@h/db")
    monkeypatch.setenv("GEARWATCH_AUTH", "off")
    monkeypatch.setenv("GEARWATCH_INBOX_DIR", str(tmp_path))
    monkeypatch.setenv("GEARWATCH_BATCH_INTERVAL_S", "5")
    monkeypatch.setenv("GEARWATCH_MAX_UPLOAD_MB", "2")
    monkeypatch.setenv("GEARWATCH_DASK_SCHEDULER", "tcp://127.0.0.1:8786")
    s = Settings()
    assert s.database_url == "postgresql+psycopg://u@h/db" and not s.auth_enabled
    assert (s.INBOX_DIR, s.BATCH_INTERVAL_S, s.max_upload_bytes) == (tmp_path, 5.0, 2 * 2**20)
    assert s.DASK_SCHEDULER == "tcp://127.0.0.1:8786"
    monkeypatch.setenv("GEARWATCH_AUTH", "maybe")
    with pytest.raises(ValueError, match="AUTH"):
        Settings()


@pytest.mark.parametrize(("wear", "levels"), [
    ([0.0, 0.1, 0.19], ["normal"] * 3),
    # rises at 0.20, holds down to 0.17, falls below it
    ([0.20, 0.171, 0.17, 0.169], ["warning", "warning", "warning", "normal"]),
    # straight to alarm; holds to 0.27; falls to warning, then to normal
    ([0.35, 0.27, 0.269, 0.2, 0.1], ["alarm", "alarm", "warning", "warning", "normal"]),
    # flicker around the warning threshold does not toggle the level
    ([0.199, 0.201, 0.199, 0.201, 0.18], ["normal"] + ["warning"] * 4),
    # a missing estimate keeps the level
    ([0.31, None, 0.28], ["alarm", "alarm", "alarm"]),
])
def test_alarm_hysteresis(wear: list, levels: list) -> None:
    assert alarm_levels(wear) == levels
