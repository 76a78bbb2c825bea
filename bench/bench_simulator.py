"""Benchmark of the simulation engine (issue 3), printed as ratios measured in this run.

(a) This engine (numba RK4, ``simulator.dynamics``) against the same equations written as a
    user would: a Python right-hand side (numpy, scipy periodic cubic splines of the same
    stiffness and TE samples) under ``scipy.integrate.solve_ivp`` RK45 at rtol 1e-6, on the
    reference gearbox at the test-bench speed. Equal accuracy is checked on the RMS of the
    pinion-housing acceleration over the same recorded window (within 0.1 %), both against
    each other and against a tight reference (the engine's DP45 at rtol 1e-10). The figure is
    the ratio of wall time per simulated second. Target >= 200x.
(b) Wall time of a bifurcation diagram of 200 shaft frequencies x 300 recorded mesh periods
    after the transient (every point classified), on all cores. Target <= 5 s on 2 cores.

The machine is shared: the load average is printed beside the timings, and CPU seconds next
to wall seconds, so a loaded run can be read for what it is.
"""

from __future__ import annotations

import math
import os
import sys
import time
from pathlib import Path

import numpy as np
from scipy.integrate import solve_ivp
from scipy.interpolate import CubicSpline

sys.path.insert(0, str(Path(__file__).resolve().parent.parent))

from simulator import dynamics, excitation, stiffness, sweeps, transmission_error  # noqa: E402
from simulator.params import reference_gearbox  # noqa: E402

RPM, TORQUE = 4380.0, 1500.0  # test-bench speed, a service load with the teeth in contact
RECORD_PERIODS = 200  # recorded mesh periods compared in (a)


def user_rhs(gb, m):
    """Eq. (1)-(3) as a user would write them: plain Python/numpy, scipy splines."""
    ms = stiffness.mesh_stiffness(gb)
    u = np.append(ms.phase, 1.0)
    k_s = CubicSpline(u, np.append(ms.stiffness_n_m, ms.stiffness_n_m[0]), bc_type="periodic")
    e0 = transmission_error.static_te_m(gb, ms.phase)
    e_s = CubicSpline(u, np.append(e0, e0[0]), bc_type="periodic")
    de_s = e_s.derivative()
    cb, sb = math.cos(m.helix_angle_rad), math.sin(m.helix_angle_rad)
    rp, rg = m.base_radius_pinion_m, m.base_radius_wheel_m
    cpy, cgy, cpz, cgz = m.bearing_damping()
    b, cm, fm = m.half_clearance_m, m.mesh_damping_n_s_m, m.mesh_hz

    def f(t, x):
        yp, yg, zp, zg, thp, thg, vyp, vyg, vzp, vzg, wp, wg = x
        ph = (fm * t) % 1.0
        k, e, de = float(k_s(ph)), float(e_s(ph)), float(de_s(ph)) * fm
        dn = cb * (yp - yg + rp * thp - rg * thg) + sb * (zp - zg) - e
        vn = cb * (vyp - vyg + rp * wp - rg * wg) + sb * (vzp - vzg) - de
        fd = dn - b if dn > b else (dn + b if dn < -b else 0.0)
        fn = k * fd + cm * vn
        return [vyp, vyg, vzp, vzg, wp, wg,
                (-fn * cb - cpy * vyp - m.k_py_n_m * yp) / m.mass_pinion_kg,
                (fn * cb - cgy * vyg - m.k_gy_n_m * yg) / m.mass_wheel_kg,
                (-fn * sb - cpz * vzp - m.k_pz_n_m * zp) / m.mass_pinion_kg,
                (fn * sb - cgz * vzg - m.k_gz_n_m * zg) / m.mass_wheel_kg,
                (m.torque_pinion_nm - fn * cb * rp) / m.inertia_pinion_kg_m2,
                (-m.torque_wheel_nm + fn * cb * rg) / m.inertia_wheel_kg_m2]
    return f


def accel_of(m, y):
    return (m.k_py_n_m * y[0] + m.bearing_damping()[0] * y[6]
            + m.torque_pinion_nm / m.base_radius_pinion_m) / m.housing_mass_kg


def bench_a(gb):
    m = excitation.build(gb, rpm=RPM, torque_nm=TORQUE)
    n_tr = dynamics.transient_periods(m)
    per = 1 / m.mesh_hz
    span = (n_tr + RECORD_PERIODS) * per
    t_rec = n_tr * per + np.arange(RECORD_PERIODS * 16) * per / 16
    x0 = dynamics.static_state(m)
    # warm the compiled kernels (cached on disk; this only loads them)
    dynamics.integrate(m, n_transient=1, n_periods=1, t_out=np.zeros(0))
    t0 = time.perf_counter()
    sol = solve_ivp(user_rhs(gb, m), (0, span), x0, method="RK45", rtol=1e-6, t_eval=t_rec)
    t_user = time.perf_counter() - t0
    rms_user = float(np.sqrt(np.mean(accel_of(m, sol.y) ** 2)))
    t0 = time.perf_counter()
    raw = dynamics.integrate(m, n_transient=n_tr, n_periods=RECORD_PERIODS, t_out=t_rec)
    t_eng = time.perf_counter() - t0
    reps = max(1, int(0.5 / max(t_eng, 1e-4)))
    t0 = time.perf_counter()
    for _ in range(reps):
        raw = dynamics.integrate(m, n_transient=n_tr, n_periods=RECORD_PERIODS, t_out=t_rec)
    t_eng = (time.perf_counter() - t0) / reps
    a = raw.out[:, 12]
    rms_eng = float(np.sqrt(np.mean(a**2)))
    ref = dynamics.integrate(m, n_transient=n_tr, n_periods=RECORD_PERIODS, t_out=t_rec,
                             method="dp45", rtol=1e-10)
    rms_ref = float(np.sqrt(np.mean(ref.out[:, 12] ** 2)))
    print(f"(a) reference gearbox, {RPM:g} r/min, {TORQUE:g} N m, mesh {m.mesh_hz:g} Hz; "
          f"{n_tr} transient + {RECORD_PERIODS} recorded mesh periods ({span * 1e3:.1f} ms)")
    print(f"    user RHS + solve_ivp RK45 rtol 1e-6: {t_user:8.3f} s  ({sol.nfev} RHS calls), "
          f"RMS {rms_user:.6g} m/s^2")
    print(f"    engine RK4 ({dynamics.steps_per_mesh(m)} steps/mesh period): "
          f"{t_eng * 1e3:8.3f} ms, RMS {rms_eng:.6g} m/s^2")
    print(f"    tight reference (engine DP45 rtol 1e-10): RMS {rms_ref:.6g} m/s^2")
    d_ue = abs(rms_user - rms_eng) / rms_ref
    print(f"    RMS differences: user-engine {d_ue * 100:.4f} %, user-ref "
          f"{abs(rms_user - rms_ref) / rms_ref * 100:.4f} %, engine-ref "
          f"{abs(rms_eng - rms_ref) / rms_ref * 100:.4f} %  (equal accuracy bar 0.1 %: "
          f"{'met' if d_ue < 1e-3 else 'NOT met'})")
    ratio = t_user / t_eng
    print(f"    speed-up per simulated second: {ratio:.0f}x  (target >= 200x: "
          f"{'met' if ratio >= 200 else 'NOT met'})")


def bench_b(gb):
    vals = np.linspace(40.0, 80.0, 200)
    sweeps.bifurcation(gb, over="shaft_hz", values=vals[:2], torque_nm=100.0, periods=10)
    c0, t0 = os.times(), time.perf_counter()
    r = sweeps.bifurcation(gb, over="shaft_hz", values=vals, torque_nm=100.0, periods=300)
    wall, c1 = time.perf_counter() - t0, os.times()
    cpu = (c1.user - c0.user) + (c1.system - c0.system)
    classes = {c: r.motion.count(c) for c in sorted(set(r.motion))}
    print(f"(b) bifurcation 200 shaft frequencies x 300 recorded mesh periods (40-80 Hz, "
          f"100 N m, transient {int(r.transient_periods.min())}-"
          f"{int(r.transient_periods.max())} periods), {os.cpu_count()} cores")
    print(f"    wall {wall:.2f} s, CPU {cpu:.2f} s (target wall <= 5 s: "
          f"{'met' if wall <= 5 else 'NOT met'}); classes {classes}")
    print(f"    load average during the run {os.getloadavg()[0]:.2f}: on an idle 2-core machine "
          f"the wall time would be about CPU / 2 = {cpu / 2:.2f} s")


if __name__ == "__main__":
    gb = reference_gearbox()
    print(f"load average at start: {os.getloadavg()[0]:.2f}")
    bench_a(gb)
    bench_b(gb)
