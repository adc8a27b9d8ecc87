"""The nodes as real processes over DDS: bad input, faults, parameters, namespaces.

Each test has its own ROS domain (26-29, 41-52), localhost-only discovery and private logs; a probe
node in this process publishes and listens. Waits poll conditions against deadlines.
"""

from __future__ import annotations

import math
import re
import subprocess
import time
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest
from rostest import (
    REPO,
    assert_within_limits,
    diagnostics_values,
    node_command,
    probe,
    processes,
    ros_env,
    with_sigint_ignored,
)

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
    from usv_msgs_py.path import path_from_reference

    s, poses = sample_poses(Circle(), 0.0, t1 - t0, 0.05)
    return path_from_reference(s + t0, poses, "odom")


def _odom(p, stamp: float, eta=(0.0, 0.0, 0.0)):
    from usv_msgs_py.odometry import odometry_from_state

    return odometry_from_state(np.array(eta), np.zeros(3), stamp)


def _tau(w) -> np.ndarray:
    return np.array([w.force.x, w.force.y, w.torque.z])


# --------------------------------------------------------------------- controller inputs


@contextmanager
def controller_harness(domain: int, tmp_path: Path, *params: str):
    """A controller process and a probe wired to it: ``(probe, ctl, cmds, diags, odom_pub,
    path_pub)``, with the controller subscribed to both publishers.

    ``cmds`` keeps every command: the probe's subscription is as deep as the controller's
    publisher history, so none is overwritten before the probe takes it.
    """
    from usv_msgs_py.qos import publisher_profile

    DiagnosticArray, Wrench, _, Odometry, Path_ = _msgs()
    COMMAND_QOS, DIAGNOSTICS_QOS, ODOMETRY_QOS, PATH_QOS = _qos()
    env = ros_env(domain, tmp_path)
    with processes(env, tmp_path) as start, probe(env) as p:
        ctl = start("controller", node_command(CONTROLLER, *params))
        cmds = p.record(Wrench, "cmd_wrench", publisher_profile(COMMAND_QOS))
        diags = p.record(DiagnosticArray, "/diagnostics", DIAGNOSTICS_QOS)
        odom_pub = p.node.create_publisher(Odometry, "odom", ODOMETRY_QOS)
        path_pub = p.node.create_publisher(Path_, "reference_path", PATH_QOS)
        p.spin_until(lambda: odom_pub.get_subscription_count() > 0
                     and path_pub.get_subscription_count() > 0, 30, "the controller", [ctl])
        yield p, ctl, cmds, diags, odom_pub, path_pub


def _counter(diags: list, key: str) -> int:
    """The controller's counter ``key`` in its newest ``/diagnostics`` status (0 before)."""
    return int(diagnostics_values(diags, "usv_controller").get(key, 0))


def _pass_start_gate(p, ctl, diags, odom_pub, t_outside: float) -> None:
    """Wait until an odometry-triggered controller passed its start gate.

    With ``min_command_subscribers:=1`` it answers no state before its ``cmd_wrench`` writer
    has matched the probe's reader (a command sent earlier could be lost). States stamped
    ``t_outside``, where the path has no pose, are dropped silently before the gate and
    counted as ``ended_path`` after it, without a command and without becoming the state
    last answered; one is sent every 0.1 s until one is counted.
    """
    k = 0
    while _counter(diags, "ended_path") == 0:
        odom_pub.publish(_odom(p, t_outside + 1e-3 * k))
        k += 1
        p.spin_for(0.1)  # pacing: the counter tells when to stop
        assert k < 600, "the controller never passed its start gate"
        if ctl.proc.poll() is not None:
            raise AssertionError(f"controller exited:\n{ctl.text()[-2000:]}")


def test_controller_guards_its_inputs(tmp_path: Path) -> None:
    _, _, _, _, Path_ = _msgs()
    with controller_harness(48, tmp_path, "-p", "rate_hz:=50.0", "-p", "input_timeout_s:=0.3",
                            "-p", "diagnostics_period_s:=0.1") as harness:
        p, ctl, cmds, diags, odom_pub, path_pub = harness

        def count(key: str) -> int:
            return _counter(diags, key)

        def stream_until(make, cond, what: str, timeout: float = 30.0) -> None:
            """Publish ``make(now)`` about every 20 ms until ``cond()`` holds."""
            deadline = time.monotonic() + timeout
            while not cond():
                assert time.monotonic() < deadline, f"timed out waiting for {what}"
                assert ctl.proc.poll() is None, ctl.text()[-2000:]
                odom_pub.publish(make(_now(p)))
                p.spin_for(0.02)

        def zero_since(n: int, k: int = 5) -> bool:
            return len(cmds) >= n + k and all(np.all(_tau(w) == 0) for w in cmds[-k:])

        # valid inputs: non-zero, finite commands
        now = _now(p)
        path_pub.publish(_path(p, now - 1.0, now + 120.0))
        stream_until(lambda t: _odom(p, t, (0.05, -0.05, 0.1)),
                     lambda: any(np.any(_tau(w) != 0) for w in cmds), "a non-zero command")

        # NaN, zero quaternion, wrong frame: each refused and counted before the next is sent
        # (the odometry subscription keeps only the newest message)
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
            p.spin_until(lambda k=kind: count("invalid_odometry") == before + k + 1, 30,
                         f"invalid odometry {kind} counted", [ctl])

        # odometry stops: zero thrust after input_timeout_s
        n, fallback = len(cmds), count("fallback_steps")
        p.spin_until(lambda: zero_since(n) and count("fallback_steps") > fallback, 30,
                     "zero thrust without odometry", [ctl])

        # a stale stamp is no valid state either
        n, stale = len(cmds), count("stale_odometry")
        stream_until(lambda t: _odom(p, t - 5.0),
                     lambda: zero_since(n) and count("stale_odometry") > stale,
                     "zero thrust on stale odometry")

        # empty, unsorted and duplicate-stamp paths: each refused and counted before the next
        before = count("invalid_path")
        empty = Path_()
        empty.header.frame_id = "odom"
        now = _now(p)
        unsorted, dup = _path(p, now, now + 1.0), _path(p, now, now + 1.0)
        s3, s4 = unsorted.poses[3].header.stamp, unsorted.poses[4].header.stamp
        unsorted.poses[3].header.stamp, unsorted.poses[4].header.stamp = s4, s3
        dup.poses[5].header.stamp = dup.poses[4].header.stamp
        for i, msg in enumerate((empty, unsorted, dup)):
            path_pub.publish(msg)
            p.spin_until(lambda i=i: count("invalid_path") == before + i + 1, 30,
                         f"refused path {i} counted", [ctl])

        # a path that ended: valid odometry, but zero thrust and counted
        now = _now(p)
        path_pub.publish(_path(p, now - 10.0, now - 5.0))
        n, ended = len(cmds), count("ended_path")
        stream_until(lambda t: _odom(p, t),
                     lambda: zero_since(n) and count("ended_path") > ended,
                     "zero thrust on an ended path")

        # refused inputs never reach the law: never a non-finite command, and no reset for it
        assert all(np.isfinite(_tau(w)).all() for w in cmds)
        assert count("non_finite_commands") == 0
        assert ctl.proc.poll() is None
    assert "ignoring odometry" in ctl.text()


def test_controller_resets_on_a_non_finite_command(tmp_path: Path) -> None:
    """States that pass every input guard but make the law overflow: the reset path.

    A surge speed of 1e307 m/s is finite, but the command computed from it is not (inf); a
    north position of 1e150 m makes a power inside the law overflow (OverflowError). Each
    time the controller must publish exactly zero thrust for that state, count it, report an
    error status, keep publishing its analysis topics without a state to report, and track
    again with the next states. Odometry trigger: one command per state, each state sent
    after the previous one was answered.
    """
    from diagnostic_msgs.msg import DiagnosticStatus
    from geometry_msgs.msg import Vector3Stamped

    from usv_msgs_py.qos import ANALYSIS_QOS

    with controller_harness(52, tmp_path, "-p", "trigger:=odometry", "-p", "rate_hz:=50.0",
                            "-p", "diagnostics_period_s:=0.05",
                            "-p", "min_command_subscribers:=1") as harness:
        p, ctl, cmds, diags, odom_pub, path_pub = harness
        errors = p.record(Vector3Stamped, "controller/tracking_error", ANALYSIS_QOS)
        path_pub.publish(_path(p, 0.0, 60.0))
        p.spin_until(lambda: "reference path" in ctl.text(), 30, "the path", [ctl])
        _pass_start_gate(p, ctl, diags, odom_pub, 100.0)  # after the path

        def status() -> tuple[bytes, str]:
            for array in reversed(diags):
                for st in array.status:
                    if "usv_controller" in st.name:
                        return st.level, st.message
            return b"", ""

        def answer(k: int, eta=(0.05, -0.05, 0.1), nu=(0.0, 0.0, 0.0)) -> np.ndarray:
            """Send state ``k`` (stamp 20 ms * k) and return the command for it."""
            from usv_msgs_py.odometry import odometry_from_state

            n = len(cmds)
            odom_pub.publish(odometry_from_state(np.array(eta), np.array(nu), 0.02 * k))
            p.spin_until(lambda: len(cmds) > n, 30, f"the command for state {k}", [ctl])
            assert len(cmds) == n + 1
            return _tau(cmds[-1])

        k = 0
        for fault in ({"nu": (1e307, 0.0, 0.0)}, {"eta": (1e150, 0.0, 0.0)}):
            before = _counter(diags, "non_finite_commands")
            tracking = []
            for _ in range(5):  # the law tracks: non-zero commands
                tracking.append(answer(k))
                k += 1
            assert np.any(tracking[-1] != 0) and np.isfinite(tracking).all()
            p.spin_until(lambda: status() == (DiagnosticStatus.OK, "tracking"), 30,
                         "status OK", [ctl])
            assert np.all(answer(k, **fault) == 0.0)  # exactly zero thrust for that state
            k += 1
            p.spin_until(lambda b=before: _counter(diags, "non_finite_commands") == b + 1, 30,
                         "the non-finite command counted", [ctl])
            assert status() == (DiagnosticStatus.ERROR, "non-finite command: controller reset")
            recovered = [answer(k + i) for i in range(5)]  # valid states again
            k += 5
            assert np.isfinite(recovered).all() and np.any(recovered[-1] != 0)
            p.spin_until(lambda: status() == (DiagnosticStatus.OK, "tracking"), 30,
                         "status OK again", [ctl])
        assert _counter(diags, "non_finite_commands") == 2
        assert len(errors) > 0  # the analysis topics were listened to throughout
        assert all(np.isfinite(_tau(w)).all() for w in cmds)
        assert ctl.proc.poll() is None
    assert "non-finite command" in ctl.text() and "Traceback" not in ctl.text()


def test_an_absurd_command_is_clipped_counted_and_resets_the_law(tmp_path: Path) -> None:
    """The paper's law (unlimited: nothing but the guard bounds it) given states 1 km off.

    ``command_bound`` is set to a model ship's [50 N, 50 N, 20 N m]. Offline, the same law
    computes an unsaturated command of more than 1e6 times that bound there (3e9 N, checked
    below with the core law),
    beyond ``absurd_factor`` (100) x the bound. The node must publish every command within the
    bound (clipped to it, not zeroed), count the clipped ones and each absurd one
    (``absurd_resets``), report an error, and command within the bound again near the path.
    """
    from diagnostic_msgs.msg import DiagnosticStatus
    from paper_config import paper_config

    from usv_control.control.controllers import make_controller
    from usv_msgs_py.odometry import odometry_from_state

    far = (1000.0, -1000.0, 0.0)
    law = make_controller(paper_config(), 0.02)
    for k in range(3):
        law.step(0.02 * k, np.array(far), np.zeros(3), np.zeros(3), np.zeros(3), np.zeros(3))
    bound = np.array([50.0, 50.0, 20.0])
    assert np.abs(law.state.tau_unsaturated).max() > 1e6 * bound.max()  # (3e9 N)

    with controller_harness(86, tmp_path, "-p", "trigger:=odometry", "-p", "rate_hz:=50.0",
                            "-p", "diagnostics_period_s:=0.05",
                            "-p", "command_bound:=[50.0, 50.0, 20.0]",
                            "-p", "min_command_subscribers:=1") as harness:
        p, ctl, cmds, diags, odom_pub, path_pub = harness
        path_pub.publish(_path(p, 0.0, 60.0))
        p.spin_until(lambda: "reference path" in ctl.text(), 30, "the path", [ctl])
        _pass_start_gate(p, ctl, diags, odom_pub, 100.0)

        def answer(k: int, eta) -> np.ndarray:
            n = len(cmds)
            odom_pub.publish(odometry_from_state(np.array(eta), np.zeros(3), 0.02 * k))
            p.spin_until(lambda: len(cmds) > n, 30, f"the command for state {k}", [ctl])
            return _tau(cmds[-1])

        def level() -> bytes:
            for array in reversed(diags):
                for st in array.status:
                    if "usv_controller" in st.name:
                        return st.level
            return b""

        taus = [answer(k, far) for k in range(6)]
        # (from rest the law's first step commands nothing, its second 2e9 N: every second
        # far step is absurd, the 6th too) the report of the 6th step, not an older one
        p.spin_until(lambda: _counter(diags, "steps") >= 6, 30, "six steps reported", [ctl])
        assert _counter(diags, "absurd_resets") == 3
        assert level() == DiagnosticStatus.ERROR
        assert all(np.all(np.abs(t) <= bound) for t in taus), taus
        assert any(np.array_equal(np.abs(t), bound) for t in taus), taus  # clipped, not zeroed
        recovered = [answer(6 + k, (0.05, -0.05, 0.1)) for k in range(5)]
        assert np.isfinite(recovered).all() and np.any(recovered[-1] != 0)
        assert all(np.all(np.abs(t) <= bound) for t in recovered), recovered
        p.spin_until(lambda: _counter(diags, "steps") >= 11, 30, "the steps counted", [ctl])
        assert _counter(diags, "clipped_commands") >= _counter(diags, "absurd_resets") >= 1
        assert _counter(diags, "non_finite_commands") == 0
        assert all(np.all(np.abs(_tau(w)) <= bound) for w in cmds)
    assert "absurd command" in ctl.text() and "Traceback" not in ctl.text()


# ---------------------------------------------------------------- simulator watchdog


def _stamp(msg) -> float:
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


def test_simulator_watchdog_zeros_thrust(tmp_path: Path) -> None:
    """The watchdog bounds, in simulated time, how long the last command acts.

    Realtime mode steps simulated time with the wall clock in whole periods p and checks the
    watchdog (wall time since the last command, W) before each step, so on any machine the
    applied wrench of the last command is stamped over at most W + p, and zero thrust comes
    no earlier than W - p after the newest state the probe had when it sent that command.
    """
    from usv_msgs_py.qos import ANALYSIS_QOS

    _, Wrench, WrenchStamped, Odometry, _ = _msgs()
    COMMAND_QOS, _, ODOMETRY_QOS, _ = _qos()
    env = ros_env(49, tmp_path)
    watchdog, period = 1.0, 0.02
    with processes(env, tmp_path) as start, probe(env) as p:
        sim = start("simulator", node_command(
            SIMULATOR, "-p", "mode:=realtime", "-p", "odom_rate_hz:=50.0",
            "-p", f"watchdog_s:={watchdog}"))
        applied = p.record(WrenchStamped, "ground_truth/applied_wrench", ANALYSIS_QOS)
        odom = p.record(Odometry, "odom", ODOMETRY_QOS)
        cmd_pub = p.node.create_publisher(Wrench, "cmd_wrench", COMMAND_QOS)
        p.spin_until(lambda: cmd_pub.get_subscription_count() > 0 and len(applied) > 0, 30,
                     "the simulator", [sim])
        cmd = Wrench()
        cmd.force.x = 2.0
        deadline = time.monotonic() + 30
        while sum(m.wrench.force.x == 2.0 for m in applied) < 10:  # the thrust acts
            assert time.monotonic() < deadline, "the command never acted"
            cmd_pub.publish(cmd)
            p.spin_for(0.02)
        cmd.force.x = 3.0  # the last command, told apart by its value
        newest = _stamp(applied[-1])
        cmd_pub.publish(cmd)
        p.spin_until(lambda: any(m.wrench.force.x == 3.0 for m in applied)
                     and applied[-1].wrench.force.x == 0.0, 30, "the watchdog", [sim])
    acting = [i for i, m in enumerate(applied) if m.wrench.force.x == 3.0]
    assert acting == list(range(acting[0], acting[-1] + 1))
    assert applied[acting[-1] + 1].wrench.force.x == 0.0  # zeroed right after
    span = _stamp(applied[acting[-1]]) - _stamp(applied[acting[0]])
    assert span <= watchdog + period + 1e-6  # the last command acted no longer than that
    assert _stamp(applied[acting[-1] + 1]) - newest >= watchdog - period - 1e-6  # nor shorter
    assert odom[-1].twist.twist.linear.x > 0.0  # the thrust did act before
    assert "zero thrust" in sim.text()


def test_lockstep_simulator_gives_up_on_a_silent_recorder(tmp_path: Path) -> None:
    """Backpressure on a recorder that stopped writing: bounded, then the loop runs on.

    The probe is the commander (one zero wrench per state) and plays a recorder whose
    ``usv_recorder/progress`` stays at 0 (it hung after its first message). With
    ``max_recorder_lag`` 5 the simulator must hold the command that would put state 6 ahead;
    after ``recorder_timeout_s`` (1 s of wall time without progress) it must say so and step
    on: the states go past 1 s of simulated time (100 steps), which without the timeout they
    never would. Nothing here is judged by how long anything took.
    """
    from std_msgs.msg import UInt64

    from usv_control.nodes.recorder import PROGRESS_QOS

    _, Wrench, _, Odometry, _ = _msgs()
    COMMAND_QOS, _, ODOMETRY_QOS, _ = _qos()
    env = ros_env(88, tmp_path)
    with processes(env, tmp_path) as start, probe(env) as p:
        progress = p.node.create_publisher(UInt64, "usv_recorder/progress", PROGRESS_QOS)
        cmd_pub = p.node.create_publisher(Wrench, "cmd_wrench", COMMAND_QOS)
        stamps: list[float] = []

        def on_odom(msg) -> None:
            t = _stamp(msg)
            if not stamps or t > stamps[-1]:
                stamps.append(t)
                cmd_pub.publish(Wrench())  # lockstep: each new state gets its command

        p.node.create_subscription(Odometry, "odom", on_odom, ODOMETRY_QOS)
        sim = start("simulator", node_command(
            SIMULATOR, "-p", "mode:=lockstep", "-p", "odom_rate_hz:=100.0",
            "-p", "max_recorder_lag:=5", "-p", "recorder_timeout_s:=1.0",
            "-p", "watchdog_s:=30.0"))
        deadline = time.monotonic() + 60
        while not (stamps and stamps[-1] >= 1.0):  # generous: did it happen at all
            assert time.monotonic() < deadline, f"stuck at {stamps[-1:]} s"
            progress.publish(UInt64(data=0))
            p.spin_for(0.05)
            assert sim.proc.poll() is None, sim.text()[-2000:]
    assert "waiting for the recorder at t = 0.050 s" in sim.text()  # it held state 5's command
    assert stamps == sorted(stamps) and len(stamps) >= 100  # then stepped on, state by state
    assert "the recorder reported nothing for 1 s" in sim.text()
    assert "Traceback" not in sim.text()


# ---------------------------------------------------- simulator restart, namespaces


def test_controller_resumes_after_simulator_restart_in_a_namespace(tmp_path: Path) -> None:
    DiagnosticArray, Wrench, _, _, _ = _msgs()
    COMMAND_QOS, DIAGNOSTICS_QOS, _, _ = _qos()
    env = ros_env(26, tmp_path)
    ns = ["-r", "__ns:=/usv1"]
    sim_args = [*ns, "-p", "mode:=realtime", "-p", "odom_rate_hz:=50.0"]
    with processes(env, tmp_path) as start, probe(env) as p:
        traj = start("trajectory", node_command(TRAJECTORY, *ns))
        # in a namespace the file's top-level sections do not apply (rcl matches them to
        # /usv_controller): every setting the test relies on is given here
        ctl = start("controller", node_command(
            CONTROLLER, *ns, "-p", "rate_hz:=50.0", "-p", "input_timeout_s:=0.3",
            "-p", "diagnostics_period_s:=0.1", "-p", "autostart:=true"))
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
            return p.call(setter, req, "set_parameters", [ctl]).results[0]

        def get_gain(name: str) -> float:
            return p.call(getter, GetParameters.Request(names=[name]), "get_parameters",
                          [ctl]).values[0].double_value

        refused = set_gain("ftfosmc.alpha_s", -1.0)
        assert not refused.successful and "alpha_s" in refused.reason
        assert get_gain("ftfosmc.alpha_s") == pytest.approx(0.2)
        accepted = set_gain("ftfosmc.alpha_s", 0.3)
        assert accepted.successful, accepted.reason
        assert get_gain("ftfosmc.alpha_s") == pytest.approx(0.3)
        read_only = set_gain("rate_hz", 50.0)
        assert not read_only.successful


def test_a_missing_achieved_wrench_is_waited_for_a_bounded_time(tmp_path: Path) -> None:
    """Lockstep with achieved-wrench feedback, and an allocator that never answers.

    The probe has a publisher on ``allocator/achieved_wrench`` (the controller's start gate
    wants one) but sends nothing on it. The controller answers state 0; state 1 must wait for
    the achieved wrench of command 0, and after ``achieved_wrench_timeout_s`` without it step
    anyway,
    counting ``achieved_timeouts`` and warning: the loop never hangs on a dead allocator.
    """
    _, _, WrenchStamped, _, _ = _msgs()
    COMMAND_QOS, _, _, _ = _qos()
    with controller_harness(89, tmp_path, "-p", "trigger:=odometry", "-p", "rate_hz:=50.0",
                            "-p", "achieved_wrench_feedback:=true", "-p",
                            "achieved_wrench_timeout_s:=0.5", "-p",
                            "diagnostics_period_s:=0.05",
                            "-p", "min_command_subscribers:=1") as harness:
        p, ctl, cmds, diags, odom_pub, path_pub = harness
        achieved_pub = p.node.create_publisher(WrenchStamped, "allocator/achieved_wrench",
                                               COMMAND_QOS)
        path_pub.publish(_path(p, 0.0, 60.0))
        p.spin_until(lambda: "reference path" in ctl.text(), 30, "the path", [ctl])
        p.spin_until(lambda: achieved_pub.get_subscription_count() > 0, 30,
                     "the achieved-wrench subscription", [ctl])
        _pass_start_gate(p, ctl, diags, odom_pub, 100.0)
        n = len(cmds)
        odom_pub.publish(_odom(p, 0.0, (0.05, 0.0, 0.0)))
        p.spin_until(lambda: len(cmds) > n, 30, "the command for state 0", [ctl])
        odom_pub.publish(_odom(p, 0.02, (0.05, 0.0, 0.0)))
        p.spin_until(lambda: len(cmds) > n + 1, 30, "the command for state 1", [ctl])
        p.spin_until(lambda: _counter(diags, "achieved_timeouts") == 1, 30,
                     "the timeout counted", [ctl])
        assert _counter(diags, "deferred_steps") == 1 and _counter(diags, "steps") == 2
    assert "no achieved wrench for the last command" in ctl.text()


def test_odometry_trigger_answers_each_state_once(tmp_path: Path) -> None:
    with controller_harness(50, tmp_path, "-p", "trigger:=odometry",
                            "-p", "diagnostics_period_s:=0.05",
                            "-p", "min_command_subscribers:=1") as harness:
        p, ctl, cmds, diags, odom_pub, path_pub = harness
        path_pub.publish(_path(p, 0.0, 10.0))
        p.spin_until(lambda: "reference path" in ctl.text(), 30, "the path", [ctl])
        _pass_start_gate(p, ctl, diags, odom_pub, 100.0)  # after the path
        duplicates = 0
        for k, repeats in enumerate((3, 1, 2)):  # states 0, 1 ms, 2 ms, some sent again
            for r in range(repeats):
                # each message is seen before the next is sent (keep-last 1 subscription)
                n = len(cmds)
                odom_pub.publish(_odom(p, k * 1e-3, (0.05, 0.0, 0.0)))
                if r == 0:  # a new state: one command
                    p.spin_until(lambda n=n: len(cmds) > n, 30, f"the command for {k}", [ctl])
                else:  # the same state again: counted, not answered
                    duplicates += 1
                    p.spin_until(lambda d=duplicates: _counter(diags, "duplicate_odometry")
                                 == d, 30, f"duplicate {duplicates} counted", [ctl])
        p.spin_until(lambda: _counter(diags, "steps") == 3, 30, "three steps reported", [ctl])
        assert _counter(diags, "duplicate_odometry") == 3
        assert len(cmds) == 3  # one command per distinct state


def test_realtime_configuration_tracks(tmp_path: Path) -> None:
    """The realtime configuration tracks the reference, judged in simulated time (stamps).

    However slowly this machine runs the realtime simulator, its states are whole 10 ms
    periods apart in simulated time; the claim is about the error after 7 s of simulated
    time, not about how many messages arrived in a wall-clock window. The offline twin of
    this configuration (same start, gains, limits and disturbance, no transport) settles in
    the 1 cm band at 3.96 s and stays under 3.3 mm after it; realtime adds what the wall
    clock does: commands arrive a scheduling delay late and a tick may integrate under the
    previous one (the reference starts with the simulated time, so start-up takes nothing; a
    late tick lets simulated time slip, max_catch_up_periods 1, instead of integrating several
    periods under one command). So the bound leaves it 3 s more and asks only that it converged
    and stayed converged: 2 cm after 7 s, 7 times below the start error (a loaded full suite
    measured 10.5 mm at 7 s, an idle machine under 1 cm).
    """
    from geometry_msgs.msg import Vector3Stamped, WrenchStamped

    from usv_msgs_py.qos import ANALYSIS_QOS

    env = ros_env(51, tmp_path)
    cfg = REPO / "config" / "realtime.yaml"
    with processes(env, tmp_path) as start, probe(env) as p:
        errors = p.record(Vector3Stamped, "controller/tracking_error", ANALYSIS_QOS)
        for topic in ("sliding_surface", "uncertainty_estimate"):
            p.record(Vector3Stamped, f"controller/{topic}", ANALYSIS_QOS)
        commands = p.record(WrenchStamped, "controller/command", ANALYSIS_QOS)
        # the controller's first command waits for these subscriptions: no sample is missed;
        # the simulator owns time (/clock, stamps from 0 once the controller is matched) and
        # the reference starts at its t = 0, so how long the processes took to start does not
        # shift the reference against the vessel
        extra = {CONTROLLER: ("-p", "min_diagnostics_subscribers:=1"),
                 SIMULATOR: ("-p", "publish_clock:=true", "-p", "min_command_publishers:=1",
                             "-p", "max_catch_up_periods:=1"),
                 TRAJECTORY: ("-p", "use_sim_time:=true", "-p", "start_at_now:=false",
                              "-p", "start_time_s:=0.0", "-p", "republish_period_s:=0.0")}
        nodes = [start(n, node_command(m, *extra[m], params_file=cfg))
                 for n, m in (("trajectory", TRAJECTORY), ("controller", CONTROLLER),
                              ("simulator", SIMULATOR))]
        p.spin_until(lambda: len(errors) > 1 and _stamp(errors[-1]) - _stamp(errors[0]) >= 8.0,
                     160, "8 s of simulated realtime control", nodes)

    def planar(m) -> float:
        return math.hypot(m.vector.x, m.vector.y)

    ns = np.array([m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec for m in errors])
    steps = np.diff(ns) / 10_000_000  # in control periods (100 Hz)
    assert np.all(np.round(steps) >= 1) and np.allclose(steps, np.round(steps), atol=1e-4)
    assert planar(errors[0]) > 0.1  # starts off the path (origin 0.1, 0.1)
    last = [planar(m) for m, t in zip(errors, ns) if t - ns[0] >= 7_000_000_000]
    assert len(last) > 0 and max(last) < 0.02  # converged, and held it
    # the defaults' force limits (config/realtime.yaml sets none): never beyond them
    assert_within_limits([(m.wrench.force.x, m.wrench.force.y, m.wrench.torque.z)
                          for m in commands], (2.0, 2.0, 1.5))


# ------------------------------------------------------------------ stopping by signal

RECORDER = "usv_control.nodes.recorder"
_STOP_DOMAINS = {"simulator": 41, "controller": 42, "trajectory": 43, "recorder": 44}


@pytest.mark.parametrize("signame", ["SIGINT", "SIGTERM"])
@pytest.mark.parametrize("node", list(_STOP_DOMAINS))
def test_node_stops_cleanly_on_signal(tmp_path: Path, node: str, signame: str) -> None:
    """Each node, started alone with its defaults and busy, exits 0 without a traceback.

    The simulator integrates and publishes odometry (realtime timer), the controller runs its
    1 kHz timer publishing zero thrust (no odometry yet), the trajectory node has published
    its path, the recorder is recording a stream that goes on while it is stopped.
    """
    import signal

    from rclpy.duration import Duration

    from usv_msgs_py.qos import COMMAND_PUBLISHER_QOS

    _, Wrench, _, Odometry, Path_ = _msgs()
    COMMAND_QOS, _, ODOMETRY_QOS, PATH_QOS = _qos()
    env = ros_env(_STOP_DOMAINS[node], tmp_path)
    bag = tmp_path / "bag"
    args = {"recorder": ("-p", f"output:={bag}", "-p", "topics:=[/cmd_wrench]"),
            "controller": ("-p", "autostart:=true")}.get(node, ())  # active: the busy state
    module = {"simulator": SIMULATOR, "controller": CONTROLLER, "trajectory": TRAJECTORY,
              "recorder": RECORDER}[node]
    with processes(env, tmp_path) as start, probe(env) as p:
        # SIGINT inherited as ignored (CI, nohup): the node must install its own handler
        proc = start(node, with_sigint_ignored(node_command(module, *args, params_file=None)))
        name = f"usv_{node}"
        p.spin_until(lambda: name in p.node.get_node_names(), 30, f"{name} in the graph",
                     [proc])
        sent = 0
        if node == "simulator":
            odom = p.record(Odometry, "odom", ODOMETRY_QOS)
            p.spin_until(lambda: len(odom) >= 5, 30, "odometry", [proc])
        elif node == "controller":
            cmds = p.record(Wrench, "cmd_wrench", COMMAND_QOS)
            p.spin_until(lambda: len(cmds) >= 5, 30, "zero-thrust commands", [proc])
            assert all(np.all(_tau(w) == 0) for w in cmds)
        elif node == "trajectory":
            paths = p.record(Path_, "reference_path", PATH_QOS)
            p.spin_until(lambda: len(paths) == 1, 30, "the reference path", [proc])
        else:
            pub = p.node.create_publisher(Wrench, "cmd_wrench", COMMAND_PUBLISHER_QOS)
            p.spin_until(lambda: pub.get_subscription_count() > 0, 30,
                         "the recorder's subscription", [proc])
            for _ in range(50):
                pub.publish(Wrench())
                sent += 1
            assert pub.wait_for_all_acked(Duration(seconds=30))  # all 50 reached the recorder
        proc.proc.send_signal(getattr(signal, signame))
        deadline = time.monotonic() + 60
        while proc.proc.poll() is None and time.monotonic() < deadline:
            if node == "recorder":  # still recording while it stops
                pub.publish(Wrench())
                sent += 1
            p.spin_for(0.01)
        code = proc.stop(signal.SIGKILL)  # only acts if it is still running
    text = proc.text()
    assert code == 0, text
    assert "Traceback" not in text, text
    if node == "recorder":
        summary = re.search(r"^\s+/cmd_wrench\s+(\d+)\s", text, re.MULTILINE)
        assert summary, text
        assert 50 <= int(summary.group(1)) <= sent, text
        assert (bag / "metadata.yaml").is_file()
    else:
        assert f"{signame}: stopping" in text, text  # stopped by its own handler
