"""Real recordings from shared/data/measured (read at test time; skipped when absent)."""

import numpy as np
import pytest

from diagnostics.features import compute_features
from diagnostics.io import read_recording
from diagnostics.spectrum import amplitude_spectrum, peak_near
from tests.conftest import measured_file

pytestmark = pytest.mark.measured


def test_gear0_mesh_line_and_shaft():
    p = measured_file("gear0-penway", "gear0_2000rpm_first4s.csv.gz")
    rec = read_recording(p, fs_hz=25600.0)
    assert rec.channels[0] == "chan1" and rec.signal.size == 102400
    # README: 23-tooth pinion at 2000 r/min, wheel count unknown
    f = compute_features(rec.signal, rec.fs_hz, pinion_hz=2000 / 60, teeth_pinion=23,
                         teeth_wheel=None)
    assert abs(f.mesh_hz - 766.4) <= 0.8
    assert abs(f.refined_pinion_hz - 33.3) <= 0.1
    assert {s["shaft"] for s in f.sidebands} == {"pinion"}
    # the first-order pinion sidebands stand clear of the spectrum around them
    spec = amplitude_spectrum(rec.signal, rec.fs_hz)
    band = (spec.hz > 700) & (spec.hz < 830)
    floor = np.median(spec.amplitude[band])
    for s in f.sidebands:
        if s["harmonic"] == 1 and abs(s["order"]) == 1:
            assert s["is_peak"] and s["amplitude"] > 10 * floor
            assert abs(s["hz"] - s["predicted_hz"]) < 0.3
    # and the shaft line itself is in the spectrum at 33.3 Hz
    fs_, a, ok = peak_near(spec, 33.3, 0.5)
    assert ok and abs(fs_ - 33.3) < 0.2 and a > 5 * np.median(spec.amplitude[spec.hz < 100])


@pytest.mark.parametrize("name", ["h30hz0", "b30hz0", "h30hz90", "b30hz90"])
def test_spectraquest_mesh_family_and_32_tooth_sidebands(name):
    rec = read_recording(measured_file("spectraquest-gfd", f"{name}.csv.gz"), fs_hz=1.0)
    assert rec.channels == ["a1", "a2", "a3", "a4"]
    # fs unknown: work in cycles/sample; the 32-tooth shaft turns at 0.00232 cycles/sample
    f = compute_features(rec.signal, 1.0, pinion_hz=0.00232, teeth_pinion=32, teeth_wheel=None)
    assert abs(f.mesh_hz - 0.0744) < 0.0744 * 0.006  # README: 0.07439 .. 0.07405 under load
    assert abs(f.mesh_hz / f.refined_pinion_hz - 32) < 1e-9
    spec = amplitude_spectrum(rec.signal, 1.0)
    zoom = (spec.hz > 0.06) & (spec.hz < 0.09)
    floor = np.median(spec.amplitude[zoom])
    found = [s for s in f.sidebands if s["harmonic"] == 1 and s["is_peak"]
             and s["amplitude"] > 3 * floor and abs(s["hz"] - s["predicted_hz"]) < 2 * spec.df]
    assert len(found) >= 2  # README: GMF sidebands at +-0.0023 and +-0.0070
    assert any(abs(s["order"]) == 1 for s in found) and any(abs(s["order"]) == 3 for s in found)
