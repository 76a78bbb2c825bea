"""Time-varying mesh stiffness by the potential-energy (slice) method: seed Eq. (11)-(14).

One tooth pair in contact at pinion roll distance s (see :mod:`simulator.geometry`):

    1/k_j = 1/k_h + sum over pinion, wheel of (1/k_b + 1/k_s + 1/k_a + 1/k_f)      (Eq. 11)

* k_b, k_s, k_a: bending, shear and axial compression of the tooth as a Timoshenko cantilever
  of micro-elements (Eq. 12, :mod:`simulator.tooth`); k_b of the seed lumps all three.
  OCR correction: the printed Eq. (12) garbles the bending term. The consistent energy of a
  rectangular element of length L_i, second moment I_i, whose top is S_ij from the load point,
  under a force at load angle alpha_j applied Y_j (half thickness) off the neutral axis, is
  ``[cos^2 a (L^3 + 3 L^2 S + 3 L S^2)/3 - sin a cos a Y (L^2 + 2 L S) + sin^2 a Y^2 L] / (E I)``
  (the printed ``(L^2 + 2 L Y S)/(2 I) cos^2 a`` term and the missing ``Y^2`` term are typos),
  plus shear ``(12 + 11 nu) L cos^2 a / (5 E A)`` and compression ``L sin^2 a / (E A)`` as printed.
  E_e = E (plane stress), as in Sainsot's Eq. (13) and in petrobras/ross.
* k_f: fillet foundation, Sainsot et al. 2004 (Eq. 13, :mod:`simulator.sainsot`).
* k_h: Hertzian contact, constant along the path (Eq. 14): pi E B / (4 (1 - nu^2)).

Pairs in contact act in parallel. The helical pair is a stack of thin spur slices along the
face width, slice k (axial position z_k from the face where contact starts first) lagging the
front slice by z_k tan(beta_b) along the transverse line of action; k_m = sum over slices.
The stiffness is referred to the transverse line of action (as ISO 6336's c_gamma); the
normal-direction value is k_m / cos^2(beta_b).

Phase reference: phase 0 is the instant a tooth pair enters contact at the start point A of
the path (pinion root, wheel tip) in the front transverse section; phase runs over one mesh
period (one transverse base pitch of roll), pinion angle = phase x 360 / z_p degrees.
"""

from __future__ import annotations

import math
from collections import OrderedDict
from dataclasses import dataclass, field

import numpy as np

from simulator import sainsot
from simulator.geometry import GearGeometry, GearSide
from simulator.params import Gearbox
from simulator.tooth import ToothSlices, contact_point, involute_point, tooth_slices

# Default discretisation: micro-elements per tooth, thin slices across the face, points of the
# single-pair table used for the staggered helical slices (linear interpolation).
TOOTH_SLICES = 200
FACE_SLICES = 1000
TABLE_POINTS = 1025
_CACHE_SIZE = 512

# Sainsot's fit clamps the gear body at its bore radius r_int (the shaft seat). A member
# without a bore is solid down to its shaft; the gearbox file states no shaft size, so the
# clamp is taken at typical shaft seats of this gearbox class (assumptions, not seed values):
# a 200 mm axle gear seat for the wheel (h_f = 3.4) and an 80 mm pinion shaft (h_f = 3.3).
# The fit's solid-body edge h_f = 7 instead halves k_m (docs/architecture.md).
WHEEL_SEAT_RADIUS_M = 0.100
PINION_SHAFT_RADIUS_M = 0.040


@dataclass(frozen=True)
class MeshModel:
    """Everything the stiffness calculation needs (SI units)."""

    geometry: GearGeometry
    youngs_modulus_pa: float
    poisson_ratio: float
    bore_radius_pinion_m: float
    bore_radius_wheel_m: float
    tooth_slices: int = TOOTH_SLICES
    face_slices: int = FACE_SLICES
    table_points: int = TABLE_POINTS


def mesh_model(gb: Gearbox) -> MeshModel:
    """The :class:`MeshModel` of a gearbox.

    The Sainsot clamp radius of the pinion is ``bodies.pinion_bore_mm / 2``, or
    :data:`PINION_SHAFT_RADIUS_M` for a pinion cut on its shaft (bore 0); the wheel, pressed on
    the axle, is clamped at :data:`WHEEL_SEAT_RADIUS_M`.
    """
    gp = gb.gear_pair
    bore = gb.bodies.pinion_bore_mm * 0.5e-3
    return MeshModel(
        geometry=GearGeometry.from_gearbox(gb), youngs_modulus_pa=gp.youngs_modulus_pa,
        poisson_ratio=gp.poisson_ratio,
        bore_radius_pinion_m=bore if bore > 0 else PINION_SHAFT_RADIUS_M,
        bore_radius_wheel_m=WHEEL_SEAT_RADIUS_M)


@dataclass(frozen=True)
class _Member:
    side: GearSide
    slices: ToothSlices
    coeffs: dict
    wear_start_y: float


def _member(model: MeshModel, which: str) -> _Member:
    g = model.geometry.gear(which)
    sl = tooth_slices(g, model.tooth_slices)
    bore = model.bore_radius_pinion_m if which == "pinion" else model.bore_radius_wheel_m
    h_f = sainsot.body_ratio(g.root_radius_m, bore)
    coeffs = sainsot.coefficients(h_f, sl.root_half_angle)
    y_sap, _ = involute_point(g, np.array(g.lowest_contact_radius_m))
    return _Member(g, sl, coeffs, float(y_sap))


def tooth_compliance(model: MeshModel, member: _Member, roll_m: np.ndarray,
                     wear_m: float = 0.0) -> np.ndarray:
    """One tooth's compliance 1/k_b + 1/k_s + 1/k_a + 1/k_f per unit face width, shape (m,).

    Implements Eq. (12) (as corrected, see the module docstring), Eq. (13), and the uniform
    wear of Eq. (20)-(21) on the elements of the active flank (radius >= start of active
    profile): A_i' = A_i - B h, I_i' = I_i - (y_i - h)^2 h B with y_i the half thickness.
    ``roll_m`` is the member's own roll distance from its base tangency point, metres.
    """
    E, nu = model.youngs_modulus_pa, model.poisson_ratio
    sl = member.slices
    yj, xj, tau = contact_point(member.side, roll_m)
    x = sl.half_thickness
    area = 2.0 * x
    inertia = 2.0 / 3.0 * x**3
    if wear_m > 0.0:
        worn = 0.5 * (sl.y_low + sl.y_high) >= member.wear_start_y
        area = np.where(worn, area - wear_m, area)                       # Eq. (20)
        inertia = np.where(worn, inertia - (x - wear_m) ** 2 * wear_m, inertia)   # Eq. (21)
        if np.any(area <= 0) or np.any(inertia <= 0):
            raise ValueError(f"`wear_mm` = {wear_m * 1e3:g} wears through the tooth")
    seg = sl.y_high - sl.y_low
    d0 = yj[:, None] - sl.y_low[None, :]
    L = np.clip(d0, 0.0, seg[None, :])
    S = d0 - L
    c, s = np.cos(tau)[:, None], np.sin(tau)[:, None]
    X = xj[:, None]
    bend = (c**2 * (L**3 + 3 * L**2 * S + 3 * L * S**2) / 3.0
            - s * c * X * (L**2 + 2 * L * S) + s**2 * X**2 * L) / inertia[None, :]
    shear = (12.0 + 11.0 * nu) / 5.0 * L * c**2 / area[None, :]
    axial = L * s**2 / area[None, :]
    beam = (bend + shear + axial).sum(axis=1) / E
    u_f = yj - xj * np.tan(tau) - member.side.root_radius_m
    fillet = sainsot.fillet_compliance(u_f, tau, member.side.root_radius_m,
                                       sl.root_half_angle, member.coeffs, E)
    return beam + fillet


def hertz_compliance(model: MeshModel) -> float:
    """Eq. (14) per unit face width for equal materials: 4 (1 - nu^2) / (pi E), m^2/N."""
    return 4.0 * (1.0 - model.poisson_ratio**2) / (math.pi * model.youngs_modulus_pa)


@dataclass
class _Pair:
    model: MeshModel
    pinion: _Member
    wheel: _Member
    tables: dict = field(default_factory=dict)

    def per_width(self, s: np.ndarray, wear_m: float) -> np.ndarray:
        """Single-pair stiffness per unit face width (N/m per m) at pinion roll s."""
        geo = self.model.geometry
        c = (hertz_compliance(self.model)
             + tooth_compliance(self.model, self.pinion, s, wear_m)
             + tooth_compliance(self.model, self.wheel, geo.line_of_action_length_m - s, wear_m))
        return 1.0 / c

    def table(self, wear_m: float) -> tuple[np.ndarray, np.ndarray]:
        if wear_m not in self.tables:
            if len(self.tables) >= 64:           # bound the memory of long wear sweeps
                self.tables.pop(next(iter(self.tables)))
            geo = self.model.geometry
            s = np.linspace(geo.path_start_m, geo.path_end_m, self.model.table_points)
            self.tables[wear_m] = (s, self.per_width(s, wear_m))
        return self.tables[wear_m]


_PAIRS: OrderedDict = OrderedDict()


def _pair(model: MeshModel) -> _Pair:
    p = _PAIRS.get(model)
    if p is None:
        p = _Pair(model, _member(model, "pinion"), _member(model, "wheel"))
        _PAIRS[model] = p
        while len(_PAIRS) > 32:
            _PAIRS.popitem(last=False)
    return p


def single_pair_stiffness(model: MeshModel, roll_m: np.ndarray, wear_mm: float = 0.0
                          ) -> np.ndarray:
    """k_j of Eq. (11) for one spur tooth pair over the full face width, N/m, shape (m,).

    ``roll_m``: pinion roll distance(s) along the transverse line of action from T1, metres,
    within ``[geometry.path_start_m, geometry.path_end_m]``.
    """
    s = np.atleast_1d(np.asarray(roll_m, dtype=float))
    geo = model.geometry
    tol = 1e-12
    if not np.all(np.isfinite(s)) or s.min() < geo.path_start_m - tol \
            or s.max() > geo.path_end_m + tol:
        raise ValueError(f"`roll_m` must lie on the path of contact "
                         f"[{geo.path_start_m:.6g}, {geo.path_end_m:.6g}] m")
    wear_m = _check_wear(wear_mm) * 1e-3
    return _pair(model).per_width(s, wear_m) * geo.face_width_m


@dataclass(frozen=True)
class StiffnessCurve:
    """Mesh stiffness over one mesh period (Fig. 2 of the seed paper).

    Attributes
    ----------
    phase : ndarray, shape (points,)  fraction of the mesh period in [0, 1), i / points
    angle_deg : ndarray, shape (points,)  pinion rotation, phase x 360 / z_p, degrees
    stiffness_n_m : ndarray, shape (points,)  k_m along the transverse line of action, N/m
    pairs_in_contact : ndarray, shape (points,)  tooth pairs in contact averaged over the face
    mean_n_m : float  mean of ``stiffness_n_m``, N/m
    """

    phase: np.ndarray
    angle_deg: np.ndarray
    stiffness_n_m: np.ndarray
    pairs_in_contact: np.ndarray
    mean_n_m: float
    contact_ratio_transverse: float
    contact_ratio_axial: float
    wear_mm: float

    @property
    def peak_to_peak_n_m(self) -> float:
        """max - min of the curve, N/m."""
        return float(self.stiffness_n_m.max() - self.stiffness_n_m.min())

    @property
    def fluctuation(self) -> float:
        """Peak-to-peak over mean (dimensionless)."""
        return self.peak_to_peak_n_m / self.mean_n_m

    def at_phase(self, phase: np.ndarray | float) -> np.ndarray:
        """Periodic linear interpolation of k_m at any phase (mesh periods), N/m."""
        p = np.mod(np.asarray(phase, dtype=float), 1.0)
        xp = np.append(self.phase, 1.0)
        fp = np.append(self.stiffness_n_m, self.stiffness_n_m[0])
        return np.interp(p, xp, fp)


def _check_wear(wear_mm: float) -> float:
    if isinstance(wear_mm, bool) or not isinstance(wear_mm, int | float) \
            or not math.isfinite(wear_mm) or wear_mm < 0:
        raise ValueError(f"`wear_mm` must be a non-negative finite number, got {wear_mm!r}")
    return float(wear_mm)


def _check_points(points: int) -> int:
    if isinstance(points, bool) or not isinstance(points, int | np.integer) \
            or not 4 <= points <= 100_000:
        raise ValueError(f"`points` must be a whole number in [4, 100000], got {points!r}")
    return int(points)


def contact_points(model: MeshModel, wear_mm: float, points: int, stagger: bool = True
                   ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Every potential contact point (tooth pair x face slice) at each sample of the period.

    Returns ``(phase, roll_m, stiffness_n_m, inside)`` with ``phase`` shape (points,) and the
    others shape (points, pairs * slices): pinion roll distance, stiffness of the point
    (slice width x single-pair stiffness per width, N/m; 0 where not in contact) and the
    in-contact mask. Summing ``stiffness_n_m`` over axis 1 gives k_m (Eq. 11 in parallel).
    """
    geo = model.geometry
    pair = _pair(model)
    wear_m = wear_mm * 1e-3
    phase = np.arange(points) / points
    b = geo.face_width_m
    spur = geo.base_helix_angle_rad == 0.0 or not stagger
    if spur:
        offsets, weight = np.zeros(1), b
    else:
        nz = model.face_slices
        z = (np.arange(nz) + 0.5) * b / nz
        offsets, weight = z * math.tan(geo.base_helix_angle_rad) / geo.base_pitch_m, b / nz
    psi = np.mod(phase[:, None] - offsets[None, :], 1.0)
    s_tab, k_tab = (None, None) if spur else pair.table(wear_m)
    rolls, ks, masks = [], [], []
    for n in range(int(math.ceil(geo.contact_ratio_transverse)) + 1):
        s = geo.path_start_m + (psi + n) * geo.base_pitch_m
        inside = s < geo.path_end_m
        if spur:
            k = np.zeros_like(s)
            k[inside] = pair.per_width(s[inside], wear_m)
        else:
            k = np.interp(s, s_tab, k_tab)
        rolls.append(s)
        ks.append(np.where(inside, k * weight, 0.0))
        masks.append(inside)
    return phase, np.hstack(rolls), np.hstack(ks), np.hstack(masks)


def stiffness_curve(model: MeshModel, wear_mm: float = 0.0, points: int = 256,
                    stagger: bool = True) -> StiffnessCurve:
    """Uncached mesh stiffness over one mesh period for a :class:`MeshModel`.

    ``stagger=False`` stacks the face slices without the helix offset: the same transverse
    section meshing as a spur pair of the same face width (the helical pair "unwound").
    """
    wear_mm = _check_wear(wear_mm)
    points = _check_points(points)
    geo = model.geometry
    phase, _, k, inside = contact_points(model, wear_mm, points, stagger)
    n_slices = 1 if (geo.base_helix_angle_rad == 0.0 or not stagger) else model.face_slices
    total = k.sum(axis=1)
    count = inside.sum(axis=1) / n_slices
    arrays = [phase, phase * 360.0 / geo.teeth_pinion, total, count]
    for a in arrays:
        a.setflags(write=False)
    return StiffnessCurve(
        phase=arrays[0], angle_deg=arrays[1], stiffness_n_m=arrays[2], pairs_in_contact=arrays[3],
        mean_n_m=float(total.mean()), contact_ratio_transverse=geo.contact_ratio_transverse,
        contact_ratio_axial=geo.contact_ratio_axial, wear_mm=wear_mm)


_CURVES: OrderedDict = OrderedDict()


def mesh_stiffness(gb: Gearbox, wear_mm: float = 0.0, points: int = 256,
                   stagger: bool = True) -> StiffnessCurve:
    """Mesh stiffness k_m over one mesh period of the gearbox's pair (Eq. 11-14, 20-21).

    Cached per ``(mesh_model(gb), wear_mm, points, stagger)`` (the curve depends on nothing
    else, so gearboxes differing in damping, supports or TE share it); the returned arrays are
    read-only. With ``gear_pair.helix_angle_deg = 0`` the pair is a spur pair.

    Parameters
    ----------
    gb : Gearbox
    wear_mm : float  uniform flank wear depth h, mm (both members, Eq. 20-21)
    points : int  samples over one mesh period
    stagger : bool  ``False`` = same transverse section without helix offset (see
        :func:`stiffness_curve`)
    """
    wear_mm = _check_wear(wear_mm)
    points = _check_points(points)
    model = mesh_model(gb)
    key = (model, wear_mm, points, bool(stagger))
    curve = _CURVES.get(key)
    if curve is None:
        curve = stiffness_curve(model, wear_mm, points, stagger)
        _CURVES[key] = curve
        while len(_CURVES) > _CACHE_SIZE:
            _CURVES.popitem(last=False)
    else:
        _CURVES.move_to_end(key)
    return curve


def clear_cache() -> None:
    """Forget every cached curve and tooth table (benchmarks use it)."""
    _CURVES.clear()
    _PAIRS.clear()
