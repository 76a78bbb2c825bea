import math

import pytest

from simulator.geometry import GearGeometry
from simulator.params import reference_gearbox


def test_reference_pair_against_hand_computation():
    g = GearGeometry.from_gearbox(reference_gearbox())
    # by hand: m_n 7 mm, 36/90 teeth, 20 deg normal, 26 deg helix, b 70 mm, ha 1, hf 1.25
    mt = 7e-3 / math.cos(math.radians(26))
    at = math.atan(math.tan(math.radians(20)) / math.cos(math.radians(26)))
    r1, r2 = 36 * mt / 2, 90 * mt / 2
    rb1, rb2 = r1 * math.cos(at), r2 * math.cos(at)
    ra1, ra2 = r1 + 7e-3, r2 + 7e-3
    a = r1 + r2
    pbt = 2 * math.pi * rb1 / 36
    eps_a = (math.sqrt(ra1**2 - rb1**2) + math.sqrt(ra2**2 - rb2**2) - a * math.sin(at)) / pbt
    eps_b = 70e-3 * math.tan(math.radians(26)) / (math.pi * mt)
    expect = {
        "transverse_module_m": mt, "transverse_pressure_angle_rad": at,
        "pitch_radius_pinion_m": r1, "pitch_radius_wheel_m": r2,
        "base_radius_pinion_m": rb1, "base_radius_wheel_m": rb2,
        "tip_radius_pinion_m": ra1, "tip_radius_wheel_m": ra2,
        "root_radius_pinion_m": r1 - 8.75e-3, "root_radius_wheel_m": r2 - 8.75e-3,
        "centre_distance_m": a, "base_pitch_m": pbt,
        "contact_ratio_transverse": eps_a, "contact_ratio_axial": eps_b,
    }
    for name, value in expect.items():
        assert getattr(g, name) == pytest.approx(value, rel=1e-9), name
    assert 1.50 < g.contact_ratio_transverse < 1.51
    assert 1.39 < g.contact_ratio_axial < 1.40


def test_mesh_frequency_of_the_test_bench():
    g = GearGeometry.from_gearbox(reference_gearbox())
    f = 4380.0 / 60.0
    assert g.mesh_frequency_hz(f) == pytest.approx(2628.0)
    assert g.mesh_period_s(f) == pytest.approx(1 / 2628.0)
    assert g.wheel_shaft_hz(f) == pytest.approx(29.2)


def test_bad_speed_is_named():
    g = GearGeometry.from_gearbox(reference_gearbox())
    with pytest.raises(ValueError, match="`pinion_shaft_hz`"):
        g.mesh_frequency_hz(-1.0)
