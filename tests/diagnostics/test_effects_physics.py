"""Each catalogue effect adds its own physics: the lines it must make, and exact pieces."""

from __future__ import annotations

import numpy as np
import pytest

from simulator import effects as fx
from simulator.params import reference_gearbox

GB = reference_gearbox()
FS = 25600.0


def _line(x, f):
    a = np.abs(np.fft.rfft(x * np.hanning(x.size))) * 4 / x.size
    k = int(round(f / (FS / x.size)))
    return a[k - 1:k + 2].max()


def test_eccentricity_makes_once_per_rev_sidebands_and_clean_model_does_not():
    r0 = fx.simulate(GB, rpm=3000, torque_nm=1000, seconds=1.0, effects={})
    r1 = fx.simulate(GB, rpm=3000, torque_nm=1000, seconds=1.0,
                     effects={"eccentricity": {"pinion_um": 20.0}})
    m1 = _line(r0.accel_m_s2, r0.mesh_hz)
    assert _line(r0.accel_m_s2, r0.mesh_hz - r0.pinion_hz) < 1e-4 * m1
    assert _line(r1.accel_m_s2, r1.mesh_hz - r1.pinion_hz) > 1e-3 * m1


def test_housing_mode_matches_base_excited_oscillator_on_a_tone():
    f, fn, z, g = 3000.0, 3100.0, 0.05, 0.7
    t = np.arange(25600) / FS
    y = fx.housing_mode(np.cos(2 * np.pi * f * t), FS, fn, z, g)
    w, wn = 2 * np.pi * f, 2 * np.pi * fn
    expect = abs(1 + g * w**2 / (wn**2 - w**2 + 2j * z * wn * w))
    np.testing.assert_allclose(np.abs(np.fft.rfft(y))[3000] * 2 / t.size, expect, rtol=1e-9)


def test_speed_warp_is_phase_modulation_of_the_angle():
    t = np.linspace(0, 1, 1001)
    tw = fx.speed_warp(t, 50.0, 0.01, 5.0, 0.0)
    # d(tw)/dt = 1 + depth cos(2 pi f t): the speed fluctuates by +-1 %
    np.testing.assert_allclose(np.gradient(tw, t)[1:-1],
                               1 + 0.01 * np.cos(2 * np.pi * 5 * t[1:-1]), atol=1e-4)


def test_friction_moment_reverses_at_the_pitch_point():
    from simulator.geometry import GearGeometry

    geo = GearGeometry.from_gearbox(GB.replace(**{"gear_pair.helix_angle_deg": 0.0}))
    import dataclasses
    geo = dataclasses.replace(geo, contact_ratio_axial=0.0)
    u = np.linspace(0, 1, 400, endpoint=False)
    mp, _ = fx.friction_moments(geo, 1000.0, 0.1, u)
    # spur pair, single slice: the moment jumps where a contact crosses the pitch point
    jumps = np.abs(np.diff(mp))
    assert jumps.max() > 20 * np.median(jumps)


def test_unknown_effect_and_out_of_range_parameters_are_refused():
    with pytest.raises(ValueError, match="unknown effect"):
        fx.check_effects({"gremlins": {}})
    with pytest.raises(ValueError, match="tooth_friction.mu"):
        fx.check_effects({"tooth_friction": {"mu": 2.0}})


def test_friction_is_nearly_invisible_on_the_line_of_action_channel():
    """The finding behind tooth_friction's 0 % in docs/validation.md: the friction force lies off
    the line of action; only its moments (~0.4 % of the torque at 1x mesh for mu = 0.1 on the
    helical pair) reach the measured line-of-action channel, where they move the mesh lines by
    well under the ~1 dB split-half scatter of a recording."""
    from simulator.geometry import GearGeometry

    geo = GearGeometry.from_gearbox(GB)
    u = np.arange(512) / 512
    mp, _ = fx.friction_moments(geo, 1000.0, 0.1, u)
    h1 = np.abs(np.fft.rfft(mp - mp.mean()))[1] / 512 * 2
    assert 1.0 < h1 < 10.0  # N m per 1000 N m: present, but a fraction of a percent
    r0 = fx.simulate(GB, rpm=3000, torque_nm=1200, seconds=0.5, effects={})
    r1 = fx.simulate(GB, rpm=3000, torque_nm=1200, seconds=0.5,
                     effects={"tooth_friction": {"mu": 0.1}})
    assert not np.allclose(r0.accel_m_s2, r1.accel_m_s2)  # the effect does act
    for h in (1, 2, 3):
        f = h * r0.mesh_hz
        assert abs(20 * np.log10(_line(r1.accel_m_s2, f) / _line(r0.accel_m_s2, f))) < 0.3


def test_ringing_bearing_impacts_have_their_rate_mode_and_load_zone():
    fs, n, fp = 25600.0, 51200, 50.0
    x = fx.bearing_impacts(n, fs, fp, 7.3, 0.0, 6000.0, 0.03, 0.0)
    assert np.max(np.abs(x)) == pytest.approx(1.0, rel=0.05)
    f = np.fft.rfftfreq(n, 1 / fs)
    spec = np.abs(np.fft.rfft(x))
    assert abs(f[np.argmax(spec)] - 6000.0) < 200.0  # rings the mode
    env = np.abs(np.fft.rfft(np.abs(x)))
    band = (f > 200) & (f < 500)
    assert f[band][np.argmax(env[band])] == pytest.approx(7.3 * fp, abs=1.0)  # at the rate
    inner = fx.bearing_impacts(n, fs, fp, 7.3, 1.0, 6000.0, 0.03, 0.0)
    env_i = np.abs(np.fft.rfft(np.abs(inner)))
    i1 = np.argmin(np.abs(f - fp))
    assert env_i[i1] > 10 * env[i1]  # the load zone modulates an inner race once per rev
    assert np.array_equal(x, fx.bearing_impacts(n, fs, fp, 7.3, 0.0, 6000.0, 0.03, 0.0))
    with pytest.raises(ValueError, match="ring_hz"):
        fx.bearing_impacts(n, fs, fp, 7.3, 0.0, 13000.0, 0.03, 0.0)


def _phm_stage2():
    from simulator.params import load_gearbox
    from tests.conftest import REPO
    return load_gearbox(REPO / "examples" / "gearboxes" / "phm09-spur.toml").stage_gearbox(1)


def _sideband_ratio(r, h: int = 1) -> float:
    x, fs = r.accel_m_s2, r.fs_hz
    a = np.abs(np.fft.rfft(x * np.hanning(x.size))) * 4 / x.size

    def line(f):
        k = int(round(f * x.size / fs))
        return a[k - 1:k + 2].max()

    sb = 0.5 * (line(h * r.mesh_hz - r.pinion_hz) + line(h * r.mesh_hz + r.pinion_hz))
    return sb / line(h * r.mesh_hz)


def test_runout_phase_modulates_the_mesh_as_its_line_of_action_displacement():
    """A runout E moves the contact E cos(alpha_t) along the line of action once per turn:
    the mesh is phase modulated with index beta = 2 pi h E cos(alpha_t) / p_bt, whose first
    sidebands stand beta / 2 below the mesh harmonic h (Randall 1982; McFadden 1986). On the
    spur pair at 600 r/min (below its modes) 50 um give -32 dB; a once-per-turn TE term alone
    (no phase modulation) leaves them 60 dB down."""
    import math

    from simulator.geometry import GearGeometry

    gb = _phm_stage2()
    geo = GearGeometry.from_gearbox(gb)
    e_um = 50.0
    r0 = fx.simulate(gb, rpm=600, torque_nm=60, seconds=1.0, fs_hz=8333.0, effects={})
    r1 = fx.simulate(gb, rpm=600, torque_nm=60, seconds=1.0, fs_hz=8333.0,
                     effects={"eccentricity": {"pinion_um": e_um}})
    for h in (1, 2):
        beta = 2 * math.pi * h * e_um * 1e-6 * math.cos(geo.transverse_pressure_angle_rad) \
            / geo.base_pitch_m
        assert _sideband_ratio(r0, h) < 0.01 * beta / 2
        assert 20 * np.log10(_sideband_ratio(r1, h) / (beta / 2)) == pytest.approx(0.0, abs=2.0)


def test_runout_load_modulation_makes_sidebands_of_half_its_depth():
    """The load modulation 1 + mu cos(theta) of the stage's response: sidebands mu / 2."""
    gb = _phm_stage2()
    r = fx.simulate(gb, rpm=600, torque_nm=60, seconds=1.0, fs_hz=8333.0,
                    effects={"eccentricity": {"pinion_load_depth": 0.3}})
    assert 20 * np.log10(_sideband_ratio(r) / 0.15) == pytest.approx(0.0, abs=0.5)


def test_load_modulation_follows_the_gear_angle_of_the_tables():
    """The modulation's angle origin is the tables' (mesh cycle n_tr + f_m t): a pinion of
    z teeth is at angle 2 pi (n_tr / z + f_p t)."""
    t = np.array([0.0, 0.25, 0.5])
    m = fx.load_modulation({"pinion_load_depth": 0.5, "pinion_load_phase_rad": 0.0}, t, 10,
                           40.0, 20, 31)
    theta = 2 * np.pi * (10 + 40.0 * t) / 20
    np.testing.assert_allclose(m, 1 + 0.5 * np.cos(theta))
