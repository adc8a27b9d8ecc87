"""Arming as ROS 2 does it: the controller as a managed (lifecycle) node, over DDS.

Real processes, each test on its own domain (55-58, 81), localhost discovery. The probe
feeds valid odometry and a path the whole time, so "no command" means the lifecycle held it
back, not missing inputs. Silence is judged against the controller's own diagnostics
reports (each a window of its timers having run), never against a fixed sleep.
"""

from __future__ import annotations

import re
import signal
import subprocess
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest
from rostest import REPO, SCENARIO, diagnostics_values, node_command, probe, processes, ros_env

from usv_control.apps.lifecycle import LifecycleClient, LifecycleError

CONTROLLER = "usv_control.nodes.controller"
RATE_HZ = 100.0
#: The controller at 100 Hz from the paper scenario, left unconfigured (no autostart).
MANAGED = ("-p", "autostart:=false", "-p", f"rate_hz:={RATE_HZ}", "-p",
           "diagnostics_period_s:=0.05", "-p", "diagnostics_decimation:=1")


def _tau(w) -> np.ndarray:
    return np.array([w.force.x, w.force.y, w.torque.z])


def _stamp(msg) -> float:
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


class _Feed:
    """Probe side of a controller: odometry at 100 Hz and a path, recorded outputs."""

    def __init__(self, p, ctl) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import Vector3Stamped, Wrench, WrenchStamped
        from lifecycle_msgs.msg import TransitionEvent
        from nav_msgs.msg import Odometry
        from nav_msgs.msg import Path as PathMsg

        from usv_control.control.trajectories import Circle, sample_poses
        from usv_msgs_py.odometry import odometry_from_state
        from usv_msgs_py.path import path_from_reference
        from usv_msgs_py.qos import (
            ANALYSIS_QOS,
            COMMAND_QOS,
            DIAGNOSTICS_QOS,
            ODOMETRY_QOS,
            PATH_QOS,
            publisher_profile,
        )

        self.p, self.ctl = p, ctl
        self.cmds = p.record(Wrench, "cmd_wrench", publisher_profile(COMMAND_QOS))
        self.stamped = p.record(WrenchStamped, "controller/command", ANALYSIS_QOS)
        self.estimates = p.record(Vector3Stamped, "controller/uncertainty_estimate",
                                  ANALYSIS_QOS)
        self.diags = p.record(DiagnosticArray, "/diagnostics", DIAGNOSTICS_QOS)
        self.events = p.record(TransitionEvent, "/usv_controller/transition_event", 10)
        self.odom_pub = p.node.create_publisher(Odometry, "odom", ODOMETRY_QOS)
        self.path_pub = p.node.create_publisher(PathMsg, "reference_path", PATH_QOS)
        now = self.now()
        s, poses = sample_poses(Circle(), 0.0, 120.0, 0.05)
        self.path_pub.publish(path_from_reference(s + now - 1.0, poses, "odom"))
        start = np.array([0.1, 0.1, 0.0])
        self.odom_pub_timer = p.node.create_timer(1.0 / RATE_HZ, lambda: self.odom_pub.publish(
            odometry_from_state(start, np.zeros(3), self.now())))
        self.client = LifecycleClient(30.0, node=p.node,
                                      spin_once=lambda t: p.executor.spin_once(timeout_sec=t))

    def matched(self) -> bool:
        """Every output of the controller this probe records has met its publisher."""
        wanted = {"/cmd_wrench", "/controller/command", "/controller/uncertainty_estimate"}
        return all(sub.get_publisher_count() > 0 for sub in self.p.node.subscriptions
                   if sub.topic_name in wanted)

    def now(self) -> float:
        return self.p.node.get_clock().now().nanoseconds * 1e-9

    def values(self) -> dict[str, str]:
        return diagnostics_values(self.diags, "usv_controller")

    def reports(self, state: str, count: int) -> None:
        """Wait for ``count`` further diagnostics reports in lifecycle ``state``."""
        def seen() -> int:
            return sum(1 for a in self.diags for st in a.status if "usv_controller" in st.name
                       and any(kv.key == "lifecycle_state" and kv.value == state
                               for kv in st.values))
        target = seen() + count
        self.p.spin_until(lambda: seen() >= target, 30, f"{count} reports in {state}",
                          [self.ctl])

    def set(self, transition: str) -> str:
        return self.client.change_state("/usv_controller", transition)


def test_no_thrust_until_activated_and_none_after_deactivation(tmp_path: Path) -> None:
    env = ros_env(55, tmp_path)
    with processes(env, tmp_path) as start, probe(env) as p:
        ctl = start("controller", node_command(CONTROLLER, *MANAGED))
        feed = _Feed(p, ctl)
        feed.reports("unconfigured", 3)
        assert feed.client.get_state("/usv_controller") == "unconfigured"
        assert feed.odom_pub.get_subscription_count() == 0  # nothing built before configure

        assert feed.set("configure") == "inactive"
        p.spin_until(lambda: "reference path" in ctl.text(), 30, "the path taken in", [ctl])
        p.spin_until(lambda: feed.odom_pub.get_subscription_count() == 1 and feed.matched(),
                     30, "the controller's topics", [ctl])
        feed.reports("inactive", 5)  # >= 0.25 s of 100 Hz control time with valid inputs
        assert feed.cmds == [] and feed.stamped == []  # configured, not armed: no command

        assert feed.set("activate") == "active"
        p.spin_until(lambda: any(np.any(_tau(w) != 0) for w in feed.cmds), 30,
                     "a non-zero command", [ctl])
        p.spin_until(lambda: feed.values().get("active_since_s", "n/a") != "n/a"
                     and len(feed.estimates) > 0, 30, "the activation time", [ctl])
        active_since = float(feed.values()["active_since_s"])
        first = _stamp(feed.stamped[0])
        assert 0.0 <= first - active_since <= 1.0 / RATE_HZ  # within one control period
        assert np.all(np.array([feed.estimates[0].vector.x, feed.estimates[0].vector.y,
                                feed.estimates[0].vector.z]) == 0.0)  # fresh RBF weights
        p.spin_until(lambda: len(feed.estimates) > 20, 30, "the estimator adapting", [ctl])
        assert abs(feed.estimates[-1].vector.x) > 0.0

        assert feed.set("deactivate") == "inactive"
        p.spin_until(lambda: np.all(_tau(feed.cmds[-1]) == 0), 30, "the zero command", [ctl])
        stopped_at = len(feed.cmds)
        feed.reports("inactive", 5)
        assert len(feed.cmds) == stopped_at  # silence after the one zero command
        assert np.any(_tau(feed.cmds[-2]) != 0)  # exactly one zero, the last
        n_est = len(feed.estimates)

        assert feed.set("activate") == "active"  # re-armed: memory starts afresh
        p.spin_until(lambda: len(feed.estimates) > n_est, 30, "estimates again", [ctl])
        again = feed.estimates[n_est]
        assert (again.vector.x, again.vector.y, again.vector.z) == (0.0, 0.0, 0.0)
        p.spin_until(lambda: feed.values().get("activations") == "2", 30,
                     "the second activation reported", [ctl])
        goals = [e.goal_state.label for e in feed.events]
        assert [g for g in goals if g in ("inactive", "active")] == \
            ["inactive", "active", "inactive", "active"]
        n = len(feed.cmds)
        assert ctl.stop(signal.SIGINT) == 0  # shutdown from active: zero thrust first
        p.spin_until(lambda: len(feed.cmds) > n and np.all(_tau(feed.cmds[-1]) == 0), 30,
                     "the zero command at shutdown")
        feed.client.close()
    assert "Traceback" not in ctl.text()


def test_configure_fails_on_a_bad_parameter_and_the_node_stays_unconfigured(
        tmp_path: Path) -> None:
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters

    env = ros_env(56, tmp_path)
    with processes(env, tmp_path) as start, probe(env) as p:
        ctl = start("controller", node_command(CONTROLLER, *MANAGED, "-p", "rate_hz:=-5.0"))
        cli = subprocess.run([sys.executable, "-m", "usv_control.apps.cli", "lifecycle", "set",
                              "/usv_controller", "configure"], cwd=REPO, env=env,
                             capture_output=True, text=True, timeout=120)
        assert cli.returncode == 1, cli.stdout + cli.stderr
        assert "configure failed" in cli.stderr and "unconfigured" in cli.stderr
        line = [x for x in ctl.text().splitlines() if "configure failed" in x]
        assert len(line) == 1 and re.search(r"rate_hz: value -5\.0 is out of range", line[0])
        client = LifecycleClient(30.0, node=p.node,
                                 spin_once=lambda t: p.executor.spin_once(timeout_sec=t))
        assert client.get_state("/usv_controller") == "unconfigured"
        with pytest.raises(LifecycleError, match="not possible in state unconfigured"):
            client.change_state("/usv_controller", "activate")

        setter = p.node.create_client(SetParameters, "/usv_controller/set_parameters")

        def set_rate(value: float):
            return p.call(setter, SetParameters.Request(parameters=[Parameter(
                name="rate_hz", value=ParameterValue(type=ParameterType.PARAMETER_DOUBLE,
                                                     double_value=value))]),
                "set_parameters", [ctl]).results[0]

        assert set_rate(50.0).successful  # unconfigured: the node settings may change
        assert client.change_state("/usv_controller", "configure") == "inactive"
        refused = set_rate(20.0)  # configured: read at configure, refused with the reason
        assert not refused.successful and "cleanup" in refused.reason
        assert "configured: rbf_ftfosmc at 50 Hz" in ctl.text()
        client.close()
        assert ctl.stop(signal.SIGTERM) == 0
    assert "Traceback" not in ctl.text()


@pytest.mark.parametrize("signame", ["SIGINT", "SIGTERM"])
@pytest.mark.parametrize(("state", "domain"), [("unconfigured", 57), ("inactive", 58)])
def test_signal_in_each_state_exits_zero(tmp_path: Path, state: str, domain: int,
                                         signame: str) -> None:
    """The active state is covered by the node signal test (autostart) and the first test."""
    env = ros_env(domain, tmp_path)
    with processes(env, tmp_path) as start, probe(env) as p:
        ctl = start("controller", node_command(CONTROLLER, *MANAGED))
        feed = _Feed(p, ctl)
        if state == "inactive":
            assert feed.set("configure") == "inactive"
        feed.reports(state, 3)
        feed.client.close()
        code = ctl.stop(getattr(signal, signame))
        assert feed.cmds == []  # never armed: not even a zero command
    assert code == 0, ctl.text()
    assert "Traceback" not in ctl.text()


@contextmanager
def _bringup(env: dict, tmp_path: Path, *args: str) -> Iterator[tuple[subprocess.Popen, Path]]:
    """``usv bringup SCENARIO *args`` as a process, its output in ``tmp_path/bringup.txt``.

    Yields ``(process, output file)``; at the end of the block SIGINT must stop it with exit
    code 0 (a process still running after a failure is killed).
    """
    out = tmp_path / "bringup.txt"
    with out.open("w") as sink:
        proc = subprocess.Popen(
            [sys.executable, "-m", "usv_control.apps.cli", "bringup", str(SCENARIO), *args,
             "--log-dir", str(tmp_path / "logs")],
            cwd=REPO, env=env, stdout=sink, stderr=subprocess.STDOUT)
    try:
        yield proc, out
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=120) == 0, out.read_text()
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()


def test_bringup_no_activate_leaves_the_controller_inactive(tmp_path: Path) -> None:
    """Bringup configures but does not arm: the vessel runs, no command is ever sent."""
    import time

    from geometry_msgs.msg import Wrench
    from nav_msgs.msg import Odometry

    from usv_control.bags.reader import read_bag
    from usv_msgs_py.qos import COMMAND_QOS, ODOMETRY_QOS

    env = ros_env(81, tmp_path)
    bag = tmp_path / "bag"
    with _bringup(env, tmp_path, "--domain", "81", "--no-activate", "--record", str(bag)) \
            as (proc, out):
        with probe(env) as p:
            odom = p.record(Odometry, "odom", ODOMETRY_QOS)
            cmds = p.record(Wrench, "cmd_wrench", COMMAND_QOS)
            deadline = time.monotonic() + 120
            while "is configured and inactive" not in out.read_text():
                assert proc.poll() is None and time.monotonic() < deadline, out.read_text()
                p.spin_for(0.1)
            n = len(odom)
            p.spin_until(lambda: len(odom) >= n + 300, 60, "300 states after configure")
            assert cmds == []  # configured, never armed: not one command
    text = out.read_text()
    assert "/usv_controller: configure -> inactive" in text
    assert "usv lifecycle set /usv_controller activate" in text
    assert "ros2 lifecycle set /usv_controller activate" in text
    data = read_bag(bag)
    # the vessel ran (discovery decides when the recorder's reader matched: not how many)
    assert len(data["/odom"]) > 0
    assert data.get("/cmd_wrench", []) == []  # ... and never commanded


def _offline_commands(states: list, path_msg, achieved_of, law_values: dict) -> np.ndarray:
    """The commands the node should send: the core law and guard, stepped by hand.

    ``states``: the Odometry messages sent; ``achieved_of(tau)``: the achieved wrench fed
    back after each command (before the next step, as the node's lockstep feedback orders it).
    """
    from usv_control.config.nodes import controller_node_param_specs
    from usv_control.control.command_guard import CommandGuard
    from usv_control.control.controllers import controller_config, make_controller
    from usv_control.control.trajectories import SampledReference
    from usv_control.nodes.controller import _NODE_KEYS
    from usv_msgs_py.odometry import state_from_odometry
    from usv_msgs_py.path import reference_from_path

    values = {sp.name: sp.default for sp in controller_node_param_specs()} | law_values
    cfg = controller_config({k: v for k, v in values.items() if k not in _NODE_KEYS})
    law = make_controller(cfg, 1.0 / RATE_HZ)
    guard = CommandGuard(cfg.common.saturation, values["command_bound"],
                         values["absurd_factor"])
    reference = SampledReference(*reference_from_path(path_msg))
    out = []
    for msg in states:
        eta, nu, t = state_from_odometry(msg)
        ref = reference.sample(t)
        tau = law.step(t, eta, nu, ref.x_r, ref.x_r_dot, ref.x_r_ddot)
        tau = guard.check(tau, law.state.tau_unsaturated).tau
        out.append(tau)
        law.feed_achieved(achieved_of(tau))
    return np.array(out)


def test_achieved_wrench_feeds_the_anti_windup(tmp_path: Path) -> None:
    """Each achieved wrench reaches the law, in order: the node's commands are the core law's
    stepped by hand with the same states and feedback, and a feedback that shows a deficit
    (half of each command delivered) changes them; a NaN one is refused and counted.

    The probe plays vessel and allocator in lockstep: state k, the node's command k, the
    achieved wrench k, then state k + 1 (the node waits for the achieved wrench before
    stepping, so the order holds whatever DDS does across topics).
    """
    from geometry_msgs.msg import Wrench, WrenchStamped
    from nav_msgs.msg import Odometry
    from nav_msgs.msg import Path as PathMsg

    from usv_control.apps.lifecycle import LifecycleClient
    from usv_control.control.trajectories import Circle, sample_poses
    from usv_msgs_py.odometry import odometry_from_state
    from usv_msgs_py.path import path_from_reference
    from usv_msgs_py.qos import COMMAND_QOS, ODOMETRY_QOS, PATH_QOS, publisher_profile
    from usv_msgs_py.wrench import tau_from_wrench, wrench_stamped_from_tau

    law_values = {"controller": "rbf_ftfosmc", "anti_windup": "back_calculation"}
    t0, steps = 100.0, 60
    s_ref, poses = sample_poses(Circle(), 0.0, 60.0, 0.05)
    path_msg = path_from_reference(s_ref + t0 - 1.0, poses, "odom")
    # states near the start of the circle, moving a little: no physics needed, only inputs
    states = [odometry_from_state(np.array([0.1 + 0.002 * k, 0.1 - 0.001 * k, 0.01 * k]),
                                  np.array([0.05, 0.01, 0.02]), t0 + k / RATE_HZ)
              for k in range(steps)]
    feedbacks = {"met": lambda tau: tau, "half": lambda tau: 0.5 * tau}
    env = ros_env(59, tmp_path)
    with processes(env, tmp_path) as start, probe(env) as p:
        ctl = start("controller", node_command(
            CONTROLLER, *MANAGED, "-p", "trigger:=odometry", "-p",
            "achieved_wrench_feedback:=true", "-p", "min_command_subscribers:=1",
            *(a for k, v in law_values.items() for a in ("-p", f"{k}:={v}")),
            params_file=None))  # the node's defaults: the offline law takes them too
        feed = _Feed.__new__(_Feed)  # only its lifecycle and diagnostics helpers
        from diagnostic_msgs.msg import DiagnosticArray

        from usv_msgs_py.qos import DIAGNOSTICS_QOS
        feed.p, feed.ctl = p, ctl
        feed.diags = p.record(DiagnosticArray, "/diagnostics", DIAGNOSTICS_QOS)
        feed.client = LifecycleClient(30.0, node=p.node,
                                      spin_once=lambda t: p.executor.spin_once(timeout_sec=t))
        cmds = p.record(Wrench, "cmd_wrench", publisher_profile(COMMAND_QOS))
        odom_pub = p.node.create_publisher(Odometry, "odom", ODOMETRY_QOS)
        path_pub = p.node.create_publisher(PathMsg, "reference_path", PATH_QOS)
        achieved = p.node.create_publisher(WrenchStamped, "allocator/achieved_wrench",
                                           COMMAND_QOS)
        path_pub.publish(path_msg)
        sent: dict[str, np.ndarray] = {}
        for run, (name, feedback) in enumerate(feedbacks.items()):
            assert feed.set("configure") == "inactive"  # a fresh law each time
            assert feed.set("activate") == "active"
            # the latched path taken in again (cleanup forgot it), the inputs matched
            p.spin_until(lambda run=run: odom_pub.get_subscription_count() == 1
                         and achieved.get_subscription_count() == 1
                         and int(feed.values().get("paths", 0)) == run + 1, 30,
                         "the path and the inputs", [ctl])
            first = len(cmds)
            for k, msg in enumerate(states):
                odom_pub.publish(msg)
                p.spin_until(lambda n=first + k: len(cmds) > n, 30, f"command {k}", [ctl])
                tau = tau_from_wrench(cmds[-1])  # body FRD
                achieved.publish(wrench_stamped_from_tau(feedback(tau), _stamp(msg)))
            sent[name] = np.array([tau_from_wrench(w) for w in cmds[first:]])
            p.spin_until(lambda run=run: int(feed.values().get("achieved_wrenches", 0))
                         == (run + 1) * steps, 30,
                         "every achieved wrench counted", [ctl])
            assert int(feed.values()["achieved_timeouts"]) == 0
            assert int(feed.values()["fallback_steps"]) == 0  # every command is the law's
            if name == "half":
                bad = wrench_stamped_from_tau(np.zeros(3), t0)
                bad.wrench.force.x = float("nan")
                achieved.publish(bad)
                p.spin_until(lambda: feed.values().get("invalid_achieved") == "1", 30,
                             "the NaN achieved wrench counted", [ctl])
            assert feed.set("deactivate") == "inactive"
            assert feed.set("cleanup") == "unconfigured"
        feed.client.close()
        assert ctl.stop(signal.SIGINT) == 0
    assert "Traceback" not in ctl.text()
    for name, feedback in feedbacks.items():
        want = _offline_commands(states, path_msg, feedback, law_values)
        assert sent[name].shape == want.shape == (steps, 3)
        np.testing.assert_allclose(sent[name], want, rtol=1e-9, atol=1e-12, err_msg=name)
    # and the feedback mattered: the deficit moved the commands (a node that dropped it
    # would send the "met" commands both times)
    assert np.abs(sent["half"] - sent["met"]).max() > 1e-3


def test_bringup_for_a_real_vessel_in_a_namespace(tmp_path: Path) -> None:
    """``usv bringup --namespace /usv1 --no-simulator --no-activate``: the stack a real vessel
    runs, every node under /usv1 and no simulator; the probe plays the vessel's driver on
    /usv1/odom. ``usv lifecycle get`` says inactive, ``usv lifecycle list`` offers activate,
    nothing is commanded until ``usv lifecycle set ... activate``, then commands come."""
    from geometry_msgs.msg import Wrench
    from nav_msgs.msg import Odometry

    from usv_msgs_py.odometry import odometry_from_state
    from usv_msgs_py.qos import COMMAND_QOS, ODOMETRY_PUBLISHER_QOS, publisher_profile

    env = ros_env(98, tmp_path)

    def lifecycle(*args: str) -> subprocess.CompletedProcess:
        return subprocess.run([sys.executable, "-m", "usv_control.apps.cli", "lifecycle",
                               *args], cwd=REPO, env=env, capture_output=True, text=True,
                              timeout=120)
    with _bringup(env, tmp_path, "--domain", "98", "--namespace", "/usv1", "--no-simulator",
                  "--no-activate") as (proc, out):
        with probe(env) as p:
            cmds = p.record(Wrench, "/usv1/cmd_wrench", publisher_profile(COMMAND_QOS))
            odom_pub = p.node.create_publisher(Odometry, "/usv1/odom", ODOMETRY_PUBLISHER_QOS)
            p.spin_until(lambda: "is configured and inactive" in out.read_text()
                         or proc.poll() is not None, 120, "the stack configured")
            assert proc.poll() is None, out.read_text()
            def graph() -> set[str]:
                return {f"{ns.rstrip('/')}/{n}" for n, ns in
                        p.node.get_node_names_and_namespaces()}
            p.spin_until(lambda: {"/usv1/usv_controller", "/usv1/usv_trajectory"} <= graph(),
                         60, "the stack's nodes in this probe's graph")
            nodes = graph()
            assert not any("usv_simulator" in n for n in nodes), nodes
            assert not any(n.startswith("/usv_") for n in nodes), nodes  # all namespaced
            got = lifecycle("get", "/usv1/usv_controller")
            assert got.returncode == 0 and got.stdout.strip() == "inactive", got
            offered = lifecycle("list", "/usv1/usv_controller")
            assert offered.returncode == 0 and "activate" in offered.stdout \
                and "cleanup" in offered.stdout, offered

            k = [0]

            def drive() -> None:  # the vessel's driver: a state every call, stamped anew
                k[0] += 1
                odom_pub.publish(odometry_from_state(np.array([0.1, 0.1, 0.0]), np.zeros(3),
                                                     p.node.get_clock().now().nanoseconds
                                                     * 1e-9))
            p.spin_until(lambda: odom_pub.get_subscription_count() >= 1, 30,
                         "the controller on /usv1/odom")
            for _ in range(30):
                drive()
                p.spin_for(0.01)  # pacing only
            assert cmds == []  # configured, not armed
            armed = lifecycle("set", "/usv1/usv_controller", "activate")
            assert armed.returncode == 0, armed
            assert lifecycle("get", "/usv1/usv_controller").stdout.strip() == "active"

            def commanded() -> bool:
                drive()
                p.spin_for(0.01)
                return len(cmds) >= 5
            p.spin_until(commanded, 60, "commands on /usv1/cmd_wrench")
    assert "Traceback" not in out.read_text()
