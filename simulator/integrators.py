"""Compiled integrators for the gear-pair equations (numba ``njit(cache=True, nogil=True)``).

- :func:`rk4_step` — one classical 4th-order Runge-Kutta step, the one every RK4 kernel takes.
- :func:`rk4_run` — classical fixed-step 4th-order Runge-Kutta with a whole number of steps per
  mesh period, so the Poincaré samples (once per mesh period) fall on step boundaries; output at
  arbitrary times by cubic Hermite interpolation between steps (4th-order accurate, it uses the
  end-point derivatives that RK4 computes anyway).
- :func:`dp45_run` — adaptive Dormand-Prince 5(4) with local extrapolation, the standard
  error-per-step control (the paper's "variable-step fourth-order Runge-Kutta"), and Shampine's
  4th-order dense output for the samples.
- :func:`rk4_lyapunov` — the largest Lyapunov exponent by two nearby trajectories with
  renormalisation once per mesh period (Benettin et al. 1980).

Every kernel writes, per output sample, the state followed by three derived columns
(:data:`C_ACCEL`, :data:`C_DN`, :data:`C_VN` offsets after the state): the measured
pinion-housing acceleration, the normal mesh deflection and its rate. The state is 12 (or,
with the off-line-of-action translations, 16; layout in :mod:`simulator.kernel`) or 10
entries long; every kernel takes its length from ``x0``. Kernels trust their inputs;
:mod:`simulator.dynamics` validates them. ``nogil=True`` lets sweeps run kernels on all cores
from threads.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from simulator.kernel import MODEL_DIM, P_RG, P_RP, measured, mesh_deflection, rhs

C_ACCEL, C_DN, C_VN = 0, 1, 2  # offsets of the derived columns after the state
N_DERIVED = 3
N_STATS = 7  # count, sum, sum^2, sum^3, sum^4, min, max of the acceleration


@njit(cache=True, inline="always")
def _derived(model, t, x, p, tab, row, n):
    row[n + C_ACCEL] = measured(model, x, p)
    dn, vn, _ = mesh_deflection(model, t, x, p, tab)
    row[n + C_DN] = dn
    row[n + C_VN] = vn


@njit(cache=True, inline="always")
def _stat_add(stats, a):
    stats[0] += 1.0
    stats[1] += a
    a2 = a * a
    stats[2] += a2
    stats[3] += a2 * a
    stats[4] += a2 * a2
    if a < stats[5]:
        stats[5] = a
    if a > stats[6]:
        stats[6] = a


@njit(cache=True, inline="always")
def rk4_step(model, t, dt, x, k1, p, tab, ext, xt, k2, k3, k4, xn):
    """One classical 4th-order Runge-Kutta step of ``dx/dt = rhs`` from ``(t, x)``.

    ``k1`` holds ``rhs(t, x)`` on entry (so a caller that has it pays three right-hand sides
    per step); ``xt``, ``k2``-``k4`` are work arrays; ``xn`` receives ``x(t + dt)``. Every
    RK4 integration of this module takes its steps here.
    """
    n = x.shape[0]
    h2 = 0.5 * dt
    for c in range(n):
        xt[c] = x[c] + h2 * k1[c]
    rhs(model, t + h2, xt, p, tab, ext, k2)
    for c in range(n):
        xt[c] = x[c] + h2 * k2[c]
    rhs(model, t + h2, xt, p, tab, ext, k3)
    for c in range(n):
        xt[c] = x[c] + dt * k3[c]
    rhs(model, t + dt, xt, p, tab, ext, k4)
    for c in range(n):
        xn[c] = x[c] + dt / 6.0 * (k1[c] + 2.0 * (k2[c] + k3[c]) + k4[c])


@njit(cache=True, nogil=True)
def rk4_run(model, x0, t0, dt, n_skip, n_rec, spp, p, tab, ext, t_out, out, poinc, stats):
    """Fixed-step RK4 from ``t0``: ``n_skip`` unrecorded steps, then ``n_rec`` recorded ones.

    Parameters
    ----------
    model : int   MODEL_DIM or MODEL_NONDIM
    x0 : ndarray, shape (n,)   initial state at ``t0``
    dt : float   step (s, or tau units)
    n_skip, n_rec : int   transient and recorded steps; ``n_rec`` a multiple of ``spp``
    spp : int   steps per mesh period
    t_out : ndarray, shape (m,)   increasing output times >= t0 (any in the run are filled)
    out : ndarray, shape (m, n + 3)   filled: state, accel, delta_n, delta_n'
    poinc : ndarray, shape (n_rec // spp, n + 3)   filled at the start of each recorded period
    stats : ndarray, shape (7,)   acceleration moments over the recorded steps (accumulated)

    Returns
    -------
    x : ndarray, shape (n,)   state at the end
    """
    n = x0.shape[0]
    x = x0.copy()
    xt = np.empty(n)
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    xn = np.empty(n)
    fn = np.empty(n)
    xi = np.empty(n)
    rhs(model, t0, x, p, tab, ext, k1)
    m_out = t_out.shape[0]
    j_out = 0
    n_tot = n_skip + n_rec
    while j_out < m_out and t_out[j_out] < t0:
        j_out += 1  # before the start: not filled
    while j_out < m_out and t_out[j_out] == t0:
        row = out[j_out]
        for c in range(n):
            row[c] = x[c]
        _derived(model, t0, x, p, tab, row, n)
        j_out += 1
    for i in range(n_tot):
        t = t0 + i * dt
        if i >= n_skip:
            r = i - n_skip
            if r % spp == 0:
                row = poinc[r // spp]
                for c in range(n):
                    row[c] = x[c]
                _derived(model, t, x, p, tab, row, n)
            _stat_add(stats, measured(model, x, p))
        rk4_step(model, t, dt, x, k1, p, tab, ext, xt, k2, k3, k4, xn)
        t1 = t0 + (i + 1) * dt
        rhs(model, t1, xn, p, tab, ext, fn)
        # cubic Hermite output on (t, t1]
        while j_out < m_out and t_out[j_out] <= t1 + 1e-12 * dt:
            s = (t_out[j_out] - t) / dt
            s2 = s * s
            s3 = s2 * s
            h00 = 2 * s3 - 3 * s2 + 1
            h10 = s3 - 2 * s2 + s
            h01 = -2 * s3 + 3 * s2
            h11 = s3 - s2
            for c in range(n):
                xi[c] = h00 * x[c] + h10 * dt * k1[c] + h01 * xn[c] + h11 * dt * fn[c]
            row = out[j_out]
            for c in range(n):
                row[c] = xi[c]
            _derived(model, t_out[j_out], xi, p, tab, row, n)
            j_out += 1
        for c in range(n):
            x[c] = xn[c]
            k1[c] = fn[c]
    return x


# Dormand-Prince 5(4) tableau and Shampine's dense-output matrix (as in scipy's RK45)
_C = np.array([0.0, 1 / 5, 3 / 10, 4 / 5, 8 / 9, 1.0])
_A = np.array([
    [0, 0, 0, 0, 0],
    [1 / 5, 0, 0, 0, 0],
    [3 / 40, 9 / 40, 0, 0, 0],
    [44 / 45, -56 / 15, 32 / 9, 0, 0],
    [19372 / 6561, -25360 / 2187, 64448 / 6561, -212 / 729, 0],
    [9017 / 3168, -355 / 33, 46732 / 5247, 49 / 176, -5103 / 18656]])
_B = np.array([35 / 384, 0, 500 / 1113, 125 / 192, -2187 / 6784, 11 / 84])
_E = np.array([-71 / 57600, 0, 71 / 16695, -71 / 1920, 17253 / 339200, -22 / 525, 1 / 40])
_P = np.array([
    [1, -8048581381 / 2820520608, 8663915743 / 2820520608, -12715105075 / 11282082432],
    [0, 0, 0, 0],
    [0, 131558114200 / 32700410799, -68118460800 / 10900136933, 87487479700 / 32700410799],
    [0, -1754552775 / 470086768, 14199869525 / 1410260304, -10690763975 / 1880347072],
    [0, 127303824393 / 49829197408, -318862633887 / 49829197408,
     701980252875 / 199316789632],
    [0, -282668133 / 205662961, 2019193451 / 616988883, -1453857185 / 822651844],
    [0, 40617522 / 29380423, -110615467 / 29380423, 69997945 / 29380423]])


@njit(cache=True, inline="always")
def _dense(x, K, h, s, Pm, xi):
    n = x.shape[0]
    q0 = s
    q1 = s * s
    q2 = q1 * s
    q3 = q2 * s
    for c in range(n):
        acc = 0.0
        for j in range(7):
            acc += K[j, c] * (Pm[j, 0] * q0 + Pm[j, 1] * q1 + Pm[j, 2] * q2 + Pm[j, 3] * q3)
        xi[c] = x[c] + h * acc


@njit(cache=True, nogil=True)
def dp45_run(model, x0, t0, t_end, p, tab, ext, t_out, out, t_poinc, poinc, rtol, atol,
             h0, h_max, Am, Bm, Cm, Em, Pm):
    """Adaptive Dormand-Prince 5(4) from ``t0`` to ``t_end``.

    Error control on the embedded 4th-order estimate, RMS norm with ``atol + rtol |x|`` per
    component; step factor ``0.9 err^(-1/5)`` clipped to [0.2, 10]. Samples at ``t_out`` (into
    ``out``) and ``t_poinc`` (into ``poinc``), both increasing, by dense output.

    Returns
    -------
    x : ndarray   state at ``t_end``
    counts : ndarray, shape (3,)   accepted steps, rejected steps, right-hand-side calls
    """
    n = x0.shape[0]
    x = x0.copy()
    K = np.empty((7, n))
    xt = np.empty(n)
    xn = np.empty(n)
    xi = np.empty(n)
    counts = np.zeros(3, dtype=np.int64)
    t = t0
    h = min(h0, h_max)
    f0 = np.empty(n)
    rhs(model, t, x, p, tab, ext, f0)
    counts[2] += 1
    jo = 0
    jp = 0
    mo = t_out.shape[0]
    mp = t_poinc.shape[0]
    while jo < mo and t_out[jo] < t0:
        jo += 1
    while jp < mp and t_poinc[jp] < t0:
        jp += 1
    # samples exactly at t0
    while jo < mo and t_out[jo] == t0:
        for c in range(n):
            out[jo, c] = x[c]
        _derived(model, t0, x, p, tab, out[jo], n)
        jo += 1
    while jp < mp and t_poinc[jp] == t0:
        for c in range(n):
            poinc[jp, c] = x[c]
        _derived(model, t0, x, p, tab, poinc[jp], n)
        jp += 1
    while t < t_end:
        if t + h > t_end:
            h = t_end - t
        for c in range(n):
            K[0, c] = f0[c]
        for s in range(1, 6):
            for c in range(n):
                acc = 0.0
                for j in range(s):
                    acc += Am[s, j] * K[j, c]
                xt[c] = x[c] + h * acc
            rhs(model, t + Cm[s] * h, xt, p, tab, ext, K[s])
        for c in range(n):
            acc = 0.0
            for j in range(6):
                acc += Bm[j] * K[j, c]
            xn[c] = x[c] + h * acc
        t_new = t + h
        rhs(model, t_new, xn, p, tab, ext, K[6])
        counts[2] += 6
        err = 0.0
        for c in range(n):
            acc = 0.0
            for j in range(7):
                acc += Em[j] * K[j, c]
            sc = atol[c] + rtol * max(abs(x[c]), abs(xn[c]))
            e = h * acc / sc
            err += e * e
        err = math.sqrt(err / n)
        if err <= 1.0:
            while jo < mo and t_out[jo] <= t_new:
                _dense(x, K, h, (t_out[jo] - t) / h, Pm, xi)
                for c in range(n):
                    out[jo, c] = xi[c]
                _derived(model, t_out[jo], xi, p, tab, out[jo], n)
                jo += 1
            while jp < mp and t_poinc[jp] <= t_new:
                _dense(x, K, h, (t_poinc[jp] - t) / h, Pm, xi)
                for c in range(n):
                    poinc[jp, c] = xi[c]
                _derived(model, t_poinc[jp], xi, p, tab, poinc[jp], n)
                jp += 1
            t = t_new
            for c in range(n):
                x[c] = xn[c]
                f0[c] = K[6, c]
            counts[0] += 1
            fac = 10.0 if err == 0.0 else min(10.0, 0.9 * err ** -0.2)
        else:
            counts[1] += 1
            fac = max(0.2, 0.9 * err ** -0.2)
        h = min(h * fac, h_max)
    return x, counts


def dp45(model, x0, t0, t_end, p, tab, ext, t_out, out, t_poinc, poinc, rtol, atol, h0, h_max):
    """:func:`dp45_run` with the Dormand-Prince tableau filled in."""
    return dp45_run(model, x0, t0, t_end, p, tab, ext, t_out, out, t_poinc, poinc, rtol, atol,
                    h0, h_max, _A, _B, _C, _E, _P)


@njit(cache=True, inline="always")
def _reduced_dist(model, d, p, ls, vs):
    """Distance in the relative coordinates (the free rigid-body rotation does not count)."""
    if model == MODEL_DIM:
        rp = p[P_RP]
        rg = p[P_RG]
        s = 0.0
        for c in range(4):
            s += (d[c] / ls) ** 2 + (d[6 + c] / vs) ** 2
        s += ((rp * d[4] - rg * d[5]) / ls) ** 2 + ((rp * d[10] - rg * d[11]) / vs) ** 2
        if d.shape[0] > 12:  # the off-line-of-action translations x_p, x_g
            s += (d[12] / ls) ** 2 + (d[13] / ls) ** 2 + (d[14] / vs) ** 2 + (d[15] / vs) ** 2
        return math.sqrt(s)
    s = 0.0
    for c in range(10):
        s += d[c] * d[c]
    return math.sqrt(s)


@njit(cache=True, nogil=True)
def rk4_lyapunov(model, x0, t0, dt, n_per, spp, n_burn, p, tab, ext, d_dir, d0, ls, vs):
    """Largest Lyapunov exponent by two trajectories renormalised once per mesh period.

    ``x0`` should be on the attractor (after the transient); the partner starts at
    ``x0 + d_dir`` scaled to distance ``d0`` in the relative coordinates (lengths scaled by
    ``ls``, velocities by ``vs``). The first ``n_burn`` periods align the separation with the
    most unstable direction and are not counted.

    Returns
    -------
    lam : float   largest exponent per unit time (1/s, or per unit tau)
    logs : ndarray, shape (n_per,)   ln(growth) per mesh period
    """
    n = x0.shape[0]
    x = x0.copy()
    y = x0.copy()
    dn0 = _reduced_dist(model, d_dir, p, ls, vs)
    for c in range(n):
        y[c] = x[c] + d_dir[c] * d0 / dn0
    k1 = np.empty(n)
    k2 = np.empty(n)
    k3 = np.empty(n)
    k4 = np.empty(n)
    xt = np.empty(n)
    xn = np.empty(n)
    d = np.empty(n)
    logs = np.zeros(n_per)
    total = 0.0
    for per in range(n_burn + n_per):
        for i in range(spp):
            t = t0 + (per * spp + i) * dt
            for traj in range(2):
                z = x if traj == 0 else y
                rhs(model, t, z, p, tab, ext, k1)
                rk4_step(model, t, dt, z, k1, p, tab, ext, xt, k2, k3, k4, xn)
                for c in range(n):
                    z[c] = xn[c]
        for c in range(n):
            d[c] = y[c] - x[c]
        dist = _reduced_dist(model, d, p, ls, vs)
        if dist == 0.0:
            dist = 1e-300
        g = math.log(dist / d0)
        if per >= n_burn:
            logs[per - n_burn] = g
            total += g
        for c in range(n):
            y[c] = x[c] + d[c] * (d0 / dist)
    return total / (n_per * spp * dt), logs
