import math

import pytest

from simulator.bodies import body_properties
from simulator.params import reference_gearbox


def test_reference_bodies_by_hand():
    gb = reference_gearbox()
    bp = body_properties(gb)
    mt = 7e-3 / math.cos(math.radians(26))
    r1, r2, b, rho = 18 * mt, 45 * mt, 0.07, 7850.0
    m1 = rho * math.pi * r1**2 * b
    m2 = rho * math.pi * r2**2 * b
    assert bp.mass_pinion_kg == pytest.approx(m1, rel=1e-12)
    assert bp.inertia_pinion_kg_m2 == pytest.approx(m1 * r1**2 / 2, rel=1e-12)
    assert bp.mass_wheel_kg == pytest.approx(0.7 * m2, rel=1e-12)
    assert bp.inertia_wheel_kg_m2 == pytest.approx(0.63 * m2 * r2**2 / 2, rel=1e-12)
    assert 30 < bp.mass_pinion_kg < 40 and 140 < bp.mass_wheel_kg < 160


def test_bore_reduces_pinion_mass_and_changes_inertia():
    gb = reference_gearbox().replace(**{"bodies.pinion_bore_mm": 100.0})
    bp = body_properties(gb)
    mt = 7e-3 / math.cos(math.radians(26))
    r1, ri = 18 * mt, 0.05
    m1 = 7850 * math.pi * (r1**2 - ri**2) * 0.07
    assert bp.mass_pinion_kg == pytest.approx(m1, rel=1e-12)
    assert bp.inertia_pinion_kg_m2 == pytest.approx(m1 * (r1**2 + ri**2) / 2, rel=1e-12)
