"""Tables built from the reference gearbox, and the public ``simulate``."""

from __future__ import annotations

import os
import subprocess
import sys

import numpy as np
import pytest

from simulator import dynamics, excitation, stiffness, transmission_error
from simulator.geometry import GearGeometry
from simulator.params import reference_gearbox
from tests.conftest import REPO


@pytest.fixture(scope="module")
def gb():
    """The paper's uniform-wear mode (Eq. 20-24: stiffness of depth h, clearance b + h)."""
    return reference_gearbox().replace(**{"wear.shape": "uniform"})


def test_spline_table_reproduces_its_samples_and_is_periodic():
    u = np.arange(64) / 64
    k = 1e9 * (1 + 0.1 * np.sign(np.sin(2 * np.pi * u)))
    e = 1e-6 * np.cos(2 * np.pi * u)
    tab = excitation.spline_table(k, e, 1)
    kk, ee = excitation.table_values(tab, 1, u)
    np.testing.assert_allclose(kk, k, rtol=1e-12)
    np.testing.assert_allclose(ee, e, atol=1e-18)
    k1, e1 = excitation.table_values(tab, 1, np.array([0.999999999]))
    assert k1[0] == pytest.approx(k[0], rel=1e-6) and e1[0] == pytest.approx(e[0], rel=1e-6)
    with pytest.raises(ValueError, match="`periods`"):
        excitation.spline_table(k, e, 0)


def test_build_uses_the_stiffness_side_tables(gb):
    m = excitation.build(gb, rpm=4380.0, torque_nm=100.0, wear_mm=0.1)
    ms = stiffness.mesh_stiffness(gb, wear_mm=0.1)
    cb = np.cos(GearGeometry.from_gearbox(gb).base_helix_angle_rad)
    assert m.helix_angle_rad == pytest.approx(np.arccos(cb))
    k, e = excitation.table_values(m.table, 1, ms.phase)
    # transverse-line-of-action values (issue 2) referred to the tooth normal
    np.testing.assert_allclose(k * cb**2, ms.stiffness_n_m, rtol=1e-12)
    np.testing.assert_allclose(e / cb, transmission_error.static_te_m(gb, ms.phase), atol=1e-18)
    assert m.k_mean_n_m * cb**2 == pytest.approx(ms.mean_n_m)
    # so the torsional mode sees k_t: the linearised mesh stiffness on R_p theta_p is k_t
    _, _, stiff, _ = dynamics.linear_matrices(m)
    rp = m.base_radius_pinion_m
    assert stiff[4, 4] / rp**2 == pytest.approx(ms.mean_n_m, rel=1e-12)
    assert m.half_clearance_m == pytest.approx(40e-6 + 0.1e-3)
    assert m.mesh_hz == pytest.approx(2628.0)
    assert m.wheel_hz == pytest.approx(29.2)


def test_simulate_returns_the_measured_channel_and_states(gb):
    r = dynamics.simulate(gb, rpm=4380.0, torque_nm=100.0, seconds=0.05)
    n = int(round(0.05 * gb.measurement.sampling_rate_hz))
    assert r.accel_m_s2.shape == (n,) and r.states.shape == (n, 12) and r.t_s.shape == (n,)
    assert r.t_s[1] - r.t_s[0] == pytest.approx(1 / gb.measurement.sampling_rate_hz)
    assert r.mesh_hz == pytest.approx(2628.0) and r.pinion_hz == pytest.approx(73.0)
    assert r.poincare.shape == (int(np.ceil(0.05 * 2628.0 - 1e-9)),)
    assert r.motion in ("period-1", "period-2", "period-n", "quasi-periodic", "chaotic")
    # the channel is the pinion transverse bearing force over the housing modal mass
    m = r.model
    cpy = m.bearing_damping()[0]
    f = m.k_py_n_m * r.states[:, 0] + cpy * r.states[:, 6] + m.torque_pinion_nm / \
        m.base_radius_pinion_m
    np.testing.assert_allclose(r.accel_m_s2, f / gb.measurement.housing_modal_mass_kg,
                               rtol=1e-9, atol=1e-9 * np.max(np.abs(r.accel_m_s2)))
    with pytest.raises(ValueError, match="`method`"):
        dynamics.simulate(gb, rpm=4380.0, torque_nm=100.0, seconds=0.01, method="euler")
    with pytest.raises(ValueError, match="`rpm`"):
        dynamics.simulate(gb, rpm=-1.0, torque_nm=100.0, seconds=0.01)


def test_wear_widens_the_clearance_and_lowers_the_stiffness(gb):
    m0 = excitation.build(gb, rpm=2580.0, torque_nm=100.0)
    m1 = excitation.build(gb, rpm=2580.0, torque_nm=100.0, wear_mm=0.3)
    assert m1.half_clearance_m > m0.half_clearance_m
    assert m1.k_mean_n_m < m0.k_mean_n_m


def test_warm_start_costs_no_compile():
    code = ("from simulator.params import reference_gearbox\n"
            "from simulator import dynamics, integrators as ig\n"
            "dynamics.simulate(reference_gearbox(), rpm=3000, torque_nm=500, seconds=0.005)\n"
            "st = [f.stats for f in (ig.rk4_run, ig.rk4_lyapunov)]\n"
            "print(sum(sum(s.cache_misses.values()) for s in st),"
            " sum(sum(s.cache_hits.values()) for s in st))\n")
    env = dict(os.environ, PYTHONPATH=str(REPO))
    subprocess.run([sys.executable, "-c", code], check=True, env=env, capture_output=True)
    out = subprocess.run([sys.executable, "-c", code], check=True, env=env,
                         capture_output=True, text=True).stdout.split()
    misses, hits = out[-2], out[-1]
    assert int(misses) == 0 and int(hits) >= 1


def test_paper_fit_gearbox_differs_from_the_reference_only_in_the_searched_values(gb):
    from simulator.params import load_gearbox

    fit = load_gearbox(REPO / "simulator" / "data" / "paper_fit_gearbox.toml")
    d_ref, d_fit = reference_gearbox().to_dict(), fit.to_dict()  # both files: default shape
    changed = {(sec, k) for sec in d_ref if isinstance(d_ref[sec], dict)
               for k in d_ref[sec] if d_ref[sec][k] != d_fit[sec][k]}
    assert changed <= {("supports", "mesh_damping_ratio"), ("mesh", "half_backlash_um"),
                       ("mesh", "static_te_mesh_harmonic_1_um"),
                       ("mesh", "static_te_mesh_harmonic_2_um")}
    assert changed  # the search did change something
    assert gb.supports.mesh_damping_ratio == 0.06  # reference defaults untouched
