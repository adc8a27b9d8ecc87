"""The last bound on a command (usv_control.control.command_guard), numbers by hand."""

from __future__ import annotations

import math

import numpy as np
import pytest
from paper_config import paper_config

from usv_control.control.command_guard import CommandGuard
from usv_control.control.controllers import make_controller


def test_a_command_within_the_bound_passes_unchanged() -> None:
    g = CommandGuard((0.0, 0.0, 0.0), (10.0, 10.0, 5.0), 100.0)
    tau = np.array([9.5, -10.0, 4.0])
    v = g.check(tau, tau)
    assert v.tau is tau and not v.clipped and v.reset is None


def test_unlimited_laws_are_clipped_to_the_bound() -> None:
    g = CommandGuard((0.0, 0.0, 0.0), (10.0, 10.0, 5.0), 100.0)
    v = g.check([25.0, -3.0, -7.5], [25.0, -3.0, -7.5])
    np.testing.assert_array_equal(v.tau, [10.0, -3.0, -5.0])
    assert v.clipped and v.reset is None


def test_the_smaller_of_limits_and_bound_counts() -> None:
    g = CommandGuard((2.0, 0.0, 1.5), (10.0, 1.0, 5.0), 100.0)
    np.testing.assert_array_equal(g.bound, [2.0, 1.0, 1.5])
    np.testing.assert_array_equal(g.absurd, [1000.0, 100.0, 500.0])  # of the bound alone
    v = g.check([2.0, 1.2, -1.5], [2.0, 1.2, -1.5])
    np.testing.assert_array_equal(v.tau, [2.0, 1.0, -1.5])


def test_an_absurd_unsaturated_command_resets_and_the_clipped_one_is_sent() -> None:
    g = CommandGuard((2.0, 2.0, 1.5), (1e4, 1e4, 1e4), 100.0)
    # the law clipped 2e6 N (1e6 x its limit) to 2 N itself: within the bound, but absurd
    v = g.check([2.0, -2.0, 1.5], [2e6, -3.0, 0.5])
    assert v.reset == "absurd" and not v.clipped
    np.testing.assert_array_equal(v.tau, [2.0, -2.0, 1.5])
    assert g.check([2.0, 0.0, 0.0], [9.9e5, 0.0, 0.0]).reset is None  # below 1e6 N


def test_a_non_finite_command_sends_zero() -> None:
    g = CommandGuard((0.0, 0.0, 0.0), (1e4, 1e4, 1e4), 100.0)
    v = g.check([math.nan, 1.0, 1.0])
    np.testing.assert_array_equal(v.tau, [0.0, 0.0, 0.0])
    assert v.reset == "non_finite"
    # a law that clipped an infinite command to its limit: still zero thrust
    v = CommandGuard((2.0, 2.0, 1.5), (1e4, 1e4, 1e4), 100.0).check([2.0, 0.0, 0.0],
                                                                      [math.inf, 0.0, 0.0])
    np.testing.assert_array_equal(v.tau, [0.0, 0.0, 0.0])
    assert v.reset == "non_finite"


def test_bad_settings_are_refused() -> None:
    with pytest.raises(ValueError):
        CommandGuard((0.0, 0.0, 0.0), (1e4, math.inf, 1e4), 100.0)
    with pytest.raises(ValueError):
        CommandGuard((0.0, 0.0, 0.0), (1e4, 1e4, 0.0), 100.0)
    with pytest.raises(ValueError):
        CommandGuard((0.0, 0.0, 0.0), (1e4, 1e4, 1e4), 0.5)


def test_the_paper_law_far_from_its_reference_is_caught() -> None:
    """The paper's settings (unlimited) 1 km off the reference: the law's own command is far
    beyond any vessel (the 1e121 N of a foreign simulator's frame start this way); the guard
    clips it to the bound and asks for a reset."""
    law = make_controller(paper_config(), 0.001)
    for k in range(5):
        tau = law.step(k * 0.001, np.array([1000.0, -800.0, 0.0]), np.zeros(3), np.zeros(3),
                       np.zeros(3), np.zeros(3))
    assert np.abs(tau).max() > 1e6  # what the paper's law computes there
    v = CommandGuard((0.0, 0.0, 0.0), (1e4, 1e4, 1e4), 100.0).check(tau,
                                                                      law.state.tau_unsaturated)
    assert v.clipped and v.reset == "absurd"
    assert np.abs(v.tau).max() == 1e4
