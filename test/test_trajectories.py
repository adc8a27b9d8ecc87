"""Reference trajectories: initial conditions, analytic derivatives, path round trip."""

import math

import numpy as np
import pytest

from usv_control.control.trajectories import (
    Circle,
    FigureEight,
    SampledReference,
    StraightLine,
    sample_poses,
)
from usv_sim.kinematics import rotation

SHAPES = [Circle(), StraightLine(speed=0.3, heading=0.7), FigureEight()]


@pytest.mark.parametrize("ref", SHAPES, ids=["circle", "line", "eight"])
def test_starts_at_origin_from_rest(ref):
    s = ref.sample(0.0)
    assert s.x_r[:2] == pytest.approx([0.1, 0.1], abs=1e-12)
    assert s.x_r_dot == pytest.approx(np.zeros(3), abs=1e-12)


@pytest.mark.parametrize("ref", SHAPES, ids=["circle", "line", "eight"])
@pytest.mark.parametrize("t", [0.7, 5.0, 23.3, 61.0])
def test_derivatives_match_finite_differences(ref, t):
    h = 1e-5
    a, b, c = ref.sample(t - h), ref.sample(t), ref.sample(t + h)
    assert b.x_r_dot == pytest.approx((c.x_r - a.x_r) / (2 * h), abs=1e-7)
    assert b.x_r_ddot == pytest.approx((c.x_r_dot - a.x_r_dot) / (2 * h), abs=1e-6)


@pytest.mark.parametrize("ref", SHAPES, ids=["circle", "line", "eight"])
def test_heading_is_tangent_and_continuous(ref):
    times = np.arange(0.5, 130.0, 0.05)
    samples = [ref.sample(t) for t in times]
    psi = np.array([s.x_r[2] for s in samples])
    assert np.abs(np.diff(psi)).max() < 0.05  # no 2 pi jumps
    for s in samples[::97]:
        body = rotation(s.x_r[2]).T @ s.x_r_dot
        assert abs(body[1]) < 1e-9 and body[0] > 0.0  # pure surge, no sway


def test_circle_is_ship_like_with_expected_speed():
    ref = Circle(radius=2.0, rate=0.1, ramp_time=2.0)
    s = ref.sample(40.0)
    body = rotation(s.x_r[2]).T @ s.x_r_dot
    theta_dot = 0.1 * (1 - math.exp(-20.0))
    assert body == pytest.approx([2.0 * theta_dot, 0.0, theta_dot], abs=1e-12)
    centre = np.array([0.1, 2.1])
    assert np.linalg.norm(s.x_r[:2] - centre) == pytest.approx(2.0, abs=1e-12)


def test_sampled_reference_reproduces_analytic():
    ref = Circle()
    stamps, poses = sample_poses(ref, 0.0, 70.0, 0.05)
    assert stamps.shape == (1401,) and poses.shape == (1401, 3)
    rebuilt = SampledReference(stamps, poses)
    for t in (0.0, 0.013, 3.21, 31.4, 62.9):
        a, b = ref.sample(t), rebuilt.sample(t)
        assert b.x_r == pytest.approx(a.x_r, abs=2e-6)
        assert b.x_r_dot == pytest.approx(a.x_r_dot, abs=5e-5)
        assert b.x_r_ddot == pytest.approx(a.x_r_ddot, abs=3e-3)


def test_sampled_reference_unwraps_heading_and_holds_after_end():
    stamps = np.arange(0.0, 10.0, 0.1)
    psi = np.mod(0.5 * stamps + math.pi - 0.2, 2 * math.pi) - math.pi  # wraps at t = 0.4
    poses = np.column_stack([stamps, np.zeros_like(stamps), psi])
    ref = SampledReference(stamps, poses)
    assert ref.sample(5.0).x_r_dot[2] == pytest.approx(0.5, abs=1e-9)
    end = ref.sample(20.0)
    assert end.x_r[0] == pytest.approx(stamps[-1])
    assert end.x_r_dot.tolist() == [0.0, 0.0, 0.0]
    assert not ref.covers(20.0) and ref.covers(3.0)


@pytest.mark.parametrize("stamps, message", [
    ([0.0, 0.1, 0.1, 0.3], "strictly increasing"),
    ([0.0, 0.2, 0.1, 0.3], "strictly increasing"),
    ([0.0, 0.1, 0.2], "at least 4"),
    ([0.0, 0.1, float("nan"), 0.3], "non-finite"),
])
def test_sampled_reference_rejects_bad_paths(stamps, message):
    poses = np.zeros((len(stamps), 3))
    with pytest.raises(ValueError, match=message):
        SampledReference(np.array(stamps), poses)


def test_waypoint_reference_passes_through_points_at_speed():
    from usv_control.control.trajectories import waypoint_reference
    pts = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 3.0]])
    ref = waypoint_reference(pts, 0.5)
    assert ref.duration == pytest.approx(14.0)
    assert ref.sample(8.0).x_r[:2] == pytest.approx([4.0, 0.0], abs=1e-3)
    assert ref.sample(14.0).x_r[:2] == pytest.approx([4.0, 3.0], abs=1e-6)
    s = ref.sample(2.0)
    assert s.x_r[2] == pytest.approx(math.atan2(s.x_r_dot[1], s.x_r_dot[0]), abs=1e-3)
    with pytest.raises(ValueError, match="differ"):
        waypoint_reference(np.array([[0.0, 0.0], [0.0, 0.0]]), 1.0)
