"""The compiled RK4 kernels against the classical RK4 formula written out in Python.

Every RK4 kernel of :mod:`simulator.integrators` takes its steps with ``rk4_step``; these
tests pin the recorded run and the Lyapunov exponent's per-period growth to a plain Python
integration of the same right-hand side (:func:`simulator.kernel.rhs`) to 1e-12.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from simulator import dynamics, kernel, kernel_params
from simulator import integrators as ig
from tests.simulator import synthetic as syn

RTOL = 1e-12


def _f(m, p, t, x):
    dx = np.empty_like(x)
    kernel.rhs(kernel.MODEL_DIM, t, x, p, m.table, None, dx)
    return dx


def _py_step(m, p, t, x, dt):
    k1 = _f(m, p, t, x)
    k2 = _f(m, p, t + 0.5 * dt, x + 0.5 * dt * k1)
    k3 = _f(m, p, t + 0.5 * dt, x + 0.5 * dt * k2)
    k4 = _f(m, p, t + dt, x + dt * k3)
    return x + dt / 6.0 * (k1 + 2.0 * (k2 + k3) + k4)


@pytest.fixture(scope="module")
def case():
    m = syn.model(pinion_hz=60.0)  # backlash, light load: the teeth separate
    spp = 32
    return m, kernel_params.param_vector(m), dynamics.static_state(m), spp, 1 / m.mesh_hz / spp


def test_rk4_run_is_the_classical_formula(case):
    m, p, x0, spp, dt = case
    n_skip, n_rec = 2 * spp, 3 * spp
    poinc = np.zeros((3, 12 + ig.N_DERIVED))
    stats = np.zeros(ig.N_STATS)
    x_end = ig.rk4_run(kernel.MODEL_DIM, x0, 0.0, dt, n_skip, n_rec, spp, p, m.table, None,
                       np.zeros(0), np.zeros((0, 12 + ig.N_DERIVED)), poinc, stats)
    x = x0.copy()
    rows = []
    for i in range(n_skip + n_rec):
        if i >= n_skip and (i - n_skip) % spp == 0:
            rows.append(x.copy())
        x = _py_step(m, p, i * dt, x, dt)
    np.testing.assert_allclose(x_end, x, rtol=RTOL, atol=RTOL * np.abs(x).max())
    np.testing.assert_allclose(poinc[:, :12], np.array(rows), rtol=RTOL,
                               atol=RTOL * np.abs(x).max())
    assert stats[0] == n_rec


def test_rk4_lyapunov_is_the_classical_formula(case):
    m, p, x0, spp, dt = case
    ls, vs = 40e-6, 40e-6 * kernel_params.natural_frequency(m)
    d_dir = np.r_[np.full(6, ls), np.full(6, vs)]
    d0, n_per, n_burn = 1e-7, 4, 1
    lam, logs = ig.rk4_lyapunov(kernel.MODEL_DIM, x0, 0.0, dt, n_per, spp, n_burn, p, m.table,
                                None, d_dir, d0, ls, vs)
    rp, rg = m.base_radius_pinion_m, m.base_radius_wheel_m

    def dist(d):
        lin = [d[c] / ls for c in range(4)] + [(rp * d[4] - rg * d[5]) / ls]
        vel = [d[6 + c] / vs for c in range(4)] + [(rp * d[10] - rg * d[11]) / vs]
        return math.sqrt(sum(v * v for v in lin + vel))

    x, y = x0.copy(), x0 + d_dir * d0 / dist(d_dir)
    want = []
    for per in range(n_burn + n_per):
        for i in range(spp):
            t = (per * spp + i) * dt
            x, y = _py_step(m, p, t, x, dt), _py_step(m, p, t, y, dt)
        d = y - x
        g = math.log(dist(d) / d0)
        if per >= n_burn:
            want.append(g)
        y = x + d * (d0 / dist(d))
    np.testing.assert_allclose(logs, want, rtol=1e-9)  # a log of a 1e-7 separation
    assert lam == pytest.approx(sum(want) / (n_per * spp * dt), rel=1e-9)
