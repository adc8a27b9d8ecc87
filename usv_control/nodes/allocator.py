"""``usv_allocator``: thrust allocation of CyberShip II behind standard messages (managed node).

Subscribes ``cmd_wrench`` (``geometry_msgs/Wrench``, body FLU; only while active) and ``odom``
(``nav_msgs/Odometry``, for the surge speed of its body-FLU twist). Publishes, at each
wrench request, ``actuator_commands`` (``sensor_msgs/JointState``: propeller speeds and rudder
angles, names and signs in :mod:`usv_msgs_py.joint_state`) and ``allocator/achieved_wrench``
(``geometry_msgs/WrenchStamped``, body FLU: the force model applied to those commands at the
surge speed used, the same stamp), and a status on ``/diagnostics``.

All maths is :class:`usv_control.control.allocation.ThrustAllocator`; this node converts
messages and guards the inputs (docs/nodes.md#thrust-allocation-usv_allocator):

* each command moves at most ``rate * max(rate_window_s, time since the last command)`` from
  the last one (node clock; in lockstep the state stamps, see below);
* a non-finite or absurd request (beyond ``allocation.request_limit``), or one at an absurd
  surge speed, never reaches an actuator: the last safe command is sent again (zero after an
  input timeout or before any), counted as ``refused``; a request that cannot be met is
  saturated at the smallest weighted error and counted as ``infeasible``;
* after ``input_timeout_s`` without a request the node commands zero, rate-limited: every
  ``rate_window_s`` a command at most ``rate * rate_window_s`` closer to zero (the actuators'
  own pace, however long the silence was), then zero, until requests resume (counted once per
  timeout in ``timeouts``);
* the surge speed is the newest valid odometry's (0 before the first; invalid odometry is
  counted and ignored). Odometry that stopped (none for ``odometry_timeout_s`` on the node
  clock: a dead driver, a lost link) is not trusted: requests are then allocated at zero surge
  speed, where the rudders give no lift, so no rudder force is counted on that a stopped or
  slower vessel would not get; each such request is counted as ``stale_odometry``.

Lockstep (``lockstep: true``, set by ``usv demo`` and ``usv bringup --mode lockstep``): DDS
orders no two topics, so the newest odometry (or ``/clock``) when a request comes need not be
the state the controller answered (measured: 10 of 301 requests of a lab-vessel run came
before their state's ``/clock``). Each request is instead paired with the next new
odometry stamp, in order, and waits for it when it is not in yet (``held_requests``): the
request of state k is allocated at the surge speed of state k, over the rate window
``max(rate_window_s, stamp_k - stamp_k-1)`` (whole nanoseconds: one control period exactly),
and its command and achieved wrench are stamped ``stamp_k``: the offline loop's arithmetic.
Should more than one new state be waiting (a free-running simulator), the request takes the
newest and the older ones are dropped (``skipped_states``).

Actuator faults (docs/nodes.md#actuator-faults): a unit out of service is allocated as held at
its value (zero when switched off, its position when stuck) and the others around it. Two ways
in, combined: the parameters ``available.<actuator>`` (false: out, at zero; may change while
active, e.g. ``ros2 param set /usv_allocator available.bow_thruster false``) and the topic
``actuator_faults`` (``sensor_msgs/JointState``, latched: the driver's current set of failed
units with the value each holds; an empty message puts them back). ``/diagnostics`` reports the
units out of service and the capability at rest that remains.

Managed: configure validates the parameters (the actuator limits by the rules of
:class:`usv_sim.actuators.CyberShip2ActuatorParams`) and builds the publishers; only activate
subscribes ``cmd_wrench``, so a controller that waits for its command subscribers
(``min_command_subscribers``) sends nothing before the actuators are armed; deactivate sends
one zero command, then silence (as ``usv_controller``).
"""

from __future__ import annotations

import sys
import time
from collections import deque

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Wrench, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from sensor_msgs.msg import JointState

from usv_control.analysis.actuated import capability
from usv_control.config.nodes import (
    AVAILABLE_PREFIX,
    AllocatorNodeConfig,
    allocator_param_specs,
    allocator_settings,
)
from usv_control.control.allocation import ThrustAllocator
from usv_control.nodes.common import (
    ParameterSet,
    analysis_publisher,
    heard_by_all,
    publish_status,
    run_node,
)
from usv_control.nodes.managed import ManagedNode
from usv_control.params import ParamError
from usv_msgs_py.conventions import InvalidMessage
from usv_msgs_py.frames import FrameConvention
from usv_msgs_py.joint_state import faults_from_joint_state, joint_state_from_actuators
from usv_msgs_py.odometry import state_from_odometry
from usv_msgs_py.qos import (
    COMMAND_PUBLISHER_QOS,
    COMMAND_QOS,
    DIAGNOSTICS_QOS,
    FAULTS_QOS,
    ODOMETRY_QOS,
)
from usv_msgs_py.wrench import tau_from_wrench, wrench_stamped_from_tau
from usv_sim.actuators import ACTUATOR_NAMES, CyberShip2Actuators

__all__ = ["AllocatorNode", "main"]

_ZERO5 = np.zeros(5)
_NAN3 = np.full(3, np.nan)


class AllocatorNode(ManagedNode):
    """Turns body-wrench requests into CyberShip II actuator commands (managed node).

    Parameters are declared at start and may change only while unconfigured; configure
    validates them and builds the allocator and the publishers (see the module docstring).
    """

    def __init__(self) -> None:
        super().__init__("usv_allocator")
        specs = allocator_param_specs()
        self._params = ParameterSet(self, specs, dynamic=[s.name for s in specs],
                                    on_change=self._on_parameters, defer_errors=True)
        self.config: AllocatorNodeConfig | None = None
        self._allocator: ThrustAllocator | None = None
        self._model: CyberShip2Actuators | None = None
        self._active = False
        self._pubs: list = []
        self._odom_sub = None
        self._wrench_sub = None
        self._timeout_timer = None
        self._diag_pub = analysis_publisher(self, DiagnosticArray, "/diagnostics",
                                            DIAGNOSTICS_QOS)
        self._diag_timer = None
        self._set_diagnostics_period(self._params.values["diagnostics_period_s"])
        self.counters = {"requests": 0, "feasible": 0, "infeasible": 0, "refused": 0,
                         "timeouts": 0, "commands": 0, "invalid_odometry": 0, "activations": 0,
                         "stale_odometry": 0, "fault_reports": 0, "invalid_faults": 0,
                         "held_requests": 0, "skipped_states": 0, "held_outputs": 0}
        self._pending: tuple | None = None  # lockstep: the first output, until it can be heard
        self._heard = False  # lockstep: the first output went out (every subscriber matched)
        self._flush_timer = None
        self._lockstep = False
        self._states: deque[tuple[int, float]] = deque()  # lockstep: (stamp ns, u) unanswered
        self._requests: deque[Wrench] = deque()  # lockstep: requests waiting for their state
        self._newest_state_ns: int | None = None  # lockstep: newest odometry stamp seen
        self._answered_ns: int | None = None  # lockstep: stamp of the last state answered
        self._u = 0.0                       # surge speed of the newest valid odometry [m/s]
        self._odom_time: float | None = None  # node-clock time it arrived [s]
        self._command = _ZERO5.copy()       # the last command sent (core signs)
        self._last_command_time = 0.0       # node-clock time of that command [s]
        self._last_request: float | None = None
        self._activated_at = 0.0
        self._timed_out = False
        self._last_refusal = ""
        self._cost = 0.0                    # cost of the last allocation [s]
        self._max_cost = 0.0                # largest in this diagnostics window [s]
        self._status = ("unconfigured: commanding nothing", DiagnosticStatus.WARN)
        self._reported: dict[int, float] = {}  # the driver's failed units and held values
        self._faults_msg: JointState | None = None  # its last report, as received
        self._capability: np.ndarray | None = None  # at rest, with the units out of service
        # latched, in every state: a report before configure is not lost
        self._faults_sub = self.create_subscription(JointState, "actuator_faults",
                                                    self._on_faults, FAULTS_QOS)

    def _set_diagnostics_period(self, period_s: float) -> None:
        if self._diag_timer is not None:
            self.destroy_timer(self._diag_timer)
        self._diag_timer = self.create_timer(period_s, self._publish_diagnostics)

    def _on_parameters(self, values: dict, changed: set[str]) -> None:
        """Refuse a run-time change while configured, but of ``available.*`` (applied now)."""
        fixed = sorted(k for k in changed - {"autostart"} if not k.startswith(AVAILABLE_PREFIX))
        if fixed and self.config is not None:
            raise ParamError(f"usv_allocator.{fixed[0]}: read at configure; change it while "
                             "unconfigured (deactivate, cleanup, set, configure)")
        if self._allocator is not None and any(k.startswith(AVAILABLE_PREFIX) for k in changed):
            self._apply_availability(values)

    def _apply_availability(self, values: dict | None = None) -> None:
        """Pin the units out of service (parameters and the driver's report) in the allocator."""
        values = self._params.values if values is None else values
        pinned = {i: 0.0 for i, name in enumerate(ACTUATOR_NAMES)
                  if not values.get(AVAILABLE_PREFIX + name, True)}
        pinned.update(self._reported)
        if pinned == self._allocator.unavailable:
            return
        self._allocator.set_unavailable(pinned)
        self._capability = capability(self._model.params, 0.0, self._allocator.unavailable)
        out = ", ".join(ACTUATOR_NAMES[i] for i in sorted(pinned)) or "none"
        self.get_logger().warn(
            f"actuators out of service: {out}; capability at rest now "
            f"{np.array2string(self._capability, precision=3)} N, N, N m")

    def _on_faults(self, msg: JointState) -> None:
        """The driver's report; read once configured (its signs follow frame_convention)."""
        self._faults_msg = msg
        if self.config is not None:
            self._read_faults()
            self._apply_availability()

    def _read_faults(self) -> None:
        try:
            self._reported = faults_from_joint_state(self._faults_msg, self._frames)
        except InvalidMessage as exc:
            self.counters["invalid_faults"] += 1
            self.get_logger().warn(f"ignoring actuator_faults: {exc}", throttle_duration_sec=2.0)
            return
        self.counters["fault_reports"] += 1

    # ------------------------------------------------------------------ lifecycle

    def _configure(self) -> None:
        if self._params.problems:
            raise ParamError(next(iter(self._params.problems.values())))
        config, weights, actuators = allocator_settings(self._params.values, "usv_allocator.")
        self._lockstep = config.lockstep
        self._model = CyberShip2Actuators(actuators)
        self._allocator = ThrustAllocator(self._model, weights)
        self._rates = actuators.rates
        self.config = config
        self._frames = FrameConvention(config.frame_convention)
        self._cmd_pub = self.create_lifecycle_publisher(JointState, "actuator_commands",
                                                        COMMAND_PUBLISHER_QOS)
        self._achieved_pub = self.create_lifecycle_publisher(
            WrenchStamped, "allocator/achieved_wrench", COMMAND_PUBLISHER_QOS)
        self._pubs = [self._cmd_pub, self._achieved_pub]
        self._odom_sub = self.create_subscription(Odometry, "odom", self._on_odometry,
                                                  ODOMETRY_QOS)
        self._u, self._odom_time = 0.0, None
        self._capability = capability(actuators, 0.0)
        if self._faults_msg is not None:
            self._read_faults()
        self._apply_availability()
        self._set_diagnostics_period(config.diagnostics_period_s)
        self._status = ("inactive: commanding nothing", DiagnosticStatus.OK)
        self.get_logger().info(
            f"configured: input timeout {config.input_timeout_s:g} s, rate window "
            f"{config.rate_window_s:g} s, propellers within [{actuators.n_main_min:.1f}, "
            f"{actuators.n_main_max:.1f}] rad/s, rudders within +-"
            f"{np.degrees(actuators.delta_max):.1f} deg"
            + ("; lockstep: each request at its state's stamp" if self._lockstep else ""))

    def _activate(self) -> None:
        now = self._now()
        self._allocator.reset()
        self._command = _ZERO5.copy()  # deactivated (or new): the actuators were sent zero
        self._last_command_time = now
        self._last_request = None
        self._activated_at = now
        self._timed_out = False
        self._states.clear()
        self._requests.clear()
        self._newest_state_ns = self._answered_ns = None
        self._active = True
        self.counters["activations"] += 1
        self._wrench_sub = self.create_subscription(Wrench, "cmd_wrench", self._on_wrench,
                                                    COMMAND_QOS)
        self._timeout_timer = self.create_timer(self.config.rate_window_s, self._on_timer)
        self._pending, self._heard = None, False
        if self._lockstep:  # on the wall clock: /clock stands still while the loop waits
            self._flush_timer = self.create_timer(0.01, self._flush_pending,
                                                  clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._status = ("active: waiting for wrench requests", DiagnosticStatus.OK)
        self.get_logger().info("active: allocating cmd_wrench to actuator_commands")

    def _stop_commanding(self) -> None:
        self._active = False
        if self._timeout_timer is not None:
            self.destroy_timer(self._timeout_timer)
            self._timeout_timer = None
        if self._flush_timer is not None:
            self.destroy_timer(self._flush_timer)
            self._flush_timer = None
        self._pending = None
        if self._wrench_sub is not None:
            self.destroy_subscription(self._wrench_sub)
            self._wrench_sub = None

    def _deactivate(self) -> None:
        self._stop_commanding()
        self._publish(_ZERO5.copy(), self._now(), hold=False)  # the last command: zero
        self._status = ("inactive: commanding nothing", DiagnosticStatus.OK)
        self.get_logger().info("stopped commanding: zero actuator command sent")

    def _cleanup(self) -> None:
        self._stop_commanding()
        if self._odom_sub is not None:
            self.destroy_subscription(self._odom_sub)
            self._odom_sub = None
        for pub in self._pubs:
            self.destroy_lifecycle_publisher(pub)
        self._pubs = []
        self.config, self._allocator, self._model = None, None, None
        self._status = ("unconfigured: commanding nothing", DiagnosticStatus.WARN)

    # ---------------------------------------------------------------------- inputs

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_odometry(self, msg: Odometry) -> None:
        try:
            _, nu, _ = state_from_odometry(msg, self.config.world_frame, self.config.body_frame,
                                           self._frames)
        except InvalidMessage as exc:
            self.counters["invalid_odometry"] += 1
            self.get_logger().warn(f"ignoring odometry: {exc}", throttle_duration_sec=2.0)
            return
        self._u = float(nu[0])
        self._odom_time = self._now()
        if not self._lockstep:
            return
        stamp = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec
        newest = self._newest_state_ns
        if newest is not None and stamp == newest:
            return  # the same state again (a lockstep simulator re-publishing it)
        if newest is not None and stamp < newest:  # time went back: a new run, pair afresh
            self._states.clear()
            self._answered_ns = None
        self._newest_state_ns = stamp
        self._states.append((stamp, self._u))
        self._serve()

    def _serve(self) -> None:
        """Lockstep: allocate each waiting request at the state it pairs with, in order."""
        while self._requests and self._states and self._active:
            if len(self._states) > 1:  # several new states for one request: the newest
                self.counters["skipped_states"] += len(self._states) - 1
                while len(self._states) > 1:
                    self._states.popleft()
            stamp, u = self._states.popleft()
            msg = self._requests.popleft()
            last, self._answered_ns = self._answered_ns, stamp
            window = self.config.rate_window_s
            dt = window if last is None else max((stamp - last) / 1e9, window)
            self._allocate(msg, u, dt, stamp * 1e-9)

    def _on_wrench(self, msg: Wrench) -> None:
        if not self._active:
            return
        now = self._now()
        self.counters["requests"] += 1
        self._last_request = now
        if self._lockstep:
            if not self._states:
                self.counters["held_requests"] += 1
            self._requests.append(msg)
            self._serve()
            return
        self._allocate(msg, self._surge_speed(now), self._window(now), now)

    def _surge_speed(self, now: float) -> float:
        """The newest odometry's surge speed [m/s], or 0 when it stopped (see the module text)."""
        if self._odom_time is None:
            return 0.0
        if now - self._odom_time > self.config.odometry_timeout_s:
            self.counters["stale_odometry"] += 1
            self.get_logger().warn(
                f"no odometry for {now - self._odom_time:.2f} s: allocating at zero surge "
                "speed", throttle_duration_sec=2.0)
            return 0.0
        return self._u

    def _allocate(self, msg: Wrench, u: float, dt: float, now: float) -> None:
        """Allocate one request at surge speed ``u`` over ``dt`` [s]; publish, stamped ``now``."""
        if self._timed_out:
            self._timed_out = False
            self.get_logger().info("wrench requests resumed")
        try:
            tau = tau_from_wrench(msg, self._frames)
        except InvalidMessage:
            tau = _NAN3  # the allocator refuses it (never reaches an actuator)
        start = time.perf_counter()
        res = self._allocator.allocate(tau, u, dt=dt, previous=self._command)
        self._cost = time.perf_counter() - start
        self._max_cost = max(self._max_cost, self._cost)
        if res.refused:
            self.counters["refused"] += 1
            self._last_refusal = res.reason
            self._status = (f"refused: {res.reason}; last safe command held",
                            DiagnosticStatus.WARN)
            self.get_logger().warn(f"wrench request refused ({res.reason}): last safe command "
                                   "held", throttle_duration_sec=2.0)
        elif not res.feasible:
            self.counters["infeasible"] += 1
            self._status = ("infeasible: commands saturated", DiagnosticStatus.WARN)
        else:
            self.counters["feasible"] += 1
            self._status = ("allocating", DiagnosticStatus.OK)
        self._publish(res.commands, now, res.achieved, u)

    def _window(self, now: float) -> float:
        """Time span [s] the next command may move over: at least one rate window."""
        return max(now - self._last_command_time, self.config.rate_window_s)

    def _on_timer(self) -> None:
        """Input timeout: command zero, one rate window at a time."""
        if not self._active:
            return
        now = self._now()
        since = self._activated_at if self._last_request is None else self._last_request
        if now - since <= self.config.input_timeout_s:
            return
        if not self._timed_out:
            self._timed_out = True
            self.counters["timeouts"] += 1
            self._allocator.reset()  # a refused request now holds zero, not an old command
            self._status = (f"no wrench request for {self.config.input_timeout_s:g} s: "
                            "commanding zero", DiagnosticStatus.WARN)
            self.get_logger().warn(f"no wrench request for {self.config.input_timeout_s:g} s: "
                                   "commanding zero")
        step = self._rates * self.config.rate_window_s  # one window per tick, not the gap
        self._publish(np.clip(0.0, self._command - step, self._command + step), now)

    def _publish(self, command: np.ndarray, now: float,
                 achieved: np.ndarray | None = None, u: float | None = None,
                 hold: bool = True) -> None:
        """Send ``command`` (first: a lockstep vessel waits for it) and its achieved wrench."""
        if achieved is None:
            achieved = self._model.wrench(command, self._u if u is None else u)
        if hold and self._lockstep and not self._heard:
            if not heard_by_all(self, self._cmd_pub):
                # a first command sent before the simulator's subscription is matched is lost,
                # and the lockstep loop would stall on a state already answered: hold it
                if self._pending is None:
                    self.counters["held_outputs"] += 1
                self._pending = (command, now, achieved, u)
                return
            self._heard = True  # a start gate: later subscribers do not hold the loop
        stamp = max(now, 0.0)
        self._cmd_pub.publish(joint_state_from_actuators(command, stamp,
                                                         convention=self._frames))
        self._achieved_pub.publish(wrench_stamped_from_tau(achieved, stamp,
                                                           self.config.body_frame,
                                                           self._frames))
        self._command = np.array(command, dtype=float)
        self._last_command_time = now
        self.counters["commands"] += 1

    def _flush_pending(self) -> None:
        """Steady timer: send the held first lockstep output once it can be heard."""
        if self._pending is not None and self._active and heard_by_all(self, self._cmd_pub):
            pending, self._pending = self._pending, None
            self._publish(*pending)

    # ------------------------------------------------------------------ diagnostics

    def _publish_diagnostics(self) -> None:
        message, level = self._status
        values = {"lifecycle_state": self.lifecycle_state}
        if self.configure_error is not None:
            values["configure_error"] = self.configure_error
        values.update({k: str(v) for k, v in self.counters.items()})
        if self._allocator is not None:
            values["out_of_service"] = ", ".join(
                ACTUATOR_NAMES[i] for i in sorted(self._allocator.unavailable)) or "none"
            values["capability_at_rest"] = np.array2string(self._capability, precision=3)
        values.update({"surge_speed_m_s": f"{self._u:.6f}",
                       "command": np.array2string(self._command, precision=4),
                       "last_refusal": self._last_refusal or "none",
                       "last_allocation_ms": f"{1e3 * self._cost:.3f}",
                       "max_allocation_ms": f"{1e3 * self._max_cost:.3f}"})
        self._max_cost = 0.0
        publish_status(self, self._diag_pub, message, level, values, self._now())


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``usv_allocator`` (``ros2 run usv_control usv_allocator``)."""
    return run_node(AllocatorNode, argv)


if __name__ == "__main__":
    sys.exit(main())
