"""Compiled right-hand sides of the gear-pair equations of motion (numba ``njit``, cached on disk).

Two forms of the same physics, selected by the integer ``model``:

``MODEL_DIM`` (0)
    Eq. (1)-(3) of the seed paper, dimensional, 12 states
    ``x = [y_p, y_g, z_p, z_g, theta_p, theta_g, and their 6 velocities]`` (m, rad, m/s, rad/s).
    The angles are the vibratory parts about the nominal rotation. OCR typos of the paper
    corrected: third line an acceleration, last line ``-T_g + F_y R_g``,
    one transmission-error displacement ``e(t)`` and its derivative in the damping bracket, the
    same combination in both brackets. The mesh force acts along the tooth normal on the normal
    mesh deflection ``delta_n = cos(b) (y_p - y_g + R_p theta_p - R_g theta_g)
    + sin(b) (z_p - z_g) - e(t)``, with the backlash dead zone of normal half-clearance ``b``
    (``+ h`` with wear) applied to ``delta_n``; the transverse part is ``F_n cos(b)``, the axial
    part ``F_n sin(b)``.

    With an off-line-of-action force table (``ext`` of 8 columns, the tooth friction of
    :mod:`simulator.effects`) the dimensional model carries 16 states: the 12 above followed by
    ``x_p, x_g, x_p', x_g'``, the translations of pinion and wheel perpendicular to the line of
    action in the transverse plane (m, m/s), each on its bearing (``k_px``, ``c_px``, ``k_gx``,
    ``c_gx``): ``m_p x_p'' + c_px x_p' + k_px x_p = F_xp(t)`` and likewise for the wheel. The
    mesh force has no component along x (it acts on the normal, which lies in the plane of the
    line of action and the axis), so x does not enter delta_n and Eq. (1)-(3) are unchanged; the
    12-state layout is the paper's model exactly (the kernel tells the two by ``x.shape[0]``).

Mesh damping (``p[P_DMODE]``, the gearbox's ``[mesh] damping``)
    ``"paper"`` (default): ``F_n = k f(delta_n) + c_m delta_n'`` as in Eq. (3), so the damping
    force acts across the backlash gap too (a tension while the teeth are apart).
    ``"in_contact"``: the contact-gated force of :func:`contact_force`. Both models read it.

``MODEL_NONDIM`` (1)
    Eq. (4)-(10), dimensionless, 10 states ``[zeta_1..zeta_5, their 5 derivatives]`` with
    ``zeta_i = (y_p, y_g, z_p, z_g, R_p theta_p - R_g theta_g) / b_s`` and ``tau = w_n t``.
    The paper's two relative displacements y_1, y_2 (Eq. 4-5) with their projected thresholds
    (Eq. 17-18) are replaced by the one normal deflection
    ``y_n = cos(b)(zeta_1 - zeta_2 + zeta_5) + sin(b)(zeta_3 - zeta_4) - e/b_s``, whose dead-zone
    threshold is ``(b + h) / b_s`` (the dimensional form, made dimensionless), and the second
    derivatives on the left of Eq. (10) are restored; zeta_5 has no support stiffness.

Excitation tables
    The mesh stiffness ``k`` and the static transmission error ``e`` are periodic cubic splines
    over P mesh periods (1 by default; ``z_p`` when a once-per-revolution or per-tooth
    effect is present; ``p[P_TABINV] = 1/P``), stored as ascending polynomial coefficients per
    knot interval, ``tab[:, 0:4]`` for k (N/m) and ``tab[:, 4:8]`` for e (m), in powers of the
    fractional position inside the interval (0..1). The table is read at the mesh cycle count
    ``u(t)``, computed from the pinion angle by :func:`mesh_cycles` (the place where a speed
    fluctuation will modulate it).

External forces
    ``ext``, shape ``(m, 6)``: generalised forces on the six coordinates (N, N, N, N, N m, N m),
    tabulated uniformly over one period of frequency ``p[P_EXTF]`` (Hz) and linearly
    interpolated; ``None`` means none and compiles a specialisation without that code (numba
    prunes the branch), so the paper's model pays nothing for the hook. Only the dimensional
    model reads it. Two more columns (8 in all) are forces on ``x_p``, ``x_g`` (N); they
    need the 16-state layout.

Sensor direction (``p[P_SCOS]``, ``p[P_SSIN]``: cosine and sine of the gearbox's
``[measurement] sensor_direction_deg``)
    :func:`measured` reads ``cos(a) a_loa + sin(a) a_x``, ``a_loa`` the line-of-action housing
    acceleration of the paper's channel and ``a_x`` the off-line-of-action pinion bearing force
    over the housing modal mass. ``sin(a) = 0`` returns ``a_loa`` untouched.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from simulator.backlash import dead_zone  # Eq. (16)/(22), dimensional, normal clearance

MODEL_DIM = 0
MODEL_NONDIM = 1
N_STATE = (12, 10)
N_STATE_OFF_LOA = 16  # dimensional model with the off-line-of-action translations x_p, x_g
N_EXT, N_EXT_OFF_LOA = 6, 8  # ext columns: the six coordinates (+ forces on x_p, x_g)

# --- parameter vector layout, dimensional model (SI units) ---
P_MP, P_MG, P_IP, P_IG, P_RP, P_RG = 0, 1, 2, 3, 4, 5
P_KPY, P_KGY, P_KPZ, P_KGZ = 6, 7, 8, 9
P_CPY, P_CGY, P_CPZ, P_CGZ, P_CM = 10, 11, 12, 13, 14
P_COSB, P_SINB, P_BH, P_TP, P_TG = 15, 16, 17, 18, 19
P_FMESH, P_TABINV, P_U0, P_EXTF, P_MH, P_KMEAN = 20, 21, 22, 23, 24, 25  # TABINV 1/periods
P_IMP, P_IMG, P_IIP, P_IIG = 26, 27, 28, 29  # reciprocals of m_p, m_g, I_p, I_g
# --- dimensionless model (Eq. 10 coefficients) ---
D_ETA11, D_ETA21, D_ETA12, D_ETA22 = 30, 31, 32, 33
D_K11, D_K21, D_K12, D_K22, D_K10, D_K20, D_K0 = 34, 35, 36, 37, 38, 39, 40
D_EPS10, D_EPS20, D_EPS0, D_THR, D_FK30B = 41, 42, 43, 44, 45
D_CYC, D_BS, D_WN = 46, 47, 48  # mesh cycles per unit tau, length scale b_s (m), w_n (rad/s)
P_DMODE = 49  # mesh damping form: DAMPING_PAPER or DAMPING_IN_CONTACT
P_KPX, P_KGX, P_CPX, P_CGX = 50, 51, 52, 53  # off-line-of-action bearings, N/m, N s/m
P_SCOS, P_SSIN = 54, 55  # cosine, sine of the sensor direction from the line of action
N_PARAM = 56
DAMPING_PAPER, DAMPING_IN_CONTACT = 0.0, 1.0  # codes of params.MESH_DAMPING_FORMS, in order


@njit(cache=True, inline="always")
def contact_force(dn, half_clearance, f_elastic, f_damping):
    """Normal mesh force with the damping gated by contact (``[mesh] damping = "in_contact"``).

    Drive flank in contact (``dn > b``): ``max(f_elastic + f_damping, 0)``; back flank
    (``dn < -b``): ``min(f_elastic + f_damping, 0)``; teeth apart (``|dn| <= b``): 0. So the
    damping acts only while the teeth touch and never pulls them together (the total force
    never changes sign against the elastic one: no tension on the drive flank).
    """
    if dn > half_clearance:
        f = f_elastic + f_damping
        return f if f > 0.0 else 0.0
    if dn < -half_clearance:
        f = f_elastic + f_damping
        return f if f < 0.0 else 0.0
    return 0.0


@njit(cache=True, inline="always")
def table_eval(tab, p, u):
    """Stiffness k, TE e and de/du at mesh cycle ``u`` from the spline table (see module doc)."""
    n = tab.shape[0]
    v = u * p[P_TABINV]
    v = (v - np.floor(v)) * n
    i = int(v)
    if i >= n:
        i = n - 1
    s = v - i
    k = tab[i, 0] + s * (tab[i, 1] + s * (tab[i, 2] + s * tab[i, 3]))
    e = tab[i, 4] + s * (tab[i, 5] + s * (tab[i, 6] + s * tab[i, 7]))
    de = (tab[i, 5] + s * (2.0 * tab[i, 6] + 3.0 * s * tab[i, 7])) * (n * p[P_TABINV])
    return k, e, de


@njit(cache=True, inline="always")
def mesh_cycles(model, t, p):
    """Mesh cycles elapsed at time ``t`` and their rate (cycles per unit time of the model).

    The pinion angle is nominal here (constant speed); a speed fluctuation modulates
    it in this one place.
    """
    if model == MODEL_DIM:
        return p[P_FMESH] * t + p[P_U0], p[P_FMESH]
    return p[D_CYC] * t + p[P_U0], p[D_CYC]


@njit(cache=True, inline="always")
def mesh_deflection(model, t, x, p, tab):
    """Normal mesh deflection and its rate: (m, m/s) or dimensionless (Eq. 4-5 combined)."""
    u, rate = mesh_cycles(model, t, p)
    k, e, de = table_eval(tab, p, u)
    cb = p[P_COSB]
    sb = p[P_SINB]
    if model == MODEL_DIM:
        rp = p[P_RP]
        rg = p[P_RG]
        dt_ = x[0] - x[1] + rp * x[4] - rg * x[5]
        vt = x[6] - x[7] + rp * x[10] - rg * x[11]
        return cb * dt_ + sb * (x[2] - x[3]) - e, cb * vt + sb * (x[8] - x[9]) - de * rate, k
    bs = p[D_BS]
    dn = cb * (x[0] - x[1] + x[4]) + sb * (x[2] - x[3]) - e / bs
    vn = cb * (x[5] - x[6] + x[9]) + sb * (x[7] - x[8]) - de * rate / bs
    return dn, vn, k


@njit(cache=True, inline="always")
def rhs_dim(t, x, p, tab, ext, dx):
    """Eq. (1)-(3), dimensional (see module doc); writes dx/dt."""
    u = p[P_FMESH] * t + p[P_U0]
    k, e, de = table_eval(tab, p, u)
    cb = p[P_COSB]
    sb = p[P_SINB]
    rp = p[P_RP]
    rg = p[P_RG]
    dn = cb * (x[0] - x[1] + rp * x[4] - rg * x[5]) + sb * (x[2] - x[3]) - e
    vn = cb * (x[6] - x[7] + rp * x[10] - rg * x[11]) + sb * (x[8] - x[9]) - de * p[P_FMESH]
    if p[P_DMODE] == DAMPING_PAPER:
        fn = k * dead_zone(dn, p[P_BH]) + p[P_CM] * vn  # normal mesh force, N (Eq. 3)
    else:
        fn = contact_force(dn, p[P_BH], k * dead_zone(dn, p[P_BH]), p[P_CM] * vn)
    fy = fn * cb
    fz = fn * sb
    g0 = -fy
    g1 = fy
    g2 = -fz
    g3 = fz
    g4 = p[P_TP] - fy * rp
    g5 = -p[P_TG] + fy * rg
    gxp = 0.0
    gxg = 0.0
    if ext is not None:  # resolved at compile time: None compiles no external-force code
        m = ext.shape[0]
        s = t * p[P_EXTF]
        s = (s - np.floor(s)) * m
        i = int(s)
        if i >= m:
            i = m - 1
        j = i + 1 if i + 1 < m else 0
        a = s - i
        g0 += ext[i, 0] + a * (ext[j, 0] - ext[i, 0])
        g1 += ext[i, 1] + a * (ext[j, 1] - ext[i, 1])
        g2 += ext[i, 2] + a * (ext[j, 2] - ext[i, 2])
        g3 += ext[i, 3] + a * (ext[j, 3] - ext[i, 3])
        g4 += ext[i, 4] + a * (ext[j, 4] - ext[i, 4])
        g5 += ext[i, 5] + a * (ext[j, 5] - ext[i, 5])
        if ext.shape[1] > N_EXT:  # forces on the off-line-of-action translations
            gxp = ext[i, 6] + a * (ext[j, 6] - ext[i, 6])
            gxg = ext[i, 7] + a * (ext[j, 7] - ext[i, 7])
    dx[0] = x[6]
    dx[1] = x[7]
    dx[2] = x[8]
    dx[3] = x[9]
    dx[4] = x[10]
    dx[5] = x[11]
    dx[6] = (g0 - p[P_CPY] * x[6] - p[P_KPY] * x[0]) * p[P_IMP]
    dx[7] = (g1 - p[P_CGY] * x[7] - p[P_KGY] * x[1]) * p[P_IMG]
    dx[8] = (g2 - p[P_CPZ] * x[8] - p[P_KPZ] * x[2]) * p[P_IMP]
    dx[9] = (g3 - p[P_CGZ] * x[9] - p[P_KGZ] * x[3]) * p[P_IMG]
    dx[10] = g4 * p[P_IIP]
    dx[11] = g5 * p[P_IIG]
    if x.shape[0] > N_STATE[MODEL_DIM]:  # x_p, x_g on their bearings (no mesh coupling)
        dx[12] = x[14]
        dx[13] = x[15]
        dx[14] = (gxp - p[P_CPX] * x[14] - p[P_KPX] * x[12]) * p[P_IMP]
        dx[15] = (gxg - p[P_CGX] * x[15] - p[P_KGX] * x[13]) * p[P_IMG]


@njit(cache=True, inline="always")
def rhs_nondim(t, x, p, tab, dx):
    """Eq. (10), dimensionless (see module doc); k / k_mean multiplies the K coefficients."""
    u = p[D_CYC] * t + p[P_U0]
    k, e, de = table_eval(tab, p, u)
    cb = p[P_COSB]
    sb = p[P_SINB]
    bs = p[D_BS]
    dn = cb * (x[0] - x[1] + x[4]) + sb * (x[2] - x[3]) - e / bs
    vn = cb * (x[5] - x[6] + x[9]) + sb * (x[7] - x[8]) - de * p[D_CYC] / bs
    f = k / p[P_KMEAN] * dead_zone(dn, p[D_THR])
    if p[P_DMODE] == DAMPING_PAPER:  # Eq. (10): the mesh terms of the pinion, wheel, relative
        a1 = p[D_K10] * f + 2 * p[D_EPS10] * vn
        a2 = p[D_K20] * f + 2 * p[D_EPS20] * vn
        a0 = p[D_K0] * f + 2 * p[D_EPS0] * vn
    else:  # the gated force in the relative coordinate's units, shared by the masses
        a0 = contact_force(dn, p[D_THR], p[D_K0] * f, 2 * p[D_EPS0] * vn)
        a1 = p[D_K10] / p[D_K0] * a0
        a2 = p[D_K20] / p[D_K0] * a0
    for i in range(5):
        dx[i] = x[5 + i]
    dx[5] = -2 * p[D_ETA11] * x[5] - p[D_K11] * x[0] - cb * a1
    dx[6] = -2 * p[D_ETA21] * x[6] - p[D_K21] * x[1] + cb * a2
    dx[7] = -2 * p[D_ETA12] * x[7] - p[D_K12] * x[2] - sb * a1
    dx[8] = -2 * p[D_ETA22] * x[8] - p[D_K22] * x[3] + sb * a2
    dx[9] = p[D_FK30B] - cb * a0


@njit(cache=True, inline="always")
def rhs(model, t, x, p, tab, ext, dx):
    """Write dx/dt into ``dx``: Eq. (1)-(3) for MODEL_DIM, Eq. (10) for MODEL_NONDIM."""
    if model == MODEL_DIM:
        rhs_dim(t, x, p, tab, ext, dx)
    else:
        rhs_nondim(t, x, p, tab, dx)


@njit(cache=True, inline="always")
def measured(model, x, p):
    """Pinion-housing acceleration, m/s^2: dynamic pinion bearing force / modal mass, read in
    the sensor's direction.

    The line-of-action bearing force is ``k_py y_p + c_py y_p'``; its static part ``T_p / R_p``
    (the mean of the transverse mesh force in any bounded steady motion, by the torque balance)
    is removed, as an AC-coupled accelerometer does. A sensor at angle ``a`` from the line of
    action reads ``cos(a)`` of that plus ``sin(a)`` of the off-line-of-action bearing force
    ``k_px x_p + c_px x_p'`` over the modal mass (zero without the 16-state layout: then
    nothing drives x). ``sin(a) = 0`` returns the line-of-action value unchanged.
    """
    if model == MODEL_DIM:
        f = p[P_KPY] * x[0] + p[P_CPY] * x[6]
    else:
        f = p[P_KPY] * p[D_BS] * x[0] + p[P_CPY] * p[D_BS] * p[D_WN] * x[5]
    a = (f + p[P_TP] / p[P_RP]) / p[P_MH]
    if p[P_SSIN] == 0.0:
        return a
    a = p[P_SCOS] * a
    if model == MODEL_DIM and x.shape[0] > N_STATE[MODEL_DIM]:
        a += p[P_SSIN] * (p[P_KPX] * x[12] + p[P_CPX] * x[14]) / p[P_MH]
    return a


