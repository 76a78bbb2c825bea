"""Numeric inputs of the equations of motion, built from a gearbox, a wear depth and a load.

This is the one module of the dynamics that calls the stiffness side of the simulator
(geometry, bodies, mesh stiffness, backlash clearance, mesh damping, transmission error).
Everything downstream (kernel, integrators, sweeps) sees only the plain numbers and tables of
:class:`GearPairModel`, so synthetic tables can drive the same code in tests.

Tables are periodic over ``table_periods`` mesh periods. One mesh period is the default; a
once-per-revolution or per-tooth effect (:mod:`simulator.effects`) uses
``table_periods = z_p`` (a full pinion revolution) and the same kernel.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np
from scipy.interpolate import CubicSpline

from simulator import bodies, damping, geometry, stiffness, transmission_error, wear
from simulator.kernel import MODEL_DIM, N_EXT_OFF_LOA, N_STATE, N_STATE_OFF_LOA


def spline_table(k_n_m: np.ndarray, e_m: np.ndarray, periods: int = 1) -> np.ndarray:
    """Periodic cubic-spline table of stiffness and transmission error for the kernel.

    Parameters
    ----------
    k_n_m : ndarray, shape (n,)   mesh stiffness at mesh cycles ``u_i = i * periods / n``, N/m
    e_m : ndarray, shape (n,)   static transmission error at the same points, m
    periods : int   number of mesh periods the samples span

    Returns
    -------
    tab : ndarray, shape (n, 8)   ascending polynomial coefficients per interval, in powers of
        the fractional position inside the interval (0..1): k in columns 0-3, e in 4-7
    """
    k = np.asarray(k_n_m, dtype=float)
    e = np.asarray(e_m, dtype=float)
    if k.ndim != 1 or k.shape != e.shape or k.size < 4:
        raise ValueError("`k_n_m` and `e_m` must be 1-D arrays of equal length >= 4")
    if not (np.all(np.isfinite(k)) and np.all(np.isfinite(e))):
        raise ValueError("`k_n_m` and `e_m` must be finite")
    if not (isinstance(periods, int | np.integer) and periods >= 1):
        raise ValueError(f"`periods` must be a whole number >= 1, got {periods!r}")
    n = k.size
    u = np.arange(n + 1) * (periods / n)
    tab = np.empty((n, 8))
    for col, y in ((0, k), (4, e)):
        cs = CubicSpline(u, np.append(y, y[0]), bc_type="periodic")
        w = periods / n  # knot spacing in mesh cycles
        tab[:, col:col + 4] = cs.c[::-1].T * w ** np.arange(4)  # scipy: descending, in u
    return tab


def table_values(tab: np.ndarray, periods: int, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Evaluate a :func:`spline_table` at mesh cycles ``u`` (numpy, for analysis and tests)."""
    n = tab.shape[0]
    v = np.mod(u, periods) * (n / periods)
    i = np.minimum(v.astype(int), n - 1)
    s = v - i
    k = tab[i, 0] + s * (tab[i, 1] + s * (tab[i, 2] + s * tab[i, 3]))
    e = tab[i, 4] + s * (tab[i, 5] + s * (tab[i, 6] + s * tab[i, 7]))
    return k, e


@dataclass(frozen=True)
class GearPairModel:
    """Every number the 6-DOF equations need, in SI units (Eq. 1-3 symbols).

    ``table`` is a :func:`spline_table`; ``ext`` a periodic generalised-force table of
    frequency ``ext_hz`` (see :mod:`simulator.kernel`), None by default.
    ``nominal_half_clearance_m`` is the unworn normal half-clearance b, m (``half_clearance_m``
    is the worn one, the dead-zone threshold); None means the two are equal.
    ``k_px_n_m``, ``k_gx_n_m``: bearing stiffnesses off the line of action in the transverse
    plane (None: ``k_py_n_m``, ``k_gy_n_m``); they act only when ``ext`` has the two
    off-line-of-action force columns (:attr:`off_loa`). ``sensor_direction_deg``: the sensor's
    angle from the line of action (see :func:`simulator.kernel.measured`).
    """

    mass_pinion_kg: float
    mass_wheel_kg: float
    inertia_pinion_kg_m2: float
    inertia_wheel_kg_m2: float
    base_radius_pinion_m: float
    base_radius_wheel_m: float
    k_py_n_m: float
    k_gy_n_m: float
    k_pz_n_m: float
    k_gz_n_m: float
    bearing_damping_ratio: float
    mesh_damping_n_s_m: float
    helix_angle_rad: float
    half_clearance_m: float
    torque_pinion_nm: float
    teeth_pinion: int
    teeth_wheel: int
    pinion_hz: float
    housing_mass_kg: float
    k_mean_n_m: float
    table: np.ndarray = field(repr=False)
    table_periods: int = 1
    ext: np.ndarray | None = field(default=None, repr=False)
    ext_hz: float = 1.0
    nominal_half_clearance_m: float | None = None
    mesh_damping: str = "paper"  # one of simulator.params.MESH_DAMPING_FORMS
    k_px_n_m: float | None = None
    k_gx_n_m: float | None = None
    sensor_direction_deg: float = 0.0

    @property
    def off_loa(self) -> bool:
        """True when the off-line-of-action translations x_p, x_g are coordinates of the model:
        ``ext`` carries forces on them (16 states instead of the paper's 12)."""
        return self.ext is not None and self.ext.shape[1] == N_EXT_OFF_LOA

    @property
    def n_state(self) -> int:
        """Length of the dimensional state vector: 12 (Eq. 1-3) or 16 (with x_p, x_g)."""
        return N_STATE_OFF_LOA if self.off_loa else N_STATE[MODEL_DIM]

    def off_loa_bearings(self) -> tuple[float, float, float, float]:
        """k_px, k_gx (N/m) and c_px, c_gx (N s/m) off the line of action: ``2 zeta sqrt(k m)``
        with the transverse bearings' damping ratio."""
        kp = self.k_py_n_m if self.k_px_n_m is None else self.k_px_n_m
        kg = self.k_gy_n_m if self.k_gx_n_m is None else self.k_gx_n_m
        z = self.bearing_damping_ratio
        return (kp, kg, 2 * z * math.sqrt(kp * self.mass_pinion_kg),
                2 * z * math.sqrt(kg * self.mass_wheel_kg))

    @property
    def mesh_hz(self) -> float:
        return self.pinion_hz * self.teeth_pinion

    @property
    def wheel_hz(self) -> float:
        return self.pinion_hz * self.teeth_pinion / self.teeth_wheel

    @property
    def torque_wheel_nm(self) -> float:
        """Output torque in static balance, ``T_g = T_p R_g / R_p`` (F = T_p/R_p = T_g/R_g)."""
        return self.torque_pinion_nm * self.base_radius_wheel_m / self.base_radius_pinion_m

    def bearing_damping(self) -> tuple[float, float, float, float]:
        """c_py, c_gy, c_pz, c_gz (N s/m): ``2 zeta sqrt(k m)`` of each support."""
        z = self.bearing_damping_ratio
        return (2 * z * math.sqrt(self.k_py_n_m * self.mass_pinion_kg),
                2 * z * math.sqrt(self.k_gy_n_m * self.mass_wheel_kg),
                2 * z * math.sqrt(self.k_pz_n_m * self.mass_pinion_kg),
                2 * z * math.sqrt(self.k_gz_n_m * self.mass_wheel_kg))

    def with_speed(self, pinion_hz: float) -> GearPairModel:
        return replace(self, pinion_hz=float(pinion_hz))


def build(gb, *, wear_mm: float = 0.0, rpm: float, torque_nm: float,
          points: int = 256) -> GearPairModel:
    """The model numbers of gearbox ``gb`` at a wear depth and an operating point.

    Stiffness ``k_m(t)`` (potential-energy method, worn by ``wear_mm``, Eq. 11-14, 20-21), static
    transmission error (Eq. 15), normal half-clearance widened by the wear (Eq. 22-24); with
    ``gb.wear.shape = "archard"`` the wear is the Archard profile of
    :func:`simulator.wear.worn_mesh` (load-dependent TE and clearance), mesh
    damping (Eq. 19) from the mean stiffness, masses and inertias, from the stiffness-side modules.
    The tooth normal is taken at the base helix angle beta_b (``helix_angle_rad`` of the
    result); k, e and c_m are converted from the transverse line of action to the normal.
    """
    if not (math.isfinite(rpm) and rpm > 0):
        raise ValueError(f"`rpm` must be a positive finite number, got {rpm!r}")
    if not (math.isfinite(torque_nm) and torque_nm >= 0):
        raise ValueError(f"`torque_nm` must be a non-negative finite number, got {torque_nm!r}")
    if not (math.isfinite(wear_mm) and wear_mm >= 0):
        raise ValueError(f"`wear_mm` must be a non-negative finite number, got {wear_mm!r}")
    geo = geometry.GearGeometry.from_gearbox(gb)
    bp = bodies.body_properties(gb)
    worn = wear.worn_mesh(gb, wear_mm, torque_nm, points)  # uniform or Archard ([wear] shape)
    ms = stiffness.mesh_stiffness(gb, wear_mm=worn.stiffness_wear_mm, points=points)
    phase = np.asarray(ms.phase, dtype=float)
    k = np.asarray(ms.stiffness_n_m, dtype=float)
    e = np.asarray(transmission_error.static_te_m(gb, phase), dtype=float)
    e = e + np.interp(phase, np.arange(points) / points, worn.te_m, period=1.0)
    n = phase.size
    if not np.allclose(phase, np.arange(n) / n, atol=1e-9):
        # resample onto the uniform grid the spline table expects
        grid = np.arange(n) / n
        k = np.interp(grid, phase, k, period=1.0)
        e = np.interp(grid, phase, e, period=1.0)
    # the stiffness side refers k_m, e and c_m (Eq. 19) to the transverse line of action; the
    # kernel's mesh spring acts on the normal deflection, inclined at the base helix angle beta_b in
    # the plane of action: k_n = k_t / cos^2(beta_b), e_n = e_t cos(beta_b),
    # c_n = c_t / cos^2(beta_b), so the torsional coordinate R_p theta_p - R_g theta_g still
    # sees k_t, c_t and e_t exactly.
    beta_b = float(geo.base_helix_angle_rad)
    cb2 = math.cos(beta_b) ** 2
    k = k / cb2
    e = e * math.cos(beta_b)
    k_mean = float(ms.mean_n_m) / cb2
    c_m = float(damping.mesh_damping(gb, float(ms.mean_n_m))) / cb2
    sup = gb.supports
    return GearPairModel(
        mass_pinion_kg=float(bp.mass_pinion_kg), mass_wheel_kg=float(bp.mass_wheel_kg),
        inertia_pinion_kg_m2=float(bp.inertia_pinion_kg_m2),
        inertia_wheel_kg_m2=float(bp.inertia_wheel_kg_m2),
        base_radius_pinion_m=float(geo.base_radius_pinion_m),
        base_radius_wheel_m=float(geo.base_radius_wheel_m),
        k_py_n_m=sup.bearing_stiffness_transverse_n_m,
        k_gy_n_m=sup.bearing_stiffness_transverse_n_m,
        k_pz_n_m=sup.bearing_stiffness_axial_n_m, k_gz_n_m=sup.bearing_stiffness_axial_n_m,
        bearing_damping_ratio=sup.bearing_damping_ratio,
        mesh_damping_n_s_m=c_m, helix_angle_rad=beta_b,
        half_clearance_m=float(worn.half_clearance_m),
        nominal_half_clearance_m=float(wear.half_clearance_m(gb, 0.0)),
        mesh_damping=gb.mesh.damping,
        torque_pinion_nm=float(torque_nm),
        teeth_pinion=gb.gear_pair.teeth_pinion, teeth_wheel=gb.gear_pair.teeth_wheel,
        pinion_hz=rpm / 60.0, housing_mass_kg=gb.measurement.housing_modal_mass_kg,
        k_mean_n_m=k_mean, table=spline_table(k, e, 1), table_periods=1,
        k_px_n_m=sup.bearing_stiffness_off_loa_n_m, k_gx_n_m=sup.bearing_stiffness_off_loa_n_m,
        sensor_direction_deg=float(gb.measurement.sensor_direction_deg),
    )
