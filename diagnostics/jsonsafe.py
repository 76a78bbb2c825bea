"""The one JSON-safe converter of the project: analysis results to plain JSON types.

Every result that is stored as JSON or sent as JSON (diagnoses, feature summaries, library
rows, calibration results, job results, CLI ``--json`` output, echoed request fields) goes
through :func:`json_safe`, so they all agree on what NaN, infinity and numpy values become.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np


def json_safe(obj: Any) -> Any:
    """A copy of ``obj`` made of JSON types only.

    Mappings become dicts with ``str`` keys, lists/tuples/arrays become lists, numpy scalars
    become Python ``bool``/``int``/``float``, and a non-finite float (NaN, +-inf: not JSON)
    becomes ``None``. Other values (``str``, ``int``, ``None``, ...) are returned as they are.

    Examples
    --------
    >>> json_safe({"rms": np.float64(2.5), "kurtosis": float("nan"), 3: (1, np.inf)})
    {'rms': 2.5, 'kurtosis': None, '3': [1, None]}
    >>> json_safe(np.array([[1.0, np.nan]]))
    [[1.0, None]]
    """
    if isinstance(obj, Mapping):
        return {str(k): json_safe(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        # fast path for the long float lists of spectra and phase planes
        return [v if type(v) is float and math.isfinite(v) else json_safe(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return json_safe(obj.tolist())
    if isinstance(obj, np.generic):
        obj = obj.item()
    if isinstance(obj, float) and not math.isfinite(obj):
        return None
    return obj
