import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from numba import njit

from simulator.backlash import dead_zone, dead_zone_array, projected_thresholds


def test_branches():
    b = 40e-6
    assert dead_zone(100e-6, b) == pytest.approx(60e-6)
    assert dead_zone(-100e-6, b) == pytest.approx(-60e-6)    # lower branch is Y < -b
    assert dead_zone(39e-6, b) == 0.0 and dead_zone(-39e-6, b) == 0.0


@given(st.floats(-1e-3, 1e-3), st.floats(0, 1e-3))
def test_array_matches_scalar_and_is_odd(x, b):
    assert dead_zone_array(np.array([x]), b)[0] == dead_zone(x, b)
    assert dead_zone(-x, b) == -dead_zone(x, b)
    assert abs(dead_zone(x, b)) <= abs(x)


def test_callable_from_compiled_code():
    @njit
    def force(x, b, k):
        return k * dead_zone(x, b)

    assert force(1e-4, 4e-5, 1e9) == pytest.approx(6e4)


def test_projected_thresholds():
    beta = math.radians(26)
    ty, tz = projected_thresholds(40e-6, beta, 1e-5)
    assert ty == pytest.approx(4.0 / math.cos(beta)) and tz == pytest.approx(4.0 / math.sin(beta))
    assert projected_thresholds(40e-6, 0.0)[1] == math.inf
    with pytest.raises(ValueError, match="`half_clearance`"):
        dead_zone_array(np.zeros(2), -1.0)
