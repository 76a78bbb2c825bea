import numpy as np
import pytest

from simulator.params import reference_gearbox
from simulator.stiffness import mesh_stiffness
from simulator.transmission_error import (
    loaded_te,
    loaded_te_m,
    solve_load_balance,
    static_te_m,
)


def test_static_te_harmonics():
    gb = reference_gearbox()
    assert static_te_m(gb, 0.25) == pytest.approx(4e-6 + 1.2e-6 * np.sin(np.pi - 0.7))
    ph = np.arange(1024) / 1024
    e = static_te_m(gb, ph)
    spec = np.abs(np.fft.rfft(e)) * 2 / ph.size
    assert spec[1] == pytest.approx(4e-6) and spec[2] == pytest.approx(1.2e-6)
    assert np.all(spec[3:] < 1e-18)


def test_loaded_equals_unloaded_at_zero_load_and_grows_with_torque():
    gb = reference_gearbox()
    ph = np.arange(128) / 128
    np.testing.assert_allclose(loaded_te_m(gb, 0.0, points=128), static_te_m(gb, ph), atol=1e-18)
    means = [loaded_te_m(gb, t, points=128).mean() for t in (0.0, 100.0, 1000.0, 3000.0)]
    assert np.all(np.diff(means) > 0)


def test_perfect_involutes_give_force_over_mesh_stiffness():
    gb = reference_gearbox()
    r = loaded_te(gb, 1000.0, points=64)
    k = mesh_stiffness(gb, points=64).stiffness_n_m
    force = 1000.0 / 0.12993799359755837
    np.testing.assert_allclose(r.elastic_m, force / k, rtol=1e-9)


def test_load_balance_two_springs_with_a_gap():
    k = np.array([[1e8, 2e8]])
    g = np.array([[0.0, 1e-6]])
    # below 100 N only the first spring carries: delta = F / k1
    assert solve_load_balance(k, g, 50.0)[0] == pytest.approx(5e-7)
    # above: 1e8 d + 2e8 (d - 1e-6) = F
    assert solve_load_balance(k, g, 700.0)[0] == pytest.approx((700 + 200) / 3e8)


def test_tip_relief_unloads_points_and_raises_te():
    gb = reference_gearbox()

    def relief(f):
        return 20e-6 * np.clip((f - 0.8) / 0.2, 0, 1) ** 2

    plain = loaded_te(gb, 500.0, points=64)
    relieved = loaded_te(gb, 500.0, points=64, profile_deviation_m=relief)
    assert np.all(relieved.elastic_m >= plain.elastic_m - 1e-15)
    assert relieved.elastic_m.mean() > plain.elastic_m.mean()
    zero = loaded_te(gb, 0.0, points=64, profile_deviation_m=relief)
    np.testing.assert_allclose(zero.te_m, zero.unloaded_te_m, atol=1e-18)


def test_bad_torque():
    with pytest.raises(ValueError, match="`torque_nm`"):
        loaded_te_m(reference_gearbox(), -1.0)
