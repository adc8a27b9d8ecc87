"""The marine convention on the wire (world NED, body FRD), checked against rotation matrices.

Expectations are built here from first principles: the rotation of a heading about the
z axis, the fixed maps between ENU/FLU and NED/FRD as 3x3 matrices, and rclpy's own
serialisation. A message written in one convention and converted by those matrices must equal
the message written in the other.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from rclpy.serialization import deserialize_message, serialize_message

from usv_msgs_py.cdr import reference_from_path_cdr
from usv_msgs_py.cdr_control import odometry_cdr, state_from_odometry_cdr, wrench_cdr
from usv_msgs_py.conventions import InvalidMessage
from usv_msgs_py.covariance import pose_covariance_to_ros, twist_covariance_to_ros
from usv_msgs_py.frames import FrameConvention
from usv_msgs_py.joint_state import actuators_from_joint_state, joint_state_from_actuators
from usv_msgs_py.odometry import covariances_from_odometry, odometry_from_state, state_from_odometry
from usv_msgs_py.path import path_from_reference, reference_from_path
from usv_msgs_py.vector3 import array_from_vector3, vector3_from_array
from usv_msgs_py.wire import reference_through_path, state_through_odometry
from usv_msgs_py.wrench import tau_from_wrench, wrench_from_tau

NED, ENU = FrameConvention.NED_FRD, FrameConvention.ENU_FLU
#: World ENU -> NED (x and y swap, z flips) and body FLU -> FRD (y and z flip).
T_WORLD = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])
T_BODY = np.diag([1.0, -1.0, -1.0])


def rot(q) -> np.ndarray:
    """Rotation matrix of a unit quaternion (x, y, z, w): body axes in world coordinates."""
    x, y, z, w = q.x, q.y, q.z, q.w
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def vec(v) -> np.ndarray:
    return np.array([v.x, v.y, v.z])


@pytest.fixture
def states():
    rng = np.random.default_rng(21)
    etas = np.column_stack([rng.uniform(-50, 50, 20), rng.uniform(-50, 50, 20),
                            rng.uniform(-math.pi, math.pi, 20)])
    nus = rng.uniform(-1.0, 1.0, (20, 3))
    return etas, nus


def test_ned_odometry_is_the_fossen_state_itself(states):
    for eta, nu in zip(*states):
        m = odometry_from_state(eta, nu, 3.0, "world", "base_link_ned", convention=NED)
        assert (m.pose.pose.position.x, m.pose.pose.position.y) == (eta[0], eta[1])
        heading_axis = rot(m.pose.pose.orientation)[:, 0]  # body x in NED
        assert heading_axis == pytest.approx([math.cos(eta[2]), math.sin(eta[2]), 0.0],
                                             abs=1e-15)
        assert vec(m.twist.twist.linear)[:2].tolist() == [nu[0], nu[1]]
        assert m.twist.twist.angular.z == nu[2]
        back = state_from_odometry(m, "world", "base_link_ned", NED)
        assert back[0] == pytest.approx(eta, abs=1e-14) and back[1].tolist() == nu.tolist()


def test_the_same_motion_in_both_conventions(states):
    """ENU message mapped by T_WORLD / T_BODY equals the NED message (pose, attitude, twist)."""
    for eta, nu in zip(*states):
        enu = odometry_from_state(eta, nu, 1.0, convention=ENU)
        ned = odometry_from_state(eta, nu, 1.0, "world", "base_link_ned", convention=NED)
        assert T_WORLD @ vec(enu.pose.pose.position) == pytest.approx(
            vec(ned.pose.pose.position), abs=1e-12)
        # the attitude of FRD in NED is T_WORLD R_enu_flu T_BODY^T
        assert T_WORLD @ rot(enu.pose.pose.orientation) @ T_BODY.T == pytest.approx(
            rot(ned.pose.pose.orientation), abs=1e-12)
        assert T_BODY @ vec(enu.twist.twist.linear) == pytest.approx(
            vec(ned.twist.twist.linear), abs=1e-15)
        assert T_BODY @ vec(enu.twist.twist.angular) == pytest.approx(
            vec(ned.twist.twist.angular), abs=1e-15)


def test_wrench_vector_and_covariance_maps_agree_with_the_matrices():
    tau = np.array([1.5, -0.7, 0.3])
    enu, ned = wrench_from_tau(tau, ENU), wrench_from_tau(tau, NED)
    assert vec(ned.force).tolist() == [1.5, -0.7, 0.0] and ned.torque.z == 0.3
    assert T_BODY @ vec(enu.force) == pytest.approx(vec(ned.force))
    assert T_BODY @ vec(enu.torque) == pytest.approx(vec(ned.torque))
    assert tau_from_wrench(ned, NED).tolist() == tau.tolist()
    rate = np.array([0.2, -0.1, 0.05])  # [north, east, cw] of an error
    assert vec(vector3_from_array(rate, "world", NED)).tolist() == rate.tolist()
    assert array_from_vector3(vector3_from_array(rate, "body", NED), "body", NED).tolist() \
        == rate.tolist()
    cov = np.array([[4.0, 1.0, 0.2], [1.0, 9.0, -0.3], [0.2, -0.3, 0.01]])
    pose36 = np.array(pose_covariance_to_ros(cov, convention=NED)).reshape(6, 6)
    twist36 = np.array(twist_covariance_to_ros(cov, convention=NED)).reshape(6, 6)
    idx = np.ix_([0, 1, 5], [0, 1, 5])
    assert pose36[idx].tolist() == cov.tolist() and twist36[idx].tolist() == cov.tolist()
    # the ENU pose covariance is the NED one seen through the planar part of T_WORLD
    j = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])  # (x, y, yaw)
    enu36 = np.array(pose_covariance_to_ros(cov, convention=ENU)).reshape(6, 6)
    assert enu36[idx] == pytest.approx(j @ cov @ j.T)
    m = odometry_from_state([1, 2, 0.3], [0.1, 0, 0], 1.0, pose_covariance=cov,
                            twist_covariance=cov, convention=NED)
    p, t = covariances_from_odometry(m, NED)
    assert p.tolist() == cov.tolist() and t.tolist() == cov.tolist()


def test_raw_cdr_equals_rclpy_in_ned(states):
    for eta, nu in zip(*states):
        msg = odometry_from_state(eta, nu, 2.5, "world", "base_link_ned", convention=NED)
        raw = odometry_cdr(eta, nu, 2.5, "world", "base_link_ned", convention=NED)
        back = deserialize_message(raw, type(msg))
        assert vec(back.pose.pose.position).tolist() == vec(msg.pose.pose.position).tolist()
        assert vec(back.twist.twist.angular).tolist() == vec(msg.twist.twist.angular).tolist()
        got = state_from_odometry_cdr(serialize_message(msg), "world", "base_link_ned", NED)
        want = state_from_odometry(msg, "world", "base_link_ned", NED)
        assert got[0].tolist() == want[0].tolist() and got[1].tolist() == want[1].tolist()
    tau = [0.4, -0.2, 0.1]
    assert wrench_cdr(tau, NED) == serialize_message(wrench_from_tau(tau, NED))


def test_ned_path_round_trip_and_its_raw_reader():
    stamps = np.array([0.0, 0.5, 1.0])
    poses = np.array([[1.0, 2.0, 0.1], [1.5, 2.5, 3.1], [2.0, 3.0, -3.1]])
    msg = path_from_reference(stamps, poses, "world", convention=NED)
    assert [(p.pose.position.x, p.pose.position.y) for p in msg.poses] == \
        [(1.0, 2.0), (1.5, 2.5), (2.0, 3.0)]
    got = reference_from_path(msg, "world", NED)
    raw = reference_from_path_cdr(serialize_message(msg), "world", NED)
    assert got[1] == pytest.approx(poses, abs=1e-14)
    assert raw[1].tolist() == got[1].tolist() and raw[0].tolist() == got[0].tolist()
    offline = reference_through_path(stamps, poses, "world", NED)
    assert offline[1].tolist() == got[1].tolist()
    # read as ENU, the same path is the mirror image: north and east swap
    mirrored = reference_from_path(msg, "world", ENU)
    assert mirrored[1][:, :2] == pytest.approx(poses[:, [1, 0]])


def test_offline_wire_model_matches_the_message_in_ned(states):
    for eta, nu in zip(*states):
        msg = odometry_from_state(eta, nu, 0.75, "world", "base_link_ned", convention=NED)
        want = state_from_odometry(msg, "world", "base_link_ned", NED)
        got = state_through_odometry(eta, nu, 0.75, NED)
        assert got[0].tolist() == want[0].tolist() and got[1].tolist() == want[1].tolist()


def test_joint_states_in_frd_carry_the_core_signs():
    a = np.array([10.0, -5.0, 3.0, 0.2, -0.1])
    ned = joint_state_from_actuators(a, 1.0, convention=NED)
    enu = joint_state_from_actuators(a, 1.0, convention=ENU)
    assert ned.velocity[2] == 3.0 and enu.velocity[2] == -3.0  # bow thrust +y: port vs stbd
    assert ned.position[3] == 0.2 and enu.position[3] == -0.2  # rudder about +z: down vs up
    assert actuators_from_joint_state(ned, NED)[0].tolist() == a.tolist()


def test_frames_are_checked_in_either_convention():
    msg = odometry_from_state([0, 0, 0], [0, 0, 0], 0.0, convention=NED)  # odom / base_link
    with pytest.raises(InvalidMessage, match="header.frame_id is 'odom', expected 'world'"):
        state_from_odometry(msg, "world", "base_link_ned", NED)


def test_the_nodes_offer_exactly_the_conventions_of_usv_msgs_py():
    from usv_control.config.nodes import (
        CONVENTIONS,
        ControllerNodeConfig,
        controller_node_param_specs,
    )
    from usv_control.params import ParamError, build

    assert CONVENTIONS == tuple(c.value for c in FrameConvention)
    spec = next(s for s in controller_node_param_specs() if s.name == "frame_convention")
    assert spec.choices == CONVENTIONS and spec.default == "enu"
    assert build(ControllerNodeConfig, {"frame_convention": "ned"}).frame_convention == "ned"
    with pytest.raises(ParamError, match="frame_convention: invalid value 'nwu'; expected "
                                         "one of enu, ned"):
        build(ControllerNodeConfig, {"frame_convention": "nwu"})
