"""Parameter vector of the compiled kernel and the scales of the relative motion.

Both the integrators' callers (:mod:`simulator.dynamics`) and the motion classifier
(:mod:`simulator.motion`) need these numbers of a :class:`~simulator.excitation.GearPairModel`;
they live here so that neither module imports the other for them.
"""

from __future__ import annotations

import math

import numpy as np

from simulator import kernel as kn
from simulator.excitation import GearPairModel
from simulator.params import MESH_DAMPING_FORMS


def equivalent_mass(m: GearPairModel) -> float:
    """m_e of Eq. (8): ``I_p I_g / (I_p R_g^2 + I_g R_p^2)``, kg."""
    ip, ig_ = m.inertia_pinion_kg_m2, m.inertia_wheel_kg_m2
    return ip * ig_ / (ip * m.base_radius_wheel_m**2 + ig_ * m.base_radius_pinion_m**2)


def natural_frequency(m: GearPairModel) -> float:
    """w_n of Eq. (7): ``sqrt(k_mean / m_e)``, rad/s."""
    return math.sqrt(m.k_mean_n_m / equivalent_mass(m))


def length_scale(m: GearPairModel) -> float:
    """b_s of Eq. (4)-(10): the normal half-clearance, or 1 um when there is no backlash."""
    return m.half_clearance_m if m.half_clearance_m > 0 else 1e-6


def scales(m: GearPairModel) -> tuple[float, float]:
    """Length (m) and velocity (m/s) scales of the relative motion: b_s and b_s w_n."""
    bs = length_scale(m)
    return bs, bs * natural_frequency(m)


def param_vector(m: GearPairModel, model: int = kn.MODEL_DIM) -> np.ndarray:
    """Parameter vector of the kernel (layout in :mod:`simulator.kernel`).

    For ``MODEL_NONDIM`` it also holds the Eq. (10) coefficients: ``eta`` bearing damping,
    ``K`` stiffness and ``epsilon`` mesh damping ratios over ``w_n = sqrt(k_mean / m_e)``
    (Eq. 7-8), the dead-zone threshold ``(b + h) / b_s`` and ``F K_30 / b_s``, F = T_p / R_p.
    ``p[P_DMODE]`` codes the mesh-damping form (``kernel.DAMPING_PAPER`` / ``_IN_CONTACT``);
    ``p[P_KPX..P_CGX]`` the off-line-of-action bearings, ``p[P_SCOS]``, ``p[P_SSIN]`` the sensor
    direction (both read by the dimensional model only).
    """
    if m.mesh_damping not in MESH_DAMPING_FORMS:
        raise ValueError(f"`mesh_damping` must be one of {MESH_DAMPING_FORMS}, "
                         f"got {m.mesh_damping!r}")
    p = np.zeros(kn.N_PARAM)
    cpy, cgy, cpz, cgz = m.bearing_damping()
    vals = {kn.P_MP: m.mass_pinion_kg, kn.P_MG: m.mass_wheel_kg, kn.P_IP: m.inertia_pinion_kg_m2,
            kn.P_IG: m.inertia_wheel_kg_m2, kn.P_RP: m.base_radius_pinion_m,
            kn.P_RG: m.base_radius_wheel_m, kn.P_KPY: m.k_py_n_m, kn.P_KGY: m.k_gy_n_m,
            kn.P_KPZ: m.k_pz_n_m, kn.P_KGZ: m.k_gz_n_m, kn.P_CPY: cpy, kn.P_CGY: cgy,
            kn.P_CPZ: cpz, kn.P_CGZ: cgz, kn.P_CM: m.mesh_damping_n_s_m,
            kn.P_COSB: math.cos(m.helix_angle_rad), kn.P_SINB: math.sin(m.helix_angle_rad),
            kn.P_BH: m.half_clearance_m, kn.P_TP: m.torque_pinion_nm, kn.P_TG: m.torque_wheel_nm,
            kn.P_FMESH: m.mesh_hz, kn.P_TABINV: 1.0 / m.table_periods, kn.P_U0: 0.0,
            kn.P_EXTF: m.ext_hz, kn.P_MH: m.housing_mass_kg, kn.P_KMEAN: m.k_mean_n_m,
            kn.P_IMP: 1 / m.mass_pinion_kg, kn.P_IMG: 1 / m.mass_wheel_kg,
            kn.P_IIP: 1 / m.inertia_pinion_kg_m2, kn.P_IIG: 1 / m.inertia_wheel_kg_m2,
            kn.P_DMODE: (kn.DAMPING_PAPER, kn.DAMPING_IN_CONTACT)[
                MESH_DAMPING_FORMS.index(m.mesh_damping)]}
    kpx, kgx, cpx, cgx = m.off_loa_bearings()
    a = math.radians(m.sensor_direction_deg)
    vals.update({kn.P_KPX: kpx, kn.P_KGX: kgx, kn.P_CPX: cpx, kn.P_CGX: cgx,
                 kn.P_SCOS: math.cos(a), kn.P_SSIN: math.sin(a)})
    for i, v in vals.items():
        p[i] = v
    if model == kn.MODEL_NONDIM:
        me = equivalent_mass(m)
        wn = natural_frequency(m)
        bs = length_scale(m)
        mp, mg = m.mass_pinion_kg, m.mass_wheel_kg
        p[kn.D_ETA11] = cpy / (2 * mp * wn)
        p[kn.D_ETA21] = cgy / (2 * mg * wn)
        p[kn.D_ETA12] = cpz / (2 * mp * wn)
        p[kn.D_ETA22] = cgz / (2 * mg * wn)
        p[kn.D_K11] = m.k_py_n_m / (mp * wn**2)
        p[kn.D_K21] = m.k_gy_n_m / (mg * wn**2)
        p[kn.D_K12] = m.k_pz_n_m / (mp * wn**2)
        p[kn.D_K22] = m.k_gz_n_m / (mg * wn**2)
        p[kn.D_K10] = m.k_mean_n_m / (mp * wn**2)
        p[kn.D_K20] = m.k_mean_n_m / (mg * wn**2)
        p[kn.D_K0] = m.k_mean_n_m / (me * wn**2)  # = 1 by Eq. (7)
        p[kn.D_EPS10] = m.mesh_damping_n_s_m / (2 * mp * wn)
        p[kn.D_EPS20] = m.mesh_damping_n_s_m / (2 * mg * wn)
        p[kn.D_EPS0] = m.mesh_damping_n_s_m / (2 * me * wn)
        p[kn.D_THR] = m.half_clearance_m / bs
        p[kn.D_FK30B] = (m.torque_pinion_nm / m.base_radius_pinion_m) / (me * wn**2) / bs
        p[kn.D_CYC] = m.mesh_hz / wn
        p[kn.D_BS] = bs
        p[kn.D_WN] = wn
    return p
