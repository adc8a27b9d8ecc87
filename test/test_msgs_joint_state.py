"""Tests of usv_msgs_py.joint_state (sensor_msgs/JointState <-> actuator values), both ways,
through rclpy's serialisation and the rosbags typestore (so bags can hold the actuator topics).
"""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip("sensor_msgs.msg")
pytest.importorskip("rclpy.serialization")

from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402

from usv_control.bags.typestore import jazzy_typestore  # noqa: E402
from usv_msgs_py.conventions import InvalidMessage  # noqa: E402
from usv_msgs_py.joint_state import (  # noqa: E402
    ACTUATOR_NAMES,
    actuators_from_joint_state,
    joint_state_from_actuators,
)
from usv_sim.actuators import CyberShip2Actuators  # noqa: E402


def test_hand_case_fields_and_signs():
    # 100 rad/s port, -50 rad/s starboard, bow pushing to starboard, rudders 0.2 / -0.1 rad
    msg = joint_state_from_actuators([100.0, -50.0, 30.0, 0.2, -0.1], 12.25)
    assert (msg.header.stamp.sec, msg.header.stamp.nanosec) == (12, 250_000_000)
    assert msg.header.frame_id == ""
    assert list(msg.name) == ["port_propeller", "starboard_propeller", "bow_thruster",
                              "port_rudder", "starboard_rudder"]
    vel, pos = list(msg.velocity), list(msg.position)
    assert vel[:3] == [100.0, -50.0, -30.0]  # bow: > 0 pushes to port (+y of FLU)
    assert pos[3:] == [-0.2, 0.1]  # about +z (up): FLU angle = -delta
    assert all(math.isnan(v) for v in vel[3:]) and all(math.isnan(p) for p in pos[:3])
    assert len(msg.effort) == 5 and all(math.isnan(e) for e in msg.effort)


def test_rudder_sign_matches_the_yaw_it_gives():
    """A positive rudder position on the wire turns the bow to starboard (N > 0 in FRD)."""
    model = CyberShip2Actuators()
    msg = joint_state_from_actuators([100.0, 100.0, 0.0, 0.0, 0.0], 0.0)
    msg.position = [math.nan, math.nan, math.nan, 0.2, 0.2]  # both rudders +0.2 rad (FLU)
    a, _ = actuators_from_joint_state(msg)
    tau = model.wrench(a, 0.5)
    assert tau[2] > 0.1 and tau[1] < -0.1  # clockwise yaw, stern pushed to port
    msg.velocity = [0.0, 0.0, 100.0, math.nan, math.nan]  # bow > 0 on the wire: to port
    msg.position = [math.nan, math.nan, math.nan, 0.0, 0.0]
    a, _ = actuators_from_joint_state(msg)
    assert a[2] == -100.0 and model.wrench(a, 0.0)[1] < 0.0  # FRD Y < 0: to port


def test_round_trip_through_cdr_and_the_bag_typestore():
    rng = np.random.default_rng(11)
    store = jazzy_typestore()
    assert "sensor_msgs/msg/JointState" in store.types
    for _ in range(50):
        a = rng.normal(size=5) * [100.0, 100.0, 100.0, 0.3, 0.3]
        t = float(rng.uniform(0, 1e5))
        msg = joint_state_from_actuators(a, t)
        back, t2 = actuators_from_joint_state(deserialize_message(serialize_message(msg),
                                                                  JointState))
        assert np.array_equal(back, a) and abs(t2 - t) <= 1e-9 * max(1.0, t)
        bag = store.deserialize_cdr(serialize_message(msg), "sensor_msgs/msg/JointState")
        assert list(bag.name) == list(ACTUATOR_NAMES)
        np.testing.assert_array_equal(bag.velocity[:3], np.array(msg.velocity[:3]))


def test_reader_maps_by_name_and_ignores_other_joints():
    msg = JointState()
    msg.name = ["mast", "starboard_rudder", "bow_thruster", "port_rudder", "port_propeller",
                "starboard_propeller"]
    msg.velocity = [9.0, math.nan, -5.0, math.nan, 1.0, 2.0]
    msg.position = [math.inf, 0.3, math.nan, -0.4, math.nan, math.nan]
    a, t = actuators_from_joint_state(msg)
    np.testing.assert_array_equal(a, [1.0, 2.0, 5.0, 0.4, -0.3])
    assert t == 0.0
    assert not np.signbit(actuators_from_joint_state(
        joint_state_from_actuators(np.zeros(5), 0.0))[0]).any()  # no -0.0 from the flips


def _valid() -> JointState:
    return joint_state_from_actuators([10.0, 20.0, 5.0, 0.1, -0.1], 1.0)


@pytest.mark.parametrize(("change", "reason"), [
    (lambda m: setattr(m, "name", list(m.name[:4])), "lacks starboard_rudder"),
    (lambda m: setattr(m, "name", [*m.name[:4], "port_rudder"]), "twice"),
    (lambda m: setattr(m, "velocity", list(m.velocity[:3])), "velocity entries"),
    (lambda m: setattr(m, "position", []), "position entries"),
    (lambda m: setattr(m, "velocity", [math.nan, *m.velocity[1:]]), "port_propeller"),
    (lambda m: setattr(m, "velocity", [*m.velocity[:2], math.inf, *m.velocity[3:]]),
     "bow_thruster"),
    (lambda m: setattr(m, "position", [*m.position[:4], math.nan]), "starboard_rudder"),
])
def test_reader_refuses(change, reason):
    msg = _valid()
    change(msg)
    with pytest.raises(InvalidMessage, match=reason):
        actuators_from_joint_state(msg)


@pytest.mark.parametrize("values", [[1.0, 2.0, 3.0, 4.0], [0, 0, math.nan, 0, 0],
                                    [0, 0, 0, 0, math.inf]])
def test_writer_refuses(values):
    with pytest.raises(ValueError):
        joint_state_from_actuators(values, 0.0)
    with pytest.raises(ValueError):
        joint_state_from_actuators(np.zeros(5), -1.0)
