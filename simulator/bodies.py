"""Masses and polar moments of inertia of the gear bodies (gearbox file, ``[bodies]``).

Not in the seed paper. The pinion is a solid steel disc of pitch radius and face width, less
its bore; the wheel is webbed: ``wheel_mass_factor`` x the solid-disc mass and
``wheel_inertia_factor`` x the solid-disc inertia at its pitch radius.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from simulator.geometry import GearGeometry
from simulator.params import Gearbox


@dataclass(frozen=True)
class BodyProperties:
    """Rigid-body data of the two gears (kg, kg m^2)."""

    mass_pinion_kg: float
    mass_wheel_kg: float
    inertia_pinion_kg_m2: float
    inertia_wheel_kg_m2: float

    def equivalent_mass_kg(self, base_radius_pinion_m: float, base_radius_wheel_m: float
                           ) -> float:
        """m_e = I_1 I_2 / (I_1 R_2^2 + I_2 R_1^2) of the seed's Eq. (8), kg (base radii)."""
        i1, i2 = self.inertia_pinion_kg_m2, self.inertia_wheel_kg_m2
        return i1 * i2 / (i1 * base_radius_wheel_m**2 + i2 * base_radius_pinion_m**2)


def body_properties(gb: Gearbox) -> BodyProperties:
    """Masses and inertias of pinion and wheel from ``gb.bodies`` and the pitch radii."""
    geo = GearGeometry.from_gearbox(gb)
    bd = gb.bodies
    rho, b = bd.density_kg_m3, geo.face_width_m
    r1, r2 = geo.pitch_radius_pinion_m, geo.pitch_radius_wheel_m
    r_bore = bd.pinion_bore_mm * 0.5e-3
    if r_bore >= geo.root_radius_pinion_m:
        raise ValueError(f"`bodies.pinion_bore_mm` = {bd.pinion_bore_mm} leaves no pinion rim")
    m1 = rho * math.pi * (r1**2 - r_bore**2) * b
    i1 = 0.5 * m1 * (r1**2 + r_bore**2)
    m2_solid = rho * math.pi * r2**2 * b
    i2_solid = 0.5 * m2_solid * r2**2
    return BodyProperties(
        mass_pinion_kg=m1, mass_wheel_kg=bd.wheel_mass_factor * m2_solid,
        inertia_pinion_kg_m2=i1, inertia_wheel_kg_m2=bd.wheel_inertia_factor * i2_solid)
