"""The matching math on a synthetic library whose answer is known (no simulator involved)."""

from __future__ import annotations

import warnings
from dataclasses import replace as dataclass_replace

import numpy as np
import pytest

from diagnostics.library import LibraryGrid
from diagnostics.matching import (
    Baseline,
    ConditionThresholds,
    LibraryMatcher,
    MatchSettings,
    OperatingPoint,
    condition_of,
)
from simulator.errors import ExtrapolationWarning
from tests.diagnostics import synthetic_library as syn


@pytest.fixture(scope="module")
def lib():
    return syn.make_library()


@pytest.fixture(scope="module")
def matcher(lib):
    return LibraryMatcher(lib)


def _cases(rng, torques, n):
    wears = (0.07, 0.17, 0.26, 0.33)
    return [(wears[c % 4], float(rng.uniform(42, 78)), float(rng.choice(torques)))
            for c in range(n)]


def test_condition_thresholds_classify_the_boundaries():
    th = ConditionThresholds()
    assert [th.classify(h) for h in (0.0, 0.0999, 0.1, 0.1999, 0.2, 0.2999, 0.3, 0.4)] == [
        "healthy", "healthy", "early_wear", "early_wear", "worn", "worn", "severe", "severe"]
    custom = ConditionThresholds(0.05, 0.15, 0.25)
    assert condition_of(0.27, custom) == "severe"
    with pytest.raises(ValueError, match="`thresholds`"):
        ConditionThresholds(0.2, 0.1, 0.3)
    with pytest.raises(ValueError, match="`wear_mm`"):
        condition_of(-0.1)


def test_noise_free_grid_point_is_recovered_exactly(lib):
    # the library's own realisation mean at a grid point is the best match: the estimate is
    # that node's wear
    m = LibraryMatcher(lib)
    i, j, k = 4, 2, 0
    mean = np.exp(np.log(lib.samples[i, j, k]).mean(axis=0))
    res = m(dict(zip(syn.NAMES, mean, strict=True)),
            {"pinion_hz": lib.grid.shaft_hz[j], "torque_nm": lib.grid.torque_nm[k]})
    assert res["wear_mm"] == pytest.approx(lib.grid.wear_mm[i], abs=0.006)
    lo, hi = res["wear_interval_mm"]
    assert lo <= lib.grid.wear_mm[i] <= hi


def test_off_grid_cases_coverage_and_light_load_accuracy(matcher):
    rng = np.random.default_rng(7)
    cases = _cases(rng, [120.0, 200.0, 450.0, 800.0, 2000.0], 50)
    covered = 0
    for h, s, t in cases:
        res = matcher(syn.draw(h, s, t, rng), {"pinion_hz": s, "torque_nm": t})
        lo, hi = res["wear_interval_mm"]
        covered += lo <= h <= hi
    assert covered / len(cases) >= 0.9
    # where the synthetic features are sensitive (g >= 0.4: wear moves log rms by >= 0.08
    # per 0.05 mm against a scatter of 0.04) the point estimate is within 0.05 mm
    light = _cases(rng, [110.0, 170.0, 240.0], 40)
    close = sum(abs(matcher(syn.draw(h, s, t, rng), {"pinion_hz": s, "torque_nm": t})["wear_mm"]
                    - h) <= 0.05 for h, s, t in light)
    assert close / len(light) >= 0.9


def test_high_load_interval_is_wide_and_condition_unknown(matcher):
    rng = np.random.default_rng(3)
    widths_low, widths_high = [], []
    for h, s, t in _cases(rng, [2500.0], 12):
        res = matcher(syn.draw(h, s, t, rng), {"pinion_hz": s, "torque_nm": t})
        widths_high.append(np.diff(res["wear_interval_mm"])[0])
        assert res["condition"] in ("unknown", syn_condition(res)), res
    for h, s, t in _cases(rng, [150.0], 12):
        res = matcher(syn.draw(h, s, t, rng), {"pinion_hz": s, "torque_nm": t})
        widths_low.append(np.diff(res["wear_interval_mm"])[0])
    # sensitivity falls 17x from 150 to 2500 N m: the interval must say so
    assert np.median(widths_high) > 0.25
    assert np.median(widths_high) > 3 * np.median(widths_low)


def syn_condition(res):
    return ConditionThresholds().classify(res["wear_mm"])


def test_healthy_never_severe_nor_the_reverse(matcher):
    rng = np.random.default_rng(11)
    for t in (100.0, 400.0, 1500.0, 3000.0):
        for _ in range(5):
            s = float(rng.uniform(40, 80))
            healthy = matcher(syn.draw(0.02, s, t, rng), {"pinion_hz": s, "torque_nm": t})
            severe = matcher(syn.draw(0.37, s, t, rng), {"pinion_hz": s, "torque_nm": t})
            assert healthy["condition"] != "severe"
            assert severe["condition"] != "healthy"


def test_posterior_is_normalised_and_probabilities_sum_to_one(matcher):
    rng = np.random.default_rng(5)
    res = matcher(syn.draw(0.2, 55.0, 300.0, rng), {"rpm": 3300.0, "torque_nm": 300.0})
    post = res["posterior"]
    w = np.array(post["wear_mm"])
    d = np.array(post["density"])
    assert np.trapezoid(d, w) == pytest.approx(1.0, rel=0.05)
    assert sum(res["condition_probabilities"].values()) == pytest.approx(1.0, abs=1e-6)
    assert res["interval_level"] == 0.95


def test_wider_level_gives_wider_interval(lib):
    rng = np.random.default_rng(9)
    obs = syn.draw(0.17, 63.0, 250.0, rng)
    op = {"pinion_hz": 63.0, "torque_nm": 250.0}
    narrow = LibraryMatcher(lib, settings=MatchSettings(interval_level=0.6))(obs, op)
    wide = LibraryMatcher(lib, settings=MatchSettings(interval_level=0.99))(obs, op)
    assert np.diff(wide["wear_interval_mm"])[0] > np.diff(narrow["wear_interval_mm"])[0]


def test_unknown_torque_is_marginalised(matcher):
    rng = np.random.default_rng(21)
    cases = _cases(rng, [150.0, 250.0], 20)
    covered = 0
    for h, s, t in cases:
        res = matcher(syn.draw(h, s, t, rng), {"pinion_hz": s})
        lo, hi = res["wear_interval_mm"]
        covered += lo <= h <= hi
    assert covered / len(cases) >= 0.85
    # a torque wrongly given as 3000 N m (where nothing depends on wear) gives a wide interval,
    # the marginal over torque does not
    obs = syn.draw(0.17, 47.0, 150.0, rng)
    wrong = matcher(obs, {"pinion_hz": 47.0, "torque_nm": 3000.0})
    marginal = matcher(obs, {"pinion_hz": 47.0})
    assert np.diff(marginal["wear_interval_mm"])[0] < np.diff(wrong["wear_interval_mm"])[0]


def test_baseline_cancels_an_unknown_transfer_path_gain(lib):
    rng = np.random.default_rng(13)
    gain = 3.0  # the real sensor reads 3x what the model predicts
    base_op = {"pinion_hz": 52.0, "torque_nm": 180.0}
    base = Baseline.from_features(syn.draw(0.0, 52.0, 180.0, rng, gain=gain), base_op)
    plain = LibraryMatcher(lib, features=("rms", "peak_to_peak"))
    rel = LibraryMatcher(lib, features=("rms", "peak_to_peak"), baseline=base)
    errs_plain, errs_rel = [], []
    for h, s, t in _cases(rng, [150.0, 250.0], 12):
        obs = syn.draw(h, s, t, rng, gain=gain)
        op = {"pinion_hz": s, "torque_nm": t}
        errs_plain.append(abs(plain(obs, op)["wear_mm"] - h))
        r = rel(obs, op)
        assert r["relative_to_baseline"] is True
        errs_rel.append(abs(r["wear_mm"] - h))
    assert np.median(errs_rel) < 0.05
    assert np.median(errs_plain) > 2 * np.median(errs_rel)


def test_with_baseline_equals_a_baseline_matcher_and_leaves_the_original_alone(lib):
    """The service keeps one matcher per library and derives each asset's baseline matcher
    from it: same answers as a matcher built with the baseline, and the shared one (its
    factor cache warm before and after) still answers without the baseline."""
    rng = np.random.default_rng(21)
    base = Baseline.from_features(syn.draw(0.0, 52.0, 180.0, rng, gain=3.0),
                                  {"pinion_hz": 52.0, "torque_nm": 180.0})
    shared = LibraryMatcher(lib, features=("rms", "peak_to_peak"))
    built = LibraryMatcher(lib, features=("rms", "peak_to_peak"), baseline=base)
    obs, op = syn.draw(0.2, 47.0, 150.0, rng, gain=3.0), {"pinion_hz": 47.0, "torque_nm": 150.0}
    before = shared(obs, op)
    derived = shared.with_baseline(base)
    r = derived(obs, op)
    assert r["relative_to_baseline"] is True
    assert r["wear_mm"] == pytest.approx(built(obs, op)["wear_mm"])
    assert r["wear_interval_mm"] == pytest.approx(built(obs, op)["wear_interval_mm"])
    after = shared(obs, op)
    assert after["relative_to_baseline"] is False
    assert after["wear_mm"] == before["wear_mm"] and after["wear_mm"] != r["wear_mm"]
    with pytest.raises(ValueError, match="`baseline` must be a Baseline"):
        shared.with_baseline({"rms": 1.0})


def test_outside_the_grid_warns_and_says_so(matcher):
    rng = np.random.default_rng(2)
    with pytest.warns(ExtrapolationWarning, match="outside the library"):
        res = matcher(syn.draw(0.1, 95.0, 200.0, rng), {"pinion_hz": 95.0, "torque_nm": 200.0})
    assert res["extrapolated"] is True
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert matcher(syn.draw(0.1, 60.0, 200.0, rng),
                       {"rpm": 3600.0, "torque_nm": 200.0})["extrapolated"] is False


def test_missing_features_are_skipped_and_none_raises(matcher):
    rng = np.random.default_rng(4)
    obs = syn.draw(0.26, 60.0, 150.0, rng)
    obs.pop("fm4")
    res = matcher({"features": obs}, {"pinion_hz": 60.0, "torque_nm": 150.0})
    assert "fm4" not in res["features_used"] and "rms" in res["features_used"]
    with pytest.raises(ValueError, match="`features`"):
        matcher({"unrelated": 1.0}, {"pinion_hz": 60.0, "torque_nm": 150.0})


def test_operating_point_validation():
    assert OperatingPoint.parse({"rpm": 4380}).shaft_hz == pytest.approx(73.0)
    with pytest.raises(ValueError, match="`operating_point`"):
        OperatingPoint.parse({"torque_nm": 100})
    with pytest.raises(ValueError, match="`torque_nm`"):
        OperatingPoint.parse({"rpm": 3000, "torque_nm": -1})


def test_motion_class_comes_from_the_library(lib):
    m = LibraryMatcher(lib)
    rng = np.random.default_rng(8)
    res = m(syn.draw(0.35, 40.0, 100.0, rng), {"pinion_hz": 40.0, "torque_nm": 100.0})
    assert res["motion_library"] == "period-2"


def test_single_torque_level_library_works():
    grid = LibraryGrid(tuple(np.linspace(0, 0.4, 9)), (40.0, 60.0, 80.0), (200.0,))
    lib = syn.make_library(grid)
    rng = np.random.default_rng(6)
    res = LibraryMatcher(lib)(syn.draw(0.17, 50.0, 200.0, rng),
                              {"pinion_hz": 50.0, "torque_nm": 200.0})
    assert abs(res["wear_mm"] - 0.17) < 0.06


def test_temperature_is_calibrated_on_held_out_realisations(lib, matcher):
    cal = matcher.calibration()
    # every realisation of the 7 interior wear levels and of the 3 interior speeds
    nw, ns, nt = lib.grid.shape
    nr = lib.samples.shape[3]
    assert cal["held_out"] == (nw - 2) * ns * nt * nr + (ns - 2) * nw * nt * nr
    t = cal["temperature"]
    assert t >= 1.0 and cal["coverage"][f"{t:g}"] >= matcher.settings.interval_level
    # coverage cannot fall as the temperature rises (wider posteriors)
    cov = list(cal["coverage"].values())
    assert all(b >= a - 1e-9 for a, b in zip(cov, cov[1:], strict=False))
    res = matcher(syn.draw(0.2, 55.0, 300.0, np.random.default_rng(1)),
                  {"pinion_hz": 55.0, "torque_nm": 300.0})
    assert res["temperature"] == t
    off = LibraryMatcher(lib, settings=MatchSettings(calibrate=False))
    assert off.calibration()["temperature"] == 1.0


def test_features_that_ignore_wear_give_a_wide_interval_and_unknown():
    # a library whose features are pure scatter, independent of wear (as uniform wear is in
    # a chaotic response): the node means scatter from level to level by chance, which must
    # not be read as wear information
    lib = syn.make_library()
    rng = np.random.default_rng(17)
    lib.samples[:] = np.exp(rng.normal(1.0, 0.05, size=lib.samples.shape))
    m = LibraryMatcher(lib)
    widths, conds = [], []
    for _ in range(3):
        obs = dict(zip(syn.NAMES, np.exp(rng.normal(1.0, 0.05, size=4)).tolist(), strict=True))
        res = m(obs, {"pinion_hz": 55.0, "torque_nm": 300.0})
        widths.append(np.diff(res["wear_interval_mm"])[0])
        conds.append(res["condition"])
    assert min(widths) > 0.3
    assert set(conds) == {"unknown"}


def _gaussian_ll(matcher, centre, sd):
    w = matcher._fine
    return -0.5 * ((w - centre) / sd) ** 2


def test_condition_is_the_estimates_class_unless_the_interval_is_wider_than_two_classes(
        matcher):
    op = OperatingPoint(60.0, 300.0)
    use = np.ones(len(matcher.feature_names), bool)
    # a 0.14 mm interval centred at 0.25 mm reaches from early_wear to severe: the width says
    # the wear is known to within 1.4 class widths, so the estimate's class stands (with the
    # probability of every class beside it)
    res = matcher._summarise(_gaussian_ll(matcher, 0.25, 0.036), op, use, False)
    lo, hi = res["wear_interval_mm"]
    assert lo < 0.2 and hi > 0.3 and hi - lo < 0.2
    assert res["condition"] == "worn"
    probs = res["condition_probabilities"]
    assert max(probs, key=probs.get) == "worn" and probs["early_wear"] > 0.01
    # wider than two classes: unknown, wherever it falls
    res = matcher._summarise(_gaussian_ll(matcher, 0.15, 0.06), op, use, False)
    assert np.diff(res["wear_interval_mm"])[0] > 0.2 and res["condition"] == "unknown"
    # healthy <-> severe in one interval (two modes): unknown
    w = matcher._fine
    two = np.logaddexp(-0.5 * ((w - 0.05) / 0.01) ** 2, -0.5 * ((w - 0.35) / 0.01) ** 2)
    assert matcher._summarise(two, op, use, False)["condition"] == "unknown"


def test_point_estimate_is_the_posterior_median_not_a_narrow_spike(matcher):
    # a tall narrow spike at 0.05 mm holding a fifth of the mass beside a broad bump at
    # 0.17 mm holding the rest: the maximum sits on the spike, the median in the bump
    op = OperatingPoint(60.0, 300.0)
    use = np.ones(len(matcher.feature_names), bool)
    w = matcher._fine
    spike, bump = 0.002, 0.02
    ll = np.logaddexp(np.log(0.2 / spike) - 0.5 * ((w - 0.05) / spike) ** 2,
                      np.log(0.8 / bump) - 0.5 * ((w - 0.17) / bump) ** 2)
    p = np.exp(ll - ll.max())
    median = w[np.searchsorted(np.cumsum(p / p.sum()), 0.5)]
    res = matcher._summarise(ll, op, use, False)
    assert res["wear_mm"] == pytest.approx(median, abs=1e-9)
    assert 0.15 < res["wear_mm"] < 0.17 and res["condition"] == "early_wear"
    lo, hi = res["wear_interval_mm"]
    assert lo <= res["wear_mm"] <= hi
    mode = LibraryMatcher(matcher.library, settings=MatchSettings(point_estimate="mode"))
    res_mode = mode._summarise(ll, op, use, False)
    assert res_mode["wear_mm"] == pytest.approx(0.05, abs=0.003)
    assert res_mode["condition"] == "healthy"
    with pytest.raises(ValueError, match="`point_estimate`"):
        MatchSettings(point_estimate="mean")


def test_class_width_is_the_narrowest_bounded_class():
    assert ConditionThresholds().class_width() == pytest.approx(0.1)
    assert ConditionThresholds(0.05, 0.2, 0.3).class_width() == pytest.approx(0.05)


def test_unknown_torque_calibration_holds_out_the_interior_torque_levels(lib):
    m = LibraryMatcher(lib)
    cal = m.unknown_torque_calibration()
    nw, ns, nt = lib.grid.shape
    assert cal["held_out"] == nw * ns * (nt - 2) * lib.samples.shape[3]
    assert cal["temperature"] in MatchSettings().calibration_levels
    # the pooled pick is the first temperature whose held-out coverage reaches the interval
    # level; the one taken covers every held-out torque level
    cover = cal["coverage"]
    pooled = cal["pooled_temperature"]
    below = [t for t in MatchSettings().calibration_levels if t < pooled]
    assert cover[f"{pooled:g}"] >= 0.95 or pooled == 8.0
    assert all(cover[f"{t:g}"] < 0.95 for t in below)
    assert set(cal["per_level"]) == {f"{t:g}" for t in lib.grid.torque_nm[1:-1]}
    assert cal["temperature"] == max(pooled, *cal["per_level"].values())
    # the temperature of a torque-unknown match is the larger one; a torque-known one is not
    # affected
    hot = LibraryMatcher(lib, settings=MatchSettings(temperature=1.0,
                                                     unknown_torque_temperature=3.0))
    obs = syn.draw(0.17, 47.0, 150.0, np.random.default_rng(5))
    assert hot(obs, {"pinion_hz": 47.0})["temperature"] == 3.0
    assert hot(obs, {"pinion_hz": 47.0, "torque_nm": 150.0})["temperature"] == 1.0
    two = LibraryMatcher(syn.make_library(LibraryGrid((0.0, 0.2, 0.4), (50.0,),
                                                      (100.0, 3000.0)), realisations=3))
    with pytest.raises(ValueError, match="3 torque levels"):
        two.unknown_torque_calibration()


def test_torque_unknown_match_reports_a_posterior_over_torque(matcher):
    rng = np.random.default_rng(8)
    obs = syn.draw(0.2, 55.0, 300.0, rng)
    res = matcher(obs, {"pinion_hz": 55.0})
    tp = res["torque_posterior"]
    assert len(tp["torque_nm"]) == len(tp["probability"]) == 10  # 3 sub-steps x 3 cells + 1
    assert sum(tp["probability"]) == pytest.approx(1.0, abs=1e-3)
    assert tp["most_probable_nm"] in tp["torque_nm"]
    assert "torque_posterior" not in matcher(obs, {"pinion_hz": 55.0, "torque_nm": 300.0})


def _one_node_library(curve, scatter: float, seed: int = 3, realisations: int = 2):
    """One (speed, torque) node, 9 wear levels, three features following ``curve(h)`` (log
    scale) with Gaussian realisation scatter ``scatter``."""
    from diagnostics.library import Library

    grid = LibraryGrid(tuple(np.linspace(0, 0.4, 9)), (60.0,), (1000.0,))
    rng = np.random.default_rng(seed)
    mu = np.array([curve(h) for h in grid.wear_mm])  # (nw, 3)
    samples = np.exp(mu[:, None, None, None, :] + rng.normal(
        0, scatter, size=(9, 1, 1, realisations, 3)))
    return Library(key=f"one-node-{seed}", grid=grid, feature_names=("rms", "kurtosis", "fm4"),
                   samples=samples, motion=np.full(grid.shape, "period-1"),
                   features=[{} for _ in grid.points()], meta={})


def _sigmoid_curve(h: float) -> np.ndarray:
    # a deterministic response whose features change steeply about 0.2 mm (a contact regime
    # changing with wear): smooth, but no cubic in wear follows it
    return np.array([1.0 + 0.6 * np.tanh((h - 0.2) / 0.04), 0.5 + 0.3 * np.tanh((h - 0.21) / 0.05),
                     0.2 + 0.4 * h])


def test_a_precise_response_no_cubic_follows_is_not_biased():
    # on the matcher before the cross-validated wear model (a cubic everywhere) the recording
    # between two levels is pulled by the cubic's misfit of the level means
    lib = _one_node_library(_sigmoid_curve, scatter=0.004)
    op = {"pinion_hz": 60.0, "torque_nm": 1000.0}
    rng = np.random.default_rng(11)
    errs = {"cv": [], "polynomial": []}
    for trend in errs:
        m = LibraryMatcher(lib, settings=MatchSettings(trend=trend, temperature=1.5))
        for h in (0.16, 0.17, 0.18, 0.22, 0.235, 0.26):
            x = np.exp(_sigmoid_curve(h) + rng.normal(0, 0.004, 3))
            errs[trend].append(m(dict(zip(("rms", "kurtosis", "fm4"), x, strict=True)), op)
                               ["wear_mm"] - h)
    assert np.mean(np.abs(errs["cv"])) < 0.01
    assert np.mean(np.abs(errs["polynomial"])) > 0.02


def test_a_scattering_response_keeps_a_smooth_trend_and_its_spread():
    # level means that scatter from level to level (a chaotic response): the cross-validation
    # keeps a polynomial, whose spread covers the scatter; a recording between levels is
    # covered by its interval
    lib = _one_node_library(lambda h: np.array([1.0 + 2.0 * h, 0.5 + h, 0.2 + 0.4 * h]),
                            scatter=0.08, seed=5)
    m = LibraryMatcher(lib, settings=MatchSettings(trend="cv", temperature=1.5))
    rng = np.random.default_rng(2)
    covered = []
    for h in np.linspace(0.03, 0.37, 24):
        x = np.exp(np.array([1.0 + 2.0 * h, 0.5 + h, 0.2 + 0.4 * h]) + rng.normal(0, 0.08, 3))
        lo, hi = m(dict(zip(("rms", "kurtosis", "fm4"), x, strict=True)),
                   {"pinion_hz": 60.0, "torque_nm": 1000.0})["wear_interval_mm"]
        covered.append(lo <= h <= hi)
    assert np.mean(covered) >= 0.85


def test_trend_settings_are_validated():
    with pytest.raises(ValueError, match="`trend`"):
        MatchSettings(trend="spline")
    with pytest.raises(ValueError, match="`cv_spread_scale`"):
        MatchSettings(cv_spread_scale=-1.0)
    with pytest.raises(ValueError, match="`trend_degree_max`"):
        MatchSettings(trend_degree_max=0)


def test_unknown_torque_temperature_covers_every_held_out_torque_level():
    # a library whose features change regime at one heavy torque level: interpolating over it
    # (that level held out) errs there alone; pooled over the levels the light ones' coverage
    # hides it, the every-level rule does not
    tq = tuple(float(t) for t in np.round(np.geomspace(100, 3000, 7), 3))
    grid = LibraryGrid(tuple(np.linspace(0, 0.4, 9)), (60.0,), tq)
    base = syn.make_library(grid, realisations=2, seed=4)
    samples = base.samples.copy()
    wear = np.asarray(grid.wear_mm)
    samples[:, 0, 5, :, :2] *= np.exp(0.25 * wear)[:, None, None]  # at 1702 N m only
    lib = dataclass_replace(base, samples=samples, key="regime-at-1702")
    every = LibraryMatcher(lib).unknown_torque_calibration()
    pooled = LibraryMatcher(lib, settings=MatchSettings(unknown_torque_rule="pooled")
                            ).unknown_torque_calibration()
    assert pooled["temperature"] == pooled["pooled_temperature"]
    assert every["per_level"]["1701.9"] > pooled["temperature"]
    assert every["temperature"] == max(every["per_level"].values())
    with pytest.raises(ValueError, match="`unknown_torque_rule`"):
        MatchSettings(unknown_torque_rule="mean")
