"""The 6-DOF bending-torsion-axial helical gear pair: parameters, runs and the public ``simulate``.

Implements Eq. (1)-(3) of the seed paper (dimensional, typos corrected as described in
:mod:`simulator.kernel`) and Eq. (4)-(10) (dimensionless); both are integrated by the same
compiled integrators (:mod:`simulator.integrators`) and give the same motion.

Data flow: :func:`simulator.excitation.build` (gearbox + wear + operating point ->
:class:`~simulator.excitation.GearPairModel`) -> :func:`simulator.kernel_params.param_vector`
-> kernel -> recorded states, measured acceleration and Poincaré samples ->
:func:`simulator.motion.classify_model`.

Start-up transient (``transient="auto"``): the run first integrates the number of whole mesh
periods in which the slowest decaying mode of the linearised system (mean stiffness, teeth in
contact) falls by :data:`TRANSIENT_DECAY_FACTOR`; see :func:`transient_periods`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from simulator import excitation, motion
from simulator import integrators as ig
from simulator import kernel as kn
from simulator.excitation import GearPairModel
from simulator.kernel_params import length_scale, param_vector, scales

# The start-up offset from the attractor is at most of the order of the transmission-error
# amplitude (~0.1 b, b the unworn half-clearance); decaying it 1e4-fold leaves 1e-5 b, 100x
# below the Poincaré return tolerance of simulator.motion (PERIOD_TOL in units of
# simulator.motion.period_scales, 1e-3 b).
TRANSIENT_DECAY_FACTOR = 1e4
MIN_TRANSIENT_PERIODS = 20  # never fewer mesh periods than this (nonlinear settling)
STEPS_PER_FASTEST_PERIOD = 40  # RK4 steps per period of the highest linearised mode
MIN_STEPS_PER_MESH = 32  # and at least this many per mesh period
METHODS = ("rk4", "dp45")


def linear_matrices(m: GearPairModel) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """M, C, K (6x6) of Eq. (1)-(3) linearised with the mean stiffness and teeth in contact,
    and the mesh direction vector g (``delta_n = g . q - e``)."""
    cb, sb = math.cos(m.helix_angle_rad), math.sin(m.helix_angle_rad)
    rp, rg = m.base_radius_pinion_m, m.base_radius_wheel_m
    g = np.array([cb, -cb, sb, -sb, cb * rp, -cb * rg])
    mass = np.diag([m.mass_pinion_kg, m.mass_wheel_kg, m.mass_pinion_kg, m.mass_wheel_kg,
                    m.inertia_pinion_kg_m2, m.inertia_wheel_kg_m2])
    cpy, cgy, cpz, cgz = m.bearing_damping()
    stiff = np.diag([m.k_py_n_m, m.k_gy_n_m, m.k_pz_n_m, m.k_gz_n_m, 0, 0]) \
        + m.k_mean_n_m * np.outer(g, g)
    damp = np.diag([cpy, cgy, cpz, cgz, 0, 0]) + m.mesh_damping_n_s_m * np.outer(g, g)
    return mass, damp, stiff, g


def linear_modes(m: GearPairModel) -> tuple[np.ndarray, np.ndarray]:
    """Natural frequencies (Hz) and decay rates (1/s) of the linearised system's elastic modes
    (the free rigid-body rotation excluded), sorted by frequency; with the off-line-of-action
    translations (:attr:`~simulator.excitation.GearPairModel.off_loa`) their two bearing modes
    ``sqrt(k_x / m)`` too."""
    mass, damp, stiff, _ = linear_matrices(m)
    minv = np.linalg.inv(mass)
    a = np.block([[np.zeros((6, 6)), np.eye(6)], [-minv @ stiff, -minv @ damp]])
    lam = np.linalg.eigvals(a)
    lam = lam[np.abs(lam) > 1e-6 * np.max(np.abs(lam))]
    lam = lam[np.imag(lam) >= 0]
    if m.off_loa:  # x_p, x_g: two single-degree-of-freedom oscillators, uncoupled from the mesh
        kpx, kgx, cpx, cgx = m.off_loa_bearings()
        for k, c, mass in ((kpx, cpx, m.mass_pinion_kg), (kgx, cgx, m.mass_wheel_kg)):
            r = np.roots([mass, c, k])
            lam = np.append(lam, r[np.argmax(np.imag(r))])
    order = np.argsort(np.abs(lam))
    lam = lam[order]
    return np.abs(lam) / (2 * np.pi), -np.real(lam)


def transient_periods(m: GearPairModel) -> int:
    """Mesh periods to discard: the slowest linearised mode decays by TRANSIENT_DECAY_FACTOR."""
    _, rates = linear_modes(m)
    slow = float(np.min(rates[rates > 0])) if np.any(rates > 0) else 0.0
    if slow <= 0:
        return 10 * MIN_TRANSIENT_PERIODS
    n = math.ceil(math.log(TRANSIENT_DECAY_FACTOR) / slow * m.mesh_hz)
    return max(MIN_TRANSIENT_PERIODS, n)


def steps_per_mesh(m: GearPairModel) -> int:
    """RK4 steps per mesh period: STEPS_PER_FASTEST_PERIOD per period of the fastest mode,
    and at least MIN_STEPS_PER_MESH (to follow the stiffness and TE tables)."""
    f, _ = linear_modes(m)
    fmax = float(np.max(f))
    return max(MIN_STEPS_PER_MESH, math.ceil(STEPS_PER_FASTEST_PERIOD * fmax / m.mesh_hz))


def static_state(m: GearPairModel, model: int = kn.MODEL_DIM) -> np.ndarray:
    """Static equilibrium under the mean stiffness (teeth in contact), velocities zero.

    Dimensional: ``m.n_state`` entries (12, or 16 with the off-line-of-action translations).
    """
    cb, sb = math.cos(m.helix_angle_rad), math.sin(m.helix_angle_rad)
    fn = m.torque_pinion_nm / (m.base_radius_pinion_m * cb)
    yp, yg = -fn * cb / m.k_py_n_m, fn * cb / m.k_gy_n_m
    zp, zg = -fn * sb / m.k_pz_n_m, fn * sb / m.k_gz_n_m
    e0 = float(m.table[0, 4])
    dn = fn / m.k_mean_n_m + m.half_clearance_m
    rel = ((dn + e0 - sb * (zp - zg)) / cb) - (yp - yg)  # R_p theta_p - R_g theta_g
    if model == kn.MODEL_DIM:
        x = np.zeros(m.n_state)  # x_p = x_g = 0: the friction force table has zero mean
        x[:6] = [yp, yg, zp, zg, rel / m.base_radius_pinion_m, 0.0]
        return x
    bs = length_scale(m)
    x = np.zeros(10)
    x[:5] = np.array([yp, yg, zp, zg, rel]) / bs
    return x


@dataclass
class SimulationResult:
    """A simulated recording and its analysis.

    Attributes
    ----------
    t_s : ndarray, shape (n,)   sample times from the end of the transient, s
    accel_m_s2 : ndarray, shape (n,)   pinion-housing acceleration (the measured channel)
    states : ndarray, shape (n, 12) or (n, 16)   y_p, y_g, z_p, z_g (m), theta_p, theta_g (rad),
        their velocities; with the off-line-of-action translations (``model.off_loa``) then
        x_p, x_g (m) and their velocities
    mesh_deflection_m, mesh_velocity_m_s : ndarray, shape (n,)   the phase plane
    poincare : ndarray, shape (N,)   normal mesh deflection once per mesh period, m
    poincare_velocity : ndarray, shape (N,)   its rate at the same instants, m/s
    motion : str   "period-1" | "period-2" | "period-n" | "quasi-periodic" | "chaotic"
    motion_evidence : dict   the classifier's numbers (see :func:`simulator.motion.classify`)
    """

    t_s: np.ndarray
    accel_m_s2: np.ndarray
    states: np.ndarray
    mesh_deflection_m: np.ndarray
    mesh_velocity_m_s: np.ndarray
    poincare: np.ndarray
    poincare_velocity: np.ndarray
    mesh_hz: float
    pinion_hz: float
    wheel_hz: float
    fs_hz: float
    motion: str
    motion_evidence: dict[str, Any]
    transient_periods: int
    steps_per_mesh: int
    method: str
    model: GearPairModel = field(repr=False)


@dataclass
class RawRun:
    """Output of :func:`integrate`: samples at ``t_out`` and once per mesh period."""

    out: np.ndarray  # (n_out, n_state + 3)
    poinc: np.ndarray  # (n_periods, n_state + 3)
    stats: np.ndarray  # (7,) acceleration moments over the internal steps (rk4 only)
    x_end: np.ndarray
    t_end: float
    dt: float
    info: dict[str, Any]


def integrate(m: GearPairModel, *, n_transient: int, n_periods: int, t_out: np.ndarray,
              method: str = "rk4", model: int = kn.MODEL_DIM, spp: int | None = None,
              rtol: float = 1e-8, x0: np.ndarray | None = None) -> RawRun:
    """Integrate ``n_transient`` unrecorded then ``n_periods`` recorded mesh periods.

    Times are seconds for ``MODEL_DIM`` and tau = w_n t for ``MODEL_NONDIM``; ``t_out`` is in
    the same unit, counted from t = 0 (the start of the transient).
    """
    p = param_vector(m, model)
    n = m.n_state if model == kn.MODEL_DIM else kn.N_STATE[model]
    x0 = static_state(m, model) if x0 is None else np.asarray(x0, dtype=float)
    tunit = 1.0 if model == kn.MODEL_DIM else p[kn.D_WN]  # tau per second
    period = tunit / m.mesh_hz
    t_out = np.ascontiguousarray(t_out, dtype=float)
    out = np.zeros((t_out.size, n + ig.N_DERIVED))
    poinc = np.zeros((n_periods, n + ig.N_DERIVED))
    stats = np.zeros(ig.N_STATS)
    stats[5], stats[6] = np.inf, -np.inf
    spp = steps_per_mesh(m) if spp is None else int(spp)
    ext = None if m.ext is None else np.ascontiguousarray(m.ext, dtype=float)
    if method == "rk4":
        dt = period / spp
        x = ig.rk4_run(model, x0, 0.0, dt, n_transient * spp, n_periods * spp, spp, p,
                       m.table, ext, t_out, out, poinc, stats)
        info = {"steps": (n_transient + n_periods) * spp, "rhs_calls":
                4 * (n_transient + n_periods) * spp}
    elif method == "dp45":
        dt = period / spp
        ls, vs = scales(m)
        if model == kn.MODEL_DIM:
            rp, rg = m.base_radius_pinion_m, m.base_radius_wheel_m
            atol = rtol * np.array([ls, ls, ls, ls, ls / rp, ls / rg, vs, vs, vs, vs,
                                    vs / rp, vs / rg] + [ls, ls, vs, vs] * m.off_loa)
        else:
            atol = np.full(n, rtol)
        t_p = (n_transient + np.arange(n_periods)) * period
        x, counts = ig.dp45(model, x0, 0.0, (n_transient + n_periods) * period, p, m.table,
                            ext, t_out, out, t_p, poinc, rtol, atol, dt, period / 4)
        info = {"steps": int(counts[0]), "rejected": int(counts[1]),
                "rhs_calls": int(counts[2])}
    else:
        raise ValueError(f"`method` must be one of {METHODS}, got {method!r}")
    return RawRun(out, poinc, stats, x, (n_transient + n_periods) * period, dt, info)


def run(m: GearPairModel, *, seconds: float = 1.0, fs_hz: float = 25600.0,
        method: str = "rk4", transient: str | int = "auto", rtol: float = 1e-8,
        seed: int | None = None, classify: bool = True) -> SimulationResult:
    """Simulate a :class:`GearPairModel` (the core of :func:`simulate`)."""
    if method not in METHODS:
        raise ValueError(f"`method` must be one of {METHODS}, got {method!r}")
    if not (math.isfinite(seconds) and seconds > 0):
        raise ValueError(f"`seconds` must be a positive finite number, got {seconds!r}")
    if not (math.isfinite(fs_hz) and fs_hz > 0):
        raise ValueError(f"`fs_hz` must be a positive finite number, got {fs_hz!r}")
    if not (math.isfinite(rtol) and 0 < rtol < 1):
        raise ValueError(f"`rtol` must lie in (0, 1), got {rtol!r}")
    if transient == "auto":
        n_tr = transient_periods(m)
    elif isinstance(transient, int | np.integer) and not isinstance(transient, bool) \
            and transient >= 0:
        n_tr = int(transient)
    else:
        raise ValueError(f"`transient` must be \"auto\" or a whole number of mesh periods >= 0, "
                         f"got {transient!r}")
    x0 = static_state(m)
    if seed is not None:
        rng = np.random.default_rng(seed)
        ls, _ = scales(m)
        x0[:4] += rng.normal(scale=0.1 * ls, size=4)
    period = 1.0 / m.mesh_hz
    n_per = max(1, math.ceil(seconds / period - 1e-9))
    n_out = max(1, int(round(seconds * fs_hz)))
    t_rec0 = n_tr * period
    t_out = t_rec0 + np.arange(n_out) / fs_hz
    spp = steps_per_mesh(m)
    raw = integrate(m, n_transient=n_tr, n_periods=n_per, t_out=t_out, method=method,
                    spp=spp, rtol=rtol, x0=x0)
    ns = m.n_state
    out = raw.out
    px, pv = raw.poinc[:, ns + ig.C_DN], raw.poinc[:, ns + ig.C_VN]
    if classify:
        cls, ev = motion.classify_model(m, px, pv, x_start=raw.x_end, t_start=raw.t_end,
                                        spp=spp)
    else:
        cls, ev = "unclassified", {}
    return SimulationResult(
        t_s=t_out - t_rec0, accel_m_s2=out[:, ns + ig.C_ACCEL].copy(), states=out[:, :ns].copy(),
        mesh_deflection_m=out[:, ns + ig.C_DN].copy(),
        mesh_velocity_m_s=out[:, ns + ig.C_VN].copy(),
        poincare=px.copy(), poincare_velocity=pv.copy(), mesh_hz=m.mesh_hz, pinion_hz=m.pinion_hz,
        wheel_hz=m.wheel_hz, fs_hz=float(fs_hz), motion=cls, motion_evidence=ev,
        transient_periods=n_tr, steps_per_mesh=spp, method=method, model=m)


def simulate(gb, *, rpm: float, torque_nm: float, wear_mm: float = 0.0, seconds: float = 1.0,
             fs_hz: float | None = None, method: str = "rk4", transient: str | int = "auto",
             rtol: float = 1e-8, seed: int | None = None) -> SimulationResult:
    """Simulate the gearbox at a pinion speed, load and wear: the measured channel and states.

    Parameters
    ----------
    gb : simulator.params.Gearbox
    rpm : float   pinion shaft speed, r/min
    torque_nm : float   pinion (input) torque, N m
    wear_mm : float   uniform flank wear depth h, mm (Eq. 20-24)
    seconds : float   recorded duration after the transient, s
    fs_hz : float, optional   sampling rate; default ``gb.measurement.sampling_rate_hz``
    method : {"rk4", "dp45"}   fixed-step RK4 or adaptive Dormand-Prince 5(4)
    transient : "auto" or int   mesh periods discarded first ("auto": :func:`transient_periods`)
    rtol : float   relative tolerance of "dp45"
    seed : int, optional   perturbs the initial displacements (to look for coexisting motions)

    Returns
    -------
    SimulationResult
    """
    fs = gb.measurement.sampling_rate_hz if fs_hz is None else fs_hz
    m = excitation.build(gb, wear_mm=wear_mm, rpm=rpm, torque_nm=torque_nm)
    return run(m, seconds=seconds, fs_hz=fs, method=method, transient=transient, rtol=rtol,
               seed=seed)
