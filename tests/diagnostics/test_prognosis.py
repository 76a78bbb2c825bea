"""Prognosis (diagnostics.prognosis): the Archard wear-growth fit and its limit kilometre.

The fast tests run the fit on histories of diagnosis objects whose estimates and intervals
come from a stated noise model (:func:`history`); the real simulation of the same service
history goes through the product's diagnose path in ``test_prognosis_simulated.py`` (slow)
and ``bench/bench_prognosis.py``.

Noise model of an estimate: its 95 % interval width ``W`` is drawn uniformly from
``[0.02, 0.10]`` mm (the usable widths: narrower than the 0.1 mm condition class), the
estimate is the true depth plus a normal error of sigma ``W / 3.92``, the interval is centred
on the estimate, and the condition is the class of the estimate. An unobservable recording
has condition ``unknown`` and the interval [0, 0.4] mm (what the matcher says there), its
point estimate anywhere in it.
"""

from __future__ import annotations

import datetime as dt

import numpy as np
import pytest

from diagnostics.matching import ConditionThresholds
from diagnostics.prognosis import (
    PrognosisRefused,
    SlidingModel,
    WearEstimate,
    cumulative_exposure,
    fit_line,
    prognose,
)
from simulator.params import reference_gearbox

GB = reference_gearbox()
TH = ConditionThresholds()
KM = np.linspace(0.0, 250_000.0, 6)
TORQUES = (548.0, 1800.0, 900.0, 3000.0, 548.0, 1500.0)
T0 = dt.datetime(2025, 1, 1, tzinfo=dt.UTC)
KM_PER_DAY = 700.0


def true_depths(km: np.ndarray, torques: tuple[float, ...], h0: float = 0.05,
                h_end: float = 0.30) -> tuple[np.ndarray, float]:
    """Archard depths along the load history (trapezoid of the recordings' loads), scaled so
    that the depth goes from ``h0`` to ``h_end``; and the coefficient k, mm per (N/m)."""
    m = SlidingModel.from_gearbox(GB)
    x = cumulative_exposure(km, np.array([m.exposure_per_mesh(t) for t in torques]),
                            m.meshes_per_km)
    k = (h_end - h0) / x[-1]
    return h0 + k * x, k


def history(seed: int, *, extra_unobservable: int = 0, km: np.ndarray = KM,
            torques: tuple[float, ...] = TORQUES, widths: tuple[float, float] = (0.02, 0.10),
            depths: np.ndarray | None = None) -> list[WearEstimate]:
    """A service history under the noise model of the module docstring."""
    rng = np.random.default_rng(seed)
    h = true_depths(km, torques)[0] if depths is None else depths
    out = []
    for i, (k, t, w) in enumerate(zip(km, torques, h, strict=True)):
        width = rng.uniform(*widths)
        e = float(np.clip(w + rng.normal(0.0, width / 3.92), 0.0, 0.4))
        out.append(WearEstimate(e, (e - width / 2, e + width / 2), TH.classify(e),
                                T0 + dt.timedelta(days=k / KM_PER_DAY), k, t, i))
    for j in range(extra_unobservable):
        k = float(km[1 + 2 * j] + 10_000.0)
        out.append(WearEstimate(float(rng.uniform(0, 0.4)), (0.0, 0.4), "unknown",
                                T0 + dt.timedelta(days=k / KM_PER_DAY), k, 100.0, 100 + j))
    return out


def test_sliding_model_of_the_reference_gearbox() -> None:
    m = SlidingModel.from_gearbox(GB)
    # 1000 m / (pi 0.92 m) axle revolutions per km, x 90/36 pinion revolutions each
    np.testing.assert_allclose(m.meshes_per_km, 1000 / (np.pi * 0.92) * 2.5, rtol=1e-12)
    a, p, ds = m.contact(1000.0)
    # Hertz: mean pressure x band width = line load; sliding = band width x specific sliding
    np.testing.assert_allclose(p * 2 * a, m.line_load(1000.0), rtol=1e-12)
    np.testing.assert_allclose(p * ds, m.exposure_per_mesh(1000.0), rtol=1e-12)
    assert 0.2 < m.specific_sliding < 2.0
    assert 1e8 < p < 1e9  # a few hundred MPa at 1000 N m: a plausible gear contact
    with pytest.raises(ValueError, match="wheel_diameter_m"):
        SlidingModel.from_gearbox(GB, wheel_diameter_m=0.0)


def test_weighted_fit_matches_the_closed_form() -> None:
    rng = np.random.default_rng(3)
    x = np.linspace(0, 5, 7)
    s = rng.uniform(0.1, 1.0, 7)
    y = 2.0 + 0.5 * x + rng.normal(0, s)
    f = fit_line(x, y, s)
    b, a = np.polyfit(x, y, 1, w=1 / s)
    np.testing.assert_allclose(f.theta, [a, b], rtol=1e-10)


def test_known_answer_noise_free() -> None:
    """Exact estimates: the limit km is the true one; beyond the history the depth grows at
    the mean load of the recordings."""
    h, k = true_depths(KM, TORQUES)
    est = [WearEstimate(float(w), (float(w) - 0.01, float(w) + 0.01), TH.classify(float(w)),
                        T0 + dt.timedelta(days=km / KM_PER_DAY), float(km), t)
           for km, t, w in zip(KM, TORQUES, h, strict=True)]
    m = SlidingModel.from_gearbox(GB)
    out = prognose(est, GB, limit_mm=0.35)
    q_future = np.mean([m.exposure_per_mesh(t) for t in TORQUES])
    true_km = 250_000 + 0.05 / (k * q_future * m.meshes_per_km)
    np.testing.assert_allclose(out["limit_at_km"][1], true_km, rtol=1e-3)
    np.testing.assert_allclose(out["wear_coefficient"], k * 1e-3, rtol=1e-6)
    np.testing.assert_allclose(out["wear_rate_mm_per_1000km"],
                               k * q_future * m.meshes_per_km * 1000, rtol=1e-3)
    assert out["limit_at_km"][0] <= true_km <= out["limit_at_km"][2]
    assert out["limit_mm"] == 0.35 and out["based_on"] == 6 and out["left_out"] == 0
    # the date follows the odometer's 700 km a day
    want = (T0 + dt.timedelta(days=true_km / KM_PER_DAY)).date()
    got = dt.date.fromisoformat(out["limit_at_date"][1])
    assert abs((got - want).days) <= 1


@pytest.mark.parametrize("extra", [0, 2])
def test_acceptance_history(extra: int) -> None:
    """6 recordings 0..250 000 km, Archard 0.05 -> 0.30 mm at varied torques; with 2 extra
    unobservable recordings (left out): the median limit within 15 % of the truth and the
    truth inside the 90 % interval."""
    out = prognose(history(11, extra_unobservable=extra), GB, thresholds=TH)
    true_km = 250_000.0  # the depth reaches the severe threshold 0.30 mm at the last one
    lo, med, hi = out["limit_at_km"]
    assert abs(med - true_km) <= 0.15 * true_km, out["limit_at_km"]
    assert lo <= true_km <= hi
    assert out["limit_mm"] == TH.worn_below
    assert out["based_on"] == 6 and out["left_out"] == extra
    if extra:
        assert out["left_out_reasons"] == {"condition unknown": extra}
    assert set(out) >= {"wear_rate_mm_per_1000km", "wear_coefficient", "limit_mm",
                        "limit_at_km", "limit_at_date", "based_on", "left_out"}
    assert out["limit_at_date"][0] <= out["limit_at_date"][1] <= out["limit_at_date"][2]


def test_interval_covers_and_weighting_matters() -> None:
    """Over many histories under the noise model the 90 % interval covers the truth about
    90 % of the time, and the weighted median is closer to the truth than an unweighted
    fit of the same estimates would be (a history mixing precise and vague estimates)."""
    true_km = 250_000.0
    hits, err = 0, []
    err_flat = []
    for seed in range(120):
        est = history(1000 + seed, widths=(0.005, 0.10))
        out = prognose(est, GB, samples=4000, seed=seed)
        lo, med, hi = out["limit_at_km"]
        hits += lo <= true_km <= hi
        err.append(abs(med - true_km))
        # the same estimates, all given the same interval: the weights switched off
        same = [WearEstimate(e.wear_mm, (e.wear_mm - 0.05, e.wear_mm + 0.05), e.condition,
                             e.recorded_at, e.odometer_km, e.torque_nm) for e in est]
        err_flat.append(abs(prognose(same, GB, samples=4000, seed=seed)["limit_at_km"][1]
                            - true_km))
    assert 0.82 <= hits / 120 <= 0.97, hits
    assert np.median(err) < 0.8 * np.median(err_flat), (np.median(err), np.median(err_flat))


def test_left_out_estimates_are_counted_by_reason() -> None:
    est = history(5)
    est.append(WearEstimate(0.2, (0.05, 0.35), "unknown", T0, 100.0, 500.0))
    est.append(WearEstimate(0.2, (0.12, 0.27), "worn", T0, 200.0, 500.0))  # 0.15 > 0.1
    est.append(WearEstimate(0.2, (0.18, 0.22), "worn", T0 + dt.timedelta(days=3), None, 500.0))
    out = prognose(est, GB)
    assert out["based_on"] == 6 and out["left_out"] == 3
    assert out["left_out_reasons"] == {"condition unknown": 1,
                                       "interval wider than the condition class": 1,
                                       "no odometer_km": 1}


def test_refuses_two_recordings() -> None:
    with pytest.raises(PrognosisRefused, match="2 usable wear estimate"):
        prognose(history(1)[:2], GB)


def test_refuses_flat_series() -> None:
    flat = np.full(6, 0.15)
    with pytest.raises(PrognosisRefused, match="includes zero"):
        prognose(history(2, depths=flat), GB)
    # also a series that shrinks
    with pytest.raises(PrognosisRefused, match="includes zero"):
        prognose(history(2, depths=np.linspace(0.3, 0.05, 6)), GB)


def test_refuses_when_only_unknown_estimates() -> None:
    est = [WearEstimate(0.2, (0.0, 0.4), "unknown", T0 + dt.timedelta(days=i), i * 1e4, 500.0)
           for i in range(8)]
    with pytest.raises(PrognosisRefused, match=r"0 usable .* 8 condition unknown"):
        prognose(est, GB)


def test_against_time_without_odometer() -> None:
    est = [WearEstimate(e.wear_mm, e.interval_mm, e.condition, e.recorded_at, None,
                        e.torque_nm) for e in history(11)]
    out = prognose(est, GB)
    assert out["axis"] == "time" and out["limit_at_km"] == [None, None, None]
    assert out["wear_coefficient"] is None and out["wear_rate_mm_per_1000km"] is None
    want = T0 + dt.timedelta(days=250_000 / KM_PER_DAY)
    lo, med, hi = (dt.date.fromisoformat(d) for d in out["limit_at_date"])
    assert lo <= want.date() <= hi
    assert abs((med - want.date()).days) <= 0.15 * 250_000 / KM_PER_DAY


def test_same_history_same_answer_and_mappings_accepted() -> None:
    est = history(4)
    maps = [{"wear_mm": e.wear_mm, "wear_interval_mm": list(e.interval_mm),
             "condition": e.condition, "recorded_at": e.recorded_at.isoformat(),
             "odometer_km": e.odometer_km, "torque_nm": e.torque_nm} for e in est]
    a, b = prognose(est, GB), prognose(maps, GB)
    assert a["limit_at_km"] == b["limit_at_km"] and a["limit_at_date"] == b["limit_at_date"]


def test_weights_only_uses_unknown_estimates_and_discounts_vague_ones() -> None:
    """``leave_out_unknown=False, max_interval_mm=1``: estimates of condition ``unknown`` (a
    wide interval) are fitted too, weighted by their intervals; a vague outlier barely moves
    the answer."""
    est = [WearEstimate(e.wear_mm, e.interval_mm, "unknown", e.recorded_at, e.odometer_km,
                        e.torque_nm) for e in history(11)]
    with pytest.raises(PrognosisRefused, match="6 condition unknown"):
        prognose(est, GB)
    base = prognose(est, GB, leave_out_unknown=False, max_interval_mm=1.0)
    assert base["based_on"] == 6 and base["left_out"] == 0
    vague = WearEstimate(0.39, (0.0, 0.4), "unknown", T0 + dt.timedelta(days=100), 70_000.0,
                         900.0)
    out = prognose([*est, vague], GB, leave_out_unknown=False, max_interval_mm=1.0)
    assert out["based_on"] == 7
    assert abs(out["limit_at_km"][1] - base["limit_at_km"][1]) < 0.05 * 250_000
    assert abs(out["limit_at_km"][1] - 250_000) <= 0.15 * 250_000
