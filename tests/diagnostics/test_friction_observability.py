"""Tooth friction is found when the sensor sees the off-line-of-action force, and said to be
unobservable (not fitted) when the sensor lies along the line of action."""

from __future__ import annotations

import numpy as np
import pytest

from diagnostics.calibration import (
    FRICTION_MIN_SENSOR_DEG,
    FRICTION_MIN_SIGNATURE_DB,
    FRICTION_NOT_OBSERVABLE,
    calibrate,
    friction_observable,
)
from simulator import effects as fx
from simulator.params import reference_gearbox

FS = 25600.0
SECONDS = 1.0


def _friction_case(angle_deg: float, seed: int, helix_deg: float | None = None):
    """GearWatch's own friction recording (mu 0.06-0.12) read by a sensor at ``angle_deg``,
    5 % sensor noise (``helix_deg``: another helix angle); returns (x, gb, rpm, torque, mu)."""
    rng = np.random.default_rng(seed)
    gb = reference_gearbox().replace(**{"measurement.sensor_direction_deg": angle_deg})
    if helix_deg is not None:
        gb = gb.replace(**{"gear_pair.helix_angle_deg": helix_deg})
    mu = float(rng.uniform(0.06, 0.12))
    rpm = float(rng.uniform(2400, 3600))
    torque = float(rng.uniform(800, 2000))
    r = fx.simulate(gb, rpm=rpm, torque_nm=torque, seconds=SECONDS, fs_hz=FS,
                    effects={"tooth_friction": {"mu": mu}})
    x = r.accel_m_s2 + rng.normal(scale=0.05 * r.accel_m_s2.std(), size=r.accel_m_s2.size)
    return x, gb, rpm, torque, mu


def _entry(out, name):
    return next(c for c in out["candidates"] if c["name"] == name)


@pytest.mark.xfail(strict=True, reason="known failure: on the helical reference pair the "
                   "friction force perpendicular to the line of action nearly cancels over the "
                   "contact lines (~70 N at 1x mesh per 1000 N m at mu = 0.1) and reaches the "
                   "housing through the off-line bearing mode (~670 Hz) above resonance: with "
                   "the sensor at 45 deg, mu = 0.1, 3000 r/min, 1200 N m the mesh lines h1-h7 "
                   "move by -0.02/+0.10/-0.02/+0.09/+0.03/+0.24/-0.04 dB, below the split-half "
                   "scatter, and the calibration reports the signature below the bar "
                   "(test_helical_friction_at_45_degrees_is_reported_below_the_scatter)")
def test_friction_named_with_the_sensor_45_degrees_off_the_line_of_action():
    x, gb, rpm, torque, mu = _friction_case(45.0, 7)
    out = calibrate(x, FS, gb=gb, rpm=rpm * 1.001, torque_nm=torque)
    names = [e["name"] for e in out["effects_added"]]
    assert names and names[0] == "tooth_friction", out["candidates"]
    assert out["effects_added"][0]["parameters"]["mu"] == pytest.approx(mu, rel=0.3)
    assert out["error_after"] <= 0.5 * out["error_before"]


def test_friction_not_observable_with_the_sensor_along_the_line_of_action():
    x, gb, rpm, torque, _ = _friction_case(0.0, 7)
    out = calibrate(x, FS, gb=gb, rpm=rpm * 1.001, torque_nm=torque,
                    candidates=("tooth_friction", "eccentricity"))
    entry = _entry(out, "tooth_friction")
    assert entry["note"] == FRICTION_NOT_OBSERVABLE
    assert entry["parameters"] == {} and not entry["accepted"]
    assert "tooth_friction" not in [e["name"] for e in out["effects_added"]]


def test_helical_friction_at_45_degrees_is_reported_below_the_scatter():
    """The helical pair's friction signature, even at mu = 0.3 and 45 deg, moves no feature by
    a line level's scatter: the calibration says so instead of fitting noise."""
    x, gb, rpm, torque, _ = _friction_case(45.0, 7)
    out = calibrate(x, FS, gb=gb, rpm=rpm * 1.001, torque_nm=torque,
                    candidates=("tooth_friction",))
    entry = _entry(out, "tooth_friction")
    assert entry["note"].startswith(
        f"tooth_friction: signature below {FRICTION_MIN_SIGNATURE_DB:g} dB"), entry
    assert entry["parameters"] == {} and out["effects_added"] == []


def test_spur_friction_at_45_degrees_is_fitted():
    """On a spur pair (helix 0) the friction force is a full reversal at the pitch point: its
    signature at 45 deg clears the bar and the coefficient is fitted (no note)."""
    x, gb, rpm, torque, _ = _friction_case(45.0, 7, helix_deg=0.0)
    out = calibrate(x, FS, gb=gb, rpm=rpm * 1.001, torque_nm=torque,
                    candidates=("tooth_friction",))
    entry = _entry(out, "tooth_friction")
    assert "note" not in entry and "mu" in entry["parameters"], entry


@pytest.mark.parametrize(("angle", "seen"), [(0.0, False), (5.0, False), (-9.0, False),
                                             (180.0, False), (FRICTION_MIN_SENSOR_DEG, True),
                                             (30.0, True), (-45.0, True), (90.0, True)])
def test_observability_rule(angle, seen):
    gb = reference_gearbox().replace(**{"measurement.sensor_direction_deg": angle})
    assert friction_observable(gb) is seen
