"""Synthetic gear-pair models for the dynamics tests (no stiffness physics involved).

Numbers close to the reference gearbox (36/90 teeth, module 7 mm, helix 26 deg, face 70 mm):
base radii from the involute geometry, solid-disc pinion, webbed wheel, ISO-order mean mesh
stiffness; the stiffness and transmission-error tables are plain harmonics.
"""

from __future__ import annotations

import math

import numpy as np

from simulator.excitation import GearPairModel, spline_table

RP, RG = 0.12996, 0.32490  # base radii, m
MP, MG = 33.9, 148.5  # kg
IP, IG = 0.333, 8.2  # kg m^2
KMEAN = 1.4e9  # N/m


def tables(n=256, periods=1, k_var=0.1, te1_um=4.0, te2_um=1.2, sub_um=0.0):
    """k = k_mean (1 + k_var cos 2 pi u), e = te1 cos 2 pi u + te2 cos(4 pi u + 0.7)
    (+ sub cos(pi u) over two periods, a half-mesh-frequency term for a period-2 case)."""
    u = np.arange(n) * periods / n
    k = KMEAN * (1 + k_var * np.cos(2 * np.pi * u))
    e = 1e-6 * (te1_um * np.cos(2 * np.pi * u) + te2_um * np.cos(4 * np.pi * u + 0.7)
                + sub_um * np.cos(np.pi * u))
    return spline_table(k, e, periods)


def model(*, pinion_hz=73.0, torque_nm=100.0, half_clearance_m=40e-6, k_var=0.1, te1_um=4.0,
          te2_um=1.2, sub_um=0.0, periods=1, zeta_b=0.04, mesh_zeta=0.06, n=256, **kw):
    me = IP * IG / (IP * RG**2 + IG * RP**2)
    cm = 2 * mesh_zeta * math.sqrt(KMEAN * me)
    args = dict(mass_pinion_kg=MP, mass_wheel_kg=MG, inertia_pinion_kg_m2=IP,
                inertia_wheel_kg_m2=IG, base_radius_pinion_m=RP, base_radius_wheel_m=RG,
                k_py_n_m=6e8, k_gy_n_m=6e8, k_pz_n_m=3e8, k_gz_n_m=3e8,
                bearing_damping_ratio=zeta_b, mesh_damping_n_s_m=cm,
                helix_angle_rad=math.radians(26.0), half_clearance_m=half_clearance_m,
                torque_pinion_nm=torque_nm, teeth_pinion=36, teeth_wheel=90,
                pinion_hz=pinion_hz, housing_mass_kg=40.0, k_mean_n_m=KMEAN,
                table=tables(n, periods, k_var, te1_um, te2_um, sub_um), table_periods=periods)
    args.update(kw)
    return GearPairModel(**args)
