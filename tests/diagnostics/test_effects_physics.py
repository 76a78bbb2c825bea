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
