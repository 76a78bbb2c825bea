import numpy as np
import pytest

from simulator.params import reference_gearbox
from simulator.stiffness import mesh_stiffness
from simulator.wear import half_clearance_m, stiffness_loss


def test_mean_stiffness_falls_strictly_with_wear():
    gb = reference_gearbox()
    h = np.linspace(0.0, 0.4, 9)
    means = np.array([mesh_stiffness(gb, float(x), 128).mean_n_m for x in h])
    assert np.all(np.diff(means) < 0)
    loss = stiffness_loss(gb, 0.4, 128)
    assert loss == pytest.approx(1 - means[-1] / means[0])
    assert 0.0 < loss < 0.1


def test_wear_lowers_the_curve_everywhere_it_touches_the_worn_flank():
    gb = reference_gearbox()
    k0 = mesh_stiffness(gb, 0.0, 64).stiffness_n_m
    k4 = mesh_stiffness(gb, 0.4, 64).stiffness_n_m
    assert np.all(k4 < k0)


def test_clearance_widens_by_the_wear_depth():
    gb = reference_gearbox()
    assert half_clearance_m(gb) == pytest.approx(40e-6)
    assert half_clearance_m(gb, 0.3) == pytest.approx(40e-6 + 0.3e-3)
    fixed = gb.replace(**{"mesh.wear_adds_to_half_backlash": False})
    assert half_clearance_m(fixed, 0.3) == pytest.approx(40e-6)
    with pytest.raises(ValueError, match="`wear_mm`"):
        half_clearance_m(gb, -0.1)


def test_wear_through_the_tooth_is_refused():
    with pytest.raises(ValueError, match="`wear_mm`"):
        mesh_stiffness(reference_gearbox(), 6.0, 16)
