"""usv_msgs_py.wire: the offline twin of the wire gives bit for bit what a node reads.

The reference is the real thing: the message built by the writer, serialised to CDR by
rclpy, and read back the way the controller node reads it (rosbags' deserialiser for the
odometry, the raw-CDR decoder for the path). The twin must equal it exactly, and the wire
must really change something (else the twin would be a no-op that passes trivially).
"""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("nav_msgs.msg")
pytest.importorskip("rclpy.serialization")

from nav_msgs.msg import Odometry  # noqa: E402
from rclpy.serialization import serialize_message  # noqa: E402

from usv_control.bags.typestore import jazzy_typestore  # noqa: E402
from usv_msgs_py.cdr import reference_from_path_cdr  # noqa: E402
from usv_msgs_py.odometry import odometry_from_state, state_from_odometry  # noqa: E402
from usv_msgs_py.path import path_from_reference  # noqa: E402
from usv_msgs_py.wire import (  # noqa: E402
    reference_through_path,
    seconds_through_stamp,
    state_through_odometry,
)


def _odometry_over_cdr(eta: np.ndarray, nu: np.ndarray, t: float):
    data = serialize_message(odometry_from_state(eta, nu, t))
    msg = jazzy_typestore().deserialize_cdr(data, "nav_msgs/msg/Odometry")
    return state_from_odometry(msg)


def test_state_through_odometry_is_what_the_controller_reads() -> None:
    rng = np.random.default_rng(3)
    changed_heading = changed_time = 0
    for k in range(400):
        eta = np.array([rng.normal(0, 20), rng.normal(0, 20), rng.uniform(-3.2, 3.2)])
        nu = rng.normal(0, 0.5, 3)
        t = k * 0.01 + (0.0 if k % 2 else rng.uniform(0, 1e-3))
        got = state_through_odometry(eta, nu, t)
        want = _odometry_over_cdr(eta, nu, t)
        assert got[0].tobytes() == want[0].tobytes()
        assert got[1].tobytes() == want[1].tobytes()
        assert got[2] == want[2]
        assert np.array_equal(got[0][:2], eta[:2]) and np.array_equal(got[1], nu)
        changed_heading += got[0][2] != eta[2]
        changed_time += got[2] != t
        assert abs(got[0][2] - eta[2]) < 1e-14 or abs(abs(got[0][2] - eta[2]) - 2 * np.pi) < 1e-12
        assert abs(got[2] - t) <= 0.5e-9 + 1e-15
    # the trip is not the identity: headings and times come back changed
    assert changed_heading > 40
    assert changed_time > 100


def test_a_step_time_comes_back_as_the_nearest_float_of_its_nanoseconds() -> None:
    # 30 simulator steps of 1 ms: the sum of floats is not the float nearest 0.03
    t = 0.0
    for _ in range(30):
        t += 0.001
    assert t != 0.03
    assert seconds_through_stamp(t) == 0.03
    assert seconds_through_stamp(1.5) == 1.5


def test_reference_through_path_is_what_the_path_decoder_reads() -> None:
    rng = np.random.default_rng(5)
    n = 257
    stamps = np.cumsum(np.full(n, 0.05)) - 0.05 + 0.003
    poses = np.column_stack([rng.normal(0, 30, n), rng.normal(0, 30, n),
                             np.unwrap(rng.uniform(-3.2, 3.2, n))])
    got_t, got_p = reference_through_path(stamps, poses)
    want_t, want_p = reference_from_path_cdr(serialize_message(path_from_reference(stamps,
                                                                                    poses)))
    assert got_t.tobytes() == want_t.tobytes()
    assert got_p.tobytes() == want_p.tobytes()
    assert np.array_equal(got_p[:, :2], poses[:, :2])
    assert np.any(got_t != stamps)
    heading_error = np.angle(np.exp(1j * (got_p[:, 2] - poses[:, 2])))
    assert np.max(np.abs(heading_error)) < 1e-14
    assert np.any(heading_error != 0.0)


def test_reference_through_path_refuses_what_the_writer_refuses() -> None:
    with pytest.raises(ValueError, match="strictly increasing at index 1"):
        reference_through_path([0.0, 0.0], np.zeros((2, 3)))
    with pytest.raises(ValueError, match="finite"):
        reference_through_path([0.0], [[np.nan, 0.0, 0.0]])


def test_odometry_writer_round_trip_unchanged_by_the_shared_pose_code() -> None:
    msg = odometry_from_state([1.0, 2.0, 0.5], [0.3, -0.1, 0.05], 2.25)
    assert isinstance(msg, Odometry)
    assert (msg.pose.pose.position.x, msg.pose.pose.position.y) == (2.0, 1.0)
    assert msg.pose.pose.orientation.z == pytest.approx(np.sin((np.pi / 2 - 0.5) / 2))
    assert (msg.twist.twist.linear.y, msg.twist.twist.angular.z) == (0.1, -0.05)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (2, 250_000_000)
