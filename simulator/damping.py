"""Mesh damping, seed Eq. (19).

    c_m = 2 epsilon sqrt( K_s I_1 I_2 / (I_1 r_2^2 + I_2 r_1^2) )

OCR correction: the printed Eq. (19) has ``K_s r_1 r_2 I_1 I_2 / (r_1^2 I_1 + r_2^2 I_2)``,
which is not a damping (its units are kg m/s). The consistent form is the critical damping of
the mesh spring on the torsional equivalent mass m_e of Eq. (8), with r_1, r_2 base radii.
"""

from __future__ import annotations

import math

from simulator.bodies import body_properties
from simulator.geometry import GearGeometry
from simulator.params import Gearbox


def mesh_damping(gb: Gearbox, mean_stiffness_n_m: float) -> float:
    """c_m (N s/m) of Eq. (19) for the mean mesh stiffness K_s (N/m) and
    ``supports.mesh_damping_ratio`` epsilon."""
    k = mean_stiffness_n_m
    if isinstance(k, bool) or not isinstance(k, int | float) or not math.isfinite(k) or k <= 0:
        raise ValueError(f"`mean_stiffness_n_m` must be a positive finite number, got {k!r}")
    geo = GearGeometry.from_gearbox(gb)
    m_e = body_properties(gb).equivalent_mass_kg(geo.base_radius_pinion_m,
                                                 geo.base_radius_wheel_m)
    return 2.0 * gb.supports.mesh_damping_ratio * math.sqrt(float(k) * m_e)
