"""Sliding-mode primitives and the fixed-time bounds (docs/paper.md#fixed-time-bound)."""

import math

import numpy as np
import pytest

from usv_control.control.bounds import (
    rbf_time_bound,
    reaching_time_bound,
    sliding_time_bound,
    total_time_bound,
)
from usv_control.control.controllers import FtfosmcGains
from usv_control.control.controllers.ftfosmc import TABLE_3
from usv_control.control.smc import PatchedPower, sat, sig, switching_exponent

LAMBDA1 = PatchedPower(5 / 3, 3 / 5, 0.1)  # xi_1 = m1^{sign(|e|-1)}
LAMBDA2 = PatchedPower(9 / 5, 5 / 9, 0.1)  # xi_2 = m2^{sign(1-|e|)}


def test_patch_coefficients_match_spec():
    assert LAMBDA1.kappa == pytest.approx(3.516641, abs=1e-6)
    assert LAMBDA1.g == pytest.approx(-10.047546, abs=1e-6)
    assert LAMBDA2.kappa == pytest.approx(4.019252, abs=1e-6)
    assert LAMBDA2.g == pytest.approx(-12.366931, abs=1e-6)


@pytest.mark.parametrize("lam, value, slope", [(LAMBDA1, 0.251189, 1.507132),
                                               (LAMBDA2, 0.278256, 1.545866)])
def test_patch_is_c1_at_eps(lam, value, slope):
    for e in (0.1, -0.1):
        v, d = lam.scalar(e)
        assert v == pytest.approx(math.copysign(value, e), abs=1e-6)
        assert d == pytest.approx(slope, abs=1e-6)
    inside = lam.scalar(0.1 - 1e-9)
    outside = lam.scalar(0.1 + 1e-9)
    assert inside[0] == pytest.approx(outside[0], abs=1e-8)
    assert inside[1] == pytest.approx(outside[1], abs=1e-6)


def test_patched_power_slope_is_derivative_and_bounded():
    e = np.linspace(-2.5, 2.5, 2001)
    e = e[np.abs(np.abs(e) - 1.0) > 1e-3]  # the exponent switches (a kink) at |e| = 1
    step = 1e-7
    v, d = LAMBDA2.value_and_slope(e)
    numeric = (LAMBDA2.value_and_slope(e + step)[0] - LAMBDA2.value_and_slope(e - step)[0])
    assert np.allclose(d, numeric / (2 * step), atol=1e-5)
    assert np.abs(d).max() < 5.0  # non-singular: sig^{5/9} alone is unbounded at 0
    assert LAMBDA1.value_and_slope(np.array([0.0]))[1][0] == pytest.approx(LAMBDA1.kappa)


def test_switching_exponent_and_helpers():
    x = np.array([-2.0, -0.5, 0.5, 1.0])
    assert switching_exponent(x, 3.0, 0.5).tolist() == [3.0, 0.5, 0.5, 3.0]
    assert sig(np.array([-4.0, 9.0]), 0.5).tolist() == [-2.0, 3.0]
    assert sat(np.array([-3.0, 0.2, 7.0])).tolist() == [-1.0, 0.2, 1.0]
    with pytest.raises(ValueError):
        PatchedPower(1.5, 0.5, 1.2)


def test_fixed_time_bounds_with_table3():
    gains = TABLE_3
    assert (gains.alpha_s, gains.beta_s, gains.alpha_r, gains.beta_r) == (0.2, 0.2, 2.3, 2.3)
    assert reaching_time_bound(gains) == pytest.approx(0.7466 + 2.1132, abs=2e-4)
    t1, t2 = sliding_time_bound(gains)
    assert t1 == pytest.approx(5.1986, abs=1e-4)
    assert t2 == pytest.approx(7.7979, abs=1e-4)
    bound = total_time_bound(gains)
    assert bound["total"] == pytest.approx(15.856, abs=1e-3)
    assert bound["sliding"] == pytest.approx(12.9965, abs=1e-4)
    assert rbf_time_bound(gains, 1.0) == pytest.approx(5.2174, abs=1e-4)
    assert rbf_time_bound(gains, 0.5) == pytest.approx(2 * 5.2174, abs=2e-4)
    with pytest.raises(ValueError):
        rbf_time_bound(gains, 0.0)


def test_bounds_depend_on_gains():
    faster = FtfosmcGains(alpha_r=4.6, beta_r=4.6)
    assert reaching_time_bound(faster) == pytest.approx(reaching_time_bound(TABLE_3) / 2)
