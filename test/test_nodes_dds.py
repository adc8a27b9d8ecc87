"""The nodes as real processes over DDS: bad input, faults, parameters, namespaces.

Each test has its own ROS domain (24-35), localhost-only discovery and private logs; a probe
node in this process publishes and listens. Waits poll conditions against deadlines.
"""

from __future__ import annotations

import math
import subprocess
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest
from rostest import REPO, diagnostics_values, node_command, probe, processes, ros_env

CONTROLLER = "usv_control.nodes.controller"
SIMULATOR = "usv_control.nodes.simulator"
TRAJECTORY = "usv_control.nodes.trajectory"


def _msgs():
    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import Wrench, WrenchStamped
    from nav_msgs.msg import Odometry, Path

    return DiagnosticArray, Wrench, WrenchStamped, Odometry, Path


def _qos():
    from usv_msgs_py.qos import COMMAND_QOS, DIAGNOSTICS_QOS, ODOMETRY_QOS, PATH_QOS

    return COMMAND_QOS, DIAGNOSTICS_QOS, ODOMETRY_QOS, PATH_QOS


def _now(p) -> float:
    return p.node.get_clock().now().nanoseconds * 1e-9


def _path(p, t0: float, t1: float):
    from usv_control.control.trajectories import Circle, sample_poses
    from usv_msgs_py.messages import path_from_reference

    s, poses = sample_poses(Circle(), 0.0, t1 - t0, 0.05)
    return path_from_reference(s + t0, poses, "odom")


def _odom(p, stamp: float, eta=(0.0, 0.0, 0.0)):
    from usv_msgs_py.messages import odometry_from_state

    return odometry_from_state(np.array(eta), np.zeros(3), stamp)


def _tau(w) -> np.ndarray:
    return np.array([w.force.x, w.force.y, w.torque.z])


# --------------------------------------------------------------------- controller inputs


@contextmanager
def controller_harness(domain: int, tmp_path: Path, *params: str):
    """A controller process and a probe wired to it: ``(probe, ctl, cmds, diags, odom_pub,
    path_pub)``, with the controller subscribed to both publishers."""
    DiagnosticArray, Wrench, _, Odometry, Path_ = _msgs()
    COMMAND_QOS, DIAGNOSTICS_QOS, ODOMETRY_QOS, PATH_QOS = _qos()
    env = ros_env(domain, tmp_path)
    with processes(env, tmp_path) as start, probe(env) as p:
        ctl = start("controller", node_command(CONTROLLER, *params))
        cmds = p.record(Wrench, "cmd_wrench", COMMAND_QOS)
        diags = p.record(DiagnosticArray, "/diagnostics", DIAGNOSTICS_QOS)
        odom_pub = p.node.create_publisher(Odometry, "odom", ODOMETRY_QOS)
        path_pub = p.node.create_publisher(Path_, "reference_path", PATH_QOS)
        p.spin_until(lambda: odom_pub.get_subscription_count() > 0
                     and path_pub.get_subscription_count() > 0, 20, "the controller", [ctl])
        yield p, ctl, cmds, diags, odom_pub, path_pub


def test_controller_guards_its_inputs(tmp_path: Path) -> None:
    _, _, _, _, Path_ = _msgs()
    with controller_harness(24, tmp_path, "-p", "rate_hz:=50.0", "-p", "input_timeout_s:=0.3",
                            "-p", "diagnostics_period_s:=0.1") as harness:
        p, ctl, cmds, diags, odom_pub, path_pub = harness

        def counters() -> dict:
            return diagnostics_values(diags, "usv_controller")

        def count(key: str) -> int:
            return int(counters().get(key, 0))

        def stream(seconds: float, make) -> None:
            end = time.monotonic() + seconds
            while time.monotonic() < end:
                odom_pub.publish(make(_now(p)))
                p.spin_for(0.02)

        # valid inputs: non-zero, finite commands
        now = _now(p)
        path_pub.publish(_path(p, now - 1.0, now + 60.0))
        stream(0.6, lambda t: _odom(p, t, (0.05, -0.05, 0.1)))
        p.spin_until(lambda: any(np.any(_tau(w) != 0) for w in cmds), 10, "a command", [ctl])

        # NaN, zero quaternion, wrong frame: refused and counted, never a non-finite command
        def bad(t: float, kind: int):
            m = _odom(p, t)
            if kind == 0:
                m.pose.pose.position.x = math.nan
            elif kind == 1:
                m.pose.pose.orientation.w = 0.0
                m.pose.pose.orientation.z = 0.0
            else:
                m.header.frame_id = "map"
            return m

        before = count("invalid_odometry")
        for kind in range(3):
            odom_pub.publish(bad(_now(p), kind))
            p.spin_for(0.02)
        p.spin_until(lambda: count("invalid_odometry") >= before + 3, 5,
                     "three invalid odometry messages counted", [ctl])

        # odometry stops: zero thrust after input_timeout_s
        n = len(cmds)
        p.spin_until(lambda: len(cmds) > n + 5 and all(np.all(_tau(w) == 0) for w in cmds[-5:]),
                     5, "zero thrust without odometry", [ctl])
        assert count("fallback_steps") > 0

        # a stale stamp is no valid state either
        n = len(cmds)
        stream(0.5, lambda t: _odom(p, t - 5.0))
        assert len(cmds) > n and all(np.all(_tau(w) == 0) for w in cmds[-5:])
        assert count("stale_odometry") > 0

        # empty, unsorted and duplicate-stamp paths are refused and counted
        before = count("invalid_path")
        empty = Path_()
        empty.header.frame_id = "odom"
        now = _now(p)
        unsorted, dup = _path(p, now, now + 1.0), _path(p, now, now + 1.0)
        s3, s4 = unsorted.poses[3].header.stamp, unsorted.poses[4].header.stamp
        unsorted.poses[3].header.stamp, unsorted.poses[4].header.stamp = s4, s3
        dup.poses[5].header.stamp = dup.poses[4].header.stamp
        for msg in (empty, unsorted, dup):
            path_pub.publish(msg)
            p.spin_for(0.05)
        p.spin_until(lambda: count("invalid_path") >= before + 3, 5, "three refused paths",
                     [ctl])

        # a path that ended: valid odometry, but zero thrust and counted
        now = _now(p)
        path_pub.publish(_path(p, now - 10.0, now - 5.0))
        stream(0.6, lambda t: _odom(p, t))
        assert count("ended_path") > 0
        assert all(np.all(_tau(w) == 0) for w in cmds[-5:])

        # never a non-finite command
        assert all(np.isfinite(_tau(w)).all() for w in cmds)
        assert ctl.proc.poll() is None
    assert "ignoring odometry" in ctl.text()


# ---------------------------------------------------------------- simulator watchdog


def test_simulator_watchdog_zeros_thrust(tmp_path: Path) -> None:
    _, Wrench, WrenchStamped, Odometry, _ = _msgs()
    COMMAND_QOS, _, ODOMETRY_QOS, _ = _qos()
    env = ros_env(25, tmp_path)
    with processes(env, tmp_path) as start, probe(env) as p:
        sim = start("simulator", node_command(
            SIMULATOR, "-p", "mode:=realtime", "-p", "odom_rate_hz:=50.0",
            "-p", "watchdog_s:=0.3"))
        applied = p.record(WrenchStamped, "ground_truth/applied_wrench", ODOMETRY_QOS)
        odom = p.record(Odometry, "odom", ODOMETRY_QOS)
        cmd_pub = p.node.create_publisher(Wrench, "cmd_wrench", COMMAND_QOS)
        p.spin_until(lambda: cmd_pub.get_subscription_count() > 0 and len(applied) > 0, 20,
                     "the simulator", [sim])
        cmd = Wrench()
        cmd.force.x = 2.0
        end = time.monotonic() + 0.5
        while time.monotonic() < end:
            cmd_pub.publish(cmd)
            p.spin_for(0.02)
        assert applied[-1].wrench.force.x == pytest.approx(2.0)
        last_cmd = time.monotonic()
        p.spin_until(lambda: applied[-1].wrench.force.x == 0.0, 5, "the watchdog", [sim])
        assert time.monotonic() - last_cmd >= 0.25  # not before watchdog_s (0.3 s)
        assert odom[-1].twist.twist.linear.x > 0.0  # the thrust did act before
    assert "zero thrust" in sim.text()


# ---------------------------------------------------- simulator restart, namespaces


def test_controller_resumes_after_simulator_restart_in_a_namespace(tmp_path: Path) -> None:
    DiagnosticArray, Wrench, _, _, _ = _msgs()
    COMMAND_QOS, DIAGNOSTICS_QOS, _, _ = _qos()
    env = ros_env(26, tmp_path)
    ns = ["-r", "__ns:=/usv1"]
    sim_args = [*ns, "-p", "mode:=realtime", "-p", "odom_rate_hz:=50.0"]
    with processes(env, tmp_path) as start, probe(env) as p:
        traj = start("trajectory", node_command(TRAJECTORY, *ns))
        ctl = start("controller", node_command(
            CONTROLLER, *ns, "-p", "rate_hz:=50.0", "-p", "input_timeout_s:=0.3",
            "-p", "diagnostics_period_s:=0.1"))
        sim = start("simulator1", node_command(SIMULATOR, *sim_args))
        cmds = p.record(Wrench, "/usv1/cmd_wrench", COMMAND_QOS)
        diags = p.record(DiagnosticArray, "/diagnostics", DIAGNOSTICS_QOS)

        def tracking(since: int) -> bool:
            return sum(np.any(_tau(w) != 0) for w in cmds[since:]) >= 10

        p.spin_until(lambda: tracking(0), 30, "commands in /usv1", [traj, ctl, sim])
        names = dict(p.node.get_topic_names_and_types())
        assert "/usv1/odom" in names and "/usv1/reference_path" in names
        assert p.node.count_publishers("/cmd_wrench") == 0
        assert sim.stop() == 0
        n = len(cmds)
        p.spin_until(lambda: len(cmds) > n + 5 and all(np.all(_tau(w) == 0) for w in cmds[-5:]),
                     5, "zero thrust while the simulator is down", [ctl])
        sim2 = start("simulator2", node_command(SIMULATOR, *sim_args))
        n = len(cmds)
        p.spin_until(lambda: tracking(n), 30, "commands after the restart", [ctl, sim2])
        p.spin_until(lambda: int(diagnostics_values(diags, "usv_controller").get("resets", 0))
                     >= 1, 5, "the controller reset after the time jump", [ctl])
        assert all(np.isfinite(_tau(w)).all() for w in cmds)


# ------------------------------------------------------------------------ parameters


@pytest.mark.parametrize(("args", "needle"), [
    (["-p", "rate_hz:=-5.0"], "rate_hz"),
    (["-p", "rate_hz:=100"], "rate_hz"),
    (["-p", "controller:=pid"], "controller"),
    (["-p", "ftfosmc.m1:=-1.0"], "ftfosmc.m1"),
])
def test_bad_parameter_stops_the_node_with_one_line(tmp_path: Path, args, needle) -> None:
    env = ros_env(27, tmp_path)
    proc = subprocess.run(node_command(CONTROLLER, *args), cwd=REPO, env=env,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    errors = [line for line in proc.stderr.splitlines() if line.startswith("error:")]
    assert len(errors) == 1 and needle in errors[0], proc.stderr
    assert "Traceback" not in proc.stderr


@pytest.mark.parametrize("content", [None, "usv_controller: [ros__parameters: {rate_hz: 1.0",
                                     "usv_controller:\n  rate_hz: 1.0\n"])
def test_missing_or_malformed_params_file_one_line(tmp_path: Path, content) -> None:
    env = ros_env(28, tmp_path)
    f = tmp_path / "params.yaml"
    if content is not None:
        f.write_text(content)
    proc = subprocess.run(node_command(CONTROLLER, params_file=f), cwd=REPO, env=env,
                          capture_output=True, text=True, timeout=60)
    assert proc.returncode == 2
    assert "Traceback" not in proc.stderr
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("error: parameter file")
    assert str(f) in lines[0]


def test_runtime_gain_changes_are_validated(tmp_path: Path) -> None:
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import GetParameters, SetParameters

    env = ros_env(29, tmp_path)
    with processes(env, tmp_path) as start, probe(env) as p:
        ctl = start("controller", node_command(CONTROLLER))
        setter = p.node.create_client(SetParameters, "/usv_controller/set_parameters")
        getter = p.node.create_client(GetParameters, "/usv_controller/get_parameters")
        p.spin_until(lambda: setter.service_is_ready() and getter.service_is_ready(), 20,
                     "the parameter services", [ctl])

        def set_gain(name: str, value: float):
            req = SetParameters.Request(parameters=[Parameter(name=name, value=ParameterValue(
                type=ParameterType.PARAMETER_DOUBLE, double_value=value))])
            fut = setter.call_async(req)
            p.spin_until(fut.done, 10, "set_parameters", [ctl])
            return fut.result().results[0]

        def get_gain(name: str) -> float:
            fut = getter.call_async(GetParameters.Request(names=[name]))
            p.spin_until(fut.done, 10, "get_parameters", [ctl])
            return fut.result().values[0].double_value

        refused = set_gain("ftfosmc.alpha_s", -1.0)
        assert not refused.successful and "alpha_s" in refused.reason
        assert get_gain("ftfosmc.alpha_s") == pytest.approx(0.2)
        accepted = set_gain("ftfosmc.alpha_s", 0.3)
        assert accepted.successful, accepted.reason
        assert get_gain("ftfosmc.alpha_s") == pytest.approx(0.3)
        read_only = set_gain("rate_hz", 50.0)
        assert not read_only.successful


def test_odometry_trigger_answers_each_state_once(tmp_path: Path) -> None:
    with controller_harness(35, tmp_path, "-p", "trigger:=odometry",
                            "-p", "diagnostics_period_s:=0.1") as harness:
        p, ctl, cmds, diags, odom_pub, path_pub = harness
        path_pub.publish(_path(p, 0.0, 10.0))
        p.spin_until(lambda: "reference path" in ctl.text(), 10, "the path", [ctl])
        for k, repeats in enumerate((3, 1, 2)):  # states 0, 1 ms, 2 ms, some sent again
            for _ in range(repeats):
                odom_pub.publish(_odom(p, k * 1e-3, (0.05, 0.0, 0.0)))
                p.spin_for(0.05)
        p.spin_until(lambda: int(diagnostics_values(diags, "usv_controller").get(
            "duplicate_odometry", 0)) == 3, 5, "three duplicates counted", [ctl])
        assert len(cmds) == 3  # one command per distinct state
        assert int(diagnostics_values(diags, "usv_controller")["steps"]) == 3


def test_realtime_configuration_tracks(tmp_path: Path) -> None:
    from geometry_msgs.msg import Vector3Stamped, WrenchStamped

    from usv_msgs_py.qos import ANALYSIS_QOS

    env = ros_env(39, tmp_path)
    cfg = REPO / "config" / "realtime.yaml"
    with processes(env, tmp_path) as start, probe(env) as p:
        errors = p.record(Vector3Stamped, "controller/tracking_error", ANALYSIS_QOS)
        for topic in ("sliding_surface", "uncertainty_estimate"):
            p.record(Vector3Stamped, f"controller/{topic}", ANALYSIS_QOS)
        p.record(WrenchStamped, "controller/command", ANALYSIS_QOS)
        # the controller's first command waits for these subscriptions: no sample is missed
        gate = ("-p", "min_diagnostics_subscribers:=1")
        nodes = [start(n, node_command(m, *(gate if m == CONTROLLER else ()), params_file=cfg))
                 for n, m in (("trajectory", TRAJECTORY), ("controller", CONTROLLER),
                              ("simulator", SIMULATOR))]
        p.spin_until(lambda: len(errors) > 600, 30, "6 s of realtime control", nodes)

    def planar(m) -> float:
        return math.hypot(m.vector.x, m.vector.y)

    stamps = np.array([m.header.stamp.sec + 1e-9 * m.header.stamp.nanosec for m in errors])
    assert np.median(np.diff(stamps)) == pytest.approx(0.01, rel=0.05)  # 100 Hz
    assert planar(errors[0]) > 0.1  # starts off the path (origin 0.1, 0.1)
    assert max(planar(m) for m in errors[-100:]) < 0.01  # and converges within ~5 s
