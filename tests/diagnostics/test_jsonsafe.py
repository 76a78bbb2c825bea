"""The one JSON-safe converter: known answers for every kind of value the analysis returns."""

from __future__ import annotations

import json
import math

import numpy as np

from diagnostics.jsonsafe import json_safe


def test_non_finite_floats_become_null_wherever_they_sit():
    obj = {"a": math.nan, "b": [math.inf, -math.inf, 1.5], "c": (np.float64("nan"),),
           "d": {"e": np.array([1.0, np.nan, np.inf])}, "f": np.float32(np.inf)}
    out = json_safe(obj)
    assert out == {"a": None, "b": [None, None, 1.5], "c": [None],
                   "d": {"e": [1.0, None, None]}, "f": None}
    json.dumps(out, allow_nan=False)  # strict JSON: raises on any NaN/inf left


def test_numpy_values_become_python_values():
    out = json_safe({"i": np.int64(7), "x": np.float32(0.5), "ok": np.bool_(True),
                     "m": np.arange(4).reshape(2, 2), 3: "three"})
    assert out == {"i": 7, "x": 0.5, "ok": True, "m": [[0, 1], [2, 3]], "3": "three"}
    assert type(out["i"]) is int and type(out["x"]) is float and type(out["ok"]) is bool
    assert all(type(v) is int for row in out["m"] for v in row)


def test_plain_json_is_returned_equal():
    obj = {"s": "text", "n": None, "t": True, "l": [1, 2.0, "x"], "d": {"k": -0.0}}
    assert json_safe(obj) == obj
