"""usv_msgs_py.cdr_control against rclpy's serializer and the message converters.

The raw writers must produce rclpy's bytes (but for padding, which rclpy leaves
uninitialised: the Odometry is compared as rclpy reads it back, field for field, and by
length) and the raw reader must return the message reader's floats exactly, and refuse what
it refuses with the same reason.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("nav_msgs.msg")
pytest.importorskip("rclpy.serialization")

from geometry_msgs.msg import Wrench  # noqa: E402
from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402

from usv_msgs_py.cdr import MalformedCdr  # noqa: E402
from usv_msgs_py.cdr_control import (  # noqa: E402
    clock_cdr,
    odometry_cdr,
    state_from_odometry_cdr,
    wrench_cdr,
)
from usv_msgs_py.conventions import InvalidMessage  # noqa: E402
from usv_msgs_py.covariance import pose_covariance_to_ros, twist_covariance_to_ros  # noqa: E402
from usv_msgs_py.odometry import odometry_from_state, state_from_odometry  # noqa: E402
from usv_msgs_py.wrench import wrench_from_tau  # noqa: E402

FRAMES = ["odom", "", "m", "map", "world_ned", "a" * 7, "base_link", "b" * 9]


def _random_state(rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray, float]:
    eta = np.array([rng.normal(0, 50), rng.normal(0, 50), rng.uniform(-4, 4)])
    return eta, rng.normal(0, 1, 3), float(rng.uniform(0, 2e5))


def test_odometry_bytes_are_rclpys_for_every_padding() -> None:
    rng = np.random.default_rng(11)
    for frame in FRAMES:
        for child in FRAMES[2:]:
            eta, nu, t = _random_state(rng)
            msg = odometry_from_state(eta, nu, t, frame, child)
            data = odometry_cdr(eta, nu, t, frame, child)
            assert len(data) == len(serialize_message(msg)), (frame, child)
            assert deserialize_message(data, Odometry) == msg, (frame, child)


def test_odometry_bytes_with_covariances_are_rclpys() -> None:
    rng = np.random.default_rng(12)
    eta, nu, t = _random_state(rng)
    a, b = rng.normal(size=(3, 3)), rng.normal(size=(3, 3))
    pose_cov, twist_cov = a @ a.T, b @ b.T
    msg = odometry_from_state(eta, nu, t, pose_covariance=pose_cov, twist_covariance=twist_cov)
    data = odometry_cdr(eta, nu, t, pose_covariance_ros=pose_covariance_to_ros(pose_cov),
                        twist_covariance_ros=twist_covariance_to_ros(twist_cov))
    assert len(data) == len(serialize_message(msg))
    assert deserialize_message(data, Odometry) == msg


def test_the_raw_reader_returns_the_message_readers_floats() -> None:
    rng = np.random.default_rng(13)
    for k in range(300):
        eta, nu, t = _random_state(rng)
        msg = odometry_from_state(eta, nu, t)
        if k % 3 == 0:  # a tilted, unnormalised quaternion and out-of-plane values
            q = msg.pose.pose.orientation
            q.x, q.y, q.z, q.w = rng.normal(0, 0.1, 2).tolist() + [2 * q.z, 2 * q.w]
            msg.pose.pose.position.z = 0.3
            msg.twist.twist.angular.x = 0.01
        data = serialize_message(msg)
        want = state_from_odometry(deserialize_message(data, Odometry))
        got = state_from_odometry_cdr(data)
        assert got[0].tobytes() == want[0].tobytes()
        assert got[1].tobytes() == want[1].tobytes()
        assert got[2] == want[2]


def test_the_raw_reader_takes_big_endian_odometry() -> None:
    """A big-endian sample (encapsulation 00 00, as rosbags writes it from the same message:
    an encoder independent of ours) gives the little-endian sample's floats bit for bit."""
    from usv_control.bags.typestore import jazzy_typestore

    ts = jazzy_typestore()
    rng = np.random.default_rng(17)
    for k in range(50):
        eta, nu, t = _random_state(rng)
        frame = FRAMES[k % len(FRAMES)] or "odom"
        le = serialize_message(odometry_from_state(eta, nu, t, frame))
        be = bytes(ts.serialize_cdr(ts.deserialize_cdr(le, "nav_msgs/msg/Odometry"),
                                    "nav_msgs/msg/Odometry", little_endian=False))
        assert be[:2] == b"\x00\x00" and be != le
        want = state_from_odometry_cdr(le, frame)
        got = state_from_odometry_cdr(be, frame)
        assert got[0].tobytes() == want[0].tobytes() and got[1].tobytes() == want[1].tobytes()
        assert got[2] == want[2] == state_from_odometry(
            deserialize_message(le, Odometry), frame)[2]


def _bad(field: str, value) -> Odometry:
    msg = odometry_from_state([1.0, 2.0, 0.3], [0.1, 0.0, 0.0], 3.0)
    obj = msg
    *path, last = field.split(".")
    for part in path:
        obj = getattr(obj, part)
    setattr(obj, last, value)
    return msg


@pytest.mark.parametrize(("field", "value"), [
    ("header.frame_id", "map"),
    ("child_frame_id", ""),
    ("child_frame_id", "imu"),
    ("pose.pose.position.y", math.nan),
    ("pose.pose.position.z", math.inf),
    ("pose.pose.orientation.w", 0.0),
    ("twist.twist.linear.z", math.nan),
    ("twist.twist.angular.z", -math.inf),
    ("header.stamp.nanosec", 1_000_000_000),
])
def test_the_raw_reader_refuses_with_the_message_readers_reason(field: str, value) -> None:
    msg = _bad(field, value)
    if field == "pose.pose.orientation.w":
        msg.pose.pose.orientation.z = 0.0
    data = serialize_message(msg)
    with pytest.raises(InvalidMessage) as want:
        state_from_odometry(deserialize_message(data, Odometry))
    with pytest.raises(InvalidMessage) as got:
        state_from_odometry_cdr(data)
    assert str(got.value) == str(want.value)
    assert not isinstance(got.value, MalformedCdr)


def test_malformed_bytes_are_refused_in_one_line() -> None:
    data = odometry_cdr([1.0, 2.0, 0.3], [0.1, 0.0, 0.0], 3.0)
    for cut in (0, 3, 10, 30, len(data) - 1):
        with pytest.raises(MalformedCdr, match="malformed CDR"):
            state_from_odometry_cdr(data[:cut])
    with pytest.raises(MalformedCdr, match="bytes after the end"):
        state_from_odometry_cdr(data + bytes(8))
    state_from_odometry_cdr(data + bytes(3))  # padding to a multiple of 4 is allowed
    with pytest.raises(MalformedCdr, match="encapsulation"):
        state_from_odometry_cdr(b"\x00\x07" + data[2:])


def test_wrench_bytes_are_rclpys() -> None:
    rng = np.random.default_rng(14)
    for _ in range(50):
        tau = rng.normal(0, 5, 3)
        assert wrench_cdr(tau) == serialize_message(wrench_from_tau(tau))
    back = deserialize_message(wrench_cdr([1.0, 2.0, 3.0]), Wrench)
    assert (back.force.x, back.force.y, back.torque.z) == (1.0, -2.0, -3.0)
    with pytest.raises(ValueError, match="finite"):
        wrench_cdr([1.0, math.nan, 0.0])


def test_clock_bytes_are_rclpys() -> None:
    from rosgraph_msgs.msg import Clock

    for t_ns in (0, 1, 999_999_999, 1_000_000_000, 1_734_567_890_123_456_789):
        msg = Clock()
        msg.clock.sec, msg.clock.nanosec = divmod(t_ns, 1_000_000_000)
        assert clock_cdr(t_ns) == serialize_message(msg)
