"""Gear-pair geometry of the seed paper's helical pair (Section 2.1, Table 1).

Standard involute teeth without profile shift, cut by a rack with tip radius
``root_fillet_radius_coefficient x m_n``. The transverse section (module m_t, pressure angle
alpha_t) carries the whole contact kinematics; heights (addendum, dedendum) are in the normal
module as for any hobbed helical gear.

Conventions used throughout :mod:`simulator`:

* Roll distance ``s`` of a contact point: its distance along the transverse line of action from
  the pinion's base-circle tangency point T1 (metres). The wheel's roll distance is
  ``T1T2 - s``.
* Path of contact: from the start point A (wheel tip circle, ``path_start_m``) to the end
  point E (pinion tip circle, ``path_end_m``); transverse contact ratio = (s_E - s_A) / p_bt.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from simulator.params import Gearbox


def involute(alpha: float) -> float:
    """inv(alpha) = tan(alpha) - alpha (radians)."""
    return math.tan(alpha) - alpha


@dataclass(frozen=True)
class GearGeometry:
    """Frozen geometry of a gear pair; lengths in metres, angles in radians.

    Build it with :meth:`from_gearbox`. Pinion = driving gear (index 1), wheel = driven (2).
    """

    teeth_pinion: int
    teeth_wheel: int
    normal_module_m: float
    transverse_module_m: float
    normal_pressure_angle_rad: float
    transverse_pressure_angle_rad: float
    helix_angle_rad: float
    base_helix_angle_rad: float
    face_width_m: float
    addendum_m: float
    dedendum_m: float
    cutter_tip_radius_m: float
    pitch_radius_pinion_m: float
    pitch_radius_wheel_m: float
    base_radius_pinion_m: float
    base_radius_wheel_m: float
    tip_radius_pinion_m: float
    tip_radius_wheel_m: float
    root_radius_pinion_m: float
    root_radius_wheel_m: float
    centre_distance_m: float
    base_pitch_m: float
    line_of_action_length_m: float
    path_start_m: float
    path_end_m: float
    contact_ratio_transverse: float
    contact_ratio_axial: float

    @classmethod
    def from_gearbox(cls, gb: Gearbox) -> GearGeometry:
        """Geometry of ``gb.gear_pair`` (standard centre distance, no profile shift).

        Raises ``ValueError`` when the teeth interfere (the contact path leaves a base circle)
        or the transverse contact ratio is below 1.
        """
        gp = gb.gear_pair
        z1, z2 = gp.teeth_pinion, gp.teeth_wheel
        mn = gp.normal_module_mm * 1e-3
        an = math.radians(gp.normal_pressure_angle_deg)
        beta = math.radians(gp.helix_angle_deg)
        mt = mn / math.cos(beta)
        at = math.atan(math.tan(an) / math.cos(beta))
        beta_b = math.atan(math.tan(beta) * math.cos(at))
        ha = gp.addendum_coefficient * mn
        hf = gp.dedendum_coefficient * mn
        rp1, rp2 = z1 * mt / 2.0, z2 * mt / 2.0
        rb1, rb2 = rp1 * math.cos(at), rp2 * math.cos(at)
        ra1, ra2 = rp1 + ha, rp2 + ha
        rf1, rf2 = rp1 - hf, rp2 - hf
        a = rp1 + rp2
        pbt = math.pi * mt * math.cos(at)
        t1t2 = a * math.sin(at)
        s_end = math.sqrt(ra1**2 - rb1**2)
        s_start = t1t2 - math.sqrt(ra2**2 - rb2**2)
        if s_start <= 0.0 or s_end >= t1t2:
            raise ValueError(
                "`gear_pair` interferes: the path of contact leaves the base circle "
                f"(s_A = {s_start:.4g} m, s_E = {s_end:.4g} m, T1T2 = {t1t2:.4g} m); "
                "use more teeth or a smaller addendum")
        eps_a = (s_end - s_start) / pbt
        if eps_a < 1.0:
            raise ValueError(f"`gear_pair` has a transverse contact ratio {eps_a:.3f} < 1")
        eps_b = gp.face_width_mm * 1e-3 * math.sin(beta) / (math.pi * mn)
        return cls(
            teeth_pinion=z1, teeth_wheel=z2, normal_module_m=mn, transverse_module_m=mt,
            normal_pressure_angle_rad=an, transverse_pressure_angle_rad=at,
            helix_angle_rad=beta, base_helix_angle_rad=beta_b,
            face_width_m=gp.face_width_mm * 1e-3, addendum_m=ha, dedendum_m=hf,
            cutter_tip_radius_m=gp.root_fillet_radius_coefficient * mn,
            pitch_radius_pinion_m=rp1, pitch_radius_wheel_m=rp2,
            base_radius_pinion_m=rb1, base_radius_wheel_m=rb2,
            tip_radius_pinion_m=ra1, tip_radius_wheel_m=ra2,
            root_radius_pinion_m=rf1, root_radius_wheel_m=rf2,
            centre_distance_m=a, base_pitch_m=pbt, line_of_action_length_m=t1t2,
            path_start_m=s_start, path_end_m=s_end,
            contact_ratio_transverse=eps_a, contact_ratio_axial=eps_b,
        )

    @property
    def contact_ratio_total(self) -> float:
        """Total contact ratio epsilon_gamma = epsilon_alpha + epsilon_beta."""
        return self.contact_ratio_transverse + self.contact_ratio_axial

    @property
    def gear_ratio(self) -> float:
        """z_wheel / z_pinion."""
        return self.teeth_wheel / self.teeth_pinion

    def mesh_frequency_hz(self, pinion_shaft_hz: float) -> float:
        """Tooth-mesh frequency z_p f_p (Hz) for a pinion shaft frequency in Hz."""
        _check_speed(pinion_shaft_hz)
        return self.teeth_pinion * float(pinion_shaft_hz)

    def mesh_period_s(self, pinion_shaft_hz: float) -> float:
        """One mesh period 1 / (z_p f_p), seconds."""
        return 1.0 / self.mesh_frequency_hz(pinion_shaft_hz)

    def wheel_shaft_hz(self, pinion_shaft_hz: float) -> float:
        """Wheel shaft frequency f_p z_p / z_g (Hz)."""
        _check_speed(pinion_shaft_hz)
        return float(pinion_shaft_hz) / self.gear_ratio

    def gear(self, which: str) -> GearSide:
        """The tooth data of one member, ``which`` = ``"pinion"`` or ``"wheel"``."""
        if which == "pinion":
            z, rp, rb = self.teeth_pinion, self.pitch_radius_pinion_m, self.base_radius_pinion_m
            ra, rf = self.tip_radius_pinion_m, self.root_radius_pinion_m
            s_low = self.path_start_m                       # pinion root side of the path
        elif which == "wheel":
            z, rp, rb = self.teeth_wheel, self.pitch_radius_wheel_m, self.base_radius_wheel_m
            ra, rf = self.tip_radius_wheel_m, self.root_radius_wheel_m
            s_low = self.line_of_action_length_m - self.path_end_m
        else:
            raise ValueError(f"`which` must be 'pinion' or 'wheel', got {which!r}")
        return GearSide(
            teeth=z, module_m=self.transverse_module_m,
            pressure_angle_rad=self.transverse_pressure_angle_rad,
            pitch_radius_m=rp, base_radius_m=rb, tip_radius_m=ra, root_radius_m=rf,
            dedendum_m=self.dedendum_m, cutter_tip_radius_m=self.cutter_tip_radius_m,
            lowest_contact_roll_m=s_low,
        )


@dataclass(frozen=True)
class GearSide:
    """Transverse tooth data of one member (pinion or wheel), metres and radians."""

    teeth: int
    module_m: float
    pressure_angle_rad: float
    pitch_radius_m: float
    base_radius_m: float
    tip_radius_m: float
    root_radius_m: float
    dedendum_m: float
    cutter_tip_radius_m: float
    lowest_contact_roll_m: float   # own roll distance at the start of active profile

    @property
    def base_half_angle_rad(self) -> float:
        """theta_b = pi / (2 z) + inv(alpha_t): tooth half-angle at the base circle."""
        return math.pi / (2 * self.teeth) + involute(self.pressure_angle_rad)

    @property
    def lowest_contact_radius_m(self) -> float:
        """Radius of the start of active profile (lowest contact point)."""
        return math.hypot(self.base_radius_m, self.lowest_contact_roll_m)


def _check_speed(f: float) -> None:
    if not (isinstance(f, int | float) and math.isfinite(f) and f > 0):
        raise ValueError(f"`pinion_shaft_hz` must be a positive finite number, got {f!r}")
