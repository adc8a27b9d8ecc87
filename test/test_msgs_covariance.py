"""Covariances on the wire: usv_msgs_py.covariance (3x3 Fossen <-> 6x6 ROS), the
PoseWithCovarianceStamped converter and the Odometry covariance fields, both ways.

The index and sign maps are checked against the frame maps themselves: samples drawn with a
known NED (FRD) covariance are converted one by one with usv_msgs_py.frames, and their sample
covariance in ENU (FLU) must be the mapped matrix.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from usv_msgs_py.covariance import (
    PLANAR_INDICES,
    UNOBSERVED_VARIANCE,
    pose_covariance_from_ros,
    pose_covariance_to_ros,
    twist_covariance_from_ros,
    twist_covariance_to_ros,
)
from usv_msgs_py.frames import frd_to_flu, ned_pose_to_enu

PI = math.pi
#: A full symmetric positive definite 3x3 with distinct entries (every cross term non-zero).
C = np.array([[4.0, 0.6, -0.3],
              [0.6, 1.0, 0.2],
              [-0.3, 0.2, 0.25]])


def _random_spd(rng: np.random.Generator) -> np.ndarray:
    a = rng.normal(size=(3, 3))
    return a @ a.T + 0.1 * np.eye(3)


# --------------------------------------------------------------- pure numpy maps


def test_pose_covariance_hand_case():
    full = np.array(pose_covariance_to_ros(C)).reshape(6, 6)
    # ENU x = NED y, ENU y = NED x, yaw = pi/2 - psi
    assert full[0, 0] == 1.0 and full[1, 1] == 4.0 and full[5, 5] == 0.25
    assert full[0, 1] == full[1, 0] == 0.6
    assert full[0, 5] == full[5, 0] == -0.2   # cov(y_ned, -psi)
    assert full[1, 5] == full[5, 1] == 0.3    # cov(x_ned, -psi) = -(-0.3)
    for i in (2, 3, 4):
        assert full[i, i] == UNOBSERVED_VARIANCE
    mask = np.ones((6, 6), bool)
    mask[np.ix_(PLANAR_INDICES, PLANAR_INDICES)] = False
    mask[(2, 3, 4), (2, 3, 4)] = False
    assert np.all(full[mask] == 0.0)


def test_twist_covariance_hand_case():
    full = np.array(twist_covariance_to_ros(C, unobserved=0.0)).reshape(6, 6)
    assert (full[0, 0], full[1, 1], full[5, 5]) == (4.0, 1.0, 0.25)
    assert full[0, 1] == -0.6 and full[0, 5] == 0.3 and full[1, 5] == 0.2  # FLU: v, r negated
    assert np.count_nonzero(full) == 9  # unobserved = 0: nothing outside the planar block


def test_pose_map_matches_the_frame_map_of_samples():
    rng = np.random.default_rng(3)
    n = 200_000
    mean = np.array([5.0, -2.0, 0.4])  # heading far from the wrap of the ENU yaw
    samples = rng.multivariate_normal(mean, C * 1e-4, size=n)  # small: linear regime
    enu = ned_pose_to_enu(samples)
    got = np.cov(enu.T)
    want = np.array(pose_covariance_to_ros(C * 1e-4)).reshape(6, 6)[
        np.ix_(PLANAR_INDICES, PLANAR_INDICES)]
    # sampling error of a covariance entry: about sqrt(2/n) of the scale
    np.testing.assert_allclose(got, want, atol=6 * math.sqrt(2 / n) * 4e-4)


def test_twist_map_matches_the_frame_map_of_samples():
    rng = np.random.default_rng(4)
    n = 200_000
    samples = rng.multivariate_normal([0.3, -0.1, 0.05], C, size=n)
    got = np.cov(frd_to_flu(samples).T)
    want = np.array(twist_covariance_to_ros(C)).reshape(6, 6)[
        np.ix_(PLANAR_INDICES, PLANAR_INDICES)]
    np.testing.assert_allclose(got, want, atol=6 * math.sqrt(2 / n) * 4.0)


def test_covariance_round_trips_exactly():
    rng = np.random.default_rng(5)
    for _ in range(50):
        c = _random_spd(rng)
        np.testing.assert_array_equal(pose_covariance_from_ros(pose_covariance_to_ros(c)), c)
        np.testing.assert_array_equal(twist_covariance_from_ros(twist_covariance_to_ros(c)), c)


def test_reader_ignores_the_unused_entries_and_passes_the_block_as_found():
    full = np.full((6, 6), -1.0)  # what some drivers write for "unknown"
    full[np.ix_(PLANAR_INDICES, PLANAR_INDICES)] = [[1.0, 2.0, 3.0], [2.0, 5.0, 6.0],
                                                    [3.0, 6.0, math.nan]]
    got = pose_covariance_from_ros(full.ravel())
    assert got[0, 0] == 5.0 and got[1, 1] == 1.0 and got[0, 1] == 2.0
    assert got[0, 2] == -6.0 and got[1, 2] == -3.0 and math.isnan(got[2, 2])  # not validated


def test_covariance_shapes_refused():
    with pytest.raises(ValueError, match="shape"):
        pose_covariance_to_ros(np.eye(2))
    with pytest.raises(ValueError, match="36"):
        twist_covariance_from_ros([0.0] * 35)


# ------------------------------------------------------------------ messages

ros = pytest.importorskip("geometry_msgs.msg")
pytest.importorskip("nav_msgs.msg")


def _messages():
    from geometry_msgs.msg import PoseWithCovarianceStamped
    from nav_msgs.msg import Odometry
    from rclpy.serialization import deserialize_message, serialize_message

    return PoseWithCovarianceStamped, Odometry, serialize_message, deserialize_message


def test_pose_with_covariance_hand_case():
    from usv_msgs_py.pose_covariance import pose_with_covariance_from_pose

    msg = pose_with_covariance_from_pose([10.0, 3.0, PI / 2], C, 12.25)
    assert msg.header.frame_id == "odom"
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (12, 250_000_000)
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    assert (p.x, p.y, p.z) == (3.0, 10.0, 0.0)
    np.testing.assert_allclose([q.x, q.y, q.z, q.w], [0, 0, 0, 1], atol=1e-15)  # east
    np.testing.assert_array_equal(np.array(msg.pose.covariance),
                                  pose_covariance_to_ros(C))


def test_pose_with_covariance_round_trip_through_cdr():
    from usv_msgs_py.pose_covariance import (
        pose_from_pose_with_covariance,
        pose_with_covariance_from_pose,
    )

    PoseMsg, _, serialize, deserialize = _messages()
    rng = np.random.default_rng(6)
    for k in range(100):
        eta = np.array([rng.uniform(-50, 50), rng.uniform(-50, 50), rng.uniform(-PI, PI)])
        if k < 4:
            eta[2] = (PI, -PI + 1e-12, PI / 2, -PI / 2)[k]  # wrap of the ENU yaw and NED psi
        cov = _random_spd(rng) * 1e-3
        stamp = float(rng.uniform(0, 1e5))
        wire = deserialize(serialize(pose_with_covariance_from_pose(eta, cov, stamp, "map")),
                           PoseMsg)
        back, cov_back, stamp_back = pose_from_pose_with_covariance(wire, "map")
        np.testing.assert_allclose(back[:2], eta[:2], atol=1e-12)
        assert abs(math.remainder(back[2] - eta[2], 2 * PI)) < 1e-12
        assert -PI < back[2] <= PI
        np.testing.assert_array_equal(cov_back, cov)
        assert abs(stamp_back - stamp) <= 5e-10


def test_pose_with_covariance_reader_refuses_bad_messages():
    from usv_msgs_py.conventions import InvalidMessage
    from usv_msgs_py.pose_covariance import (
        pose_from_pose_with_covariance,
        pose_with_covariance_from_pose,
    )

    good = pose_with_covariance_from_pose([1.0, 2.0, 0.3], C, 1.0)
    with pytest.raises(InvalidMessage, match="frame_id"):
        pose_from_pose_with_covariance(good, "map")
    pose_from_pose_with_covariance(good, None)  # not checked
    nan = pose_with_covariance_from_pose([1.0, 2.0, 0.3], C, 1.0)
    nan.pose.pose.position.x = math.nan
    with pytest.raises(InvalidMessage, match="non-finite"):
        pose_from_pose_with_covariance(nan)
    zero = pose_with_covariance_from_pose([1.0, 2.0, 0.3], C, 1.0)
    q = zero.pose.pose.orientation
    q.x = q.y = q.z = q.w = 0.0
    with pytest.raises(InvalidMessage, match="orientation"):
        pose_from_pose_with_covariance(zero)
    with pytest.raises(ValueError):
        pose_with_covariance_from_pose([1.0, math.inf, 0.3], C, 1.0)


def test_odometry_covariances_both_ways():
    from usv_msgs_py.odometry import (
        covariances_from_odometry,
        odometry_from_state,
        state_from_odometry,
    )

    _, Odometry, serialize, deserialize = _messages()
    bare = odometry_from_state([1.0, 2.0, 0.3], [0.2, 0.1, -0.05], 3.0)
    assert not any(bare.pose.covariance) and not any(bare.twist.covariance)  # as before
    twist_c = np.diag([1e-4, 4e-4, 9e-4]) + np.array([[0, 1e-5, 0], [1e-5, 0, 2e-5],
                                                       [0, 2e-5, 0]])
    msg = deserialize(serialize(odometry_from_state([1.0, 2.0, 0.3], [0.2, 0.1, -0.05], 3.0,
                                                    pose_covariance=C,
                                                    twist_covariance=twist_c)), Odometry)
    full = np.array(msg.twist.covariance).reshape(6, 6)
    assert full[0, 1] == -1e-5 and full[1, 5] == 2e-5 and full[2, 2] == UNOBSERVED_VARIANCE
    pose_c, twist_back = covariances_from_odometry(msg)
    np.testing.assert_array_equal(pose_c, C)
    np.testing.assert_array_equal(twist_back, twist_c)
    eta, nu, _ = state_from_odometry(msg)  # the state is unchanged by the covariances
    np.testing.assert_allclose(nu, [0.2, 0.1, -0.05], atol=1e-15)
    np.testing.assert_allclose(eta, [1.0, 2.0, 0.3], atol=1e-12)
