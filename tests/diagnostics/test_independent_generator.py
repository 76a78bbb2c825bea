"""The independent generator (tests/independent_gearbox.py) against known answers, and the
closed loop on one of its families (the bearing defect as measured)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.signal import hilbert

from diagnostics.calibration import calibrate
from simulator.params import reference_gearbox
from tests.independent_gearbox import (
    FAMILIES,
    FS,
    PAIR,
    _archard_flanks,
    _friction_sign,
    _WearGrid,
    _worn_te,
    generate,
)


def _line(x: np.ndarray, f0: float) -> float:
    spec = np.abs(np.fft.rfft(x * np.hanning(x.size))) * 4 / x.size
    f = np.fft.rfftfreq(x.size, 1 / FS)
    i = int(np.argmin(np.abs(f - f0)))
    return float(spec[i - 2:i + 3].max())


def test_geometry_matches_the_textbook_contact_ratios():
    # ISO 21771 for 36/90, m_n 7 mm, beta 26 deg, alpha_n 20 deg, b 70 mm, x = 0
    assert PAIR.eps_a == pytest.approx(1.507, abs=2e-3)
    assert PAIR.eps_b == pytest.approx(70 * math.sin(math.radians(26)) / (math.pi * 7), rel=1e-12)
    assert 0.0 < PAIR.s_pitch < PAIR.path


def test_archard_wear_of_both_flanks_vanishes_at_the_pitch_point():
    hp, hw = _archard_flanks(40.0, 2500.0)
    nodes = np.linspace(0.0, PAIR.path, hp.shape[0])
    assert hp.max() == pytest.approx(40e-6, rel=1e-9)  # the depth is the pinion's maximum
    i_p = int(np.argmin(np.abs(nodes - PAIR.s_pitch)))
    assert hp[i_p].max() < 0.02 * hp.max() and hw[i_p].max() < 0.02 * hp.max()
    # pure rolling at P, sliding grows away from it: the pinion wears most at its root (the
    # start of the path), the wheel at its root (the end); the wheel's flank meets the pinion
    # z1/z2 as often and wears less
    prof_p, prof_w = hp.mean(axis=1), hw.mean(axis=1)
    assert np.argmax(prof_p) < i_p and np.argmax(prof_w) > i_p
    assert prof_w.max() < prof_p.max()


def test_run_in_wear_keeps_every_contact_loaded_at_its_run_in_torque():
    """Archard wear is proportional to the load, so a run-in flank keeps touching everywhere
    at the load it wore at: the worn TE there is the linear mean gap of the loaded contacts
    (all of them share), while at a light load part of the worn flank lifts off."""
    u = np.arange(256) / 256
    hp, hw = _archard_flanks(40.0, 2500.0)
    g = _WearGrid(u)
    gaps = g.gaps(hp + hw)
    lin = np.where(g.on, gaps, 0.0).sum(axis=(1, 2)) / g.on.sum(axis=(1, 2))
    te = _worn_te(u, 40.0, 2500.0, 2500.0)
    assert np.ptp(te - lin) < 0.02 * np.ptp(te)
    light = _worn_te(u, 40.0, 2500.0, 300.0)
    assert np.ptp(light - lin) > 0.1 * np.ptp(light)


def test_worn_te_is_mostly_the_first_mesh_harmonic():
    """The run-in profile is smooth: its TE falls off with the harmonic (no spur-like load
    steps in a helical pair of overlap 1.4)."""
    u = np.arange(1024) / 1024
    c = np.abs(np.fft.rfft(_worn_te(u, 55.0, 3000.0, 1600.0)))[1:7]
    assert c[0] > 4 * c[1] > 4 * c[4]


def test_the_mesh_pushes_and_never_pulls():
    """Near the mesh resonance (about 1.48 kHz) at light load the dynamic load exceeds the
    static one and the teeth part for part of each cycle; at 3000 N m they stay in contact."""
    light = generate("clean", np.random.default_rng(5), seconds=0.5, rpm=3000.0,
                     torque_nm=800.0, instance=11)
    heavy = generate("clean", np.random.default_rng(5), seconds=0.5, rpm=3000.0,
                     torque_nm=3000.0, instance=11)
    assert light.contact_lost > 0.05
    assert heavy.contact_lost == 0.0


def test_friction_reverses_at_the_pitch_point():
    u = np.linspace(0.0, 1.0, 256, endpoint=False)
    sgn = _friction_sign(u)
    assert np.all(np.abs(sgn) <= 1.0)
    # contacts spend (s_pitch / path) of their time before P: the mean sign says so
    assert sgn.mean() == pytest.approx(2 * PAIR.s_pitch / PAIR.path - 1, abs=0.05)


@pytest.mark.parametrize("family", FAMILIES)
def test_each_family_has_its_mesh_line_and_noise(family):
    c = generate(family, np.random.default_rng(2), seconds=1.0)
    assert c.x.size == int(FS) and np.all(np.isfinite(c.x))
    fm = c.rpm / 60 * 36
    if family != "speed":  # a 1-2 % fluctuation smears the mesh line over many bins
        assert _line(c.x, fm) > 10 * np.median(np.abs(np.fft.rfft(c.x))) * 4 / c.x.size
    assert (family == "clean") == (c.truth == {})


@pytest.mark.parametrize("family", ["wear", "friction"])
def test_mesh_periodic_excitation_makes_no_aliased_lines(family):
    """A worn profile's and the friction sign's steps have mesh harmonics far above the
    synthesis rate; read at discrete times they would fold into the band as lines that are no
    order of either shaft (at 3100 r/min, harmonic 56 of the 1860 Hz mesh folds to 1760 Hz of
    the 102.4 kHz internal rate). Between the mesh line and its second harmonic, away from the
    shaft orders, nothing may stand 20 dB above the floor (the noise's largest bin stands
    ~11 dB above it)."""
    c = generate(family, np.random.default_rng(3), rpm=3100.0, torque_nm=1500.0, seconds=2.0)
    spec = np.abs(np.fft.rfft(c.x * np.hanning(c.x.size)))
    f = np.fft.rfftfreq(c.x.size, 1 / FS)
    fp, fw = 3100.0 / 60, 3100.0 / 60 * 36 / 90
    sync = np.zeros(f.size, bool)
    for r in (fp, fw):
        sync |= np.abs(f / r - np.round(f / r)) * r < 1.5
    sel = (f > 1500.0) & (f < 3500.0) & ~sync
    assert spec[sel].max() < 10 ** (20 / 20) * np.median(spec[sel])


def test_runout_raises_the_once_per_revolution_line_and_its_sidebands():
    kw = {"rpm": 3000.0, "torque_nm": 1500.0, "seconds": 2.0}
    clean = generate("clean", np.random.default_rng(4), **kw)
    ecc = generate("runout", np.random.default_rng(4), **kw)
    fp, fm = 50.0, 1800.0
    assert _line(ecc.x, fp) > 5 * _line(clean.x, fp)
    # the tooth timing shifts with the runout's arc (phase modulation of index ~ 2 pi e / p_bt):
    # weak sidebands, as in a real torque-driven pair (the 1x line stands well above them)
    assert _line(ecc.x, fm + fp) > 1.3 * _line(clean.x, fm + fp)


def test_bearing_impacts_show_at_their_order_in_the_envelope():
    c = generate("bearing", np.random.default_rng(8), rpm=3000.0, torque_nm=1500.0)
    fr = c.truth["bearing"]["ring_hz"]
    spec = np.fft.rfft(c.x)
    f = np.fft.rfftfreq(c.x.size, 1 / FS)
    spec[(f < fr - 1000) | (f > fr + 1000)] = 0
    env = np.abs(hilbert(np.fft.irfft(spec, n=c.x.size)))
    fd = c.truth["bearing"]["order"] * 50.0
    e_spec = np.abs(np.fft.rfft(env - env.mean()))
    band = (f > 0.5 * fd) & (f < 1.5 * fd)
    assert abs(f[band][np.argmax(e_spec[band])] - fd) < 0.03 * fd


def test_loop_names_an_independent_bearing_defect_at_its_order():
    c = generate("bearing", np.random.default_rng(2))
    out = calibrate(c.x, FS, gb=reference_gearbox(), rpm=c.rpm * 1.001, torque_nm=c.torque_nm)
    found = {e["name"]: e["parameters"] for e in out["effects_added"]}
    assert "bearing_defect" in found, out["candidates"]
    p = found["bearing_defect"]
    assert p["order"] == pytest.approx(c.truth["bearing"]["order"], rel=0.02)
    assert p["race"] == c.truth["bearing"]["race"]
    assert p["ring_hz"] > 0  # the ringing form (its frequency is only roughly estimated)
    assert out["error_after"] < 0.7 * out["error_before"]


def test_nominal_fit_tracks_a_slow_speed_wander_and_only_that():
    """The nominal fit's angle track (``_wander_track``): a 1-2 % wander at 1-3 Hz of the
    independent speed family is read from the mesh phase (depth and rate within 5 %), on the
    refined mean speed; a clean recording gets none (it is fitted as it is)."""
    from diagnostics.calibration import _wander_track
    from diagnostics.tsa import refine_operating_point

    for seed in (0, 1):
        c = generate("speed", np.random.default_rng(seed))
        fp = refine_operating_point(c.x, FS, c.rpm * 1.001, 36)
        assert fp == pytest.approx(c.rpm / 60, rel=5e-4)
        tr = _wander_track(c.x, FS, fp, 36)
        assert tr is not None
        wander = tr.rev - fp * tr.t_s
        d, f = c.truth["speed"]["depth"], c.truth["speed"]["freq_hz"]
        amp = 0.5 * (wander.max() - wander.min())  # fp d / (2 pi f) when a cycle is in
        assert amp == pytest.approx(fp * d / (2 * math.pi * f), rel=0.05)
    clean = generate("clean", np.random.default_rng(0))
    assert _wander_track(clean.x, FS, refine_operating_point(clean.x, FS, clean.rpm, 36),
                         36) is None


@pytest.mark.slow
def test_loop_names_a_visible_independent_wear_against_its_baseline():
    """Wear case 5 of bench/validate_independent.py (48 um, 1118 N m, the teeth apart 47 % of
    the time): against the healthy recording of its gearbox the change is 3.0 dB on the held-out
    half, below the absolute scan gate (3 dB), and the surrogate's depth (about 0) explains
    nothing; the scan that no accepted candidate now allows (``_scan_due``) finds the depth."""
    from tests.independent_gearbox import baseline_of

    i = 5
    c = generate("wear", np.random.default_rng(7000 + 97 * i + 13 * FAMILIES.index("wear")))
    b = baseline_of(c, seed=i)
    out = calibrate(c.x, FS, gb=reference_gearbox(), rpm=c.rpm * 1.001, torque_nm=c.torque_nm,
                    baseline=b.x, candidates=("wear_profile",))
    found = {e["name"]: e["parameters"] for e in out["effects_added"]}
    assert "wear_profile" in found, out["candidates"]
    assert found["wear_profile"]["max_depth_um"] == pytest.approx(
        c.truth["wear"]["max_depth_um"], abs=6.0)
    assert out["error_after"] < 0.7 * out["error_before"]
