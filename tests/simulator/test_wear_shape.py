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
    return reference_gearbox()


@pytest.fixture(scope="module")
def arch(gb):
    return gb.replace(**{"wear.shape": "archard"})


def test_shape_setting_validates_defaults_and_enters_the_hash(gb, arch):
    assert gb.wear.shape == "uniform"  # the paper's model stays the default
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


def test_archard_gap_is_zero_at_the_pitch_point_and_h_at_the_far_end(arch):
    a, e, s_p = wear._path(arch)
    f_pitch = (s_p - a) / (e - a)
    g = wear.archard_gap_m(arch, 0.3, np.array([0.0, f_pitch, 1.0]))
    assert g[1] == pytest.approx(0.0, abs=1e-12)
    assert max(g[0], g[2]) == pytest.approx(0.3e-3)
    f = np.linspace(0, 1, 20001)
    assert wear.archard_mean_depth_mm(arch, 0.3) == pytest.approx(
        1e3 * wear.archard_gap_m(arch, 0.3, f).mean(), rel=1e-3)


def test_archard_te_grows_with_depth_and_load(arch):
    p2p = {(h, t): float(np.ptp(wear.worn_mesh(arch, h, t).te_m))
           for h in (0.1, 0.4) for t in (100.0, 3000.0)}
    for w in (0.1, 0.4):
        m = wear.worn_mesh(arch, w, 500.0)
        assert abs(m.te_m.mean()) < 1e-12  # the mean goes to the clearance
        assert m.half_clearance_m > 40e-6
    assert p2p[(0.4, 100.0)] > p2p[(0.1, 100.0)] > 1e-6  # more than the 4 um static TE's scale
    assert p2p[(0.4, 3000.0)] > p2p[(0.4, 100.0)]  # more contact lines loaded: more TE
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
    assert rms(ra) / rms(r0) > 1.5
