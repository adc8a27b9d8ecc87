"""The largest disturbance scale a vessel can hold a reference against (docs/practical.md)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from usv_control.analysis.feasibility import (
    allocator_attainable,
    box_attainable,
    largest_feasible_scale,
    reference_wrench,
)
from usv_control.control.trajectories import Circle, StraightLine
from usv_sim.actuators import CS2_ACTUATORS
from usv_sim.parameters import parameter_set

PLANT = parameter_set("B_completed")


def test_at_rest_the_scale_is_the_limit_over_the_disturbance_peak():
    # a reference that does not move needs no wrench of its own: only the disturbance is held
    still = StraightLine(speed=0.0)
    tau, nu = reference_wrench(still, PLANT, np.linspace(0.0, 40.0, 9))
    assert np.abs(tau).max() == 0.0 and np.abs(nu).max() == 0.0
    # eq. 48: dN = 950/636 (1 + 0.4 sin 0.1 t), largest 950/636 * 1.4 at t = 5 pi = 15.7 s
    res = largest_feasible_scale(still, PLANT, box_attainable((0.0, 0.0, 1.0)), 40.0,
                                 step_s=0.05, tolerance=1e-6)
    assert res.scale == pytest.approx(1.0 / (950.0 / 636.0 * 1.4), rel=1e-4)
    assert res.worst_time_s == pytest.approx(5.0 * math.pi, abs=0.06)


def test_the_reference_wrench_is_the_inverse_dynamics():
    """At constant speed on a straight line, surge damping alone: -(X_u u + X_|u|u |u| u + ...)."""
    line = StraightLine(speed=0.3, heading=0.7, ramp_time=1.0)
    tau, nu = reference_wrench(line, PLANT, np.array([60.0, 90.0]))  # the ramp has settled
    u = 0.3
    expected_x = -(PLANT.X_u * u + PLANT.X_uu * abs(u) * u + PLANT.X_uuu * u**3)
    assert nu[:, 0] == pytest.approx([u, u], abs=1e-9)
    assert nu[:, 1:] == pytest.approx(np.zeros((2, 2)), abs=1e-12)
    assert tau[:, 0] == pytest.approx([expected_x] * 2, rel=1e-6)
    assert np.abs(tau[:, 1:]).max() < 1e-9


def test_the_lab_circle_on_the_actuators():
    res = largest_feasible_scale(Circle(), PLANT, allocator_attainable(CS2_ACTUATORS), 63.0,
                                 step_s=0.25, tolerance=0.01)
    # the paper's disturbance (scale 1) is not holdable, calm water is
    assert 0.3 < res.scale < 1.0
    check = allocator_attainable(CS2_ACTUATORS)
    tau, nu = reference_wrench(Circle(), PLANT, res.times)
    from usv_sim.disturbance import PaperDisturbance

    d = np.array([PaperDisturbance(1.0)(t) for t in res.times])
    assert all(check(tau[k] - res.scale * d[k], nu[k, 0]) for k in range(len(res.times)))
    above = res.scale + 0.01
    assert not all(check(tau[k] - above * d[k], nu[k, 0]) for k in range(len(res.times)))
