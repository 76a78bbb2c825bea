"""Service settings: one :class:`Settings` read from ``GEARWATCH_*`` environment variables.

Names and defaults follow ``docs/interfaces.md`` (Settings table). Read them through the
cached :func:`get_settings`; tests call ``get_settings.cache_clear()`` after changing the
environment, or override the FastAPI dependency.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path
from typing import Literal

from pydantic import Field, field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

REPO_DIR = Path(__file__).resolve().parents[2]
# Default data directory: `var/` of the checkout (git-ignored), as interfaces.md says.
DEFAULT_DATA_DIR = REPO_DIR / "var"


class Settings(BaseSettings):
    """GearWatch service settings (environment variables ``GEARWATCH_<NAME>``, or ``.env``)."""

    model_config = SettingsConfigDict(env_prefix="GEARWATCH_", env_file=".env",
                                      extra="ignore")

    DATABASE_URL: str = Field(
        default="", description="SQLAlchemy URL: sqlite:///... or postgresql+psycopg://...; "
        "empty = sqlite file gearwatch.db under DATA_DIR")
    DATA_DIR: Path = Field(default=DEFAULT_DATA_DIR,
                           description="where raw recordings, keys and caches live")
    DASK_SCHEDULER: str | None = Field(
        default=None, description="tcp://host:8786 of a Dask scheduler; unset = local pool")
    AUTH: Literal["on", "off"] = Field(default="on", description="API-key authentication")
    INBOX_DIR: Path | None = Field(default=None, description="batch inbox; unset = idle")
    BATCH_INTERVAL_S: float = Field(default=300.0, gt=0, description="seconds between scans")
    MAX_UPLOAD_MB: float = Field(default=50.0, gt=0, description="upload size limit, MB")
    MAX_COLUMNS: int = Field(default=64, ge=1, le=4096, description="most columns (time and "
                             "channels) a recording may have; more is refused before parsing")
    BLOB_COMPRESSION: Literal["none", "zlib"] = Field(
        default="none", description="how uploaded files are stored (both lossless): none is "
        "fastest, zlib a few times smaller on CSV at some CPU time per MB")
    BLOB_STORE: Literal["auto", "database", "files"] = Field(
        default="auto", description="where uploaded files are kept: files under "
        "DATA_DIR/blobs (fast on sqlite), or in the database (one place to back up, and what "
        "several hosts on one PostgreSQL need); auto = files on sqlite, database otherwise")
    SQLITE_SYNCHRONOUS: Literal["FULL", "NORMAL"] = Field(
        default="FULL", description="sqlite's synchronous mode (WAL): FULL fsyncs every "
        "commit, so an acknowledged upload survives a power cut; NORMAL only at checkpoints "
        "(the last commits can be lost on power loss, never corrupted)")
    # per-caller token bucket (app/api/ratelimit.py); 0 = no limit
    RATE_LIMIT_PER_S: float = Field(default=100.0, ge=0, description="sustained requests/s "
                                    "per API key (or client address); 0 = off")
    RATE_LIMIT_BURST: int = Field(default=200, ge=1, description="requests a caller may send "
                                  "at once before the sustained rate applies")
    CALIBRATION_WAIT_S: float = Field(default=120.0, gt=0, le=3600, description="how long "
                                      "POST /api/v1/calibrations waits for the result before "
                                      "answering 202 with the job")
    ANALYSIS_CONCURRENCY: int = Field(default=1, ge=1, le=64, description="uploads analysed "
                                      "at once per server process (CPU-bound; more threads "
                                      "only contend for the GIL); others wait their turn")
    ANALYSIS_MAX_SAMPLES: int = Field(
        default=1 << 19, ge=4096, le=1 << 26, description="samples of a recording the "
        "dashboard analysis (GET /recordings/{id}/analysis) reads: the first this many; "
        "bounds its time and memory on long recordings")
    WORKERS: int = Field(default=1, ge=1, le=64, description="server processes (`gearwatch "
                         "serve --workers`); with more than one, a busy process closes an "
                         "uploading client's connection so its next upload may reach another")
    JOB_WORKERS: int = Field(default=1, ge=1, le=64,
                             description="local worker processes for simulation jobs")
    # condition classes of the wear matcher: healthy < HEALTHY <= early_wear < EARLY
    # <= worn < WORN <= severe, wear depth in mm
    WEAR_HEALTHY_BELOW_MM: float = Field(default=0.1, gt=0, description="healthy below, mm")
    WEAR_EARLY_BELOW_MM: float = Field(default=0.2, gt=0, description="early_wear below, mm")
    WEAR_WORN_BELOW_MM: float = Field(default=0.3, gt=0, description="worn below; severe above")
    WHEEL_DIAMETER_MM: float = Field(
        default=920.0, ge=300, le=2000, description="train wheel (tread) diameter, mm: turns "
        "the odometer's km into axle and pinion revolutions for the wear prognosis")
    REFINE_AFTER_UPLOAD: bool = Field(
        default=True, description="queue a `refine` job after each new upload: the wear "
        "estimate refined with signatures at the recording's operating point")
    LIBRARY_WORKERS: int | None = Field(
        default=None, ge=1, le=256, description="local processes building the reference "
        "library; unset = one per CPU")

    @field_validator("AUTH", mode="before")
    @classmethod
    def _auth_words(cls, v: object) -> object:
        if isinstance(v, bool):
            return "on" if v else "off"
        if isinstance(v, str):
            w = v.strip().lower()
            return {"true": "on", "1": "on", "yes": "on", "false": "off", "0": "off",
                    "no": "off"}.get(w, w)
        return v

    @field_validator("DASK_SCHEDULER", "INBOX_DIR", mode="before")
    @classmethod
    def _empty_is_unset(cls, v: object) -> object:
        return None if isinstance(v, str) and not v.strip() else v

    @property
    def database_url(self) -> str:
        """The effective database URL (the default sqlite file when none is set)."""
        if self.DATABASE_URL:
            return self.DATABASE_URL
        return f"sqlite:///{(Path(self.DATA_DIR) / 'gearwatch.db').resolve()}"

    @property
    def blob_root(self) -> Path:
        """Where file-stored uploads are (app.crud.blobfiles)."""
        return Path(self.DATA_DIR) / "blobs"

    @property
    def blob_dir(self) -> Path | None:
        """Where new uploads are written, or None to keep them in the database."""
        files = self.BLOB_STORE == "files" or (
            self.BLOB_STORE == "auto" and self.database_url.startswith("sqlite"))
        return self.blob_root if files else None

    @property
    def auth_enabled(self) -> bool:
        return self.AUTH == "on"

    @property
    def max_upload_bytes(self) -> int:
        return int(self.MAX_UPLOAD_MB * 1024 * 1024)

    @property
    def admin_key_path(self) -> Path:
        """Where ``gearwatch init`` writes the first admin key (mode 0600)."""
        return Path(self.DATA_DIR) / "admin.key"


@lru_cache(maxsize=1)
def get_settings() -> Settings:
    """The process-wide settings (cached; ``get_settings.cache_clear()`` re-reads them)."""
    return Settings()
