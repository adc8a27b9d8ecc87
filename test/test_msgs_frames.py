"""Tests of usv_msgs_py.frames: NED/FRD (Fossen) <-> ENU/FLU (REP-103) with no ROS at all."""

from __future__ import annotations

import math
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from usv_msgs_py.frames import (
    enu_pose_to_ned,
    enu_rate_to_ned,
    enu_yaw_to_ned_heading,
    flu_to_frd,
    frd_to_flu,
    ned_heading_to_enu_yaw,
    ned_pose_to_enu,
    ned_rate_to_enu,
    quaternion_to_yaw,
    yaw_to_quaternion,
)
from usv_sim.kinematics import rotation, wrap_angle

PI = math.pi
REPO = Path(__file__).resolve().parents[1]


def angle_diff(a, b):
    return np.abs(wrap_angle(np.asarray(a) - np.asarray(b)))


@pytest.fixture
def rng():
    return np.random.default_rng(20240611)


# ------------------------------------------------------------------ poses


@pytest.mark.parametrize(
    ("psi_ned", "yaw_enu"),
    [
        (0.0, PI / 2),  # north
        (PI / 2, 0.0),  # east
        (-PI / 2, PI),  # west (yaw wrapped to +pi, not -pi)
        (PI, -PI / 2),  # south
        (-PI, -PI / 2),  # south, the other representative
        (PI / 4, PI / 4),  # north-east is its own mirror
        (3 * PI / 4, -PI / 4),  # south-east
        (-3 * PI / 4, -3 * PI / 4 + 2 * PI),  # south-west: yaw = 5pi/4 -> -3pi/4
    ],
)
def test_heading_known_values(psi_ned, yaw_enu):
    yaw = ned_heading_to_enu_yaw(psi_ned)
    assert angle_diff(yaw, yaw_enu) < 1e-15
    assert -PI < yaw <= PI
    back = enu_yaw_to_ned_heading(yaw_enu)
    assert angle_diff(back, psi_ned) < 1e-15
    assert -PI < back <= PI


def test_west_is_plus_pi_exactly():
    assert ned_heading_to_enu_yaw(-PI / 2) == pytest.approx(PI, abs=1e-15)
    assert ned_heading_to_enu_yaw(-PI / 2) > 0.0
    assert enu_yaw_to_ned_heading(-PI / 2) == pytest.approx(PI, abs=1e-15)  # south


def test_pose_hand_case():
    # 10 m north, 3 m east, heading east -> ENU x = 3 (east), y = 10 (north), yaw 0.
    np.testing.assert_allclose(ned_pose_to_enu([10.0, 3.0, PI / 2]), [3.0, 10.0, 0.0],
                               atol=1e-15)
    np.testing.assert_allclose(enu_pose_to_ned([3.0, 10.0, 0.0]), [10.0, 3.0, PI / 2],
                               atol=1e-15)
    # heading north-west (psi = -pi/4) -> yaw = 3pi/4 (ccw from east)
    np.testing.assert_allclose(ned_pose_to_enu([-1.0, 2.0, -PI / 4]), [2.0, -1.0, 3 * PI / 4],
                               atol=1e-15)


def test_pose_round_trip_random(rng):
    eta = np.column_stack([rng.uniform(-100, 100, 500), rng.uniform(-100, 100, 500),
                           rng.uniform(-PI, PI, 500)])
    enu = ned_pose_to_enu(eta)
    assert enu.shape == (500, 3)
    np.testing.assert_array_equal(enu[:, 0], eta[:, 1])
    np.testing.assert_array_equal(enu[:, 1], eta[:, 0])
    assert np.all(enu[:, 2] > -PI) and np.all(enu[:, 2] <= PI)
    back = enu_pose_to_ned(enu)
    np.testing.assert_array_equal(back[:, :2], eta[:, :2])
    assert np.max(angle_diff(back[:, 2], eta[:, 2])) < 1e-14
    # rows agree with the scalar conversion
    for k in range(0, 500, 97):
        np.testing.assert_array_equal(ned_pose_to_enu(eta[k]), enu[k])


@pytest.mark.parametrize("psi", [PI, -PI, PI - 1e-12, -PI + 1e-12, 0.0, 1e-13, -1e-13,
                                 PI / 2 + 1e-12, PI / 2 - 1e-12, 7.0, -7.0])
def test_pose_round_trip_wrap_points(psi):
    enu = ned_pose_to_enu([1.0, 2.0, psi])
    assert -PI < enu[2] <= PI
    back = enu_pose_to_ned(enu)
    assert -PI < back[2] <= PI
    assert angle_diff(back[2], psi) < 1e-14


@pytest.mark.parametrize("yaw", [PI, -PI + 1e-12, PI - 1e-12, 0.0, 1e-13, -1e-13, -PI / 2])
def test_enu_round_trip_wrap_points(yaw):
    eta = enu_pose_to_ned([5.0, -4.0, yaw])
    np.testing.assert_array_equal(eta[:2], [-4.0, 5.0])
    back = ned_pose_to_enu(eta)
    assert angle_diff(back[2], yaw) < 1e-14
    assert -PI < back[2] <= PI


def test_bad_shape_rejected():
    with pytest.raises(ValueError):
        ned_pose_to_enu([1.0, 2.0])
    with pytest.raises(ValueError):
        frd_to_flu(np.zeros((4, 2)))
    with pytest.raises(ValueError):
        ned_rate_to_enu(3.0)


def test_inputs_not_modified():
    eta = np.array([[1.0, 2.0, 3.0]])
    ned_pose_to_enu(eta)
    frd_to_flu(eta)
    ned_rate_to_enu(eta)
    np.testing.assert_array_equal(eta, [[1.0, 2.0, 3.0]])


# ------------------------------------------------------------- body vectors


def test_frd_flu_values_and_round_trip(rng):
    np.testing.assert_array_equal(frd_to_flu([1.0, 0.5, 0.2]), [1.0, -0.5, -0.2])
    np.testing.assert_array_equal(flu_to_frd([1.0, 0.5, 0.2]), [1.0, -0.5, -0.2])
    v = rng.normal(size=(100, 3))
    np.testing.assert_array_equal(flu_to_frd(frd_to_flu(v)), v)
    np.testing.assert_array_equal(frd_to_flu(v)[:, 0], v[:, 0])
    np.testing.assert_array_equal(frd_to_flu(v)[:, 1:], -v[:, 1:])


# ----------------------------------------------------------- world rates


def test_rate_map_values_and_round_trip(rng):
    np.testing.assert_array_equal(ned_rate_to_enu([1.0, 2.0, 0.3]), [2.0, 1.0, -0.3])
    np.testing.assert_array_equal(enu_rate_to_ned([2.0, 1.0, -0.3]), [1.0, 2.0, 0.3])
    v = rng.normal(size=(50, 3))
    np.testing.assert_array_equal(enu_rate_to_ned(ned_rate_to_enu(v)), v)


def test_heading_east_surge_moves_plus_x_enu():
    psi = PI / 2  # heading east
    nu = np.array([1.0, 0.0, 0.0])  # pure surge
    eta_dot_ned = rotation(psi) @ nu
    np.testing.assert_allclose(eta_dot_ned, [0.0, 1.0, 0.0], atol=1e-15)  # east in NED
    np.testing.assert_allclose(ned_rate_to_enu(eta_dot_ned), [1.0, 0.0, 0.0], atol=1e-15)


def test_clockwise_ned_yaw_rate_is_negative_enu():
    eta_dot_ned = rotation(0.3) @ np.array([0.0, 0.0, 0.2])  # r > 0: turning to starboard
    assert ned_rate_to_enu(eta_dot_ned)[2] == pytest.approx(-0.2)
    assert frd_to_flu([0.0, 0.0, 0.2])[2] == pytest.approx(-0.2)


def test_pose_derivative_matches_rate_map(rng):
    # d/dt ned_pose_to_enu(eta(t)) == ned_rate_to_enu(eta_dot): the pi/2 offset cancels.
    for _ in range(20):
        eta = np.array([*rng.normal(size=2) * 10, rng.uniform(-PI, PI)])
        eta_dot = rng.normal(size=3)
        h = 1e-6
        p1, p0 = ned_pose_to_enu(eta + h * eta_dot), ned_pose_to_enu(eta - h * eta_dot)
        fd = (p1 - p0) / (2 * h)
        fd[2] = wrap_angle(p1[2] - p0[2]) / (2 * h)
        np.testing.assert_allclose(fd, ned_rate_to_enu(eta_dot), atol=1e-7)


def test_body_to_world_commutes_between_conventions(rng):
    # ENU world rate from FLU twist with the ENU rotation == converted NED world rate.
    for _ in range(50):
        psi = rng.uniform(-PI, PI)
        nu = rng.normal(size=3)
        yaw = ned_heading_to_enu_yaw(psi)
        enu_from_flu = rotation(yaw) @ frd_to_flu(nu)
        np.testing.assert_allclose(enu_from_flu, ned_rate_to_enu(rotation(psi) @ nu),
                                   atol=1e-14)


# ------------------------------------------------------------- quaternions


def test_quaternion_known_values():
    np.testing.assert_allclose(yaw_to_quaternion(0.0), (0, 0, 0, 1), atol=1e-16)
    s = math.sqrt(0.5)
    np.testing.assert_allclose(yaw_to_quaternion(PI / 2), (0, 0, s, s), atol=1e-16)
    np.testing.assert_allclose(yaw_to_quaternion(PI), (0, 0, 1, 0), atol=1e-16)
    assert quaternion_to_yaw(0, 0, s, s) == pytest.approx(PI / 2, abs=1e-15)
    assert quaternion_to_yaw(0, 0, -s, s) == pytest.approx(-PI / 2, abs=1e-15)
    # q and -q are the same rotation
    assert quaternion_to_yaw(0, 0, -s, -s) == pytest.approx(PI / 2, abs=1e-15)


def test_quaternion_round_trip_over_interval():
    yaws = np.concatenate([np.linspace(-PI, PI, 2001)[1:], [PI, -PI + 1e-12, PI - 1e-12,
                                                            0.0, 1e-14, -1e-14]])
    for yaw in yaws:
        q = yaw_to_quaternion(float(yaw))
        assert math.isclose(sum(c * c for c in q), 1.0, rel_tol=1e-15)
        got = quaternion_to_yaw(*q)
        assert -PI < got <= PI
        assert angle_diff(got, yaw) < 1e-14


def test_quaternion_yaw_pi_is_plus_pi():
    assert quaternion_to_yaw(0.0, 0.0, 1.0, 0.0) == pytest.approx(PI, abs=1e-15)
    assert quaternion_to_yaw(0.0, 0.0, -1.0, 0.0) == pytest.approx(PI, abs=1e-15)
    assert quaternion_to_yaw(0.0, 0.0, -1.0, 0.0) > 0


@pytest.mark.parametrize("scale", [1e-6, 0.5, 3.0, 1e6, -2.0])
def test_scaled_quaternion_is_normalised(scale):
    q = np.array(yaw_to_quaternion(2.0)) * scale
    assert quaternion_to_yaw(*q) == pytest.approx(2.0, abs=1e-14)
    # a non-unit quaternion with roll/pitch parts as well
    q2 = np.array([0.1, -0.05, 0.6, 0.7]) * scale
    q2n = q2 / np.linalg.norm(q2)
    expect = math.atan2(2 * (q2n[3] * q2n[2] + q2n[0] * q2n[1]),
                        1 - 2 * (q2n[1] ** 2 + q2n[2] ** 2))
    assert quaternion_to_yaw(*q2) == pytest.approx(expect, abs=1e-14)


def test_quaternion_with_roll_pitch_gives_projected_heading():
    # yaw 1.0 then roll 0.3 about the body x axis: body x axis is unchanged, heading 1.0.
    cy, sy, cr, sr = math.cos(0.5), math.sin(0.5), math.cos(0.15), math.sin(0.15)
    q_yaw = np.array([0.0, 0.0, sy, cy])
    q_roll = np.array([sr, 0.0, 0.0, cr])

    def mul(a, b):
        ax, ay, az, aw = a
        bx, by, bz, bw = b
        return np.array([aw * bx + ax * bw + ay * bz - az * by,
                         aw * by - ax * bz + ay * bw + az * bx,
                         aw * bz + ax * by - ay * bx + az * bw,
                         aw * bw - ax * bx - ay * by - az * bz])

    assert quaternion_to_yaw(*mul(q_yaw, q_roll)) == pytest.approx(1.0, abs=1e-14)
    # pitch 0.4 (nose down) keeps the projected heading too
    q_pitch = np.array([0.0, math.sin(0.2), 0.0, math.cos(0.2)])
    assert quaternion_to_yaw(*mul(q_yaw, q_pitch)) == pytest.approx(1.0, abs=1e-14)


@pytest.mark.parametrize(
    "q",
    [
        (0.0, 0.0, 0.0, 0.0),
        (1e-10, 0.0, 0.0, 1e-10),
        (math.nan, 0.0, 0.0, 1.0),
        (0.0, 0.0, math.inf, 1.0),
        (0.0, 0.0, 0.0, -math.inf),
    ],
)
def test_bad_quaternion_raises(q):
    with pytest.raises(ValueError):
        quaternion_to_yaw(*q)


def test_vertical_body_axis_raises():
    s = math.sqrt(0.5)
    with pytest.raises(ValueError):
        quaternion_to_yaw(0.0, s, 0.0, s)  # pitch 90 deg: x axis points down


def test_non_finite_yaw_raises():
    with pytest.raises(ValueError):
        yaw_to_quaternion(math.nan)


# ------------------------------------------------------------- no ROS needed


def test_imports_with_rclpy_blocked():
    code = textwrap.dedent(
        """
        import sys
        for name in ("rclpy", "geometry_msgs", "nav_msgs", "builtin_interfaces", "std_msgs"):
            sys.modules[name] = None
        import importlib
        import usv_msgs_py
        from usv_msgs_py import conventions, frames
        assert usv_msgs_py.ned_pose_to_enu is frames.ned_pose_to_enu
        assert usv_msgs_py.InvalidMessage is conventions.InvalidMessage
        print(frames.ned_pose_to_enu([0.0, 0.0, 0.0]).tolist())
        for name in ("stamps", "odometry", "wrench", "path", "vector3"):
            try:
                importlib.import_module("usv_msgs_py." + name)
            except ImportError:
                print(name + "-needs-ros")
        """
    )
    env = dict(os.environ, PYTHONPATH=str(REPO) + os.pathsep + os.environ.get("PYTHONPATH", ""))
    res = subprocess.run([sys.executable, "-c", code], cwd=REPO, env=env, capture_output=True,
                         text=True, timeout=60, check=False)
    assert res.returncode == 0, res.stderr
    lines = res.stdout.split()
    assert lines[0].startswith("[0.0,")
    needs_ros = [w.removesuffix("-needs-ros") for w in lines if w.endswith("-needs-ros")]
    assert needs_ros == ["stamps", "odometry", "wrench", "path", "vector3"]
