"""Mesh damping forms (``[mesh] damping``): the paper's c_m v_n across the backlash gap, and
the contact-gated force that acts only while the teeth touch and is never a tension."""

from __future__ import annotations

import numpy as np
import pytest

from simulator import dynamics, excitation, kernel, kernel_params
from simulator.params import reference_gearbox
from tests.simulator import synthetic as syn


def test_contact_force_known_answers():
    b = 10e-6
    cf = kernel.contact_force
    assert cf(5e-6, b, 0.0, -300.0) == 0.0  # apart: no force whatever the velocity
    assert cf(-5e-6, b, 0.0, 300.0) == 0.0
    assert cf(12e-6, b, 2000.0, -500.0) == 1500.0  # drive flank: elastic + damping
    assert cf(12e-6, b, 2000.0, -2500.0) == 0.0  # ... but never pulling the teeth together
    assert cf(-12e-6, b, -2000.0, 500.0) == -1500.0  # back flank, mirrored
    assert cf(-12e-6, b, -2000.0, 2500.0) == 0.0


def _torsional_accel(m, x):
    dx = np.empty(12)
    kernel.rhs(kernel.MODEL_DIM, 0.0, x, kernel_params.param_vector(m), m.table, None, dx)
    return dx[10]


@pytest.mark.parametrize("model", [kernel.MODEL_DIM, kernel.MODEL_NONDIM])
def test_teeth_apart_feel_no_mesh_force_in_contact_mode_only(model):
    # a state inside the gap (delta_n = e(0) + 0, |.| < b) with a separating velocity
    paper, gated = (syn.model(mesh_damping=d) for d in ("paper", "in_contact"))
    x = np.zeros(12)
    x[10] = -1.0  # pinion falling behind: delta_n' = -R_p cos(b) rad/s
    if model == kernel.MODEL_DIM:
        # with no mesh force the pinion accelerates by T_p / I_p
        assert _torsional_accel(gated, x) == pytest.approx(gated.torque_pinion_nm
                                                           / gated.inertia_pinion_kg_m2)
        assert _torsional_accel(paper, x) > 1.5 * _torsional_accel(gated, x)  # c_m v_n < 0
    else:
        p_g = kernel_params.param_vector(gated, model)
        p_p = kernel_params.param_vector(paper, model)
        z = np.zeros(10)
        z[9] = x[10] * gated.base_radius_pinion_m / p_g[kernel.D_BS] / p_g[kernel.D_WN]
        dg, dp = np.empty(10), np.empty(10)
        kernel.rhs(model, 0.0, z, p_g, gated.table, None, dg)
        kernel.rhs(model, 0.0, z, p_p, paper.table, None, dp)
        assert dg[9] == pytest.approx(p_g[kernel.D_FK30B])  # the load alone
        assert dp[9] > 1.5 * dg[9]


def test_gearbox_option_reaches_the_kernel_and_is_checked():
    gb = reference_gearbox().replace(**{"mesh.damping": "in_contact"})
    m = excitation.build(gb, rpm=2700.0, torque_nm=300.0)
    assert m.mesh_damping == "in_contact"
    assert kernel_params.param_vector(m)[kernel.P_DMODE] == kernel.DAMPING_IN_CONTACT
    assert excitation.build(reference_gearbox(), rpm=2700.0, torque_nm=300.0).mesh_damping \
        == "paper"
    with pytest.raises(ValueError, match="mesh.damping"):
        reference_gearbox().replace(**{"mesh.damping": "always"})


def test_paper_damping_pulls_across_the_gap_and_in_contact_moves_otherwise():
    # paper-fit values at 45 Hz: period-1 with the teeth apart part of every mesh period
    fit = {"supports.mesh_damping_ratio": 0.0597, "mesh.half_backlash_um": 25.94,
           "mesh.static_te_mesh_harmonic_1_um": 1.0, "mesh.static_te_mesh_harmonic_2_um": 0.3}
    force = {}
    for form in ("paper", "in_contact"):
        gb = reference_gearbox().replace(**fit, **{"mesh.damping": form})
        r = dynamics.simulate(gb, rpm=2700.0, torque_nm=109.0, seconds=0.02)
        m = r.model
        apart = np.abs(r.mesh_deflection_m) <= m.half_clearance_m
        assert 0.05 < apart.mean() < 0.95
        # the damping force while apart is the whole mesh force there
        force[form] = (m.mesh_damping_n_s_m * r.mesh_velocity_m_s[apart]).min(), r
    assert force["paper"][0] < -200.0  # N: the paper's damping pulls across the gap
    # in contact mode the recorded motion differs: the gap is crossed without that pull
    a, b = force["paper"][1].mesh_deflection_m, force["in_contact"][1].mesh_deflection_m
    assert np.max(np.abs(a - b)) > 0.01 * np.ptp(a)
