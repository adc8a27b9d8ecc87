"""Tests of the usv_msgs_py message converters and usv_msgs_py.qos (ROS message packages, no
rclpy.init): stamps, odometry, wrench, path, vector3 and their shared conventions.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("nav_msgs.msg")
pytest.importorskip("rclpy.serialization")

from builtin_interfaces.msg import Time  # noqa: E402
from geometry_msgs.msg import PoseStamped, Vector3Stamped, Wrench, WrenchStamped  # noqa: E402
from nav_msgs.msg import Odometry, Path  # noqa: E402
from rclpy.qos import DurabilityPolicy, HistoryPolicy, ReliabilityPolicy  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402

from usv_msgs_py import qos  # noqa: E402
from usv_msgs_py.conventions import InvalidMessage  # noqa: E402
from usv_msgs_py.odometry import odometry_from_state, state_from_odometry  # noqa: E402
from usv_msgs_py.path import path_from_reference, reference_from_path  # noqa: E402
from usv_msgs_py.stamps import (  # noqa: E402
    seconds_to_time,
    time_to_nanoseconds,
    time_to_seconds,
)
from usv_msgs_py.vector3 import (  # noqa: E402
    array_from_vector3,
    array_from_vector3_stamped,
    vector3_from_array,
    vector3_stamped_from_array,
)
from usv_msgs_py.wrench import (  # noqa: E402
    tau_from_wrench,
    tau_from_wrench_stamped,
    wrench_from_tau,
    wrench_stamped_from_tau,
)
from usv_sim.kinematics import wrap_angle  # noqa: E402

PI = math.pi


def angle_diff(a, b):
    return np.abs(wrap_angle(np.asarray(a) - np.asarray(b)))


# --------------------------------------------------------------------- time


@pytest.mark.parametrize(
    ("t", "sec", "nsec"),
    [
        (0.0, 0, 0),
        (1.5, 1, 500_000_000),
        (1e9 + 0.25, 1_000_000_000, 250_000_000),
        (0.1, 0, 100_000_000),
        (1.0000000004, 1, 0),  # rounds down to the nanosecond
        (1.0000000006, 1, 1),  # rounds up
        (2.9999999996, 3, 0),  # carries into sec
        (123.456789012, 123, 456_789_012),
        (1_700_000_000.123456, 1_700_000_000, 123_456_001),  # exact binary value, rounded
    ],
)
def test_seconds_to_time_exact(t, sec, nsec):
    stamp = seconds_to_time(t)
    assert (stamp.sec, stamp.nanosec) == (sec, nsec)


def test_time_to_seconds_exact():
    assert time_to_seconds(Time(sec=1, nanosec=500_000_000)) == 1.5
    assert time_to_seconds(Time(sec=1_000_000_000, nanosec=250_000_000)) == 1e9 + 0.25
    assert time_to_seconds(Time(sec=0, nanosec=1)) == 1e-9
    assert time_to_seconds(Time(sec=12, nanosec=345_678_901)) == 12.345678901
    assert time_to_nanoseconds(Time(sec=3, nanosec=7)) == 3_000_000_007


def test_time_round_trip_to_the_nanosecond():
    rng = np.random.default_rng(7)
    for ns in rng.integers(0, 10**15, 200):  # up to ~11.6 days: float holds every ns
        ns = int(ns)
        stamp = Time(sec=ns // 10**9, nanosec=ns % 10**9)
        back = seconds_to_time(time_to_seconds(stamp))
        assert time_to_nanoseconds(back) == ns


@pytest.mark.parametrize("t", [-1e-9, -1.0, math.nan, math.inf, 2.0**31])
def test_seconds_to_time_refuses(t):
    with pytest.raises(ValueError):
        seconds_to_time(t)


def test_time_to_seconds_refuses_bad_stamps():
    with pytest.raises(InvalidMessage):
        time_to_seconds(Time(sec=-1, nanosec=0))
    bad = Time(sec=1)
    bad.nanosec = 1_000_000_000
    with pytest.raises(InvalidMessage):
        time_to_seconds(bad)


# ----------------------------------------------------------------- odometry


def test_odometry_hand_case_fields_in_enu_flu():
    # 10 m north, 3 m east, heading east; surge 1.2, sway 0.4 to starboard, turning to
    # starboard (clockwise) at 0.1 rad/s.
    msg = odometry_from_state([10.0, 3.0, PI / 2], [1.2, 0.4, 0.1], 12.25)
    assert msg.header.frame_id == "odom"
    assert msg.child_frame_id == "base_link"
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (12, 250_000_000)
    p = msg.pose.pose.position
    assert (p.x, p.y, p.z) == (3.0, 10.0, 0.0)  # x east, y north
    q = msg.pose.pose.orientation
    np.testing.assert_allclose([q.x, q.y, q.z, q.w], [0, 0, 0, 1], atol=1e-15)  # yaw 0 = east
    lin, ang = msg.twist.twist.linear, msg.twist.twist.angular
    assert (lin.x, lin.y, lin.z) == (1.2, -0.4, 0.0)  # FLU: sway to port positive
    assert (ang.x, ang.y, ang.z) == (0.0, 0.0, -0.1)  # ccw positive

    # heading north: quaternion of yaw +pi/2
    msg = odometry_from_state([0.0, 0.0, 0.0], [0.0, 0.0, 0.0], 0.0)
    q = msg.pose.pose.orientation
    s = math.sqrt(0.5)
    np.testing.assert_allclose([q.x, q.y, q.z, q.w], [0, 0, s, s], atol=1e-15)


def test_odometry_round_trip_random():
    rng = np.random.default_rng(3)
    psis = np.concatenate([rng.uniform(-PI, PI, 200), [PI, -PI + 1e-12, PI - 1e-12, 0.0,
                                                       PI / 2, -PI / 2]])
    for psi in psis:
        eta = np.array([*rng.uniform(-50, 50, 2), psi])
        nu = rng.normal(size=3)
        t = float(rng.uniform(0, 1000))
        msg = odometry_from_state(eta, nu, t)
        eta2, nu2, t2 = state_from_odometry(msg)
        np.testing.assert_allclose(eta2[:2], eta[:2], atol=1e-12, rtol=0)
        assert angle_diff(eta2[2], eta[2]) < 1e-12
        assert -PI < eta2[2] <= PI
        np.testing.assert_allclose(nu2, nu, atol=1e-12, rtol=0)
        assert abs(t2 - t) <= 0.5e-9 + 1e-12


def test_odometry_serialisation_round_trip():
    eta, nu = np.array([4.0, -2.0, -2.5]), np.array([0.7, -0.1, 0.05])
    msg = odometry_from_state(eta, nu, 3.75)
    data = serialize_message(msg)
    assert isinstance(data, bytes) and len(data) > 0
    msg2 = deserialize_message(data, Odometry)
    assert msg2 == msg
    eta2, nu2, t2 = state_from_odometry(msg2)
    np.testing.assert_allclose(eta2, eta, atol=1e-12)
    np.testing.assert_allclose(nu2, nu, atol=1e-12)
    assert t2 == 3.75


def _odom() -> Odometry:
    return odometry_from_state([1.0, 2.0, 0.3], [0.5, 0.1, 0.02], 1.0)


@pytest.mark.parametrize(
    "field",
    [
        ("pose", "position", "x"), ("pose", "position", "y"), ("pose", "position", "z"),
        ("pose", "orientation", "z"), ("pose", "orientation", "w"),
        ("pose", "orientation", "x"),
        ("twist", "linear", "x"), ("twist", "linear", "y"), ("twist", "linear", "z"),
        ("twist", "angular", "z"), ("twist", "angular", "x"),
    ],
)
@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_odometry_non_finite_refused(field, bad):
    msg = _odom()
    obj = getattr(getattr(msg, field[0]), field[0])
    setattr(getattr(obj, field[1]), field[2], bad)
    with pytest.raises(InvalidMessage):
        state_from_odometry(msg)


def test_odometry_zero_quaternion_refused():
    msg = _odom()
    q = msg.pose.pose.orientation
    q.x = q.y = q.z = q.w = 0.0
    with pytest.raises(InvalidMessage, match="norm"):
        state_from_odometry(msg)


def test_odometry_scaled_quaternion_accepted():
    msg = _odom()
    q = msg.pose.pose.orientation
    q.z, q.w = 3.0 * q.z, 3.0 * q.w
    eta, _, _ = state_from_odometry(msg)
    assert eta[2] == pytest.approx(0.3, abs=1e-14)


def test_odometry_frames():
    msg = _odom()
    msg.header.frame_id = "map"
    with pytest.raises(InvalidMessage, match="frame_id"):
        state_from_odometry(msg)
    msg = _odom()
    msg.child_frame_id = "imu_link"
    with pytest.raises(InvalidMessage, match="child_frame_id"):
        state_from_odometry(msg)
    msg = _odom()
    msg.child_frame_id = ""
    with pytest.raises(InvalidMessage, match="empty"):
        state_from_odometry(msg)
    msg = _odom()
    msg.header.frame_id = ""
    with pytest.raises(InvalidMessage):
        state_from_odometry(msg)
    # a leading '/' is tolerated on either side
    msg = _odom()
    msg.header.frame_id, msg.child_frame_id = "/odom", "/base_link"
    state_from_odometry(msg)
    state_from_odometry(_odom(), frame_id="/odom", child_frame_id="base_link")
    # custom frames and disabling the check
    msg = odometry_from_state([0, 0, 0], [0, 0, 0], 0.0, frame_id="world",
                              child_frame_id="usv/base_link")
    state_from_odometry(msg, frame_id="world", child_frame_id="usv/base_link")
    state_from_odometry(msg, frame_id=None, child_frame_id=None)
    with pytest.raises(InvalidMessage):
        state_from_odometry(msg)


def test_odometry_writer_refuses_bad_input():
    with pytest.raises(ValueError):
        odometry_from_state([0.0, 0.0], [0.0, 0.0, 0.0], 0.0)
    with pytest.raises(ValueError):
        odometry_from_state([0.0, 0.0, math.nan], [0.0, 0.0, 0.0], 0.0)
    with pytest.raises(ValueError):
        odometry_from_state([0.0, 0.0, 0.0], [0.0, 0.0, 0.0], -1.0)


def test_odometry_ignores_roll_pitch():
    msg = _odom()
    # tilt by roll 0.2 about body x: q_yaw * q_roll; heading stays 0.3 (NED)
    yaw = PI / 2 - 0.3
    cy, sy, cr, sr = math.cos(yaw / 2), math.sin(yaw / 2), math.cos(0.1), math.sin(0.1)
    q = msg.pose.pose.orientation
    q.x, q.y, q.z, q.w = cy * sr, sy * sr, sy * cr, cy * cr
    msg.twist.twist.angular.x = 0.01
    eta, nu, _ = state_from_odometry(msg)
    assert eta[2] == pytest.approx(0.3, abs=1e-14)
    np.testing.assert_allclose(nu, [0.5, 0.1, 0.02], atol=1e-15)


# ------------------------------------------------------------------- wrench


def test_wrench_hand_case_and_round_trip():
    w = wrench_from_tau([2.0, 0.5, -0.3])  # FRD: starboard force, anticlockwise moment
    assert (w.force.x, w.force.y, w.force.z) == (2.0, -0.5, 0.0)
    assert (w.torque.x, w.torque.y, w.torque.z) == (0.0, 0.0, 0.3)
    np.testing.assert_array_equal(tau_from_wrench(w), [2.0, 0.5, -0.3])
    w2 = deserialize_message(serialize_message(w), Wrench)
    np.testing.assert_array_equal(tau_from_wrench(w2), [2.0, 0.5, -0.3])

    ws = wrench_stamped_from_tau([1.0, -1.0, 0.25], 4.5)
    assert ws.header.frame_id == "base_link"
    ws2 = deserialize_message(serialize_message(ws), WrenchStamped)
    tau, t = tau_from_wrench_stamped(ws2)
    np.testing.assert_array_equal(tau, [1.0, -1.0, 0.25])
    assert t == 4.5
    ws2.header.frame_id = "odom"
    with pytest.raises(InvalidMessage):
        tau_from_wrench_stamped(ws2)


@pytest.mark.parametrize("part", ["force.x", "force.y", "force.z", "torque.x", "torque.z"])
@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_wrench_non_finite_refused(part, bad):
    w = wrench_from_tau([1.0, 2.0, 3.0])
    vec, comp = part.split(".")
    setattr(getattr(w, vec), comp, bad)
    with pytest.raises(InvalidMessage):
        tau_from_wrench(w)


def test_wrench_writer_refuses_nan():
    with pytest.raises(ValueError):
        wrench_from_tau([1.0, math.nan, 0.0])


# --------------------------------------------------------------------- path


def _reference(n=50):
    t = 0.1 * np.arange(n) + 2.0
    psi = wrap_angle(np.linspace(2.5, 2.5 + 4 * PI, n))  # goes around twice: wraps at +-pi
    poses = np.column_stack([np.cos(t) * 5, np.sin(t) * 3, psi])
    return t, poses


def test_path_hand_case():
    msg = path_from_reference([0.5, 1.0], [[1.0, 2.0, -PI / 2], [3.0, 4.0, PI]])
    assert msg.header.frame_id == "odom"
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (0, 500_000_000)
    assert len(msg.poses) == 2
    p0, p1 = msg.poses
    assert p0.header.frame_id == "odom"
    assert (p0.header.stamp.sec, p0.header.stamp.nanosec) == (0, 500_000_000)
    assert (p1.header.stamp.sec, p1.header.stamp.nanosec) == (1, 0)
    assert (p0.pose.position.x, p0.pose.position.y, p0.pose.position.z) == (2.0, 1.0, 0.0)
    q = p0.pose.orientation  # heading west -> yaw pi
    np.testing.assert_allclose([q.x, q.y, abs(q.z), q.w], [0, 0, 1, 0], atol=1e-15)
    q = p1.pose.orientation  # heading south -> yaw -pi/2
    s = math.sqrt(0.5)
    np.testing.assert_allclose([q.x, q.y, q.z, q.w], [0, 0, -s, s], atol=1e-15)
    msg = path_from_reference([0.5, 1.0], np.zeros((2, 3)), header_stamp_s=7.0)
    assert msg.header.stamp.sec == 7


def test_path_round_trip_with_wrapping_headings():
    t, poses = _reference()
    assert np.any(np.abs(np.diff(poses[:, 2])) > PI)  # the reference really wraps
    msg = path_from_reference(t, poses)
    msg = deserialize_message(serialize_message(msg), Path)
    t2, poses2 = reference_from_path(msg)
    assert t2.shape == (50,) and poses2.shape == (50, 3)
    np.testing.assert_allclose(t2, t, atol=1e-12, rtol=0)
    np.testing.assert_allclose(poses2[:, :2], poses[:, :2], atol=1e-12, rtol=0)
    assert np.max(angle_diff(poses2[:, 2], poses[:, 2])) < 1e-12
    assert np.all(poses2[:, 2] > -PI) and np.all(poses2[:, 2] <= PI)


def test_path_pose_frame_may_be_empty_but_not_wrong():
    t, poses = _reference(3)
    msg = path_from_reference(t, poses)
    msg.poses[1].header.frame_id = ""
    reference_from_path(msg)
    msg.poses[1].header.frame_id = "base_link"
    with pytest.raises(InvalidMessage, match=r"poses\[1\]"):
        reference_from_path(msg)


def test_path_wrong_frame_refused():
    t, poses = _reference(3)
    msg = path_from_reference(t, poses, frame_id="map")
    with pytest.raises(InvalidMessage, match="frame_id"):
        reference_from_path(msg)
    reference_from_path(msg, frame_id="map")


def test_path_empty_refused():
    msg = Path()
    msg.header.frame_id = "odom"
    with pytest.raises(InvalidMessage, match="empty"):
        reference_from_path(msg)


def test_path_duplicate_stamps_refused():
    t, poses = _reference(5)
    msg = path_from_reference(t, poses)
    msg.poses[3].header.stamp = msg.poses[2].header.stamp
    with pytest.raises(InvalidMessage, match="duplicate at index 3"):
        reference_from_path(msg)


def test_path_unsorted_stamps_refused():
    t, poses = _reference(5)
    msg = path_from_reference(t, poses)
    msg.poses[2].header.stamp, msg.poses[3].header.stamp = (msg.poses[3].header.stamp,
                                                            msg.poses[2].header.stamp)
    with pytest.raises(InvalidMessage, match="decreasing at index 3"):
        reference_from_path(msg)


def test_path_stamps_one_nanosecond_apart_accepted():
    msg = Path()
    msg.header.frame_id = "odom"
    for ns in (5, 6):
        ps = PoseStamped()
        ps.header.stamp = Time(sec=1, nanosec=ns)
        ps.pose.orientation.w = 1.0
        msg.poses.append(ps)
    t, poses = reference_from_path(msg)
    assert t[1] > t[0]
    np.testing.assert_allclose(poses, [[0, 0, PI / 2], [0, 0, PI / 2]], atol=1e-15)


@pytest.mark.parametrize("attr", ["position.x", "position.y", "position.z", "orientation.z",
                                  "orientation.w"])
@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_path_non_finite_refused(attr, bad):
    t, poses = _reference(4)
    msg = path_from_reference(t, poses)
    part, comp = attr.split(".")
    setattr(getattr(msg.poses[2].pose, part), comp, bad)
    with pytest.raises(InvalidMessage, match=r"poses\[2\]"):
        reference_from_path(msg)


def test_path_zero_quaternion_refused():
    t, poses = _reference(4)
    msg = path_from_reference(t, poses)
    q = msg.poses[1].pose.orientation
    q.x = q.y = q.z = q.w = 0.0
    with pytest.raises(InvalidMessage, match=r"poses\[1\]"):
        reference_from_path(msg)


def test_path_writer_refuses_bad_input():
    with pytest.raises(ValueError):
        path_from_reference([], np.zeros((0, 3)))
    with pytest.raises(ValueError):
        path_from_reference([0.0, 0.0], np.zeros((2, 3)))
    with pytest.raises(ValueError):
        path_from_reference([1.0, 0.5], np.zeros((2, 3)))
    with pytest.raises(ValueError):
        path_from_reference([0.0, 1.0], np.zeros((3, 3)))
    with pytest.raises(ValueError):
        path_from_reference([0.0, 1.0], [[0, 0, 0], [0, math.nan, 0]])
    with pytest.raises(ValueError):  # distinct floats, same nanosecond
        path_from_reference([1.0, 1.0 + 1e-12], np.zeros((2, 3)))


# ----------------------------------------------------------------- vector3


def test_vector3_world_and_body_rules():
    v = vector3_from_array([1.0, 2.0, 0.3], "world")  # NED [north, east, cw]
    assert (v.x, v.y, v.z) == (2.0, 1.0, -0.3)
    np.testing.assert_array_equal(array_from_vector3(v, "world"), [1.0, 2.0, 0.3])
    v = vector3_from_array([1.0, 2.0, 0.3], "body")  # FRD [fwd, starboard, cw]
    assert (v.x, v.y, v.z) == (1.0, -2.0, -0.3)
    np.testing.assert_array_equal(array_from_vector3(v, "body"), [1.0, 2.0, 0.3])
    with pytest.raises(ValueError):
        vector3_from_array([1.0, 2.0, 3.0], "ned")


def test_vector3_stamped():
    msg = vector3_stamped_from_array([0.1, 0.2, 0.3], 2.5, "world")
    assert msg.header.frame_id == "odom"
    msg = deserialize_message(serialize_message(msg), Vector3Stamped)
    v, t = array_from_vector3_stamped(msg, "world")
    np.testing.assert_array_equal(v, [0.1, 0.2, 0.3])
    assert t == 2.5
    with pytest.raises(InvalidMessage):
        array_from_vector3_stamped(msg, "body")  # expects base_link
    body = vector3_stamped_from_array([0.1, 0.2, 0.3], 2.5, "body")
    assert body.header.frame_id == "base_link"
    body.vector.y = math.nan
    with pytest.raises(InvalidMessage):
        array_from_vector3_stamped(body, "body")


# ---------------------------------------------------------------------- qos


def test_qos_profiles():
    for prof in (qos.ODOMETRY_QOS, qos.COMMAND_QOS):
        assert prof.reliability == ReliabilityPolicy.RELIABLE
        assert prof.durability == DurabilityPolicy.VOLATILE
        assert prof.history == HistoryPolicy.KEEP_LAST and prof.depth == 1
    assert qos.PATH_QOS.reliability == ReliabilityPolicy.RELIABLE
    assert qos.PATH_QOS.durability == DurabilityPolicy.TRANSIENT_LOCAL
    assert qos.PATH_QOS.history == HistoryPolicy.KEEP_LAST and qos.PATH_QOS.depth == 1
    assert qos.DIAGNOSTICS_QOS.reliability == ReliabilityPolicy.RELIABLE
    assert qos.DIAGNOSTICS_QOS.durability == DurabilityPolicy.VOLATILE
    assert qos.DIAGNOSTICS_QOS.depth >= 1


def test_clock_qos_matches_rclpy_time_source():
    import inspect

    import rclpy.time_source

    src = inspect.getsource(rclpy.time_source.TimeSource._subscribe_to_clock_topic)
    assert "depth=1" in src and "BEST_EFFORT" in src
    assert qos.CLOCK_QOS.depth == 1
    assert qos.CLOCK_QOS.history == HistoryPolicy.KEEP_LAST
    assert qos.CLOCK_QOS.reliability == ReliabilityPolicy.BEST_EFFORT
    assert qos.CLOCK_QOS.durability == DurabilityPolicy.VOLATILE
