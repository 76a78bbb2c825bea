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
    # a period-1 operating point: at 4380 r/min / 100 N m the response is chaotic, its
    # broadband content fills the sideband bins and the ratio (2.6 on one machine, > 3 on
    # another) depends on the last bits of the integration
    plain = compute_signature(SignatureJob(gb, 0.0, 3000.0, 1000.0, st))
    assert plain.motion == "period-1"
    ecc = compute_signature(SignatureJob(
        gb.replace(effects={"eccentricity": {"pinion_um": 20.0}}), 0.0, 3000.0, 1000.0, st))
    # pinion runout modulates the mesh once per pinion revolution: sidebands at mesh +- f_p
    assert np.mean(ecc.samples["sideband_index"]) > 3 * np.mean(plain.samples["sideband_index"])
    # the mesh tone itself is the same model
    assert abs(np.mean(ecc.samples["mesh_h1"]) / np.mean(plain.samples["mesh_h1"]) - 1) < 0.1
