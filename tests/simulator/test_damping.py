import math

import pytest

from simulator.bodies import body_properties
from simulator.damping import mesh_damping
from simulator.geometry import GearGeometry
from simulator.params import reference_gearbox


def test_eq19_by_hand():
    gb = reference_gearbox()
    g = GearGeometry.from_gearbox(gb)
    bp = body_properties(gb)
    i1, i2, r1, r2 = (bp.inertia_pinion_kg_m2, bp.inertia_wheel_kg_m2,
                      g.base_radius_pinion_m, g.base_radius_wheel_m)
    k = 1.3e9
    expect = 2 * 0.06 * math.sqrt(k * i1 * i2 / (i1 * r2**2 + i2 * r1**2))
    assert mesh_damping(gb, k) == pytest.approx(expect, rel=1e-12)
    # scales with sqrt(K) and linearly with the damping ratio
    assert mesh_damping(gb, 4 * k) == pytest.approx(2 * expect)
    gb2 = gb.replace(**{"supports.mesh_damping_ratio": 0.03})
    assert mesh_damping(gb2, k) == pytest.approx(expect / 2)


def test_bad_stiffness():
    with pytest.raises(ValueError, match="`mean_stiffness_n_m`"):
        mesh_damping(reference_gearbox(), 0.0)
