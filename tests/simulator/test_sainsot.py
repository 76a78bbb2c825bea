import warnings

import numpy as np
import pytest

from simulator import sainsot
from simulator.errors import ExtrapolationWarning

# Sainsot, Velex & Duverger (2004), Table 1, typed from the published table (as reproduced by
# petrobras/ross gear_mesh_TVMS.py and the PHM-BGU MATLAB model): rows L*, M*, P*, Q*,
# columns A_i .. F_i.
PUBLISHED = [
    [-5.574e-5, -1.9986e-3, -2.3015e-4, 4.7702e-3, 0.0271, 6.8045],
    [60.111e-5, 28.100e-3, -83.431e-4, -9.9256e-3, 0.1624, 0.9086],
    [-50.952e-5, 185.50e-3, 0.0538e-4, 53.300e-3, 0.2895, 0.9236],
    [-6.2042e-5, 9.0889e-3, -4.0964e-4, 7.8297e-3, -0.1472, 0.6904],
]


def test_coefficients_pinned_to_the_published_table():
    table = np.array([sainsot.SAINSOT_TABLE[k] for k in "LMPQ"])
    np.testing.assert_array_equal(table, np.array(PUBLISHED))
    assert sainsot.H_F_RANGE == (1.4, 7.0) and sainsot.THETA_F_RANGE == (0.01, 0.12)


def test_polynomial_form_by_hand():
    h, th = 3.4, 0.05
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        c = sainsot.coefficients(h, th)
    for name, row in zip("LMPQ", PUBLISHED, strict=True):
        a, b, cc, d, e, f = row
        assert c[name] == pytest.approx(a / th**2 + b * h**2 + cc * h / th + d / th + e * h + f,
                                        rel=1e-14)
    # the fitted values lie in the ranges Sainsot's table spans
    assert 6.82 <= c["L"] <= 6.94 and 1.08 <= c["M"] <= 3.29
    assert 2.56 <= c["P"] <= 13.47 and 0.141 <= c["Q"] <= 0.62


def test_extrapolation_warns():
    with pytest.warns(ExtrapolationWarning, match="theta_f"):
        sainsot.coefficients(3.0, 0.2)
    with pytest.warns(ExtrapolationWarning, match="h_f"):
        assert sainsot.body_ratio(0.1, 0.01) == 7.0
    with pytest.warns(ExtrapolationWarning, match="solid body"):
        assert sainsot.body_ratio(0.1, 0.0) == 7.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert sainsot.body_ratio(0.1, 0.05) == pytest.approx(2.0)


def test_fillet_compliance_uses_tan_squared():
    c = {"L": 0.0, "M": 0.0, "P": 1.0, "Q": 1.0}
    tau = np.array([0.3])
    got = sainsot.fillet_compliance(np.array([0.0]), tau, 0.1, 0.05, c, 2e11)
    assert got[0] == pytest.approx(np.cos(0.3) ** 2 / 2e11 * (1 + np.tan(0.3) ** 2))
