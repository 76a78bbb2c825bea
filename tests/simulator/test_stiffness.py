import dataclasses
import math
import warnings

import numpy as np
import pytest

from simulator.params import GearPair, reference_gearbox
from simulator.stiffness import (
    contact_points,
    mesh_model,
    mesh_stiffness,
    single_pair_stiffness,
    stiffness_curve,
)

# petrobras/ross, ross/gear_mesh_TVMS.py, class Mesh doctest: peak mesh stiffness over one mesh
# period of a 62/62 spur pair (module 2 mm, face 20 mm, bore 35 mm, 0.349066 rad, E 211 GPa,
# G 81.2 GPa) computed by the potential-energy method with Sainsot's fillet term.
ROSS_PEAK_N_M = 429787128.434


@pytest.fixture(scope="module")
def gb():
    return reference_gearbox()


@pytest.fixture(scope="module")
def spur_gb(gb):
    return gb.replace(**{"gear_pair.helix_angle_deg": 0.0})


def ross_model():
    gp = GearPair(normal_module_mm=2.0, teeth_pinion=62, teeth_wheel=62,
                  normal_pressure_angle_deg=math.degrees(0.349066), helix_angle_deg=0.0,
                  face_width_mm=20.0, youngs_modulus_pa=211e9, poisson_ratio=211 / (2 * 81.2) - 1,
                  root_fillet_radius_coefficient=0.25 / (1 - math.sin(0.349066)))
    g = reference_gearbox().replace(gear_pair=gp, **{"bodies.pinion_bore_mm": 35.0})
    return dataclasses.replace(mesh_model(g), bore_radius_wheel_m=0.0175)


def test_published_peak_of_ross_within_10_percent():
    with warnings.catch_warnings():
        warnings.simplefilter("error")       # h_f = 3.4, theta_f = 0.049: inside Sainsot's range
        curve = stiffness_curve(ross_model(), points=1000)
    peak = curve.stiffness_n_m.max()
    assert peak == pytest.approx(ROSS_PEAK_N_M, rel=0.10)


def test_spur_limit_single_and_double_pair_zones(spur_gb):
    n = 256
    curve = mesh_stiffness(spur_gb, points=n)
    eps = curve.contact_ratio_transverse
    assert 1 < eps < 2
    k = curve.stiffness_n_m
    threshold = 0.5 * (k.min() + k.max())
    double = k > threshold
    assert abs(double.sum() - (eps - 1) * n) <= 1
    # the double zone is the contiguous start of the period (phase 0 = a pair enters at A)
    assert double[: int((eps - 1) * n)].all() and not double[int((eps - 1) * n) + 1:].any()
    np.testing.assert_array_equal(curve.pairs_in_contact, np.where(double, 2.0, 1.0))


def test_spur_curve_is_the_sum_of_single_pair_stiffnesses(spur_gb):
    model = mesh_model(spur_gb)
    geo = model.geometry
    curve = stiffness_curve(model, points=64)
    for phase, k in zip(curve.phase[::7], curve.stiffness_n_m[::7], strict=True):
        s = geo.path_start_m + (phase + np.arange(3)) * geo.base_pitch_m
        s = s[s < geo.path_end_m]
        assert k == pytest.approx(single_pair_stiffness(model, s).sum(), rel=1e-12)


def test_single_pair_stiffness_shape_and_bounds():
    model = mesh_model(reference_gearbox())
    geo = model.geometry
    s = np.linspace(geo.path_start_m, geo.path_end_m, 9)
    k = single_pair_stiffness(model, s)
    mid = k[4]
    assert k[0] < mid and k[-1] < mid          # a pair is most compliant at root or tip contact
    with pytest.raises(ValueError, match="`roll_m`"):
        single_pair_stiffness(model, geo.path_end_m + 1e-3)


def test_mean_in_iso_6336_order(gb):
    curve = mesh_stiffness(gb)
    iso = 20.0 * 1e9 * gb.gear_pair.face_width_mm * 1e-3    # c_gamma 20 N/(mm um) x b
    ratio = curve.mean_n_m / iso
    # the potential-energy method is more compliant than ISO, by at most 40 %
    assert 0.6 <= ratio <= 1.0, ratio


def test_helical_fluctuation_far_below_spur(gb, spur_gb):
    helical = mesh_stiffness(gb)
    unwound = mesh_stiffness(gb, stagger=False)    # same transverse section, no helix offset
    spur = mesh_stiffness(spur_gb)                 # helix angle 0
    assert helical.fluctuation < 0.35 * unwound.fluctuation
    assert helical.fluctuation < 0.35 * spur.fluctuation
    assert spur.fluctuation > 0.4


def test_helical_slices_equal_the_moving_average_of_the_spur_section(gb):
    # thin staggered slices -> k(phi) = b / eps_beta * integral of the per-width spur curve
    # over the phase window [phi - eps_beta, phi]
    n = 512
    spur = mesh_stiffness(gb, points=8192, stagger=False)
    helical = mesh_stiffness(gb, points=n)
    eps_b = helical.contact_ratio_axial
    fine = 20000
    ph = (np.arange(fine) + 0.5) / fine
    per = spur.at_phase(ph)
    window = ph * eps_b
    expect = np.array([spur.at_phase(p - window).mean() for p in helical.phase[::32]])
    np.testing.assert_allclose(helical.stiffness_n_m[::32], expect, rtol=1e-3)
    assert helical.mean_n_m == pytest.approx(per.mean(), rel=2e-3)


def test_curve_periodic_over_the_mesh_period(gb):
    c = mesh_stiffness(gb, points=256)
    steps = np.abs(np.diff(c.stiffness_n_m))
    closure = abs(c.stiffness_n_m[0] - c.stiffness_n_m[-1])
    assert closure <= 1.5 * steps.max()
    # two periods computed directly (contact points at phase + 1) repeat the first
    model = mesh_model(gb)
    _, _, k1, _ = contact_points(model, 0.0, 64)
    np.testing.assert_allclose(c.at_phase(np.arange(64) / 64 + 1.0), c.at_phase(np.arange(64) / 64))
    np.testing.assert_allclose(k1.sum(axis=1), stiffness_curve(model, points=64).stiffness_n_m)
    np.testing.assert_allclose(c.angle_deg[1] * 256, 360.0 / 36)
    assert c.phase[0] == 0.0 and c.phase[-1] < 1.0


def test_cache_returns_read_only_identical_curve(gb):
    a = mesh_stiffness(gb, 0.1, 128)
    b = mesh_stiffness(gb, 0.1, 128)
    assert a is b
    with pytest.raises(ValueError):
        a.stiffness_n_m[0] = 0.0
    half = gb.replace(**{"gear_pair.face_width_mm": 35.0})
    c = mesh_stiffness(half, 0.1, 128, stagger=False)
    d = mesh_stiffness(gb, 0.1, 128, stagger=False)
    np.testing.assert_allclose(c.stiffness_n_m, d.stiffness_n_m / 2, rtol=1e-12)  # linear in b


def test_converged_in_the_tooth_discretisation(gb):
    model = mesh_model(gb)
    k200 = stiffness_curve(model, points=32).mean_n_m
    k800 = stiffness_curve(dataclasses.replace(model, tooth_slices=800), points=32).mean_n_m
    assert k200 == pytest.approx(k800, rel=1e-3)


@pytest.mark.parametrize("kw, name", [({"wear_mm": -0.1}, "`wear_mm`"),
                                      ({"points": 2}, "`points`"),
                                      ({"points": 10.5}, "`points`")])
def test_bad_inputs_are_named(gb, kw, name):
    with pytest.raises(ValueError, match=name):
        mesh_stiffness(gb, **kw)
