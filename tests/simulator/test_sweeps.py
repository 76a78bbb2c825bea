"""Bifurcation sweeps: parallel runs, progress, statistics."""

from __future__ import annotations

import numpy as np
import pytest
from scipy import stats

from simulator import dynamics, sweeps
from simulator import integrators as ig
from tests.simulator import synthetic as syn


def test_sweep_models_is_deterministic_across_workers_and_reports_progress():
    vals = np.array([45.0, 60.0, 75.0])
    models = [syn.model(pinion_hz=v) for v in vals]
    seen = []
    r2 = sweeps.sweep_models(models, over="shaft_hz", values=vals, periods=40, workers=2,
                             progress=lambda d, n: seen.append((d, n)))
    r1 = sweeps.sweep_models(models, over="shaft_hz", values=vals, periods=40, workers=1)
    assert seen[-1] == (3, 3) and len(seen) == 3
    assert r2.poincare.shape == (3, 40)
    np.testing.assert_array_equal(r1.poincare, r2.poincare)
    assert r1.motion == r2.motion
    np.testing.assert_allclose(r2.mesh_hz, 36 * vals)


def test_sweep_statistics_match_the_recorded_signal():
    m = syn.model(pinion_hz=60.0)
    n_tr, spp, nper = dynamics.transient_periods(m), dynamics.steps_per_mesh(m), 50
    per = 1 / m.mesh_hz
    t_out = n_tr * per + np.arange(nper * spp) * per / spp  # the internal step instants
    raw = dynamics.integrate(m, n_transient=n_tr, n_periods=nper, t_out=t_out, spp=spp)
    a = raw.out[:, 12 + ig.C_ACCEL]
    rms, kurt, p2p = sweeps.stats_features(raw.stats)
    assert rms == pytest.approx(np.sqrt(np.mean(a**2)), rel=1e-9)
    assert kurt == pytest.approx(stats.kurtosis(a, fisher=False), rel=1e-6)
    assert p2p == pytest.approx(np.ptp(a), rel=1e-9)


def test_linear_sweep_is_period_1_everywhere():
    vals = np.array([40.0, 55.0, 70.0])
    models = [syn.model(pinion_hz=v, half_clearance_m=0.0, k_var=0.0) for v in vals]
    r = sweeps.sweep_models(models, over="shaft_hz", values=vals, periods=30)
    assert r.motion == ["period-1"] * 3
    assert np.all(np.ptp(r.poincare, axis=1) < 1e-9)


def test_bifurcation_rejects_bad_arguments():
    from simulator.params import reference_gearbox

    gb = reference_gearbox()
    with pytest.raises(ValueError, match="`over`"):
        sweeps.bifurcation(gb, over="speed", values=[50.0], torque_nm=100.0)
    with pytest.raises(ValueError, match="`rpm`"):
        sweeps.bifurcation(gb, over="wear_mm", values=[0.1], torque_nm=100.0)
    with pytest.raises(ValueError, match="`values`"):
        sweeps.bifurcation(gb, over="shaft_hz", values=[], torque_nm=100.0)


def test_wear_sweep_on_the_reference_gearbox():
    from simulator.params import reference_gearbox

    uniform = reference_gearbox().replace(**{"wear.shape": "uniform"})  # the paper's wear
    r = sweeps.bifurcation(uniform, over="wear_mm", values=[0.0, 0.3], rpm=3000.0,
                           torque_nm=2000.0, periods=20, workers=1)
    assert r.over == "wear_mm" and r.poincare.shape == (2, 20)
    # a heavy load keeps the teeth in contact: period-1, and the clearance b + h never matters
    assert r.motion == ["period-1", "period-1"]
    assert np.all(r.rms > 0)


def test_transient_rule_follows_the_slowest_decay_rate():
    m = syn.model()
    _, rates = dynamics.linear_modes(m)
    expected = np.log(dynamics.TRANSIENT_DECAY_FACTOR) / rates.min() * m.mesh_hz
    assert dynamics.transient_periods(m) == int(np.ceil(expected))
    slower = syn.model(zeta_b=0.02)  # half the bearing damping: about twice the periods
    assert dynamics.transient_periods(slower) > 1.6 * dynamics.transient_periods(m)
