"""Shared test fixtures: a derandomised hypothesis profile and the shared-data folders."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, settings

REPO = Path(__file__).resolve().parent.parent
SHARED = Path(os.environ.get("GEARWATCH_SHARED_DIR", REPO.parent / "shared"))
MEASURED = SHARED / "data" / "measured"

settings.register_profile(
    "ci", derandomize=True, max_examples=60, deadline=None,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile(os.environ.get("HYPOTHESIS_PROFILE", "ci"))


@pytest.fixture
def measured_dir() -> Path:
    """``shared/data/measured``; the test skips with a reason when it is absent."""
    if not MEASURED.is_dir():
        pytest.skip(f"measured recordings not found at {MEASURED} (shared/ folder absent)")
    return MEASURED


def measured_file(*parts: str) -> Path:
    """A file under ``shared/data/measured``, or skip with a reason."""
    p = MEASURED.joinpath(*parts)
    if not p.exists():
        pytest.skip(f"measured recording {p} not present (shared/ folder absent)")
    return p
