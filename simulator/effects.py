"""The catalogue of effects the seed paper's model lacks, as physical additions to the simulator.

Each effect is a parameterised change of what drives the 6-DOF equations of motion (Eq. 1-3):
the periodic stiffness / transmission-error tables ``k_m(u)``, ``e(u)`` of
:mod:`simulator.excitation` (read by the kernel at mesh cycle ``u``), its external generalised
force table ``ext`` (forces on ``y_p, y_g, z_p, z_g``, moments on ``theta_p, theta_g``), the
pinion's angle against time, or the path from the pinion bearing force to the sensor.

===========================  =============================================================
``eccentricity``             runout ``E`` of pinion / wheel, as the mesh reaches the sensor
                             (Randall 1982; McFadden 1986): TE term ``d = E cos alpha_t
                             cos(2 pi u / z + phi)`` (once per revolution, projected on the
                             line of action); phase modulation of the mesh: the runout moves
                             the contact ``d`` along the line of action, so the tooth-pair
                             tables are read at ``u + d / p_bt``; centre-distance modulation:
                             ``Delta a = E sin(...)`` changes the transverse contact ratio by
                             ``-Delta a / (p_bt sin alpha_t)`` and ``k_m`` in proportion; load
                             (amplitude) modulation: the stage's response scaled by
                             ``1 + mu cos(theta + phi_L)`` over the gear's turn ``theta``
                             (``*_load_depth`` ``mu`` = ``Delta F / F``: the once-per-turn
                             mesh-load change the drive line's torsional stiffness makes of the
                             runout, which the free-rotating pair of Eq. 1-3 cannot carry);
                             ``dynamic_load_increase`` ``g`` (default 0, off): the stage's
                             dynamic mesh force times ``1 + g``, the rise of the dynamic
                             factor's increment ``K_v - 1`` that a gear's runout (its
                             accumulated pitch deviation ``F_p ~ 2 E`` entering the effective
                             pitch deviation) makes (ISO 6336-1 Method B: ``K_v - 1`` linear in
                             the effective pitch and profile deviations; Velex & Maatar 1996 on
                             mounting errors); raises the mesh lines and their sidebands
``transfer_path_resonance``  a housing mode (``f_n``, ``zeta``) between bearing and sensor: the
                             sensor reads ``a_h + g a_rel``, ``a_rel`` the relative acceleration
                             of a base-excited oscillator driven by the housing acceleration
                             ``a_h`` (exact ZOH-free discretisation in the frequency domain)
``bearing_defect``           outer (race = 0) / inner (race = 1) race defect at ``order x f_p``;
                             inner race modulated by the load zone once per pinion revolution.
                             ``ring_hz = 0``: half-sine force pulses on ``y_p`` through the gear
                             dynamics. ``ring_hz > 0`` (as measured, McFadden & Smith 1984):
                             each impact rings a housing structural mode (``ring_hz``,
                             ``damping_ratio``) at the sensor, ``accel_m_s2`` peak, arrival
                             times jittered by the rolling elements' ``slip`` (fraction)
``speed_fluctuation``        pinion angle ``phi(t) = 2 pi f_p (t + eps / (2 pi f_s)
                             sin(2 pi f_s t))``: the response is read at the fluctuating angle
                             (quasi-static: ``f_s`` well below the first mode)
``tooth_friction``           Coulomb sliding friction ``mu F`` of every contact, reversing at the
                             pitch point; its moments about both gear centres (arms ``rho_p``,
                             ``rho_g``), averaged over contact lines of the helical face, and its
                             force perpendicular to the line of action on both gears (equal and
                             opposite), on the off-line-of-action translations ``x_p``, ``x_g``
``wear_profile``             Archard wear ``h(s) = h_max |s - s_P| / max |s - s_P|`` (zero at the
                             pitch point P, growing with sliding): the stiffness of the mean
                             wear depth (sim's uniform-wear stiffness, Eq. 20-21) and the TE of
                             the profile deviation averaged over the contact lines
``local_tooth_defect``       one pinion tooth loses a fraction of its stiffness (crack) and
                             material ``spall_um`` deep while it is in mesh (once per revolution)
===========================  =============================================================

Only the dimensional model (``MODEL_DIM``) carries the ``ext`` table. With ``tooth_friction``
the table has 8 columns (forces on ``x_p``, ``x_g`` last) and the model 16 states
(:mod:`simulator.kernel`); without it the paper's 12-state model runs unchanged.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace

import numpy as np
from scipy.signal import fftconvolve

from simulator import dynamics, excitation, geometry
from simulator.excitation import spline_table, table_values
from simulator.kernel import N_EXT, N_EXT_OFF_LOA

EFFECT_NAMES = ("eccentricity", "transfer_path_resonance", "bearing_defect", "speed_fluctuation",
                "tooth_friction", "wear_profile", "local_tooth_defect")

# name -> {parameter: (default, low, high)}; units in the parameter names.
PARAMETERS: dict[str, dict[str, tuple[float, float, float]]] = {
    "eccentricity": {"pinion_um": (0.0, 0.0, 200.0), "pinion_phase_rad": (0.0, -7.0, 7.0),
                     "wheel_um": (0.0, 0.0, 200.0), "wheel_phase_rad": (0.0, -7.0, 7.0),
                     "pinion_load_depth": (0.0, 0.0, 1.0),
                     "pinion_load_phase_rad": (0.0, -7.0, 7.0),
                     "wheel_load_depth": (0.0, 0.0, 1.0),
                     "wheel_load_phase_rad": (0.0, -7.0, 7.0),
                     "dynamic_load_increase": (0.0, 0.0, 3.0)},
    "transfer_path_resonance": {"freq_hz": (3000.0, 10.0, 1e6), "damping_ratio": (0.03, 1e-3, 0.5),
                                "gain": (0.0, 0.0, 50.0)},
    "bearing_defect": {"order": (4.3, 0.2, 50.0), "force_n": (0.0, 0.0, 1e6),
                       "race": (0.0, 0.0, 1.0), "pulse_ms": (0.15, 0.01, 5.0),
                       "ring_hz": (0.0, 0.0, 2e4), "damping_ratio": (0.03, 2e-3, 0.3),
                       "accel_m_s2": (0.0, 0.0, 1e5), "slip": (0.01, 0.0, 0.05)},
    "speed_fluctuation": {"depth": (0.0, 0.0, 0.2), "freq_hz": (5.0, 0.01, 1e3),
                          "phase_rad": (0.0, -7.0, 7.0)},
    "tooth_friction": {"mu": (0.0, 0.0, 0.3)},
    "wear_profile": {"max_depth_um": (0.0, 0.0, 500.0)},
    "local_tooth_defect": {"stiffness_loss": (0.0, 0.0, 0.95), "spall_um": (0.0, 0.0, 200.0),
                           "tooth": (0.0, 0.0, 1000.0)},
}
POINTS_PER_MESH = 64  # table knots per mesh period when an effect spans several mesh periods
FACE_SLICES = 24  # contact-line slices across the face for friction and wear-profile averages


def check_effects(effects: Mapping[str, Mapping[str, float]]) -> dict[str, dict[str, float]]:
    """Validate an effects mapping and fill defaults; raises ValueError naming the culprit."""
    out: dict[str, dict[str, float]] = {}
    for name, params in dict(effects).items():
        if name not in PARAMETERS:
            raise ValueError(f"`effects`: unknown effect `{name}`; expected one of {EFFECT_NAMES}")
        spec = PARAMETERS[name]
        unknown = set(params) - set(spec)
        if unknown:
            raise ValueError(f"`effects.{name}` has unknown parameter(s) {sorted(unknown)}")
        full = {}
        for p, (default, lo, hi) in spec.items():
            v = float(params.get(p, default))
            if not (math.isfinite(v) and lo <= v <= hi):
                raise ValueError(f"`effects.{name}.{p}` must lie in [{lo}, {hi}], got {v!r}")
            full[p] = v
        out[name] = full
    return out


# ----------------------------------------------------------------------------- contact kinematics
@dataclass(frozen=True)
class Contact:
    """Where the contact points of all tooth pairs sit along the line of action at mesh cycle u.

    ``s`` : ndarray, shape (n_u, n_pairs, FACE_SLICES), position along the line of action
    measured from the pitch point, m (negative in approach); NaN where no contact.
    ``tooth`` : ndarray, same shape, int: pinion tooth index (in mesh cycles) of each contact.
    """

    s: np.ndarray
    tooth: np.ndarray


def contact_points(geo, u: np.ndarray) -> Contact:
    """Contact positions of the helical pair at mesh cycles ``u`` (face sliced, helix stagger)."""
    pbt = geo.base_pitch_m
    s_pitch = geo.base_radius_pinion_m * math.tan(geo.transverse_pressure_angle_rad)
    s_a, s_e = geo.path_start_m, geo.path_end_m
    eps_b = geo.contact_ratio_axial
    stagger = (np.arange(FACE_SLICES) + 0.5) / FACE_SLICES * eps_b  # mesh cycles across the face
    n_pairs = int(math.ceil(geo.contact_ratio_total)) + 2
    uu = u[:, None, None] - stagger[None, None, :]
    j = np.floor(uu) - np.arange(n_pairs)[None, :, None]  # tooth that entered at cycle j
    s = s_a + (uu - j) * pbt
    inside = s <= s_e
    return Contact(s=np.where(inside, s - s_pitch, np.nan), tooth=j.astype(np.int64))


# ----------------------------------------------------------------------------- table effects
def _table_span(gb, effects) -> int:
    """Mesh periods the tables must span: 1, z_p (pinion once per rev) or lcm(z_p, z_w)."""
    zp, zw = gb.gear_pair.teeth_pinion, gb.gear_pair.teeth_wheel
    span = 1
    ecc = effects.get("eccentricity")
    if ecc and ecc["pinion_um"] > 0 or "local_tooth_defect" in effects:
        span = zp
    if ecc and ecc["wheel_um"] > 0:
        span = math.lcm(span, zw)
    return span


def excitation_tables(gb, m, effects, geo) -> tuple[np.ndarray, np.ndarray, int]:
    """Stiffness (N/m) and TE (m) at ``POINTS_PER_MESH`` knots per mesh over the span."""
    span = _table_span(gb, effects)
    n = span * (256 if span == 1 else POINTS_PER_MESH)
    u = np.arange(n) * span / n
    zp, zw = gb.gear_pair.teeth_pinion, gb.gear_pair.teeth_wheel
    at = geo.transverse_pressure_angle_rad
    d_loa = np.zeros_like(u)  # runout's displacement of the profiles along the line of action
    d_eps = np.zeros_like(u)
    if "eccentricity" in effects:
        p = effects["eccentricity"]
        for z, key in ((zp, "pinion"), (zw, "wheel")):
            amp = p[f"{key}_um"] * 1e-6
            if amp > 0:
                arg = 2 * np.pi * u / z + p[f"{key}_phase_rad"]
                d_loa += amp * np.cos(at) * np.cos(arg)  # runout projected on the line of action
                da = amp * np.sin(arg)  # centre-distance change, m
                d_eps += -da / (geo.base_pitch_m * math.sin(at))
    # the contact sits d further along the line of action: the tooth pairs' stiffness and
    # profile TE are those of mesh cycle u + d / p_bt (phase modulation of the mesh)
    k, e = table_values(m.table, m.table_periods, np.mod(u + d_loa / geo.base_pitch_m, span))
    k, e = k.copy(), e.copy()
    if "eccentricity" in effects:
        e += d_loa
        k *= 1.0 + d_eps / geo.contact_ratio_transverse
    if "wear_profile" in effects:
        h = effects["wear_profile"]["max_depth_um"] * 1e-6
        uc = np.arange(256) / 256
        c = contact_points(geo, uc)
        smax = max(abs(geo.path_start_m - geo.base_radius_pinion_m * math.tan(at)),
                   abs(geo.path_end_m - geo.base_radius_pinion_m * math.tan(at)))
        depth = h * np.abs(c.s) / smax  # both flanks worn alike: removed material per flank
        mean_dev = np.nanmean(np.where(np.isnan(c.s), np.nan, 2 * depth), axis=(1, 2))
        e += np.interp(np.mod(u, 1.0), uc, mean_dev - mean_dev.mean(), period=1.0)
    if "local_tooth_defect" in effects:
        p = effects["local_tooth_defect"]
        tooth = int(p["tooth"]) % zp
        uc = np.arange(POINTS_PER_MESH * zp) * 1.0 / POINTS_PER_MESH
        c = contact_points(geo, np.mod(uc, zp))
        present = ~np.isnan(c.s)
        mine = present & (np.mod(c.tooth, zp) == tooth)
        share = mine.sum(axis=(1, 2)) / np.maximum(present.sum(axis=(1, 2)), 1)
        share = np.interp(u, uc, share, period=zp)
        k *= 1.0 - p["stiffness_loss"] * share
        e += p["spall_um"] * 1e-6 * share
    return k, e, span


# ----------------------------------------------------------------------------- external forces
def friction_moments(geo, torque_nm: float, mu: float, u: np.ndarray) -> tuple[np.ndarray, ...]:
    """Friction moments on pinion and wheel (N m) at mesh cycles ``u``.

    Every contact carries an equal share of the normal force ``F = T_p / r_bp`` (rigid-tooth
    load sharing over the contact lines); its friction ``mu F_i`` acts perpendicular to the line
    of action, reversing at the pitch point, with arms ``rho_p = r_bp tan alpha_t + s`` and
    ``rho_g = r_bg tan alpha_t - s`` about the gear centres.
    """
    c = contact_points(geo, np.mod(u, 1.0))
    present = ~np.isnan(c.s)
    f_each = torque_nm / geo.base_radius_pinion_m / np.maximum(present.sum(axis=(1, 2)), 1)
    at = geo.transverse_pressure_angle_rad
    sgn = np.where(present, np.sign(np.nan_to_num(c.s)), 0.0)
    rho_p = geo.base_radius_pinion_m * math.tan(at) + np.nan_to_num(c.s)
    rho_g = geo.base_radius_wheel_m * math.tan(at) - np.nan_to_num(c.s)
    mp = -mu * f_each * (sgn * rho_p).sum(axis=(1, 2))
    mg = -mu * f_each * (sgn * rho_g).sum(axis=(1, 2))
    return mp, mg


def friction_forces(geo, torque_nm: float, mu: float, u: np.ndarray) -> np.ndarray:
    """Friction force on the pinion perpendicular to the line of action (N) at mesh cycles ``u``.

    The sum over the contacts of ``-mu F_i sign(s_i)`` (load sharing as in
    :func:`friction_moments`), in the direction ``x`` in which a force on the pinion at the
    contact has the moment ``+F rho_p``: the same forces whose moments
    :func:`friction_moments` gives. The wheel carries the opposite force.
    """
    c = contact_points(geo, np.mod(u, 1.0))
    present = ~np.isnan(c.s)
    f_each = torque_nm / geo.base_radius_pinion_m / np.maximum(present.sum(axis=(1, 2)), 1)
    sgn = np.where(present, np.sign(np.nan_to_num(c.s)), 0.0)
    return -mu * f_each * sgn.sum(axis=(1, 2))


def external_table(gb, m, effects, geo, torque_nm: float, t_total_s: float
                   ) -> tuple[np.ndarray, float]:
    """The ``ext`` table (rows uniform in time over ``t_total_s``) of friction and bearing
    forces; 8 columns with ``tooth_friction`` (its forces on ``x_p``, ``x_g``), else 6.

    Friction moments and forces enter without their means: the mean moments are part of the
    torque balance (a loss the constant torques do not carry), the mean force only deflects
    the bearings statically, which the AC-coupled sensor does not see.
    """
    fs = max(gb.measurement.sampling_rate_hz, 16 * m.mesh_hz)
    n = int(math.ceil(t_total_s * 2 * fs))
    t = np.arange(n) * (t_total_s / n)
    ext = np.zeros((n, N_EXT_OFF_LOA if "tooth_friction" in effects else N_EXT))
    if "tooth_friction" in effects:
        uc = np.arange(512) / 512
        mu = effects["tooth_friction"]["mu"]
        mp, mg = friction_moments(geo, m.torque_pinion_nm, mu, uc)
        fxp = friction_forces(geo, m.torque_pinion_nm, mu, uc)
        u = np.mod(m.mesh_hz * t, 1.0)
        ext[:, 4] += np.interp(u, uc, mp - mp.mean(), period=1.0)
        ext[:, 5] += np.interp(u, uc, mg - mg.mean(), period=1.0)
        ext[:, 6] = np.interp(u, uc, fxp - fxp.mean(), period=1.0)
        ext[:, 7] = -ext[:, 6]
    if "bearing_defect" in effects and not rings_at_sensor(effects):
        p = effects["bearing_defect"]
        f_d = p["order"] * m.pinion_hz
        w = p["pulse_ms"] * 1e-3
        ph = np.mod(t * f_d, 1.0) / f_d  # time since the last impact, s
        pulse = np.where(ph < w, np.sin(np.pi * ph / w), 0.0)
        if p["race"] >= 0.5:  # inner race turns with the shaft through the load zone
            pulse *= 0.5 * (1.0 + np.cos(2 * np.pi * m.pinion_hz * t))
        ext[:, 0] += p["force_n"] * (pulse - pulse.mean())
    return ext, t_total_s


# ----------------------------------------------------------------------------- sensor side
SLIP_SEED = 20240  # the slip jitter's draw: fixed, so a model signal is reproducible


def rings_at_sensor(effects) -> bool:
    """True when the effects' bearing defect is the sensor-side (ringing) form."""
    p = effects.get("bearing_defect")
    return p is not None and p.get("ring_hz", 0.0) > 0.0


def bearing_impacts(n: int, fs_hz: float, pinion_hz: float, order: float, race: float,
                    ring_hz: float, damping_ratio: float, slip: float) -> np.ndarray:
    """Impacts of a rolling-bearing defect ringing a structural mode, peak 1 (McFadden & Smith
    1984; Randall & Antoni 2011).

    Impacts arrive at ``order x f_p`` with each interval jittered by ``slip`` (the rolling
    elements' slip, a fraction of the interval; fixed draw :data:`SLIP_SEED`); each one starts
    a decaying ring ``exp(-zeta w t) sin(w_d t)`` of the mode ``ring_hz`` / ``damping_ratio``.
    An inner-race defect (``race >= 0.5``) passes through the load zone once per revolution:
    its impacts are weighted by ``(1 + cos 2 pi f_p t) / 2``.

    Returns
    -------
    ndarray, shape (n,)   the impact signal, peak of one isolated ring 1
    """
    if not 0 < ring_hz < 0.5 * fs_hz:
        raise ValueError(f"`bearing_defect.ring_hz` must lie below fs/2 = {0.5 * fs_hz:g} Hz, "
                         f"got {ring_hz!r}")
    f_d = order * pinion_hz
    t_end = n / fs_hz
    rng = np.random.default_rng(SLIP_SEED)
    m = int(t_end * f_d) + 3
    gaps = np.maximum(1.0 + slip * rng.standard_normal(m), 0.2) / f_d
    times = np.cumsum(gaps) - gaps[0]
    times = times[times < t_end]
    weight = np.ones_like(times)
    if race >= 0.5:
        weight = 0.5 * (1.0 + np.cos(2 * np.pi * pinion_hz * times))
    train = np.zeros(n)
    np.add.at(train, np.minimum((times * fs_hz).astype(np.int64), n - 1), weight)
    wn = 2 * np.pi * ring_hz
    decay = damping_ratio * wn
    tau = np.arange(min(n, int(10.0 / decay * fs_hz) + 1)) / fs_hz
    ring = np.exp(-decay * tau) * np.sin(wn * math.sqrt(1 - damping_ratio**2) * tau)
    ring /= max(float(np.max(np.abs(ring))), 1e-30)
    return fftconvolve(train, ring)[:n]


def housing_mode(a: np.ndarray, fs_hz: float, freq_hz: float, damping_ratio: float,
                 gain: float) -> np.ndarray:
    """Sensor signal through a housing mode: ``a + g a_rel`` (base-excited oscillator).

    ``a_rel'' ... : x'' + 2 zeta w x' + w^2 x = -a_h``, ``a_rel = x''``; solved exactly for the
    periodic extension of the record by its frequency response
    ``H = w^2 ... = omega^2 / (w^2 - omega^2 + 2 i zeta w omega)`` (the transmissibility minus 1).
    """
    n = a.size
    om = 2 * np.pi * np.fft.rfftfreq(n, 1.0 / fs_hz)
    wn = 2 * np.pi * freq_hz
    h = om**2 / (wn**2 - om**2 + 2j * damping_ratio * wn * om)
    return a + gain * np.fft.irfft(np.fft.rfft(a) * h, n=n)


def speed_warp(t_s: np.ndarray, pinion_hz: float, depth: float, freq_hz: float,
               phase_rad: float) -> np.ndarray:
    """Nominal-speed time at which the pinion reaches the angle it has at ``t_s``, s."""
    return t_s + depth / (2 * np.pi * freq_hz) * (np.sin(2 * np.pi * freq_hz * t_s + phase_rad)
                                                    - math.sin(phase_rad))


# ----------------------------------------------------------------------------- simulation
@dataclass(frozen=True)
class EffectRun:
    """A simulated recording with effects: ``accel_m_s2`` sampled at ``fs_hz``."""

    t_s: np.ndarray
    accel_m_s2: np.ndarray
    fs_hz: float
    pinion_hz: float
    mesh_hz: float
    wheel_hz: float


def build_model(gb, *, rpm: float, torque_nm: float, wear_mm: float = 0.0, effects=None,
                seconds: float = 1.0):
    """The kernel model (:class:`simulator.excitation.GearPairModel`) with table/force effects."""
    eff = check_effects(gb.effects if effects is None else effects)
    gb0 = gb.replace(effects={})
    extra_wear = 0.0
    gb_mesh = gb0
    if "wear_profile" in eff:  # mean depth of the Archard profile through sim's wear code
        extra_wear = 0.5 * eff["wear_profile"]["max_depth_um"] * 1e-3
        if wear_mm == 0.0:  # the effect's own profile gives the TE: its mean depth is uniform
            gb_mesh = gb0.replace(**{"wear.shape": "uniform"})
    m = excitation.build(gb_mesh, wear_mm=wear_mm + extra_wear, rpm=rpm, torque_nm=torque_nm)
    geo = geometry.GearGeometry.from_gearbox(gb0)
    if {"eccentricity", "wear_profile", "local_tooth_defect"} & set(eff):
        k, e, span = excitation_tables(gb0, m, eff, geo)
        m = replace(m, table=spline_table(k, e, span), table_periods=span)
    if "tooth_friction" in eff or ("bearing_defect" in eff and not rings_at_sensor(eff)):
        n_tr = dynamics.transient_periods(m)
        t_total = (n_tr + 2) / m.mesh_hz + seconds + RAW_MARGIN_S + 0.05
        ext, period = external_table(gb0, m, eff, geo, torque_nm, t_total)
        m = replace(m, ext=ext, ext_hz=1.0 / period)
    return m, eff


RAW_MARGIN_S = 0.1  # extra simulated time so a speed-fluctuation warp never runs off the end


def simulate_raw(gb, *, rpm: float, torque_nm: float, wear_mm: float = 0.0, seconds: float = 1.0,
                 fs_hz: float | None = None, effects=None, seed: int | None = None):
    """Pinion-housing acceleration (kernel side effects only) over ``seconds + RAW_MARGIN_S``.

    Returns ``(accel, model)``: ndarray, shape (round((seconds + RAW_MARGIN_S) fs),), m/s^2,
    and the :class:`~simulator.excitation.GearPairModel` that made it.
    """
    if not (math.isfinite(seconds) and seconds > 0):
        raise ValueError(f"`seconds` must be a positive finite number, got {seconds!r}")
    fs = float(gb.measurement.sampling_rate_hz if fs_hz is None else fs_hz)
    m, _ = build_model(gb, rpm=rpm, torque_nm=torque_nm, wear_mm=wear_mm, effects=effects,
                       seconds=seconds)
    r = dynamics.run(m, seconds=seconds + RAW_MARGIN_S, fs_hz=fs, seed=seed, classify=False)
    a = np.asarray(r.accel_m_s2, dtype=float)
    ecc = check_effects(gb.effects if effects is None else effects).get("eccentricity")
    if ecc is not None:
        a = a * load_modulation(ecc, r.t_s, r.transient_periods, m.mesh_hz,
                                gb.gear_pair.teeth_pinion, gb.gear_pair.teeth_wheel)
    return a, m


def load_modulation(ecc: Mapping[str, float], t_s: np.ndarray, transient_periods: int,
                    mesh_hz: float, teeth_pinion: int, teeth_wheel: int) -> np.ndarray:
    """The eccentricity's load (amplitude) modulation of the stage's response at ``t_s``:
    ``prod (1 + mu cos(theta + phi_L))`` over pinion and wheel, ``theta`` the gear's angle from
    the same origin as the excitation tables (mesh cycle ``u = n_tr + f_m t``).

    The mesh response scales with the mesh load (Randall 1982); a runout displaces the profile
    along the line of action once per turn, and a drive line of finite torsional stiffness turns
    that into a once-per-turn load change ``Delta F / F = mu``; the free-rotating pair of Eq. 1-3
    (constant torques) absorbs it by rigid rotation, so it is applied to the stage's response.
    The ``dynamic_load_increase`` ``g`` scales it by ``1 + g``: the dynamic mesh force's
    increment over the static load (ISO 6336-1's ``K_v - 1``) grows with the effective pitch
    deviation, which a runout raises (Velex & Maatar 1996); its size is fitted, not predicted.
    """
    u = transient_periods + mesh_hz * t_s
    out = np.full_like(t_s, 1.0 + ecc.get("dynamic_load_increase", 0.0))
    for z, key in ((teeth_pinion, "pinion"), (teeth_wheel, "wheel")):
        mu = ecc.get(f"{key}_load_depth", 0.0)
        if mu > 0:
            out = out * (1.0 + mu * np.cos(2 * np.pi * u / z + ecc[f"{key}_load_phase_rad"]))
    return out


def sensor_chain(raw: np.ndarray, fs_hz: float, pinion_hz: float, effects, seconds: float
                 ) -> np.ndarray:
    """Apply the sensor-side effects to a raw run: a ringing bearing defect's impacts (on the
    raw run's time base, so the angle warp carries them too), the angle (speed fluctuation) and
    the transfer path; shape (n,)."""
    eff = check_effects(effects)
    n = int(round(seconds * fs_hz))
    t = np.arange(n) / fs_hz
    if rings_at_sensor(eff) and eff["bearing_defect"]["accel_m_s2"] > 0:
        p = eff["bearing_defect"]
        raw = raw + p["accel_m_s2"] * bearing_impacts(
            raw.size, fs_hz, pinion_hz, p["order"], p["race"], p["ring_hz"], p["damping_ratio"],
            p["slip"])
    sf = eff.get("speed_fluctuation")
    if sf is not None and sf["depth"] > 0:
        lead = min(sf["depth"] / (2 * np.pi * sf["freq_hz"]), 0.45 * RAW_MARGIN_S)
        tw = speed_warp(t, pinion_hz, sf["depth"], sf["freq_hz"], sf["phase_rad"]) + lead
        a = np.interp(tw, np.arange(raw.size) / fs_hz, raw)
    else:
        a = raw[:n].copy()
    tp = eff.get("transfer_path_resonance")
    if tp is not None and tp["gain"] > 0:
        a = housing_mode(a, fs_hz, tp["freq_hz"], tp["damping_ratio"], tp["gain"])
    return a


def simulate(gb, *, rpm: float, torque_nm: float, wear_mm: float = 0.0, seconds: float = 1.0,
             fs_hz: float | None = None, effects: Mapping[str, Mapping[str, float]] | None = None,
             seed: int | None = None) -> EffectRun:
    """Simulate the gearbox with its effects (``gb.effects`` unless ``effects`` is given).

    Parameters
    ----------
    gb : simulator.params.Gearbox
    rpm, torque_nm, wear_mm : float   pinion speed (r/min), pinion torque (N m), uniform wear (mm)
    seconds : float   recorded duration, s
    fs_hz : float, optional   sampling rate, Hz (default the gearbox's)
    effects : mapping, optional   effect name -> parameters (see :data:`PARAMETERS`)
    seed : int, optional   perturbs the initial state (see :func:`simulator.dynamics.run`)

    Returns
    -------
    EffectRun
    """
    eff = check_effects(gb.effects if effects is None else effects)
    fs = float(gb.measurement.sampling_rate_hz if fs_hz is None else fs_hz)
    raw, m = simulate_raw(gb, rpm=rpm, torque_nm=torque_nm, wear_mm=wear_mm, seconds=seconds,
                          fs_hz=fs, effects=eff, seed=seed)
    a = sensor_chain(raw, fs, m.pinion_hz, eff, seconds)
    return EffectRun(t_s=np.arange(a.size) / fs, accel_m_s2=a, fs_hz=fs, pinion_hz=m.pinion_hz,
                     mesh_hz=m.mesh_hz, wheel_hz=m.wheel_hz)
