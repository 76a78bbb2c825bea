"""Tachometer speed/angle, multi-stage lines in the residual, Gear0 and PHM09 recordings."""

from __future__ import annotations

import numpy as np
import pytest
from numpy.testing import assert_allclose

from diagnostics import residual as rs
from diagnostics.diagnose import diagnose
from diagnostics.io import Recording, read_recording
from diagnostics.tacho import order_track, recording_track, speed_at, tach_track
from diagnostics.train import tach_ratio, train_lines
from diagnostics.validate import RecordingError
from simulator.params import gearbox_from_dict, load_gearbox
from tests.conftest import MEASURED, REPO

FS = 20000.0


def _ramp_pulses(f0=20.0, slope=5.0, ppr=10, seconds=2.0, noise=0.05, seed=1):
    """Pulses of a shaft whose speed ramps f0 + slope t (Hz): angle f0 t + slope t^2 / 2."""
    t = np.arange(int(seconds * FS)) / FS
    rev = f0 * t + 0.5 * slope * t * t
    p = 5.0 * (np.mod(rev * ppr, 1.0) < 0.3) + noise * np.random.default_rng(seed).standard_normal(
        t.size)
    return t, rev, p


def test_tach_speed_and_angle_on_a_ramp():
    t, rev, p = _ramp_pulses()
    tr = tach_track(p, FS, 10)
    # angle at every edge (k / 10 rev after the first) against the true angle
    truth = np.interp(tr.t_s, t, rev)
    assert_allclose(tr.rev - tr.rev[0], truth - truth[0], atol=2e-3)
    tm = np.linspace(0.2, 1.8, 9)
    assert_allclose(speed_at(tr, tm), 20.0 + 5.0 * tm, rtol=5e-3)
    assert_allclose(tr.pinion_hz, (truth[-1] - truth[0]) / (tr.t_s[-1] - tr.t_s[0]), rtol=1e-4)


def test_order_tracking_makes_a_ramp_a_line():
    t, rev, p = _ramp_pulses()
    x = np.sin(2 * np.pi * 7 * rev)  # order 7 of the ramping shaft
    tr = tach_track(p, FS, 10)
    y = order_track(x, FS, tr)
    spec = np.abs(np.fft.rfft(y * np.hanning(y.size)))
    f = np.fft.rfftfreq(y.size, 1 / FS)
    assert abs(f[np.argmax(spec)] - 7 * tr.pinion_hz) < 1.0
    raw = np.abs(np.fft.rfft(x * np.hanning(x.size)))
    assert spec.max() / np.sum(spec) > 5 * raw.max() / np.sum(raw)  # concentrated, not smeared


@pytest.mark.parametrize("kind", ["noise", "constant", "missing", "too_short"])
def test_unreadable_pulses_refused(kind):
    _, _, p = _ramp_pulses()
    rng = np.random.default_rng(2)
    if kind == "noise":
        p = rng.standard_normal(p.size)
    elif kind == "constant":
        p = np.full(p.size, 4.9)
    elif kind == "missing":  # three pulses lost (drop-outs of the pick-up)
        _, rev, _ = _ramp_pulses()
        k = np.floor(rev * 10).astype(int)
        p = np.where(np.isin(k, (57, 58, 203, 330)), 0.0, p)
    else:
        p = p[: int(0.1 * FS)]
    with pytest.raises(RecordingError, match="unreadable"):
        tach_track(p, FS, 10)


@pytest.mark.parametrize("ext", [".wav", ".npy"])
def test_tach_channel_of_a_wav_or_npy_file(tmp_path, ext):
    """The pulse channel is read from the binary formats as from a CSV: the samples as
    stored (no acceleration checks), the sampling rate from the WAV header or ``fs_hz``."""
    from scipy.io import wavfile

    t, rev, p = _ramp_pulses()
    data = np.column_stack([np.sin(2 * np.pi * 7 * rev), p]).astype(np.float32)
    path = tmp_path / f"r{ext}"
    if ext == ".wav":
        wavfile.write(path, int(FS), data)
    else:
        np.save(path, data)
    tr = recording_track(path, channel=1, pulses_per_rev=10, fs_hz=FS)
    truth = np.interp(tr.t_s, t, rev)
    assert_allclose(tr.rev - tr.rev[0], truth - truth[0], atol=2e-3)


TWO = {
    "input": {"shaft": "in"},
    "stages": [
        {"name": "s1", "pinion_shaft": "in", "wheel_shaft": "mid", "teeth_pinion": 32,
         "teeth_wheel": 96},
        {"name": "s2", "pinion_shaft": "mid", "wheel_shaft": "out", "teeth_pinion": 48,
         "teeth_wheel": 80}],
    "bearings": [{"name": "b", "shaft": "in", "rolling_elements": 8,
                  "element_diameter_mm": 7.9375, "pitch_diameter_mm": 33.5026}],
}


def test_documented_lines_are_not_nonsynchronous():
    fs, fin = 20000.0, 30.0
    t = np.arange(int(4 * fs)) / fs
    gb = gearbox_from_dict(TWO)
    lines = train_lines(gb)
    bpfo = 3.052 * fin
    x = (np.sin(2 * np.pi * 32 * fin * t) + 0.5 * np.sin(2 * np.pi * 16 * fin * t)
         + 0.3 * np.sin(2 * np.pi * (16 * fin + fin / 3) * t) + 0.2 * np.sin(2 * np.pi * bpfo * t)
         + 0.2 * np.sin(2 * np.pi * 7 * fin / 5 * t)
         + 1e-3 * np.random.default_rng(0).standard_normal(t.size))
    plain = rs.design(x, fs, pinion_hz=fin, teeth_pinion=32, teeth_wheel=96)
    full = rs.design(x, fs, pinion_hz=fin, teeth_pinion=32, teeth_wheel=96, lines=lines)
    ns = [f for f, n in zip(plain.hz, plain.names, strict=True) if n.startswith("nonsync")]
    assert any(abs(f - 16 * fin) < 1 for f in ns)  # the single-pair space misses stage 2
    ns = [f for f, n in zip(full.hz, full.names, strict=True) if n.startswith("nonsync")]
    assert ns == [] and "s2_mesh_h1" in full.names and "sb_s2_h1_mid+1" in full.names
    assert "s2_mesh_h2" not in full.names  # = stage-1 mesh: measured once
    assert "shaft_out_x1" in full.names and "env_b_bpfo" in full.names


GEAR0 = MEASURED / "gear0-penway" / "gear0_2000rpm_first4s.csv.gz"
PHM = MEASURED / "phm09-gearbox"


@pytest.mark.skipif(not GEAR0.exists(), reason="Gear0 data folder absent")
def test_gear0_mesh_with_a_23_tooth_gearbox(tmp_path):
    from diagnostics.calibration import refine_operating_point

    f = tmp_path / "gear0.toml"
    f.write_text("[gear_pair]\nteeth_pinion = 23\nteeth_wheel = 57\n")
    gb = load_gearbox(f)
    rec = read_recording(GEAR0, fs_hz=25600.0, channel="chan1")
    rec2 = Recording(signal=rec.signal[: 2 * 25600], fs_hz=rec.fs_hz, channel=rec.channel)
    out = diagnose(rec2, rpm=2000.0, gearbox=gb)
    assert abs(out["mesh_hz"] - 766.5) <= 1.0 and out["teeth_pinion"] == 23
    assert abs(out["rpm"] / 2000.0 - 1.0) <= 0.005
    fp = refine_operating_point(rec2.signal, rec2.fs_hz, 2000.0, 23)  # what calibrate uses
    assert abs(fp * 60 / 2000.0 - 1.0) <= 0.005 and abs(fp * 23 - 766.5) <= 1.0


@pytest.mark.skipif(not PHM.exists(), reason="PHM09 data folder absent")
def test_phm09_spur1_tach_and_stages():
    gb = load_gearbox(REPO / "examples" / "gearboxes" / "phm09-spur.toml")
    path = PHM / "spur1_30hz_High_1.csv.gz"
    fs = 200000.0 / 3.0
    tr = recording_track(path, channel="tach_V", pulses_per_rev=10, fs_hz=fs,
                         ratio=tach_ratio(gb))
    assert abs(tr.pinion_hz - 29.905) < 0.01  # the data set's README: 29.905 Hz
    rec = read_recording(path, fs_hz=fs, channel="accel_input_V")
    out = diagnose(rec, gearbox=gb, tach=tr)
    assert out["speed_source"] == "tachometer" and abs(out["rpm"] / 60 - 29.905) < 0.01
    (s1, s2) = out["stages"]
    assert abs(s1["harmonics"][0]["hz"] - 957.0) < 0.5
    assert abs(s2["harmonics"][0]["hz"] - 478.5) < 0.5


def test_baseline_is_resampled_to_the_recordings_speed():
    """A baseline run at another (ramping) speed, order-tracked with its own pulses, has its
    orders at the recording's line frequencies (``calibration.baseline_at_speed``)."""
    from diagnostics.calibration import baseline_at_speed

    t, rev, p = _ramp_pulses(f0=20.0, slope=2.0)
    x = np.sin(2 * np.pi * 9 * rev)  # order 9 of the baseline's shaft
    tr = tach_track(p, FS, 10)
    fp = 23.0  # the recording's pinion speed, Hz: not the baseline's (20-24 Hz ramp)
    y = baseline_at_speed(x, FS, tr, fp)
    spec = np.abs(np.fft.rfft(y * np.hanning(y.size)))
    f = np.fft.rfftfreq(y.size, 1 / FS)
    assert abs(f[np.argmax(spec)] - 9 * fp) < 1.0
    assert abs(y.size - (tr.rev[-1] - tr.rev[0]) / fp * FS) < 2  # the tracked span, at fp


def _two_stage_signal(fs, fin, seconds, defect):
    """Both meshes of TWO at input speed ``fin``, and, with ``defect``, a short ring once per
    turn of the middle shaft (a local defect of its 48-tooth gear)."""
    t = np.arange(int(seconds * fs)) / fs
    x = np.sin(2 * np.pi * 32 * fin * t) + 0.5 * np.sin(2 * np.pi * 16 * fin * t)
    x = x + 0.05 * np.random.default_rng(3).standard_normal(t.size)
    if defect:
        phase = np.mod(t * fin / 3, 1.0)  # the middle shaft turns at fin / 3
        x = x + 2.0 * np.exp(-phase * 60.0) * np.sin(2 * np.pi * 16 * fin * t)
    return x


def test_each_geared_shaft_has_its_tsa_features():
    fs, fin = 8000.0, 30.0
    lines = train_lines(gearbox_from_dict(TWO))
    kw = {"pinion_hz": fin, "teeth_pinion": 32, "teeth_wheel": 96, "lines": lines}
    healthy = _two_stage_signal(fs, fin, 2.0, defect=False)
    sp = rs.design(healthy, fs, **kw)
    # 2 s: the middle shaft turns 20 times, the output 12 (< MIN_TSA_REVOLUTIONS: no average)
    assert [n for n in sp.names if n.startswith("tsa_")] == [
        "tsa_residual_kurtosis", "tsa_residual_energy", "tsa_mid_residual_kurtosis",
        "tsa_mid_residual_energy"]
    longer = rs.design(_two_stage_signal(fs, fin, 3.0, defect=False), fs, **kw)
    assert "tsa_out_residual_energy" in longer.names  # 18 output turns in 3 s
    single = rs.design(healthy, fs, pinion_hz=fin, teeth_pinion=32, teeth_wheel=96)
    assert [n for n in single.names if n.startswith("tsa_")] == [
        "tsa_residual_kurtosis", "tsa_residual_energy"]  # one pair: as before
    a = dict(zip(sp.names, rs.features(healthy, sp), strict=True))
    b = dict(zip(sp.names, rs.features(_two_stage_signal(fs, fin, 2.0, True), sp), strict=True))
    # the defect once per middle-shaft turn: plain in that shaft's average
    assert b["tsa_mid_residual_kurtosis"] - a["tsa_mid_residual_kurtosis"] > 3.0
    assert b["tsa_mid_residual_energy"] - a["tsa_mid_residual_energy"] > 3.0


def test_gear_signature_is_its_stages_shaft_sidebands_and_averages():
    from diagnostics.calibration import _State, gear_signature

    fs, fin = 8000.0, 30.0
    gb = gearbox_from_dict(TWO)
    x = _two_stage_signal(fs, fin, 2.0, defect=False)
    sp = rs.design(x, fs, pinion_hz=fin, teeth_pinion=32, teeth_wheel=96, lines=train_lines(gb))
    st = _State(gb=gb, rpm=fin * 60, torque_nm=10.0, wear_mm=0.0, fs=fs, seconds=2.0,
                pinion_hz=fin, space=sp, train=True)
    names = [n for n, m in zip(sp.names, gear_signature(st, 1), strict=True) if m]
    assert "sb_s2_h1_mid-1" in names and "sb_s2_h1_out+2" in names
    assert "tsa_mid_residual_kurtosis" in names and "tsa_mid_residual_energy" in names
    assert "tsa_residual_kurtosis" not in names  # the input shaft is not stage 2's
    assert "sb_h1_wheel-1" in names  # stage 1's mesh = 2 x stage 2's: the shared line
    assert not any(n.startswith(("mesh_", "band_", "env_", "pinion_x")) for n in names)
    # (sb_h1_pinion-1 = sb_s2_h2_mid-3 here: 3 middle-shaft turns are one input turn)
    first = [n for n, m in zip(sp.names, gear_signature(st, 0), strict=True) if m]
    assert "sb_h1_pinion+1" in first and "tsa_residual_kurtosis" in first
