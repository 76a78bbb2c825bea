"""Off-line-of-action translations x_p, x_g and the sensor direction, against known answers.

The paper's 6-DOF model (Eq. 1-3, 12 states) is the special case: without a friction force the
new coordinates are absent and nothing the paper model computes changes.
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
import pytest
from numpy.testing import assert_allclose, assert_array_equal

from simulator import dynamics, excitation, kernel
from simulator import effects as fx
from simulator.kernel_params import param_vector
from simulator.params import gearbox_from_dict, reference_gearbox

GB = reference_gearbox()
RPM, TORQUE = 3000.0, 1200.0


def _model(gb=GB, ext_cols=None, rows=64):
    """The reference model with a constant external table of 8 columns (``ext_cols``)."""
    m = excitation.build(gb, rpm=RPM, torque_nm=TORQUE)
    if ext_cols is None:
        return m
    ext = np.tile(np.asarray(ext_cols, dtype=float), (rows, 1))
    return replace(m, ext=ext, ext_hz=1.0)


def test_static_deflection_under_a_constant_friction_force_is_f_over_k():
    k_x = 4.0e8  # the optional [supports] key, different from the transverse 6e8
    gb = GB.replace(**{"supports.bearing_stiffness_off_loa_n_m": k_x})
    f_p, f_g = 250.0, -250.0
    m = _model(gb, [0, 0, 0, 0, 0, 0, f_p, f_g])
    assert m.off_loa and m.n_state == 16
    n_per = int(0.3 * m.mesh_hz)  # the slower (wheel) bearing mode, zeta 0.04, decays e^-20
    raw = dynamics.integrate(m, n_transient=n_per, n_periods=1, t_out=np.zeros(0))
    assert_allclose(raw.x_end[12:14], [f_p / k_x, f_g / k_x], rtol=1e-6)
    assert_allclose(raw.x_end[14:16], 0.0, atol=1e-9)


def test_off_loa_mode_frequency_is_sqrt_k_over_m():
    gb = GB.replace(**{"supports.bearing_damping_ratio": 0.0})
    m = _model(gb, np.zeros(8))
    k_x = m.off_loa_bearings()[0]
    f_n = math.sqrt(k_x / m.mass_pinion_kg) / (2 * math.pi)
    assert any(abs(f - f_n) < 1e-6 * f_n for f in dynamics.linear_modes(m)[0])
    x0 = dynamics.static_state(m)
    x0[12] = 1e-6
    fs = 200.0 * f_n
    n_per = int(math.ceil(0.2 * m.mesh_hz))
    t_out = np.arange(int(0.2 * fs)) / fs
    raw = dynamics.integrate(m, n_transient=0, n_periods=n_per, t_out=t_out, x0=x0)
    xp = raw.out[:, 12]
    up = np.nonzero((xp[:-1] < 0) & (xp[1:] >= 0))[0]  # upward zero crossings, interpolated
    tc = t_out[up] - xp[up] / (xp[up + 1] - xp[up]) / fs
    f_meas = (tc.size - 1) / (tc[-1] - tc[0])
    assert f_meas == pytest.approx(f_n, rel=0.01)
    assert np.max(np.abs(xp)) == pytest.approx(1e-6, rel=1e-3)  # undamped: no decay


def test_without_friction_the_paper_model_has_twelve_states():
    r = fx.simulate_raw(GB, rpm=RPM, torque_nm=TORQUE, seconds=0.02,
                        effects={"bearing_defect": {"force_n": 300.0}})[1]
    assert not r.off_loa and r.n_state == 12 and r.ext.shape[1] == 6
    s = dynamics.simulate(GB, rpm=RPM, torque_nm=TORQUE, seconds=0.01)
    assert s.states.shape[1] == 12 and not s.model.off_loa


def test_friction_force_does_not_feed_back_into_the_line_of_action_dynamics():
    """The x forces change only x_p, x_g: the 12 paper states and the line-of-action channel
    are bit-identical to a run with the friction moments alone."""
    m, _ = fx.build_model(GB, rpm=RPM, torque_nm=TORQUE, effects={"tooth_friction": {"mu": 0.1}},
                          seconds=0.03)
    assert m.off_loa and np.ptp(m.ext[:, 6]) > 10.0
    m6 = replace(m, ext=np.ascontiguousarray(m.ext[:, :6]))
    r16 = dynamics.run(m, seconds=0.03, classify=False)
    r12 = dynamics.run(m6, seconds=0.03, classify=False)
    assert r16.states.shape[1] == 16 and r12.states.shape[1] == 12
    assert_array_equal(r16.states[:, :12], r12.states)
    assert_array_equal(r16.accel_m_s2, r12.accel_m_s2)
    assert np.ptp(r16.states[:, 12]) > 0  # the friction force does move the pinion


def test_zero_friction_leaves_the_new_coordinates_at_rest():
    m, _ = fx.build_model(GB, rpm=RPM, torque_nm=TORQUE, effects={"tooth_friction": {"mu": 0.0}},
                          seconds=0.02)
    r = dynamics.run(m, seconds=0.02, classify=False)
    assert_array_equal(r.states[:, 12:], 0.0)
    r0 = dynamics.run(excitation.build(GB, rpm=RPM, torque_nm=TORQUE), seconds=0.02,
                      classify=False)
    assert_array_equal(r.states[:, :12], r0.states)
    assert_array_equal(r.accel_m_s2, r0.accel_m_s2)


@pytest.mark.parametrize("angle", [30.0, -45.0, 90.0])
def test_sensor_reads_cos_of_the_loa_channel_plus_sin_of_the_off_loa_force(angle):
    eff = {"tooth_friction": {"mu": 0.1}}
    gb = GB.replace(**{"measurement.sensor_direction_deg": angle})
    m0, _ = fx.build_model(GB, rpm=RPM, torque_nm=TORQUE, effects=eff, seconds=0.03)
    m, _ = fx.build_model(gb, rpm=RPM, torque_nm=TORQUE, effects=eff, seconds=0.03)
    assert m.sensor_direction_deg == angle
    loa = dynamics.run(m0, seconds=0.03, classify=False).accel_m_s2
    r = dynamics.run(m, seconds=0.03, classify=False)
    kpx, _, cpx, _ = m.off_loa_bearings()
    off = (kpx * r.states[:, 12] + cpx * r.states[:, 14]) / m.housing_mass_kg
    a = math.radians(angle)
    assert_allclose(r.accel_m_s2, math.cos(a) * loa + math.sin(a) * off,
                    rtol=1e-12, atol=1e-12 * np.max(np.abs(loa)))
    assert np.std(off) > 1e-3 * np.std(loa)  # present (small on the helical pair: section 2)


def test_sensor_direction_without_friction_scales_the_loa_channel():
    gb = GB.replace(**{"measurement.sensor_direction_deg": 60.0})
    a = dynamics.simulate(gb, rpm=RPM, torque_nm=TORQUE, seconds=0.01).accel_m_s2
    b = dynamics.simulate(GB, rpm=RPM, torque_nm=TORQUE, seconds=0.01).accel_m_s2
    assert_allclose(a, 0.5 * b, rtol=1e-12, atol=1e-15)


def test_default_gearbox_keeps_the_paper_sensor_and_bearings():
    assert GB.measurement.sensor_direction_deg == 0.0
    assert GB.supports.bearing_stiffness_off_loa_n_m is None
    m = excitation.build(GB, rpm=RPM, torque_nm=TORQUE)
    kpx, kgx, _, _ = m.off_loa_bearings()
    assert kpx == m.k_py_n_m and kgx == m.k_gy_n_m
    p = param_vector(m)
    assert p[kernel.P_SSIN] == 0.0 and p[kernel.P_SCOS] == 1.0


def test_new_gearbox_keys_are_validated():
    d = GB.to_dict()
    d["measurement"]["sensor_direction_deg"] = 45
    assert gearbox_from_dict(d).measurement.sensor_direction_deg == 45
    d["measurement"]["sensor_direction_deg"] = float("nan")
    with pytest.raises(ValueError, match="sensor_direction_deg"):
        gearbox_from_dict(d)
    with pytest.raises(ValueError, match="bearing_stiffness_off_loa_n_m"):
        GB.replace(**{"supports.bearing_stiffness_off_loa_n_m": -1.0})


@pytest.mark.slow  # the 16-state DP45 and Lyapunov kernels' compile: minutes in a fresh clone
def test_sixteen_states_through_dp45_and_the_lyapunov_classifier():
    """DP45 (error control over all 16 states) agrees with RK4 on the sensor at 45 deg, and
    the motion classifier (Lyapunov exponent with the x coordinates in the distance) runs
    on a friction model in the chaotic regime of the paper's model."""
    gb = GB.replace(**{"measurement.sensor_direction_deg": 45.0})
    m, _ = fx.build_model(gb, rpm=RPM, torque_nm=TORQUE, effects={"tooth_friction": {"mu": 0.1}},
                          seconds=0.02)
    a = dynamics.run(m, seconds=0.02, classify=False).accel_m_s2
    b = dynamics.run(m, seconds=0.02, method="dp45", rtol=1e-9, classify=False).accel_m_s2
    assert np.sqrt(np.mean((a - b) ** 2)) < 1e-3 * np.std(a)
    mc, _ = fx.build_model(GB, rpm=4380.0, torque_nm=100.0,
                           effects={"tooth_friction": {"mu": 0.1}}, seconds=0.05)
    r = dynamics.run(mc, seconds=0.05)
    assert r.states.shape[1] == 16
    assert r.motion == "chaotic" and r.motion_evidence["lyapunov_per_s"] > 0
