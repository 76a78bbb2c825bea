"""The dimensional Eq. (1)-(3) and the dimensionless Eq. (4)-(10) give the same motion."""

from __future__ import annotations

import numpy as np
import pytest

from simulator import dynamics, kernel, kernel_params
from simulator import integrators as ig
from tests.simulator import synthetic as syn


@pytest.mark.parametrize("damping", ["paper", "in_contact"])
@pytest.mark.parametrize("clearance", [40e-6, 0.0])
def test_dimensional_and_dimensionless_forms_agree(clearance, damping):
    m = syn.model(pinion_hz=60.0, half_clearance_m=clearance, mesh_damping=damping)
    p_nd = kernel_params.param_vector(m, kernel.MODEL_NONDIM)
    wn = p_nd[kernel.D_WN]
    bs = kernel_params.length_scale(m)
    per, nper, spp = 1 / m.mesh_hz, 60, 64
    t_out = np.linspace(0, nper * per, 1201)
    a = dynamics.integrate(m, n_transient=0, n_periods=nper, t_out=t_out, spp=spp)
    b = dynamics.integrate(m, n_transient=0, n_periods=nper, t_out=t_out * wn, spp=spp,
                           model=kernel.MODEL_NONDIM)
    dn_a = a.out[:, 12 + ig.C_DN]
    dn_b = b.out[:, 10 + ig.C_DN] * bs
    assert np.max(np.abs(dn_a - dn_b)) / np.max(np.abs(dn_a)) < 1e-6
    acc_a, acc_b = a.out[:, 12 + ig.C_ACCEL], b.out[:, 10 + ig.C_ACCEL]
    assert np.max(np.abs(acc_a - acc_b)) / np.max(np.abs(acc_a)) < 1e-6
    # every coordinate: zeta_1..4 = y_p, y_g, z_p, z_g over b_s; zeta_5 the relative rotation
    rel = m.base_radius_pinion_m * a.out[:, 4] - m.base_radius_wheel_m * a.out[:, 5]
    for za, zb in ((a.out[:, 0], b.out[:, 0]), (a.out[:, 3], b.out[:, 3]), (rel, b.out[:, 4])):
        assert np.max(np.abs(za - zb * bs)) / np.max(np.abs(za)) < 1e-6
    if clearance:
        assert np.any(np.abs(dn_a) < clearance)  # the run crosses the dead zone


def test_dimensionless_coefficients_follow_eq_7_and_8():
    m = syn.model()
    p = kernel_params.param_vector(m, kernel.MODEL_NONDIM)
    me = kernel_params.equivalent_mass(m)
    assert p[kernel.D_K0] == pytest.approx(1.0)
    assert p[kernel.D_WN] == pytest.approx(np.sqrt(m.k_mean_n_m / me))
    assert p[kernel.D_K10] == pytest.approx(me / m.mass_pinion_kg)
    assert p[kernel.D_THR] == pytest.approx(1.0)  # (b + h) / b with h = 0
