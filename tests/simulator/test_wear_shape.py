"""The ``[wear] shape`` setting: uniform wear (the seed's Eq. 20-24) against an Archard profile.

The physics finding behind it (docs/wear-observability.md): a uniformly worn involute is an
involute on the same base circle, so uniform wear only shifts the drive flank by h (absorbed
by the free rotation) and softens the mesh by < 1 %; an Archard profile changes the
transmission error itself.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from diagnostics.library import SignatureSettings, library_key
from simulator import wear
from simulator.dynamics import simulate
from simulator.params import Wear, gearbox_from_dict, reference_gearbox


@pytest.fixture(scope="module")
def gb():
    """The paper's uniform-wear mode."""
    return reference_gearbox().replace(**{"wear.shape": "uniform"})


@pytest.fixture(scope="module")
def arch():
    return reference_gearbox()


def test_shape_setting_validates_defaults_and_enters_the_hash(gb, arch):
    # the product default: the reference gearbox file has no [wear] section
    assert reference_gearbox().wear.shape == "archard" == Wear().shape
    assert gb.wear.shape == "uniform"
    with pytest.raises(ValueError, match="`wear.shape`"):
        Wear(shape="pitting")
    d = gb.to_dict()
    d["wear"] = {"shape": "archard"}
    assert gearbox_from_dict(d).wear.shape == "archard"
    d["wear"] = {"depth": 1.0}
    with pytest.raises(ValueError, match="unknown key"):
        gearbox_from_dict(d)
    assert arch.model_hash() != gb.model_hash()
    assert library_key(arch, SignatureSettings()) != library_key(gb, SignatureSettings())


def test_uniform_worn_mesh_is_the_papers(gb):
    w = wear.worn_mesh(gb, 0.2, 500.0)
    assert w.stiffness_wear_mm == 0.2
    assert w.half_clearance_m == pytest.approx(40e-6 + 0.2e-3)  # Eq. (22)-(24): b + h
    assert np.all(w.te_m == 0.0)


def _at(p, frac):
    return int(np.argmin(np.abs(p.frac - frac)))


def test_archard_depth_is_zero_at_the_pitch_point_and_largest_at_the_pinion_root(arch):
    p = wear.archard_wear(arch, torque_nm=3000.0, wear_coefficient_m2_n=1e-17,
                          pinion_cycles=1e6)
    i_p = _at(p, wear.pitch_fraction(arch))
    assert p.frac[i_p] == pytest.approx(wear.pitch_fraction(arch), abs=1e-12)
    assert p.slide_pinion[i_p] == pytest.approx(0.0, abs=1e-9)
    assert p.pinion_depth_m[i_p] == pytest.approx(0.0, abs=1e-15)
    assert p.wheel_depth_m[i_p] == pytest.approx(0.0, abs=1e-15)
    # specific sliding: pinion largest at its root (path start), wheel at its root (end)
    assert int(np.argmax(p.slide_pinion)) == 0 and int(np.argmax(p.slide_wheel)) == p.frac.size - 1
    assert int(np.argmax(p.pinion_depth_m)) == 0
    # asymmetric: the pinion's dedendum (approach) wears more than its addendum (recess),
    # and the pinion (z2/z1 more passes) more than the wheel
    assert p.pinion_depth_m[0] > 1.5 * p.pinion_depth_m[-1]
    assert p.pinion_depth_m.max() > 1.5 * p.wheel_depth_m.max()
    # wheel/pinion depth at one contact point = rho_1 / rho_2 (kinematics, same load)
    j = _at(p, 0.2)
    rho1 = p.roll_m[j]
    rho2 = rho1 / (p.wheel_depth_m[j] / p.pinion_depth_m[j])
    lp = wear.mesh_model(arch).geometry.line_of_action_length_m
    assert rho1 + rho2 == pytest.approx(lp, rel=1e-9)
    # Hertz: p_mean * 2a = w, so the depth per pass is k w slide; p0 of the order of 1 GPa
    assert 3e8 < p.pressure_pa.max() < 3e9


def test_archard_depth_is_linear_in_k_and_cycles_and_depends_on_their_product(arch):
    kw = {"torque_nm": 1500.0}
    base = wear.archard_wear(arch, wear_coefficient_m2_n=1e-17, pinion_cycles=1e6, **kw)
    twice_k = wear.archard_wear(arch, wear_coefficient_m2_n=2e-17, pinion_cycles=1e6, **kw)
    twice_n = wear.archard_wear(arch, wear_coefficient_m2_n=1e-17, pinion_cycles=2e6, **kw)
    np.testing.assert_allclose(twice_k.pinion_depth_m, 2 * base.pinion_depth_m, rtol=1e-12)
    np.testing.assert_allclose(twice_n.wheel_depth_m, 2 * base.wheel_depth_m, rtol=1e-12)
    # with the load sharing updated on the worn gaps only k N matters, and it is no
    # longer linear once the depth exceeds the elastic approach (wear runs in)
    fb1 = wear.archard_wear(arch, wear_coefficient_m2_n=2e-17, pinion_cycles=4e8, steps=20, **kw)
    fb2 = wear.archard_wear(arch, wear_coefficient_m2_n=4e-17, pinion_cycles=2e8, steps=20, **kw)
    np.testing.assert_allclose(fb1.pinion_depth_m, fb2.pinion_depth_m, rtol=1e-9)
    lin = wear.archard_wear(arch, wear_coefficient_m2_n=2e-17, pinion_cycles=4e8, **kw)
    assert fb1.pinion_depth_m.max() < 0.9 * lin.pinion_depth_m.max()


def test_archard_profile_is_scaled_to_the_pinion_maximum(arch):
    for h in (0.05, 0.2, 0.4):
        p = wear.archard_profile(arch, h)
        assert p.pinion_depth_m.max() == pytest.approx(h * 1e-3, rel=1e-6)
        assert p.torque_nm == wear.design_torque_nm(arch) == 3000.0
        assert p.pinion_depth_m[_at(p, wear.pitch_fraction(arch))] == pytest.approx(0, abs=1e-15)
    a, b = wear.archard_profile(arch, 0.1), wear.archard_profile(arch, 0.3)
    assert b.wear_coefficient_cycles_m2_n > 3 * a.wear_coefficient_cycles_m2_n  # runs in
    assert np.all(b.pinion_depth_m >= a.pinion_depth_m - 1e-12)  # wear never un-wears


def test_archard_te_grows_with_depth_and_load(arch):
    p2p = {(h, t): float(np.ptp(wear.worn_mesh(arch, h, t).te_m))
           for h in (0.1, 0.4) for t in (100.0, 3000.0)}
    for w in (0.1, 0.4):
        m = wear.worn_mesh(arch, w, 500.0)
        assert abs(m.te_m.mean()) < 1e-12  # the mean goes to the clearance
        assert m.half_clearance_m > 40e-6
    assert p2p[(0.4, 100.0)] > p2p[(0.1, 100.0)] > 1e-6  # more than the 4 um static TE's scale
    # worn in at the design load (3000 N m) the flanks conform there: less TE than at light
    # load, where the unworn pitch band carries the mesh alone
    assert p2p[(0.4, 3000.0)] < p2p[(0.4, 100.0)]
    assert np.all(wear.worn_mesh(arch, 0.0, 500.0).te_m == 0.0)


def test_uniform_wear_only_shifts_the_mesh_archard_changes_the_signal(gb, arch):
    # 3000 N m, 60 Hz: period-1, teeth always in contact (docs/wear-observability-data.md)
    kw = {"rpm": 3600.0, "torque_nm": 3000.0, "seconds": 0.1}
    r0 = simulate(gb, wear_mm=0.0, **kw)
    ru = simulate(gb, wear_mm=0.2, **kw)
    ra = simulate(arch, wear_mm=0.2, **kw)
    shift = ru.mesh_deflection_m - r0.mesh_deflection_m
    # the motion is the unworn one moved by h (up to the < 1 % softer mesh of Eq. 20-21)
    assert np.median(shift) == pytest.approx(0.2e-3, rel=0.01)
    assert np.ptp(shift) < 0.05 * np.ptp(r0.mesh_deflection_m) + 1e-7
    # in particular it never reaches the back flank x < -(b + h)
    assert ru.mesh_deflection_m.min() > -ru.model.half_clearance_m

    def rms(r):
        return math.sqrt(float(np.mean(np.square(r.accel_m_s2))))

    assert abs(rms(ru) / rms(r0) - 1) < 0.03
    assert rms(ra) / rms(r0) > 1.15  # 0.2 mm of Archard wear: about +28 % at 3000 N m
