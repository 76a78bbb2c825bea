"""Flank wear of depth h: seed Section 2.6 (uniform) and Archard sliding wear (``[wear] shape``).

Uniform wear (``shape = "uniform"``, the paper's model)
* Stiffness (Eq. 20-21): every micro-element of the active flank loses A_i' = A_i - B h and
  I_i' = I_i - (y_i - h)^2 h B; applied inside :func:`simulator.stiffness.tooth_compliance`.
  :func:`worn_stiffness` gives the resulting mesh stiffness curve (Fig. 5).
* Clearance (Eq. 22-24): the normal half-clearance widens from b to b + h when the gearbox
  says ``mesh.wear_adds_to_half_backlash``.
A uniformly worn involute is an involute on the same base circle: the profile gap is the
constant h at every contact point, so apart from the 0.2-0.8 % stiffness loss uniform wear
only shifts the drive flank by h, which the free rigid-body rotation absorbs
(docs/wear-observability.md).

Archard wear (``shape = "archard"``, the product default)
Archard's law dh = k p ds on each flank, after Flodin & Andersson (Wear 207, 1997) and Bajpai,
Kahraman & Anderson (J. Tribology 126, 2004):

* load: the mesh force P = T / r_b1 shared by the contact points (tooth pair x face slice) by
  the load balance of the seed's Eq. (15) (:func:`simulator.transmission_error.
  solve_load_balance`), with the current worn gaps as the initial separations; w = load per
  unit length of contact line (N/m);
* pressure: Hertz line contact of the two equivalent cylinders at roll distance s along the
  path of contact, radii rho_1 = s / cos(beta_b) and rho_2 = (T1T2 - s) / cos(beta_b) (normal
  plane), E* = E / (2 (1 - nu^2)): half-width a = sqrt(4 w R / (pi E*)), maximum pressure
  p_0 = sqrt(w E* / (pi R)), R = rho_1 rho_2 / (rho_1 + rho_2);
* sliding: a flank point passes through the contact band 2a at its own rolling speed v_i
  while the other flank slides past it at |v_1 - v_2|, so it slides ds_i = 2 a |v_1 - v_2| / v_i
  per pass; v_1 = w_1 s, v_2 = w_2 (T1T2 - s): zero at the pitch point, largest at the pinion
  root (start of the path) for the pinion and at the wheel root (end) for the wheel;
* depth per pass: h_i = k p_mean ds_i = k w |v_1 - v_2| / v_i (p_mean 2a = w for the
  elliptic Hertz pressure); the pinion's point is loaded once per pinion revolution, the
  wheel's once per wheel revolution (z_1 / z_2 passes per pinion revolution).

The profile is integrated in steps: after each step the worn gaps change the load sharing
(:func:`archard_wear`). The user-facing wear state stays one number: h = ``wear_mm`` = the
maximum depth on the pinion flank; :func:`archard_profile` gives both flanks' depths at the
state where the pinion's maximum reaches h, worn at the gearbox's design load
(:func:`design_torque_nm`). Its effect on the mesh (:func:`worn_mesh`):
* transmission error: the loaded static TE of the Eq. (15) load balance at the operating
  torque with the combined gap (pinion + wheel depth at each contact point, along the
  transverse line of action), minus that of the perfect involutes (the kernel's own elastic
  deflection F/k_m(t) provides that part); its mean widens the half-clearance (as h does for
  uniform wear: uniform wear is the special case of a constant gap) and its fluctuation is
  added to the static TE table;
* stiffness: the uniform-wear stiffness (Eq. 20-21) of the two flanks' mean depth.
The mesh stiffness table stays that of the (mean-depth) worn involutes, so the quasi-static
TE under load is exact while the dynamic mesh stiffness is that of full contact: an
approximation, stated here.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from simulator.params import Gearbox
from simulator.stiffness import StiffnessCurve, contact_points, mesh_model, mesh_stiffness
from simulator.transmission_error import loaded_te, solve_load_balance

# Nodes of the wear profile along the path of contact (plus the pitch point itself).
PROFILE_NODES = 161
# Mesh-period samples and face slices of the load balance that drives the wear: coarser
# than the stiffness tables (the wear integrates the load over many passes; the profile moves
# by < 1 % of h against 256 x 1000).
LOAD_POINTS = 128
LOAD_SLICES = 100
# Increment of the pinion's maximum depth per Archard step, m: the load sharing is updated
# after every step (0.4 mm in 80 steps; halving it moves the profile by < 1 % of h).
STEP_DEPTH_M = 5e-6


def _check(wear_mm: float) -> float:
    if isinstance(wear_mm, bool) or not isinstance(wear_mm, int | float) \
            or not math.isfinite(wear_mm) or wear_mm < 0:
        raise ValueError(f"`wear_mm` must be a non-negative finite number, got {wear_mm!r}")
    return float(wear_mm)


def half_clearance_m(gb: Gearbox, wear_mm: float = 0.0) -> float:
    """Normal half-clearance b (+ h) of Eq. (22)-(24) for uniform wear, metres.

    For ``wear.shape = "archard"`` the widening depends on the load: see :func:`worn_mesh`.
    """
    h = _check(wear_mm)
    b = gb.mesh.half_backlash_um * 1e-6
    return b + h * 1e-3 if gb.mesh.wear_adds_to_half_backlash else b


def worn_stiffness(gb: Gearbox, wear_mm: float, points: int = 256) -> StiffnessCurve:
    """Mesh stiffness of the pair worn uniformly by ``wear_mm`` (Eq. 20-21 + 11-14)."""
    return mesh_stiffness(gb, _check(wear_mm), points)


def stiffness_loss(gb: Gearbox, wear_mm: float, points: int = 256) -> float:
    """Relative loss of mean mesh stiffness, 1 - k_mean(h) / k_mean(0) (Fig. 5)."""
    k0 = mesh_stiffness(gb, 0.0, points).mean_n_m
    return 1.0 - worn_stiffness(gb, wear_mm, points).mean_n_m / k0


def design_torque_nm(gb: Gearbox) -> float:
    """Pinion torque the Archard profile is worn at: the top of the service torque range
    (``operation.service_torque_range_nm``, the rated load), N m."""
    return float(gb.operation.service_torque_range_nm[1])


def pitch_fraction(gb: Gearbox) -> float:
    """Position of the pitch point P along the path of contact (0 at A, 1 at E)."""
    geo = mesh_model(gb).geometry
    s_p = geo.base_radius_pinion_m * math.tan(geo.transverse_pressure_angle_rad)
    return float((s_p - geo.path_start_m) / (geo.path_end_m - geo.path_start_m))


@dataclass(frozen=True)
class ArchardProfile:
    """Archard wear of both flanks along the path of contact (arrays shape (n,)).

    Attributes
    ----------
    frac : ndarray
        Position along the path of contact, 0 at the start point A (pinion root, wheel tip)
        to 1 at the end point E (pinion tip, wheel root); includes the pitch point.
    roll_m : ndarray
        Roll distance s from the pinion's base-circle tangent point T1, m.
    pinion_radius_m, wheel_radius_m : ndarray
        Radius of the contact point on the pinion and on the wheel, m (each flank's own
        profile coordinate).
    pinion_depth_m, wheel_depth_m : ndarray
        Wear depth normal to each flank, m.
    pressure_pa : ndarray
        Hertz maximum pressure p_0 at the design torque in the final state, Pa (0 unloaded).
    slide_pinion, slide_wheel : ndarray
        Sliding per rolling distance of each flank, |v_1 - v_2| / v_i (0 at the pitch point).
    torque_nm : float
        Torque the wear was integrated at, N m.
    wear_coefficient_cycles_m2_n : float
        k N: Archard coefficient (m^2/N) times pinion revolutions that produced the profile.
    """

    frac: np.ndarray
    roll_m: np.ndarray
    pinion_radius_m: np.ndarray
    wheel_radius_m: np.ndarray
    pinion_depth_m: np.ndarray
    wheel_depth_m: np.ndarray
    pressure_pa: np.ndarray
    slide_pinion: np.ndarray
    slide_wheel: np.ndarray
    torque_nm: float
    wear_coefficient_cycles_m2_n: float

    def gap_m(self, frac: np.ndarray) -> np.ndarray:
        """Combined normal gap (pinion + wheel depth) at ``frac`` along the path, m."""
        return np.interp(np.asarray(frac, dtype=float), self.frac,
                         self.pinion_depth_m + self.wheel_depth_m)


class _Mesh:
    """The fixed part of the Archard integration for one gear geometry and load."""

    def __init__(self, gb: Gearbox, torque_nm: float) -> None:
        model = dataclasses.replace(mesh_model(gb), face_slices=LOAD_SLICES)
        geo = model.geometry
        self.geo = geo
        phase, roll, k, inside = contact_points(model, 0.0, LOAD_POINTS)
        helical = geo.base_helix_angle_rad != 0.0
        slice_w = geo.face_width_m / (model.face_slices if helical else 1)
        a, e = geo.path_start_m, geo.path_end_m
        s_p = geo.base_radius_pinion_m * math.tan(geo.transverse_pressure_angle_rad)
        s = np.unique(np.r_[np.linspace(a, e, PROFILE_NODES), s_p])
        self.s, self.frac = s, (s - a) / (e - a)
        self.k, self.inside = k, inside
        self.col_frac = np.clip((roll - a) / (e - a), 0.0, 1.0)
        self.force = float(torque_nm) / geo.base_radius_pinion_m
        self.slice_w = slice_w
        cb = math.cos(geo.base_helix_angle_rad)
        self.cos_b = cb
        # bins of the load samples along the path (all slices and pairs alike)
        self.n_bins = 64
        self.bin = np.minimum((self.col_frac * self.n_bins).astype(int), self.n_bins - 1)
        self.bin_frac = (np.arange(self.n_bins) + 0.5) / self.n_bins
        self.count = np.bincount(self.bin[inside], minlength=self.n_bins)
        # kinematics: rolling radii of the equivalent cylinders, normal plane
        ratio = geo.teeth_pinion / geo.teeth_wheel
        r1 = s
        r2 = geo.line_of_action_length_m - s
        self.ratio = ratio
        self.slide_pinion = np.abs(r1 - ratio * r2) / r1
        self.slide_wheel = np.abs(r1 - ratio * r2) / (ratio * r2)
        rho1, rho2 = r1 / cb, r2 / cb
        self.r_eq = rho1 * rho2 / (rho1 + rho2)
        nu, young = model.poisson_ratio, model.youngs_modulus_pa
        self.e_star = young / (2.0 * (1.0 - nu**2))
        self.pinion_radius = np.hypot(geo.base_radius_pinion_m, r1)
        self.wheel_radius = np.hypot(geo.base_radius_wheel_m, r2)
        # a contact line bears on the flanks over its Hertz band 2a: it sees the gap averaged
        # over that width (box filter of the unworn contact's widest band, on a uniform grid)
        self.s_uniform = np.linspace(a, e, PROFILE_NODES)
        self.window = 1
        w0 = self.load_per_length(np.zeros_like(s))
        band = 2.0 * float(np.sqrt(4.0 * w0 * self.r_eq / (math.pi * self.e_star)).max())
        self.window = max(1, int(round(band / (self.s_uniform[1] - self.s_uniform[0]))) | 1)

    def _band_average(self, gap_m: np.ndarray) -> np.ndarray:
        if self.window == 1:
            return gap_m
        g = np.interp(self.s_uniform, self.s, gap_m)
        half = self.window // 2
        padded = np.pad(g, half, mode="edge")
        smooth = np.convolve(padded, np.ones(self.window) / self.window, mode="valid")
        return np.interp(self.s, self.s_uniform, smooth)

    def load_per_length(self, gap_m: np.ndarray) -> np.ndarray:
        """Load per unit contact length w (N/m) at the profile nodes for combined normal gaps
        ``gap_m`` at the nodes (Eq. 15 load sharing, gaps along the transverse line)."""
        eps = np.interp(self.col_frac, self.frac, self._band_average(gap_m)) / self.cos_b
        delta = solve_load_balance(self.k, eps, self.force)
        f = np.where(self.inside, self.k * np.maximum(delta[:, None] - eps, 0.0), 0.0)
        # transverse load f on a slice of width b_s: normal load f / cos(beta_b) on a contact
        # line b_s / cos(beta_b) long
        w_bins = np.bincount(self.bin[self.inside], weights=f[self.inside] / self.slice_w,
                             minlength=self.n_bins) / np.maximum(self.count, 1)
        return np.interp(self.frac, self.bin_frac, w_bins)

    def rates(self, gap_m: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Depth per unit k N (m per m^2/N per pinion revolution) of pinion and wheel, and
        the Hertz pressure p_0 (Pa), at the nodes."""
        w = self.load_per_length(gap_m)
        p0 = np.sqrt(w * self.e_star / (math.pi * self.r_eq))
        a = np.sqrt(4.0 * w * self.r_eq / (math.pi * self.e_star))
        p_mean = np.where(a > 0, math.pi * p0 / 4.0, 0.0)
        pinion = p_mean * 2.0 * a * self.slide_pinion            # one pass per revolution
        wheel = p_mean * 2.0 * a * self.slide_wheel * self.ratio  # z1/z2 passes
        return pinion, wheel, p0


def archard_wear(gb: Gearbox, *, torque_nm: float, wear_coefficient_m2_n: float,
                 pinion_cycles: float, steps: int = 1) -> ArchardProfile:
    """Archard wear of both flanks after ``pinion_cycles`` pinion revolutions at ``torque_nm``.

    Parameters
    ----------
    gb : Gearbox
    torque_nm : float
        Pinion torque, N m (> 0).
    wear_coefficient_m2_n : float
        Archard's dimensional wear coefficient k, m^2/N (k = K / H, ~1e-18..1e-16 for
        lubricated steel gears).
    pinion_cycles : float
        Pinion revolutions N.
    steps : int
        Integration steps; the load sharing (Eq. 15) is recomputed with the worn gaps after
        each. ``steps=1`` is Archard's law on the unworn load: depth exactly linear in k N.

    Examples
    --------
    >>> from simulator.params import reference_gearbox
    >>> p = archard_wear(reference_gearbox(), torque_nm=3000.0, wear_coefficient_m2_n=1e-17,
    ...                  pinion_cycles=1e6)
    >>> bool(p.pinion_depth_m[abs(p.frac - pitch_fraction(reference_gearbox())).argmin()] == 0)
    True
    """
    for name, v in (("torque_nm", torque_nm), ("wear_coefficient_m2_n", wear_coefficient_m2_n),
                    ("pinion_cycles", pinion_cycles)):
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v) \
                or v < 0 or (name == "torque_nm" and v == 0):
            kind = "positive" if name == "torque_nm" else "non-negative"
            raise ValueError(f"`{name}` must be a {kind} finite number, got {v!r}")
    if not isinstance(steps, int) or steps < 1:
        raise ValueError(f"`steps` must be an integer >= 1, got {steps!r}")
    m = _Mesh(gb, torque_nm)
    kn = float(wear_coefficient_m2_n) * float(pinion_cycles)
    hp = np.zeros_like(m.s)
    hw = np.zeros_like(m.s)
    for _ in range(steps):
        rp, rw, _p0 = m.rates(hp + hw)
        hp = hp + rp * kn / steps
        hw = hw + rw * kn / steps
    _, _, p0 = m.rates(hp + hw)
    return _profile(m, hp, hw, p0, float(torque_nm), kn)


def _profile(m: _Mesh, hp: np.ndarray, hw: np.ndarray, p0: np.ndarray, torque: float,
             kn: float) -> ArchardProfile:
    arrays = [m.frac, m.s, m.pinion_radius, m.wheel_radius, hp, hw, p0, m.slide_pinion,
              m.slide_wheel]
    for arr in arrays:
        arr.setflags(write=False)
    return ArchardProfile(*arrays, torque_nm=torque, wear_coefficient_cycles_m2_n=kn)


@lru_cache(maxsize=16)
def _history(key: tuple, torque_nm: float, max_depth_m: float
             ) -> tuple[_Mesh, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Archard states from new to a pinion maximum depth >= ``max_depth_m``, in steps of
    :data:`STEP_DEPTH_M`: (mesh, k N, pinion depths, wheel depths, pressures) per state."""
    m = _Mesh(Gearbox(gear_pair=key[0], bodies=key[1]), torque_nm)
    hp, hw = np.zeros_like(m.s), np.zeros_like(m.s)
    rp, rw, p0 = m.rates(hp + hw)
    kns, hps, hws, p0s = [0.0], [hp], [hw], [p0]
    kn = 0.0
    while hp.max() < max_depth_m - 1e-15:
        dkn = STEP_DEPTH_M / rp.max()
        hp, hw, kn = hp + rp * dkn, hw + rw * dkn, kn + dkn
        rp, rw, p0 = m.rates(hp + hw)
        kns.append(kn)
        hps.append(hp)
        hws.append(hw)
        p0s.append(p0)
    return m, np.array(kns), np.array(hps), np.array(hws), np.array(p0s)


def archard_profile(gb: Gearbox, wear_mm: float, torque_nm: float | None = None
                    ) -> ArchardProfile:
    """Archard profiles of both flanks at the state where the pinion's maximum depth is
    ``wear_mm``, worn at ``torque_nm`` (default :func:`design_torque_nm`)."""
    h = _check(wear_mm) * 1e-3
    t = design_torque_nm(gb) if torque_nm is None else float(torque_nm)
    if not (math.isfinite(t) and t > 0):
        raise ValueError(f"`torque_nm` must be positive, got {torque_nm!r}")
    top = max(gb.operation.wear_depth_range_mm[1] * 1e-3, h)
    top = math.ceil(top / STEP_DEPTH_M - 1e-9) * STEP_DEPTH_M
    m, kns, hps, hws, p0s = _history((gb.gear_pair, gb.bodies), round(t, 6), round(top, 12))
    peak = hps.max(axis=1)
    i = int(np.clip(np.searchsorted(peak, h), 1, len(peak) - 1))
    u = 0.0 if peak[i] == peak[i - 1] else (h - peak[i - 1]) / (peak[i] - peak[i - 1])
    u = float(np.clip(u, 0.0, 1.0))

    def lerp(a: np.ndarray) -> np.ndarray:
        return (1 - u) * a[i - 1] + u * a[i]

    return _profile(m, lerp(hps), lerp(hws), lerp(p0s), t, float(lerp(kns)))


@dataclass(frozen=True)
class WornMesh:
    """What wear changes in the mesh at one torque.

    ``stiffness_wear_mm``: uniform depth whose Eq. (20)-(21) stiffness the mesh takes, mm;
    ``half_clearance_m``: normal half-clearance, m; ``te_m``: extra static transmission error
    at mesh phases ``i / points`` (zero-mean), m, shape (points,).
    """

    stiffness_wear_mm: float
    half_clearance_m: float
    te_m: np.ndarray


@lru_cache(maxsize=64)
def _perfect_te(key: tuple, torque_nm: float, points: int) -> np.ndarray:
    return loaded_te(Gearbox(gear_pair=key[0], bodies=key[1]), torque_nm, 0.0, points).te_m


@lru_cache(maxsize=256)
def _archard_te(key: tuple, wear_mm: float, design_nm: float, torque_nm: float, points: int
                ) -> tuple[float, float, np.ndarray]:
    gb_key = Gearbox(gear_pair=key[0], bodies=key[1])
    prof = archard_profile(gb_key, wear_mm, design_nm)
    cb = math.cos(mesh_model(gb_key).geometry.base_helix_angle_rad)
    t = max(float(torque_nm), 1e-3)  # the load balance needs a load to share
    d0 = _perfect_te(key, t, points)
    dw = loaded_te(gb_key, t, 0.0, points,
                   profile_deviation_m=lambda f: prof.gap_m(f) / cb).te_m
    d = dw - d0
    mean_depth_mm = 0.5e3 * float(np.trapezoid(prof.pinion_depth_m + prof.wheel_depth_m,
                                               prof.frac))
    d_mean = float(d.mean())
    d = d - d_mean
    d.setflags(write=False)
    return mean_depth_mm, d_mean, d


def worn_mesh(gb: Gearbox, wear_mm: float, torque_nm: float, points: int = 256) -> WornMesh:
    """Stiffness depth, half-clearance and extra TE of wear ``wear_mm`` at ``torque_nm``.

    Uniform: (h, b + h, 0) as in the seed (Eq. 20-24). Archard: see the module docstring.
    """
    h = _check(wear_mm)
    b = gb.mesh.half_backlash_um * 1e-6
    if gb.wear.shape == "uniform" or h == 0.0:
        return WornMesh(h, half_clearance_m(gb, h), np.zeros(points))
    # the wear and the load balance depend on the geometry and material only: key on those
    key = (gb.gear_pair, gb.bodies)
    depth, d_mean, d = _archard_te(key, round(h, 9), round(design_torque_nm(gb), 6),
                                   round(float(torque_nm), 6), int(points))
    # d is along the transverse line of action (Eq. 15); the clearance lives on the normal
    cb = math.cos(mesh_model(gb).geometry.base_helix_angle_rad)
    widen = d_mean * cb if gb.mesh.wear_adds_to_half_backlash else 0.0
    return WornMesh(depth, b + widen, d.copy())
