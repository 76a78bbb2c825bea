"""The residual's feature space: lines a model predicts and the recording lacks."""

from __future__ import annotations

import numpy as np
from numpy.testing import assert_allclose

from diagnostics import residual as rs

FS = 25600.0


def _tone_recording(extra_hz: float | None = None, seed: int = 0) -> np.ndarray:
    t = np.arange(int(2 * FS)) / FS
    x = np.cos(2 * np.pi * 1800 * t) + 0.3 * np.cos(2 * np.pi * 3600 * t)
    if extra_hz is not None:
        x = x + 0.05 * np.cos(2 * np.pi * extra_hz * t)
    return x + 0.01 * np.random.default_rng(seed).normal(size=t.size)


def test_predicted_line_absent_from_the_recording_is_charged():
    rec = _tone_recording()
    model = _tone_recording(extra_hz=437.3, seed=1)  # 437.3 Hz: no combination of 50 / 20 Hz
    sp = rs.design(rec, FS, pinion_hz=50.0, teeth_pinion=36, teeth_wheel=90)
    assert not any(n.startswith("nonsync_43") for n in sp.names)
    ext = rs.with_predicted_lines(sp, rec, [model])
    n = len(sp.names)
    assert ext.names[:n] == sp.names
    # the recording's own features are unchanged in the extended space
    assert_allclose(rs.features(rec, ext)[:n], rs.features(rec, sp), atol=1e-12)
    new = [i for i, nm in enumerate(ext.names) if nm.startswith("nonsync_43")]
    assert len(new) == 1 and abs(ext.hz[new[0]] - 437.3) < 1.0
    # the floor is the recording's noise floor there: the line costs its height above it
    d = rs.features(rec, ext)[new[0]] - rs.features(model, ext)[new[0]]
    assert d < -20.0
    e_base = rs.compare(rs.features(rec, sp), rs.features(model, sp), sp).error
    e_ext = rs.compare(rs.features(rec, ext), rs.features(model, ext), ext).error
    assert e_ext > e_base + 5.0
    # a model without the line costs no more than the noise's scatter in the extended space
    same = _tone_recording(seed=2)
    e_same = rs.compare(rs.features(rec, ext), rs.features(same, ext), ext).error
    assert e_same < 2.0
