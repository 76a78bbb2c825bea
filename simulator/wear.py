"""Flank wear of depth h: seed Section 2.6 (uniform) and an Archard profile (``[wear] shape``).

Uniform wear (``shape = "uniform"``, the paper's model, default)
* Stiffness (Eq. 20-21): every micro-element of the active flank loses A_i' = A_i - B h and
  I_i' = I_i - (y_i - h)^2 h B; applied inside :func:`simulator.stiffness.tooth_compliance`.
  :func:`worn_stiffness` gives the resulting mesh stiffness curve (Fig. 5).
* Clearance (Eq. 22-24): the normal half-clearance widens from b to b + h when the gearbox
  says ``mesh.wear_adds_to_half_backlash``.
A uniformly worn involute is an involute on the same base circle: the profile gap is the
constant h at every contact point, so apart from the 0.2-0.8 % stiffness loss uniform wear
only shifts the drive flank by h, which the free rigid-body rotation absorbs; it shows in the
signal only when the motion reaches the back flank (docs/wear-observability.md).

Archard wear (``shape = "archard"``)
Sliding wear (Archard: depth proportional to the sliding distance, i.e. to the distance from
the pitch point P, where the flanks roll without sliding) leaves the normal profile gap

    g(s) = h |s - s_P| / max |s - s_P|   (s along the path of contact, g along the transverse
                                          line of action, as the TE of Eq. 15)

zero at P and h at the path end farthest from it; h is the library's wear depth. Its effect on
the mesh (:func:`worn_mesh`):
* transmission error: the loaded static TE of the seed's Eq. (15) load balance with these gaps
  at the operating torque, minus that of the perfect involutes (the kernel's own elastic
  deflection F/k_m(t) provides that part), i.e. d(phi) = delta_worn(phi) - delta_0(phi);
  its mean d_mean widens the half-clearance (as h does for uniform wear: uniform wear is the
  special case g = h, d = h, no fluctuation) and its fluctuation d - d_mean is added to the
  static TE table: the drive flank gap follows b + d(phi) exactly;
* stiffness: the uniform-wear stiffness (Eq. 20-21) of the profile's mean depth over the path.
The mesh stiffness table stays that of the (mean-depth) worn involutes, so the quasi-static
TE under load is exact while the dynamic mesh stiffness is that of full contact: an
approximation, stated here.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from functools import lru_cache

import numpy as np

from simulator.params import Gearbox
from simulator.stiffness import StiffnessCurve, mesh_model, mesh_stiffness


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


def _path(gb: Gearbox) -> tuple[float, float, float]:
    geo = mesh_model(gb).geometry
    s_p = geo.base_radius_pinion_m * math.tan(geo.transverse_pressure_angle_rad)
    return float(geo.path_start_m), float(geo.path_end_m), float(s_p)


def archard_gap_m(gb: Gearbox, wear_mm: float, frac: np.ndarray) -> np.ndarray:
    """Normal profile gap g (m) of the Archard profile at ``frac`` along the path of contact
    (0 at the start point A, 1 at the end point E), same shape."""
    h = _check(wear_mm) * 1e-3
    a, e, s_p = _path(gb)
    s = a + np.asarray(frac, dtype=float) * (e - a)
    return h * np.abs(s - s_p) / max(abs(a - s_p), abs(e - s_p))


def archard_mean_depth_mm(gb: Gearbox, wear_mm: float) -> float:
    """Mean depth of the Archard profile over the path of contact, mm."""
    a, e, s_p = _path(gb)
    # mean of |s - s_P| over [a, e] in closed form
    mean_abs = ((s_p - a) ** 2 + (e - s_p) ** 2) / (2 * (e - a))
    return _check(wear_mm) * mean_abs / max(abs(a - s_p), abs(e - s_p))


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
    from simulator.transmission_error import loaded_te

    return loaded_te(Gearbox(gear_pair=key[0], bodies=key[1]), torque_nm, 0.0, points).te_m


@lru_cache(maxsize=256)
def _archard_te(key: tuple, wear_mm: float, torque_nm: float, points: int
                ) -> tuple[float, np.ndarray]:
    from simulator.transmission_error import loaded_te

    gb_key = Gearbox(gear_pair=key[0], bodies=key[1])
    t = max(float(torque_nm), 1e-3)  # the load balance needs a load to share
    d0 = _perfect_te(key, t, points)
    dw = loaded_te(gb_key, t, 0.0, points,
                   profile_deviation_m=lambda f: archard_gap_m(gb_key, wear_mm, f)).te_m
    d = dw - d0
    d = d - d.mean() + 0.0
    d.setflags(write=False)
    return float((dw - d0).mean()), d


def worn_mesh(gb: Gearbox, wear_mm: float, torque_nm: float, points: int = 256) -> WornMesh:
    """Stiffness depth, half-clearance and extra TE of wear ``wear_mm`` at ``torque_nm``.

    Uniform: (h, b + h, 0) as in the seed (Eq. 20-24). Archard: see the module docstring.
    """
    h = _check(wear_mm)
    b = gb.mesh.half_backlash_um * 1e-6
    if gb.wear.shape == "uniform" or h == 0.0:
        return WornMesh(h, half_clearance_m(gb, h), np.zeros(points))
    # the load balance depends on the geometry and material only: key the cache on those
    key = (gb.gear_pair, gb.bodies)
    d_mean, d = _archard_te(key, round(h, 9), round(float(torque_nm), 6), int(points))
    # d is along the transverse line of action (Eq. 15); the clearance lives on the normal
    cb = math.cos(mesh_model(gb).geometry.base_helix_angle_rad)
    widen = d_mean * cb if gb.mesh.wear_adds_to_half_backlash else 0.0
    return WornMesh(archard_mean_depth_mm(gb, h), b + widen, d.copy())
