"""The thrust allocator and the simulator's actuator input mode over DDS.

Real processes on domains 100 and 101 (localhost discovery): ``usv_simulator`` in lockstep
with ``input_mode: actuators`` and ``usv_allocator``; this test's probe plays the controller,
answering each new state with a wrench request. Lockstep makes every step one round trip
probe -> allocator -> simulator, so what the vessel did is read off message stamps and counts;
silence is judged against the allocator's own diagnostics reports, never a sleep.

The feasibility check needs a vessel whose surge speed hardly changes (the thrust depends on
it, and the servos lag their commands by their time constant): the hull starts at
u = 0.1 m/s with the request ``X`` equal to its drag there, so after the servo transient the
applied wrench equals the request to 1e-7 relative (the same run offline: 1.0e-7).
"""

from __future__ import annotations

import signal
import subprocess
from pathlib import Path

import numpy as np
from rostest import REPO, diagnostics_values, node_command, probe, processes, ros_env

from usv_sim.actuators import CS2_ACTUATORS, CyberShip2Actuators
from usv_sim.parameters import parameter_set

SIM = "usv_control.nodes.simulator"
ALLOCATOR = "usv_control.nodes.allocator"
U0 = 0.1  # initial surge speed [m/s]
_P = parameter_set("B_completed")
DRAG = -(_P.X_u * U0 + _P.X_uu * U0 * U0 + _P.X_uuu * U0 ** 3)  # [N] at U0, about 0.0914
STEADY = np.array([DRAG, 0.0, 0.0])  # body FRD
SETTLED = 50  # consecutive states within the tolerance that count as settled
RATE_WINDOW = 0.01
WATCHDOG_S = 5.0  # [s] wall; long, so that a slow probe never trips it in the lockstep phases
INPUT_TIMEOUT_S = 0.5  # [s] wall, the allocator's, in its own phase only


def _stamp(msg) -> float:
    return msg.header.stamp.sec + 1e-9 * msg.header.stamp.nanosec


class _Loop:
    """The probe as the controller of a lockstep simulation, plus what it records."""

    def __init__(self, p, procs) -> None:
        from diagnostic_msgs.msg import DiagnosticArray
        from geometry_msgs.msg import Wrench, WrenchStamped
        from nav_msgs.msg import Odometry
        from sensor_msgs.msg import JointState

        from usv_control.apps.lifecycle import LifecycleClient
        from usv_msgs_py.qos import (
            ANALYSIS_QOS,
            COMMAND_QOS,
            DIAGNOSTICS_QOS,
            ODOMETRY_QOS,
            publisher_profile,
        )
        from usv_msgs_py.wrench import wrench_from_tau

        self.p, self.procs = p, procs
        self._wrench, self._Wrench = wrench_from_tau, Wrench
        self.commands = p.record(JointState, "actuator_commands",
                                 publisher_profile(COMMAND_QOS))
        self.states = p.record(JointState, "actuator_states", ODOMETRY_QOS)
        self.applied = p.record(WrenchStamped, "ground_truth/applied_wrench", ANALYSIS_QOS)
        self.achieved = p.record(WrenchStamped, "allocator/achieved_wrench",
                                 publisher_profile(COMMAND_QOS))
        self.diags = p.record(DiagnosticArray, "/diagnostics", DIAGNOSTICS_QOS)
        self.odom: list = []
        p.node.create_subscription(Odometry, "odom", self._on_odom, ODOMETRY_QOS)
        self.wrench_pub = p.node.create_publisher(Wrench, "cmd_wrench",
                                                  publisher_profile(COMMAND_QOS))
        self.direct_pub = p.node.create_publisher(JointState, "actuator_commands",
                                                  publisher_profile(COMMAND_QOS))
        self.client = LifecycleClient(30.0, node=p.node,
                                      spin_once=lambda t: p.executor.spin_once(timeout_sec=t))
        self.queue: list[np.ndarray] = []  # requests to send before ``request``
        self.request: np.ndarray | None = None  # answer each new state with this (None: mute)
        self.every_state = False  # also answer re-published states (the inactive check)
        self.until_stepped = False  # answer every state until the vessel stepped once
        self.answered: float | None = None
        self.sent: list[tuple[float, np.ndarray]] = []  # (state stamp, request) answered

    def _on_odom(self, msg) -> None:
        self.odom.append(msg)
        stamp = _stamp(msg)
        if self.until_stepped and stamp > 0.0:
            self.until_stepped = self.every_state = False
        if self.request is None or (stamp == self.answered and not self.every_state):
            return
        tau = self.queue.pop(0) if self.queue else self.request
        self.answered = stamp
        self.sent.append((stamp, tau))
        w = self._Wrench()  # wrench_from_tau refuses non-finite values: build it by hand
        w.force.x, w.force.y, w.torque.z = float(tau[0]), float(-tau[1]), float(-tau[2])
        self.wrench_pub.publish(w)

    def until(self, cond, what: str, timeout: float = 30.0) -> None:
        self.p.spin_until(cond, timeout, what, self.procs)

    def values(self) -> dict[str, str]:
        return diagnostics_values(self.diags, "usv_allocator")

    def reports(self, state: str, count: int) -> None:
        """Wait for ``count`` further allocator diagnostics reports in lifecycle ``state``."""
        def seen() -> int:
            return sum(1 for a in self.diags for st in a.status if "usv_allocator" in st.name
                       and any(kv.key == "lifecycle_state" and kv.value == state
                               for kv in st.values))
        target = seen() + count
        self.until(lambda: seen() >= target, f"{count} reports in {state}")

    def counter(self, key: str) -> int:
        return int(self.values().get(key, "-1"))

    def set(self, transition: str) -> str:
        return self.client.change_state("/usv_allocator", transition)


def _cmd(msg) -> np.ndarray:
    from usv_msgs_py.joint_state import actuators_from_joint_state

    return actuators_from_joint_state(msg)[0]


def _tau(msg) -> np.ndarray:
    from usv_msgs_py.wrench import tau_from_wrench_stamped

    return tau_from_wrench_stamped(msg)[0]


def _rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.linalg.norm(a - b) / np.linalg.norm(b))


def _settled_since(loop: _Loop, start: float, target: np.ndarray, tol: float) -> float | None:
    """Stamp from which ``SETTLED`` consecutive applied wrenches (stamp >= ``start``) are
    within ``tol`` relative of ``target``, or None."""
    run = 0
    for msg in loop.applied:
        t = _stamp(msg)
        if t < start:
            continue
        run = run + 1 if _rel(_tau(msg), target) <= tol else 0
        if run == SETTLED:
            return t
    return None


def _check_rates(commands: list) -> None:
    """Each command within ``rate * max(stamp gap, rate window)`` of the previous one."""
    rates = CS2_ACTUATORS.rates
    for a, b in zip(commands, commands[1:]):
        gap = max(_stamp(b) - _stamp(a), RATE_WINDOW)
        assert np.all(np.abs(_cmd(b) - _cmd(a)) <= rates * gap * (1 + 1e-6) + 1e-9), (a, b)


def test_allocator_drives_the_actuated_simulator(tmp_path: Path) -> None:
    from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
    from rcl_interfaces.srv import SetParameters

    from usv_msgs_py.joint_state import joint_state_from_actuators

    env = ros_env(100, tmp_path)
    model = CyberShip2Actuators()
    n_max = CS2_ACTUATORS.n_main_max
    with processes(env, tmp_path) as start, probe(env) as p:
        sim = start("simulator", node_command(
            SIM, "-p", "mode:=lockstep", "-p", "input_mode:=actuators", "-p",
            "disturbance_scale:=0.0", "-p", f"initial_velocity:=[{U0}, 0.0, 0.0]", "-p",
            f"watchdog_s:={WATCHDOG_S}", "-p", "progress_period_s:=0.0", params_file=None))
        # the lockstep phases must not depend on how fast this process answers: the input
        # timeout is long until its own phase (set there to INPUT_TIMEOUT_S)
        alloc = start("allocator", node_command(
            ALLOCATOR, "-p", "diagnostics_period_s:=0.1", "-p", "input_timeout_s:=60.0",
            "-p", f"rate_window_s:={RATE_WINDOW}", params_file=None))
        loop = _Loop(p, [sim, alloc])

        # ---- unconfigured, then inactive: wrenches flow, no actuator command
        loop.request, loop.every_state = STEADY, True
        loop.until(lambda: len(loop.odom) >= 3, "the simulator's first state")
        loop.reports("unconfigured", 2)
        assert loop.set("configure") == "inactive"
        n_odom = len(loop.odom)
        loop.reports("inactive", 3)
        loop.until(lambda: len(loop.odom) >= n_odom + 5, "the initial state re-published")
        assert len(loop.sent) >= 8 and loop.commands == [] and loop.achieved == []
        assert loop.wrench_pub.get_subscription_count() == 0  # inactive: not even listening
        assert {_stamp(m) for m in loop.odom} == {0.0}  # the vessel never stepped
        assert loop.counter("requests") == 0

        # ---- active: a feasible request is met once the servos settled
        loop.every_state = False  # (t0 answered: silent until the allocator listens)
        assert loop.set("activate") == "active"
        loop.until(lambda: loop.wrench_pub.get_subscription_count() == 1, "cmd_wrench matched")
        # now answer the re-published initial state, each time until the vessel steps: an
        # actuator command sent before the simulator matched the allocator's writer is lost
        # (this simulator has no start gate), and the same request again changes nothing
        loop.answered, loop.every_state, loop.until_stepped = None, True, True
        loop.until(lambda: _settled_since(loop, 0.0, STEADY, 1e-6) is not None,
                   "the applied wrench within 1e-6 of the request", 60.0)
        settled = _settled_since(loop, 0.0, STEADY, 1e-6)
        first = [m for m in loop.applied if _stamp(m) > 0.0][0]
        assert _rel(_tau(first), STEADY) > 0.5  # the servos really started from rest
        assert 2.0 < settled < 5.0  # about 14 servo time constants (offline: 3.5 s)
        assert loop.counter("timeouts") == 0
        # the allocator's own estimate: the request, met exactly at every step once its rate
        # limits let it (this allocator runs on the wall clock: a request that comes soon after
        # the activation is met over a few rate windows from zero; _check_rates below)
        errors = [_rel(_tau(m), STEADY) for m in loop.achieved]
        met = next(i for i, e in enumerate(errors) if e < 1e-6)
        assert max(errors[met:]) < 1e-6 and met < 0.1 * len(errors)
        assert loop.counter("infeasible") == 0 and loop.counter("feasible") > 300

        # the simulator's applied wrench is the force model of its actuator states
        odom_u = {_stamp(m): m.twist.twist.linear.x for m in loop.odom}
        states = {_stamp(m): _cmd(m) for m in loop.states}
        checked = 0
        for msg in loop.applied:
            t = _stamp(msg)
            if t in states and t in odom_u and t > 0.0:
                want = model.wrench(states[t], odom_u[t])
                assert np.allclose(_tau(msg), want, rtol=1e-12, atol=1e-12), t
                checked += 1
        assert checked > 100

        # ---- NaN and absurd requests never reach an actuator: the last safe one is held
        burst_from = loop.answered
        refused0 = loop.counter("refused")
        loop.queue = [np.full(3, np.nan)] * 5 + [np.array([1e6, 0.0, 0.0])] * 5
        loop.until(lambda: len(loop.queue) == 0 and loop.answered > burst_from + 0.6,
                   "the burst and 60 steady states after it")
        loop.until(lambda: loop.counter("refused") == refused0 + 10, "10 refusals counted")
        after = [m for m in loop.applied if _stamp(m) >= settled]
        assert max(_rel(_tau(m), STEADY) for m in after) < 1e-6  # the vessel never noticed
        assert loop.values()["last_refusal"] == "request beyond 100"
        assert "request is not 3 finite numbers" in alloc.text()

        # ---- an infeasible request saturates at the smallest error, flagged
        infeasible0 = loop.counter("infeasible")
        sat_from = loop.answered
        loop.request = np.array([50.0, 0.0, 0.0])

        def saturated() -> bool:
            tail = [m for m in loop.commands[-10:] if _stamp(m) > 0.0]
            return len(tail) == 10 and all(
                np.allclose(_cmd(m), [n_max, n_max, 0.0, 0.0, 0.0], atol=1e-9) for m in tail)
        loop.until(saturated, "both propellers at full speed, rudders and bow at zero")
        x = _tau(loop.achieved[-1])
        u = loop.odom[-1].twist.twist.linear.x
        assert abs(x[0] - 2.0 * model.thrust(n_max, u)) < 1e-3 and 8.0 < x[0] < 8.2
        assert np.all(np.abs(x[1:]) < 1e-9)
        loop.until(lambda: loop.counter("infeasible") >= infeasible0 + 40, "flagged")
        assert loop.values()["_message"].startswith("infeasible")
        assert loop.answered > sat_from

        # ---- deactivate: one zero command, then silence
        assert loop.set("deactivate") == "inactive"
        loop.until(lambda: np.all(_cmd(loop.commands[-1]) == 0.0), "the zero command")
        stopped_at = len(loop.commands)
        assert np.any(_cmd(loop.commands[-2]) != 0.0)  # exactly one zero, the last
        loop.request = None
        loop.reports("inactive", 3)
        assert len(loop.commands) == stopped_at
        _check_rates(loop.commands[:-1])  # the deactivation zero is not rate-limited

        # ---- the simulator's watchdog zeros an actuator command that stopped coming
        n_states = len(loop.states)
        warning = f"no command for {WATCHDOG_S:g} s: zero thrust"
        warned = sim.text().count(warning)
        loop.direct_pub.publish(joint_state_from_actuators([60.0, 60.0, 0.0, 0.0, 0.0], 0.0))
        loop.until(lambda: sim.text().count(warning) > warned, "the watchdog", 60.0)
        loop.until(lambda: len(loop.states) > n_states and
                   abs(_cmd(loop.states[-1])[0]) < 1.0, "the propellers run down")
        assert max(_cmd(m)[0] for m in loop.states[n_states:]) > 1.0  # it did spin up

        # ---- input timeout: zero, one rate window at a time (reconfigured for it)
        assert loop.set("cleanup") == "unconfigured"
        result = p.call(p.node.create_client(SetParameters, "/usv_allocator/set_parameters"),
                        SetParameters.Request(parameters=[Parameter(
                            name="input_timeout_s", value=ParameterValue(
                                type=ParameterType.PARAMETER_DOUBLE,
                                double_value=INPUT_TIMEOUT_S))]),
                        "set_parameters", [sim, alloc]).results[0]
        assert result.successful, result.reason
        assert loop.set("configure") == "inactive"
        assert loop.set("activate") == "active"
        loop.until(lambda: loop.wrench_pub.get_subscription_count() == 1, "cmd_wrench again")
        n_cmd = len(loop.commands)
        loop.answered, loop.request = None, np.array([4.0, 0.0, 0.0])
        loop.until(lambda: len(loop.commands) >= n_cmd + 30, "30 commands at 4 N")
        peak = _cmd(loop.commands[-1])
        assert peak[0] > 50.0
        timeouts0 = loop.counter("timeouts")
        loop.request = None  # the controller went quiet
        quiet = len(loop.commands) - n_cmd - 1  # the last command of a request (or after)
        loop.until(lambda: loop.counter("timeouts") > timeouts0, "the timeout counted")
        loop.until(lambda: np.all(_cmd(loop.commands[-1]) == 0.0), "the zero command")
        ramp = loop.commands[n_cmd:]
        _check_rates(ramp)
        speeds = [_cmd(m)[0] for m in ramp]
        # (a request in flight may still raise it once; a stall of this process during the
        # ramp-up could only have started an earlier ramp-down, before ``quiet``)
        top = quiet + int(np.argmax(speeds[quiet:]))
        down = speeds[top:]
        assert all(b <= a for a, b in zip(down, down[1:]))  # straight down, never up
        assert sum(0.0 < v < peak[0] for v in down) >= 5  # in steps, not at once
        steps = np.abs(np.diff([_cmd(m) for m in ramp[top:]], axis=0))
        assert np.all(steps <= CS2_ACTUATORS.rates * RATE_WINDOW * (1 + 1e-9))  # tick by tick
        assert f"no wrench request for {INPUT_TIMEOUT_S:g} s: commanding zero" in alloc.text()

        # ---- SIGINT: both exit 0
        loop.client.close()
        assert alloc.stop(signal.SIGINT) == 0
        assert sim.stop(signal.SIGINT) == 0
    for proc in (sim, alloc):
        assert "Traceback" not in proc.text()


def test_bad_actuator_limits_refused_in_one_line(tmp_path: Path) -> None:
    env = ros_env(101, tmp_path)
    bad = ("-p", "actuators.n_main_min:=0.0")  # in its range, but not < 0 < n_main_max
    runs = {
        "simulator": node_command(SIM, "-p", "input_mode:=actuators", *bad, params_file=None),
        "allocator": node_command(ALLOCATOR, "-p", "autostart:=true", *bad, params_file=None),
    }
    procs = {name: subprocess.Popen(cmd, cwd=REPO, env=env, stdout=subprocess.PIPE,
                                    stderr=subprocess.PIPE, text=True)
             for name, cmd in runs.items()}
    for name, proc in procs.items():
        out, err = proc.communicate(timeout=120)
        assert proc.returncode == 2, (name, out, err)
        lines = [x for x in err.splitlines() if x.startswith("error:")]
        assert len(lines) == 1, err
        assert f"usv_{name}.actuators: actuator limits n_main_min < 0 < n_main_max" in lines[0]
        assert "Traceback" not in err


def test_stale_odometry_is_allocated_at_zero_surge_speed(tmp_path: Path) -> None:
    """Odometry that stopped is not trusted: the allocator then allocates at u = 0.

    The probe sends one odometry at 0.5 m/s, a request right after it (fresh), lets the
    odometry go stale (``odometry_timeout_s`` 0.3 s), and sends the same request again. The
    published achieved wrench of each must be the CyberShip II force model (usv_sim) of the
    published actuator command at the surge speed the node should have used: 0.5 m/s for the
    first, 0 for the second (where the rudders give nothing), and the second is counted.
    """
    from geometry_msgs.msg import Wrench, WrenchStamped
    from nav_msgs.msg import Odometry
    from sensor_msgs.msg import JointState

    from usv_msgs_py.odometry import odometry_from_state
    from usv_msgs_py.qos import COMMAND_QOS, DIAGNOSTICS_QOS, ODOMETRY_QOS, publisher_profile
    from usv_msgs_py.wrench import wrench_from_tau

    env = ros_env(85, tmp_path)
    model = CyberShip2Actuators()
    request = np.array([1.0, 0.3, 0.1])  # body FRD: sway and yaw want the rudders too
    with processes(env, tmp_path) as start, probe(env) as p:
        alloc = start("allocator", node_command(
            ALLOCATOR, "-p", "autostart:=true", "-p", "diagnostics_period_s:=0.05",
            "-p", "input_timeout_s:=30.0", "-p", "odometry_timeout_s:=0.3",
            params_file=None))
        from diagnostic_msgs.msg import DiagnosticArray

        diags = p.record(DiagnosticArray, "/diagnostics", DIAGNOSTICS_QOS)
        commands = p.record(JointState, "actuator_commands", publisher_profile(COMMAND_QOS))
        achieved = p.record(WrenchStamped, "allocator/achieved_wrench",
                            publisher_profile(COMMAND_QOS))
        odom_pub = p.node.create_publisher(Odometry, "odom", ODOMETRY_QOS)
        wrench_pub = p.node.create_publisher(Wrench, "cmd_wrench", publisher_profile(COMMAND_QOS))
        p.spin_until(lambda: odom_pub.get_subscription_count() > 0
                     and wrench_pub.get_subscription_count() > 0, 30, "the allocator", [alloc])

        def surge_seen() -> float:
            return float(diagnostics_values(diags, "usv_allocator").get("surge_speed_m_s",
                                                                          "nan"))
        odom_pub.publish(odometry_from_state(np.zeros(3), np.array([0.5, 0.0, 0.0]), 0.0))
        p.spin_until(lambda: surge_seen() == 0.5, 30, "the odometry taken", [alloc])
        wrench_pub.publish(wrench_from_tau(request))
        p.spin_until(lambda: len(achieved) == 1, 30, "the first answer", [alloc])
        fresh_ok = int(diagnostics_values(diags, "usv_allocator")["stale_odometry"]) == 0
        p.spin_for(0.5)  # pacing: the odometry is now older than 0.3 s
        wrench_pub.publish(wrench_from_tau(request))
        p.spin_until(lambda: len(achieved) == 2, 30, "the second answer", [alloc])
        p.spin_until(lambda: diagnostics_values(diags, "usv_allocator").get("stale_odometry")
                     == "1", 30, "the stale odometry counted", [alloc])
    fresh, stale = (_cmd(m) for m in commands[:2])
    np.testing.assert_allclose(_tau(achieved[0]), model.wrench(fresh, 0.5), atol=1e-9)
    np.testing.assert_allclose(_tau(achieved[1]), model.wrench(stale, 0.0), atol=1e-9)
    assert np.abs(model.wrench(stale, 0.5) - model.wrench(stale, 0.0)).max() > 1e-3
    assert fresh_ok
