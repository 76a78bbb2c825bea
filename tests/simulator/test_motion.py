"""Motion classifier: Poincaré clustering, Lyapunov exponent, 0-1 test, on known cases."""

from __future__ import annotations

import numpy as np
import pytest

from simulator import dynamics, excitation, motion, sweeps
from simulator.params import reference_gearbox
from tests.simulator import synthetic as syn


def _run(m, seconds=0.08):
    return dynamics.run(m, seconds=seconds, fs_hz=25600.0)


def test_linear_forced_case_is_period_1():
    r = _run(syn.model(half_clearance_m=0.0, k_var=0.0, te2_um=0.0))
    assert r.motion == "period-1"
    assert r.motion_evidence["period"] == 1
    assert r.motion_evidence["return_distance_1"] < motion.PERIOD_TOL


def test_constructed_period_2_case_is_period_2():
    # linear mesh excited by a transmission error with a half-mesh-frequency component: the
    # excitation repeats every two mesh periods (a two-period table), so must the response
    m = syn.model(half_clearance_m=0.0, k_var=0.0, te2_um=0.0, sub_um=2.0, periods=2)
    r = _run(m)
    assert r.motion == "period-2"
    assert r.motion_evidence["return_distance_1"] > 10 * motion.PERIOD_TOL


def test_light_load_high_speed_backlash_case_is_chaotic_with_positive_exponent():
    # the paper's high-frequency regime: 75 Hz shaft, light load, TE larger than the static
    # deflection, so the teeth separate and impact inside the clearance
    r = _run(syn.model(pinion_hz=75.0), seconds=0.15)
    ev = r.motion_evidence
    assert r.motion == "chaotic"
    assert ev["lyapunov_per_mesh_period"] > 0.05
    assert ev["lyapunov_per_s"] > 0
    assert ev["k01"] > 0.8


def test_lyapunov_exponent_of_a_linear_system_is_its_slowest_decay_rate():
    m = syn.model(half_clearance_m=0.0, k_var=0.0)
    _, rates = dynamics.linear_modes(m)
    lam, _ = motion.lyapunov(m, dynamics.static_state(m), 0.0, dynamics.steps_per_mesh(m),
                             n_periods=1500)
    assert lam == pytest.approx(-np.min(rates), rel=0.03)


def test_detect_period_on_constructed_sequences():
    k = np.arange(60)
    for n in (1, 2, 3, 5):
        px = np.cos(2 * np.pi * k / n) + 0.3 * np.sin(4 * np.pi * k / n)
        got, _ = motion.detect_period(px, np.zeros_like(px), 1.0, 1.0)
        assert got == n
    rng = np.random.default_rng(1)
    got, _ = motion.detect_period(rng.normal(size=60), rng.normal(size=60), 1.0, 1.0)
    assert got == 0
    cls, ev = motion.classify(np.tile([0.0, 1.0, 2.0], 20), np.zeros(60), 1.0, 1.0, None)
    assert (cls, ev["period"]) == ("period-n", 3)


def test_zero_one_test_separates_chaos_from_regular_motion():
    x = np.empty(1000)
    x[0] = 0.3
    for i in range(999):
        x[i + 1] = 3.97 * x[i] * (1 - x[i])  # logistic map, chaotic
    assert motion.zero_one_test(x) > 0.8
    quasi = np.cos(2 * np.pi * 0.5 * (np.sqrt(5) - 1) * np.arange(1000))
    assert motion.zero_one_test(quasi) < 0.2


def test_quasi_periodic_when_no_period_and_no_positive_exponent():
    k = np.arange(300)
    px = np.cos(2 * np.pi * 0.1234567 * k)
    cls, ev = motion.classify(px, np.sin(2 * np.pi * 0.1234567 * k), 1.0, 1.0, -0.01)
    assert cls == "quasi-periodic" and ev["period"] is None
    cls, _ = motion.classify(px, px, 1.0, 1.0, 0.2)
    assert cls == "chaotic"


# the paper-fit values of bench/paper_comparison.py's first search (the file it writes may
# change when the search is rerun; this orbit is pinned to these values)
FIT_66 = {"supports.mesh_damping_ratio": 0.0597, "mesh.half_backlash_um": 25.94,
          "mesh.static_te_mesh_harmonic_1_um": 1.0, "mesh.static_te_mesh_harmonic_2_um": 0.3,
          "wear.shape": "uniform"}  # the paper's wear: a rigid shift of the orbit


@pytest.mark.parametrize("shape", ["uniform", "archard"])
def test_period_scales_do_not_depend_on_the_wear_depth(shape):
    gb = reference_gearbox().replace(**{"wear.shape": shape})
    m0, m4 = (excitation.build(gb, wear_mm=h, rpm=3000.0, torque_nm=500.0) for h in (0.0, 0.4))
    assert m4.half_clearance_m > m0.half_clearance_m  # the dead zone does widen with wear
    assert motion.period_scales(m4) == motion.period_scales(m0)
    assert motion.period_scales(m0)[0] == pytest.approx(40e-6)  # the unworn half-backlash


def test_wear_does_not_turn_an_unchanged_period_2_orbit_into_period_1():
    # paper-fit values, 66.5 Hz: a period-2 orbit whose two section points lie 67 nm apart
    # at every uniform wear depth up to 0.35 mm; with the worn clearance b + h as the unit the
    # classifier called it period-1 from h = 0.05 mm on
    gb = reference_gearbox().replace(**FIT_66)
    r = sweeps.bifurcation(gb, over="wear_mm", values=[0.0, 0.1, 0.3], rpm=60 * 66.5,
                           torque_nm=109.0, periods=120, workers=1)
    assert r.motion == ["period-2"] * 3
    d = [ev["return_distance_1"] for ev in r.evidence]
    np.testing.assert_allclose(d, d[0], rtol=0.01)
    ls, _ = motion.period_scales(excitation.build(gb, rpm=60 * 66.5, torque_nm=109.0))
    assert 40e-9 < d[0] * ls < 100e-9
