"""Actuator faults: the simulated unit, the allocator around it, the lap, the nodes.

Expected values by hand from the servo law (first order, rate limit) and the capability table of
docs/actuators.md; the lap against the 0.05 rad heading target; the nodes over DDS (domain 91,
localhost discovery) through their parameters and the ``actuator_faults`` topic.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from usv_control.analysis.actuated import capability, simulate_actuated, unavailable_now
from usv_control.config.nodes import make_reference
from usv_control.config.scenario import load_scenario
from usv_control.control.allocation import ThrustAllocator
from usv_sim.actuated import ActuatedSimulation
from usv_sim.actuators import ACTUATOR_NAMES, CS2_ACTUATORS, CyberShip2Actuators
from usv_sim.faults import ActuatorFault, FaultKind
from usv_sim.parameters import parameter_set
from usv_sim.simulation import VesselSimulation

ROOT = Path(__file__).resolve().parents[1]
BOW = ACTUATOR_NAMES.index("bow_thruster")
RUDDER = ACTUATOR_NAMES.index("port_rudder")


def _vessel(faults=()) -> ActuatedSimulation:
    hull = VesselSimulation(parameter_set("B_completed"), 1e-3, 0.0, (0.0, 0.0, 0.0),
                            (0.0, 0.0, 0.0))
    return ActuatedSimulation(hull, CS2_ACTUATORS, faults=faults)


def _run(vessel: ActuatedSimulation, command, seconds: float, every: float = 0.1):
    out = []
    vessel.set_command(command)
    for _ in range(round(seconds / every)):
        vessel.advance(every)
        out.append(vessel.actuators)
    return np.array(out)


def test_faults_override_the_servo_from_their_time_on() -> None:
    a = CS2_ACTUATORS
    full = np.array([a.n_main_max, a.n_main_max, a.n_bow_max, 0.3, 0.3])
    clean = _run(_vessel(), full, 2.0)
    # zero: from 1 s the bow thruster is commanded 0 and runs down at its own rate
    zero = _run(_vessel([ActuatorFault("bow_thruster", 1.0, FaultKind.ZERO)]), full, 2.0)
    np.testing.assert_array_equal(zero[:10], clean[:10])  # the same before the fault
    assert zero[10, BOW] < clean[9, BOW]
    rate = a.rates[BOW]
    assert clean[9, BOW] - zero[10, BOW] <= rate * 0.1 + 1e-9  # no faster than its rate
    assert zero[-1, BOW] < 0.05 * a.n_bow_max  # and nearly stopped 1 s later
    np.testing.assert_array_equal(zero[:, :BOW], clean[:, :BOW])  # the others untouched
    # stuck: the rudder stays where it was at 1 s, whatever it is commanded
    stuck = _run(_vessel([ActuatorFault("port_rudder", 1.0, FaultKind.STUCK)]), full, 2.0)
    at_fault = stuck[9, RUDDER]
    assert np.all(np.abs(stuck[10:, RUDDER] - at_fault) <= rate_step(RUDDER))
    assert np.ptp(stuck[11:, RUDDER]) == 0.0
    # drift: 0.05 rad/s from 1 s, regardless of the (zero) command
    drift = _run(_vessel([ActuatorFault("port_rudder", 1.0, FaultKind.DRIFT, 0.05)]),
                 np.zeros(5), 2.0)
    np.testing.assert_allclose(np.diff(drift[10:, RUDDER]), 0.05 * 0.1, atol=1e-12)


def rate_step(i: int) -> float:
    """The most a servo moves in one 1 ms step [its unit]."""
    return float(CS2_ACTUATORS.rates[i]) * 1e-3 + 1e-12


def test_a_fault_needs_a_known_actuator_and_a_time() -> None:
    with pytest.raises(ValueError):
        ActuatorFault("bow", 1.0)
    with pytest.raises(ValueError):
        ActuatorFault("bow_thruster", -1.0)


def test_the_allocator_works_around_a_unit_out_of_service() -> None:
    """Without the bow thruster the yaw capability at rest falls from 0.81 to 0.63 N m: a
    0.7 N m request is met with it and not without, and the pinned unit is never commanded."""
    alloc = ThrustAllocator(CyberShip2Actuators())
    yaw = np.array([0.0, 0.0, 0.7])
    assert alloc.allocate(yaw, 0.0).feasible
    alloc.set_unavailable({BOW: 0.0})
    res = alloc.allocate(yaw, 0.0)
    assert not res.feasible and res.commands[BOW] == 0.0
    res = alloc.allocate(np.array([1.0, 0.2, 0.3]), 0.1, dt=0.01, previous=np.zeros(5))
    assert res.commands[BOW] == 0.0
    before, after = capability(CS2_ACTUATORS), capability(CS2_ACTUATORS, 0.0, {BOW: 0.0})
    np.testing.assert_allclose(before, [11.34, 1.37, 0.81], atol=0.01)
    assert after[0] == pytest.approx(before[0], rel=1e-3)  # surge is the propellers'
    assert 0.60 < after[2] < 0.66 and 1.1 < after[1] < 1.2
    alloc.set_unavailable({})
    assert alloc.allocate(yaw, 0.0).feasible
    with pytest.raises(ValueError):
        alloc.set_unavailable({7: 0.0})


def test_what_the_driver_reports() -> None:
    faults = (ActuatorFault("bow_thruster", 1.0, FaultKind.ZERO),
              ActuatorFault("port_rudder", 2.0, FaultKind.STUCK))
    values = np.array([10.0, 10.0, 5.0, 0.2, 0.1])
    assert unavailable_now(0.5, faults, values) == {}
    assert unavailable_now(1.0, faults, values) == {BOW: 0.0}
    assert unavailable_now(2.5, faults, values) == {BOW: 0.0, RUDDER: 0.2}


def test_the_lap_holds_its_heading_without_the_bow_thruster() -> None:
    """The fault scenario shortened: the bow thruster switched off at 6 s of a 12 s lap start.

    Reported, the heading stays within 0.05 rad (measured 1e-3 rad over the whole lap of
    ``usv experiment config/scenarios/lab_vessel_fault.yaml``) and the allocator never commands
    the failed unit again; the hull's bow thruster has run down."""
    sc = load_scenario(ROOT / "config" / "scenarios" / "lab_vessel_fault.yaml")
    assert sc.simulator_fault is not None
    fault, reported = sc.simulator_fault
    assert (fault.actuator, fault.kind, reported) == ("bow_thruster", FaultKind.ZERO, True)
    fault = dataclasses.replace(fault, at_s=6.0)
    sim = sc.simulator
    log, trace, info = simulate_actuated(
        sc.controller("rbf_ftfosmc"), sim.parameter_set, sim.step_s, sim.disturbance_scale,
        sim.initial_pose_ned, sim.initial_velocity, make_reference(sc.trajectory), 12.0,
        0.01, sc.simulator_actuators, sc.allocator[1], faults=(fault,))
    assert info["diverged_at_s"] is None
    after = log.t >= 6.0
    assert np.abs(log.error[after, 2]).max() < 0.05
    assert np.all(trace.commands[trace.t >= 6.0, BOW] == 0.0)
    assert abs(trace.actuators[-1, BOW]) < 1.0  # rad/s: run down
    assert np.any(trace.commands[trace.t < 6.0, BOW] != 0.0)  # it was used before


def test_an_unreported_fault_leaves_the_allocator_commanding_it() -> None:
    sc = load_scenario(ROOT / "config" / "scenarios" / "lab_vessel_fault.yaml")
    fault = dataclasses.replace(sc.simulator_fault[0], at_s=2.0)
    sim = sc.simulator
    _, trace, _ = simulate_actuated(
        sc.controller("rbf_ftfosmc"), sim.parameter_set, sim.step_s, sim.disturbance_scale,
        sim.initial_pose_ned, sim.initial_velocity, make_reference(sc.trajectory), 4.0, 0.01,
        sc.simulator_actuators, sc.allocator[1], faults=(fault,), faults_reported=False)
    late = trace.t >= 2.5
    assert np.any(trace.commands[late, BOW] != 0.0)  # still asked for
    assert abs(trace.actuators[-1, BOW]) < abs(trace.commands[-1, BOW]) + 1e-9


# ------------------------------------------------------------------------------- nodes

def test_the_allocator_node_takes_units_out_of_service(tmp_path: Path) -> None:
    """Over DDS: ``available.bow_thruster`` set false while active, then the driver's
    ``actuator_faults`` report (the port rudder stuck at 0.1 rad) and its withdrawal. After
    each, the diagnostics name the units out of service and the capability that is left, and
    the actuator commands hold them at their values."""
    pytest.importorskip("rclpy")
    from geometry_msgs.msg import Wrench
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters
    from rostest import diagnostics_values, node_command, probe, processes, ros_env
    from sensor_msgs.msg import JointState

    from usv_msgs_py.joint_state import actuators_from_joint_state, joint_state_from_faults
    from usv_msgs_py.qos import COMMAND_QOS, DIAGNOSTICS_QOS, FAULTS_QOS, publisher_profile
    from usv_msgs_py.wrench import wrench_from_tau

    env = ros_env(91, tmp_path)
    with processes(env, tmp_path) as start, probe(env) as p:
        from diagnostic_msgs.msg import DiagnosticArray

        alloc = start("allocator", node_command(
            "usv_control.nodes.allocator", "-p", "autostart:=true",
            "-p", "diagnostics_period_s:=0.05", "-p", "input_timeout_s:=30.0",
            params_file=None))
        diags = p.record(DiagnosticArray, "/diagnostics", DIAGNOSTICS_QOS)
        commands = p.record(JointState, "actuator_commands", publisher_profile(COMMAND_QOS))
        wrench_pub = p.node.create_publisher(Wrench, "cmd_wrench", publisher_profile(COMMAND_QOS))
        faults_pub = p.node.create_publisher(JointState, "actuator_faults", FAULTS_QOS)
        p.spin_until(lambda: wrench_pub.get_subscription_count() > 0, 30, "the allocator",
                     [alloc])

        def values() -> dict:
            return diagnostics_values(diags, "usv_allocator")

        def command_for(tau) -> np.ndarray:
            n = len(commands)
            wrench_pub.publish(wrench_from_tau(np.asarray(tau, float)))
            p.spin_until(lambda: len(commands) > n, 30, "an actuator command", [alloc])
            return actuators_from_joint_state(commands[-1])[0]

        p.spin_until(lambda: values().get("out_of_service") == "none", 30, "configured",
                     [alloc])
        assert command_for([1.0, 0.3, 0.2])[BOW] != 0.0  # in service: used
        setter = p.node.create_client(SetParameters, "/usv_allocator/set_parameters")
        result = p.call(setter, SetParameters.Request(parameters=[Parameter(
            name="available.bow_thruster", value=ParameterValue(
                type=ParameterType.PARAMETER_BOOL, bool_value=False))]), "set_parameters",
            [alloc]).results[0]
        assert result.successful, result.reason
        p.spin_until(lambda: values().get("out_of_service") == "bow_thruster", 30,
                     "the bow thruster out", [alloc])
        cap = np.array([float(x) for x in values()["capability_at_rest"].strip("[]").split()])
        np.testing.assert_allclose(cap, capability(CS2_ACTUATORS, 0.0, {BOW: 0.0}), rtol=1e-3)
        for _ in range(3):  # rate-limited down to zero, then held there
            c = command_for([1.0, 0.3, 0.2])
        assert c[BOW] == 0.0
        faults_pub.publish(joint_state_from_faults({RUDDER: 0.1}, 0.0))
        p.spin_until(lambda: values().get("out_of_service") == "bow_thruster, port_rudder",
                     30, "the rudder reported", [alloc])
        for _ in range(3):
            c = command_for([1.0, -0.3, -0.2])
        assert c[RUDDER] == pytest.approx(0.1) and c[BOW] == 0.0
        faults_pub.publish(joint_state_from_faults({}, 0.0))  # the driver: repaired
        p.spin_until(lambda: values().get("out_of_service") == "bow_thruster", 30,
                     "the rudder back", [alloc])
        assert int(values()["fault_reports"]) == 2


def test_the_simulator_node_fails_the_unit_and_reports_it(tmp_path: Path) -> None:
    """Lockstep, input_mode actuators, ``fault.*`` = the bow thruster off at 0.05 s: the probe
    (as the allocator) commands full bow thrust at every state; the actuator states show it
    running down after the fault, and ``actuator_faults`` names it, at zero."""
    pytest.importorskip("rclpy")
    from nav_msgs.msg import Odometry
    from rostest import node_command, probe, processes, ros_env
    from sensor_msgs.msg import JointState

    from usv_msgs_py.joint_state import (
        actuators_from_joint_state,
        faults_from_joint_state,
        joint_state_from_actuators,
    )
    from usv_msgs_py.qos import COMMAND_QOS, FAULTS_QOS, ODOMETRY_QOS, publisher_profile

    env = ros_env(92, tmp_path)
    full = np.array([0.0, 0.0, CS2_ACTUATORS.n_bow_max, 0.0, 0.0])
    with processes(env, tmp_path) as start, probe(env) as p:
        reports = p.record(JointState, "actuator_faults", FAULTS_QOS)
        states = p.record(JointState, "actuator_states", ODOMETRY_QOS)
        cmd_pub = p.node.create_publisher(JointState, "actuator_commands",
                                          publisher_profile(COMMAND_QOS))
        seen: list[float] = []

        def on_odom(msg) -> None:
            t = msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec
            if not seen or t > seen[-1]:
                seen.append(t)
                cmd_pub.publish(joint_state_from_actuators(full, t))

        p.node.create_subscription(Odometry, "odom", on_odom, ODOMETRY_QOS)
        sim = start("simulator", node_command(
            "usv_control.nodes.simulator", "-p", "mode:=lockstep", "-p", "input_mode:=actuators",
            "-p", "odom_rate_hz:=100.0", "-p", "fault.enabled:=true", "-p", "fault.at_s:=0.05",
            "-p", "watchdog_s:=30.0", params_file=None))
        p.spin_until(lambda: len(seen) > 0 and seen[-1] >= 1.0 and len(reports) > 0, 60,
                     "1 s of lockstep and the report", [sim])
    assert faults_from_joint_state(reports[-1]) == {BOW: 0.0}
    bow = [(m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec,
            actuators_from_joint_state(m)[0][BOW]) for m in states]
    peak = max(v for t, v in bow if t <= 0.06)
    assert peak > 0.0  # it spun up before the fault
    assert bow[-1][1] < peak  # and ran down after it, commanded full all along
    assert "the bow_thruster failed (zero); reported on actuator_faults" in sim.text()
