"""Integrators and equations of motion against known answers (synthetic tables)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from numpy.testing import assert_allclose
from scipy.integrate import solve_ivp

from simulator import dynamics, kernel, kernel_params
from simulator import integrators as ig
from tests.simulator import synthetic as syn

NS = 12


def _end_error(a, b, m):
    ls, vs = kernel_params.scales(m)
    rp, rg = m.base_radius_pinion_m, m.base_radius_wheel_m
    d = a - b
    red = np.r_[d[:4] / ls, (rp * d[4] - rg * d[5]) / ls, d[6:10] / vs,
                (rp * d[10] - rg * d[11]) / vs]
    return float(np.linalg.norm(red))


def test_rk4_is_fourth_order_on_a_smooth_case():
    # no backlash (linear contact), smooth sinusoidal stiffness and TE
    m = syn.model(half_clearance_m=0.0, k_var=0.2, te1_um=4.0, te2_um=1.2)
    x0 = dynamics.static_state(m)
    x0[0] += 5e-6  # start off equilibrium so all modes move

    def end(spp):
        return dynamics.integrate(m, n_transient=0, n_periods=20, t_out=np.zeros(0), spp=spp,
                                  x0=x0).x_end

    ref = end(1024)
    errs = [_end_error(end(s), ref, m) for s in (32, 64, 128)]
    r1, r2 = errs[0] / errs[1], errs[1] / errs[2]
    assert 13.0 < r1 < 19.0 and 13.0 < r2 < 19.0, (errs, r1, r2)


def _linear_case(pinion_hz):
    return syn.model(pinion_hz=pinion_hz, half_clearance_m=0.0, k_var=0.0, te1_um=3.0,
                     te2_um=0.0)


@pytest.mark.parametrize("pinion_hz", [40.0, 48.5, 73.0])  # 48.5 Hz: mesh near the top mode
def test_linear_case_matches_closed_form_frequency_response(pinion_hz):
    m = _linear_case(pinion_hz)
    mass, damp, stiff, g = dynamics.linear_matrices(m)
    w = 2 * math.pi * m.mesh_hz
    amp = 3e-6  # e(t) = A cos(w t)
    q = np.linalg.solve(stiff - w**2 * mass + 1j * w * damp,
                        g * (m.k_mean_n_m + 1j * w * m.mesh_damping_n_s_m) * amp)
    cpy = m.bearing_damping()[0]
    acc_cf = (m.k_py_n_m + 1j * w * cpy) * q[0] / m.housing_mass_kg
    dn_cf = g @ q - amp
    n_tr = dynamics.transient_periods(m)
    per, nper, spp_out = 1 / m.mesh_hz, 40, 32
    t_out = n_tr * per + np.arange(nper * spp_out) * per / spp_out
    raw = dynamics.integrate(m, n_transient=n_tr, n_periods=nper + 1, t_out=t_out)
    ph = np.exp(-1j * w * t_out)
    acc = 2 * np.mean(raw.out[:, NS + ig.C_ACCEL] * ph)
    dn = 2 * np.mean(raw.out[:, NS + ig.C_DN] * ph)
    assert abs(acc - acc_cf) / abs(acc_cf) < 5e-3
    assert abs(dn - dn_cf) / abs(dn_cf) < 5e-3
    # and the motion is a pure tone plus the static part (nothing else left)
    resid = raw.out[:, NS + ig.C_ACCEL] - np.real(acc * np.exp(1j * w * t_out))
    assert np.max(np.abs(resid)) < 5e-3 * abs(acc_cf)


def _energy(m, x):
    mass, _, stiff, g = dynamics.linear_matrices(m)
    q, v = x[:6], x[6:]
    bear = np.array([m.k_py_n_m, m.k_gy_n_m, m.k_pz_n_m, m.k_gz_n_m, 0, 0])
    f = kernel.dead_zone(float(g @ q), m.half_clearance_m)
    return 0.5 * v @ mass @ v + 0.5 * np.sum(bear * q**2) + 0.5 * m.k_mean_n_m * f**2


@pytest.mark.parametrize("clearance, method, kw, tol", [
    (0.0, "rk4", {"spp": 128}, 1e-6),  # linear: RK4 truncation only
    (40e-6, "dp45", {"rtol": 1e-11}, 1e-6),  # backlash: impacts resolved by the step control
])
def test_energy_is_conserved_without_damping_and_forcing(clearance, method, kw, tol):
    m = syn.model(half_clearance_m=clearance, k_var=0.0, te1_um=0.0, te2_um=0.0, zeta_b=0.0,
                  mesh_zeta=0.0, torque_nm=0.0)
    x0 = np.zeros(12)
    x0[0], x0[4], x0[8] = 30e-6, 90e-6 / m.base_radius_pinion_m, 0.02  # contact and free flight
    per, nper = 1 / m.mesh_hz, 200
    t_out = np.linspace(0, nper * per, 2001)
    raw = dynamics.integrate(m, n_transient=0, n_periods=nper, t_out=t_out, method=method,
                             x0=x0, **kw)
    e = np.array([_energy(m, row[:12]) for row in raw.out])
    dn = raw.out[:, NS + ig.C_DN]
    if clearance:
        assert np.any(np.abs(dn) < clearance) and np.any(np.abs(dn) > clearance)  # real impacts
    assert np.max(np.abs(e / e[0] - 1)) < tol


def _py_rhs(m):
    """The kernel's right-hand side called from Python (what scipy integrates)."""
    p = kernel_params.param_vector(m)

    def f(t, x):
        dx = np.empty(12)
        kernel.rhs(kernel.MODEL_DIM, t, x, p, m.table, None, dx)
        return dx
    return f


def test_agreement_with_scipy_dop853_on_a_backlash_run():
    m = syn.model(pinion_hz=75.0)  # light load, 4 um TE: the teeth separate
    per = 1 / m.mesh_hz
    # short: this regime is chaotic (about +0.25 per mesh period), so over long runs even two
    # DOP853 tolerances part; over 6 periods DOP853 at 1e-10 and 1e-12 agree to 4e-7
    nper = 6
    x0 = dynamics.static_state(m)
    t_out = np.linspace(0, nper * per, 601)
    ls, vs = kernel_params.scales(m)
    rp, rg = m.base_radius_pinion_m, m.base_radius_wheel_m
    atol = 1e-12 * np.array([ls] * 4 + [ls / rp, ls / rg] + [vs] * 4 + [vs / rp, vs / rg])
    ref = solve_ivp(_py_rhs(m), (0, nper * per), x0, method="DOP853", t_eval=t_out, rtol=1e-10,
                    atol=atol)
    assert ref.success
    p = kernel_params.param_vector(m)
    dn_ref = np.array([kernel.mesh_deflection(0, t, x, p, m.table)[0]
                       for t, x in zip(t_out, ref.y.T, strict=True)])
    assert np.any(np.abs(dn_ref) < m.half_clearance_m)  # contact is lost during the run
    acc_ref = (m.k_py_n_m * ref.y[0] + m.bearing_damping()[0] * ref.y[6]
               + m.torque_pinion_nm / rp) / m.housing_mass_kg
    for method, kw in (("dp45", {"rtol": 1e-10}), ("rk4", {"spp": 2048})):
        raw = dynamics.integrate(m, n_transient=0, n_periods=nper, t_out=t_out, method=method,
                                 x0=x0, **kw)
        dn = raw.out[:, NS + ig.C_DN]
        acc = raw.out[:, NS + ig.C_ACCEL]
        assert np.max(np.abs(dn - dn_ref)) / np.max(np.abs(dn_ref)) < 1e-6, method
        assert np.max(np.abs(acc - acc_ref)) / np.max(np.abs(acc_ref)) < 1e-6, method


def test_dp45_error_control_tracks_the_tolerance():
    m = syn.model(half_clearance_m=0.0, k_var=0.2)
    x0 = dynamics.static_state(m)
    x0[0] += 5e-6
    ref = dynamics.integrate(m, n_transient=0, n_periods=20, t_out=np.zeros(0), spp=1024,
                             x0=x0).x_end
    e6 = _end_error(dynamics.integrate(m, n_transient=0, n_periods=20, t_out=np.zeros(0),
                                       method="dp45", rtol=1e-6, x0=x0).x_end, ref, m)
    e9 = _end_error(dynamics.integrate(m, n_transient=0, n_periods=20, t_out=np.zeros(0),
                                       method="dp45", rtol=1e-9, x0=x0).x_end, ref, m)
    assert e9 < e6 / 20
    assert e9 < 1e-6


def test_static_state_is_an_equilibrium_of_the_mean_system():
    m = syn.model(k_var=0.0, te1_um=0.0, te2_um=0.0, torque_nm=2000.0)
    x = dynamics.static_state(m)
    dx = np.empty(12)
    kernel.rhs(0, 0.0, x, kernel_params.param_vector(m), m.table, None, dx)
    assert_allclose(dx[6:], 0.0, atol=1e-6 * np.max(np.abs(
        [m.torque_pinion_nm / m.inertia_pinion_kg_m2, 1.0])))


def test_external_force_hook_adds_a_generalised_force():
    m0 = syn.model(half_clearance_m=0.0, k_var=0.0, te1_um=0.0, te2_um=0.0)
    ext = np.zeros((8, 6))
    ext[:, 0] = 500.0  # a constant 500 N on the pinion, transverse
    m1 = syn.model(half_clearance_m=0.0, k_var=0.0, te1_um=0.0, te2_um=0.0, ext=ext, ext_hz=50.)
    x = dynamics.static_state(m0)
    d0, d1 = np.empty(12), np.empty(12)
    kernel.rhs(0, 0.001, x, kernel_params.param_vector(m0), m0.table, None, d0)
    kernel.rhs(0, 0.001, x, kernel_params.param_vector(m1), m1.table, ext, d1)
    assert_allclose(d1[6] - d0[6], 500.0 / m0.mass_pinion_kg, rtol=1e-12)
    assert_allclose(d1[7:], d0[7:], rtol=1e-12, atol=1e-12)
