"""A calibrated gearbox's library is simulated with its effects (issue 6 step 3): the rebuilt
library of an asset whose calibration added pinion eccentricity carries the once-per-revolution
sidebands that the paper's model lacks."""

from __future__ import annotations

import numpy as np

from diagnostics.library import SignatureJob, SignatureSettings, compute_signature
from simulator.params import reference_gearbox


def test_signature_of_a_calibrated_gearbox_includes_its_effects() -> None:
    gb = reference_gearbox()
    st = SignatureSettings(realisations=2, perturbation=0.0)
    plain = compute_signature(SignatureJob(gb, 0.0, 4380.0, 100.0, st))
    ecc = compute_signature(SignatureJob(
        gb.replace(effects={"eccentricity": {"pinion_um": 20.0}}), 0.0, 4380.0, 100.0, st))
    # pinion runout modulates the mesh once per pinion revolution: sidebands at mesh +- f_p
    assert np.mean(ecc.samples["sideband_index"]) > 3 * np.mean(plain.samples["sideband_index"])
    # the mesh tone itself is the same model
    assert abs(np.mean(ecc.samples["mesh_h1"]) / np.mean(plain.samples["mesh_h1"]) - 1) < 0.1
