"""What the service stores as JSON is strict JSON: no NaN/inf, no numpy values."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest

from app.services import analysis, ingest
from tests.app.fake_analysis import sine_csv


def test_a_diagnosis_with_nan_and_inf_is_stored_as_null(fake: None,
                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    def diagnose(recording, **_kw):
        return {"wear_mm": np.float64("nan"), "mesh_hz": 2628.0,
                "features": {"kurtosis": math.inf, "crest_factor": np.float32(1.5),
                             "bands": np.array([1.0, -np.inf])}}

    monkeypatch.setattr(analysis, "diagnose", diagnose)
    out = ingest.analyse(sine_csv(1.0), filename="r.csv", params=ingest.IngestParams(),
                         geometry=None)
    d = out.diagnosis
    json.dumps(d, allow_nan=False)  # raises on NaN/inf
    assert d["wear_mm"] is None and d["features"]["kurtosis"] is None
    assert d["features"]["crest_factor"] == 1.5 and type(d["features"]["crest_factor"]) is float
    assert d["features"]["bands"] == [1.0, None]
