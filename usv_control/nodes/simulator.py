"""``usv_simulator``: CyberShip II with the eq. 48 disturbance behind standard messages.

Publishes ``odom`` (``nav_msgs/Odometry``: pose in ``odom`` ENU, twist in ``base_link`` FLU),
the ground truth ``ground_truth/lumped_uncertainty`` (``geometry_msgs/Vector3Stamped``, world
ENU, z = yaw acceleration counter-clockwise), ``ground_truth/disturbance`` and
``ground_truth/applied_wrench`` (``geometry_msgs/WrenchStamped``, body FLU), and ``/clock``
when it owns time. Subscribes ``cmd_wrench`` (``geometry_msgs/Wrench``, body FLU).

Modes:

* ``realtime``: a wall timer at ``odom_rate_hz`` integrates the elapsed period under the
  latest command and publishes.
* ``lockstep``: after publishing the state at ``t_k`` it waits for one command, then
  integrates one period ``1/odom_rate_hz`` and publishes ``t_{k+1}``: deterministic and as
  fast as the loop allows. Until the first command arrives it re-publishes ``t_0``; with
  ``stop_after_s`` it exits once the command for the final state arrived. With the sensor
  on, each step publishes the measurements then available, the exact state on
  ``ground_truth/odom`` and ``/clock``; ``run_up_to_measurement`` steps at zero thrust until
  the first measurement is out, so a loop closed through ``usv_observer`` (``publish_on:
  clock``) starts (nothing behind the sensor can answer before it).

Recorder backpressure (``max_recorder_lag`` > 0, lockstep only): the simulator subscribes
``usv_recorder/progress`` (``std_msgs/UInt64``: the fewest messages the recorder has written
on any of its ``progress_topics``), starts only once that topic has a publisher, and holds a
command that would put the next state more than ``max_recorder_lag`` steps ahead of the
recorder until the recorder reports it has caught up: the bag then holds every step whatever
the CPU share of the recorder (no message changes; the steps are only delayed). A recorder that
reports no progress for ``recorder_timeout_s`` of wall time while a command is held (it died or
hung) ends the backpressure: the simulator logs an error, counts it and runs on without waiting
for the recorder again, so the stack never hangs on it (the bag then misses what the recorder
did not write).

Watchdog: when no command arrived for ``watchdog_s`` of wall time the thrust is zeroed (and in
lockstep time advances at wall-clock pace with zero thrust until commands resume).

Input modes (``input_mode``; docs/actuators.md): ``body_wrench`` (default) applies
``cmd_wrench`` exactly. ``actuators`` subscribes ``actuator_commands`` instead
(``sensor_msgs/JointState``, :mod:`usv_msgs_py.joint_state`), runs the actuator servos and
the CyberShip II force model inside the integration (:class:`usv_sim.actuated.
ActuatedSimulation`, limits and dynamics from ``actuators.*``) and publishes the servo states
on ``actuator_states`` (``sensor_msgs/JointState``) with each state; in lockstep an actuator
command steps the simulation; ``ground_truth/applied_wrench`` is the wrench the actuators
apply; the watchdog zeros the actuator commands (the servos run down at their rates).

Actuator fault (``fault.*``, input mode ``actuators``; :mod:`usv_sim.faults`): at ``fault.at_s``
of simulated time one actuator stops (``zero``), sticks or drifts; with ``fault.reported`` the
simulator, as a driver would, publishes the failed unit and the value it holds on
``actuator_faults`` (``sensor_msgs/JointState``, latched) for ``usv_allocator``.

Sensor model (``sensor.enabled``; docs/sensing.md): the
:class:`usv_sim.sensors.Sensor` is fed the true state at every integration step, and each
measurement is published at the first timer tick at or after the time it becomes available,
stamped with its sample time, its covariance fields the configured noise: on ``odom``
(``nav_msgs/Odometry``) in odometry mode, on ``pose`` (``geometry_msgs/PoseWithCovarianceStamped``)
in pose mode, which then publishes no ``odom`` at all. The exact state goes to
``ground_truth/odom`` (``nav_msgs/Odometry``) with each state instead. In lockstep that exact
state is the loop's clock: it goes out at every step and each step waits for the command
answering it, while the measurements go out as they become available, so a node that steps
on ``ground_truth/odom`` (the identification manoeuvre, ``usv_excite``) runs deterministically
over DDS and the bag holds the noisy measurements a real vessel's driver would give; a
controller that closes its loop on the measurements runs in realtime mode.
"""

from __future__ import annotations

import math
import sys
import time

import numpy as np
from geometry_msgs.msg import PoseWithCovarianceStamped, Vector3Stamped, Wrench, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rosgraph_msgs.msg import Clock as ClockMsg
from sensor_msgs.msg import JointState
from std_msgs.msg import UInt64

from usv_control.config.nodes import (
    ACTUATOR_PREFIX,
    FAULT_PREFIX,
    SENSOR_PREFIX,
    InputMode,
    SimMode,
    SimulatorConfig,
    SimulatorNodeConfig,
    actuators_from_values,
    fault_from_values,
    sensor_from_values,
    simulator_node_param_specs,
    simulator_param_specs,
    split_build,
)
from usv_control.nodes.common import ParameterSet, analysis_publisher, listened, run_node
from usv_control.params import ParamError
from usv_msgs_py.cdr_control import clock_cdr, odometry_cdr
from usv_msgs_py.conventions import InvalidMessage, seconds_to_nanoseconds
from usv_msgs_py.frames import FrameConvention
from usv_msgs_py.joint_state import (
    actuators_from_joint_state,
    joint_state_from_actuators,
    joint_state_from_faults,
)
from usv_msgs_py.odometry import odometry_from_state
from usv_msgs_py.pose_covariance import pose_with_covariance_from_pose
from usv_msgs_py.qos import (
    ANALYSIS_QOS,
    CLOCK_QOS,
    COMMAND_QOS,
    FAULTS_QOS,
    ODOMETRY_PUBLISHER_QOS,
)
from usv_msgs_py.vector3 import vector3_stamped_from_array
from usv_msgs_py.wrench import tau_from_wrench, wrench_stamped_from_tau
from usv_sim.actuated import ActuatedSimulation
from usv_sim.faults import FaultKind
from usv_sim.parameters import parameter_set
from usv_sim.sensors import Measurement, Sensor, SensorMode
from usv_sim.simulation import VesselSimulation

__all__ = ["SimulatorNode", "main"]


class SimulatorNode(Node):
    """The simulated vessel (a real vessel driver replaces this node)."""

    def __init__(self) -> None:
        super().__init__("usv_simulator")
        self._params = ParameterSet(self, simulator_node_param_specs())
        actuator_params = actuators_from_values(self._params.values, "usv_simulator.")
        sensor_params = sensor_from_values(self._params.values, "usv_simulator.")
        fault = fault_from_values(self._params.values, "usv_simulator.")
        plant, node = split_build({k: v for k, v in self._params.values.items()
                                   if not k.startswith((SENSOR_PREFIX, ACTUATOR_PREFIX,
                                                        FAULT_PREFIX))},
                                  (SimulatorConfig, SimulatorNodeConfig),
                                  tuple(simulator_param_specs()[:1]), "usv_simulator.")
        self.config: SimulatorNodeConfig = node
        self._frames = FrameConvention(node.frame_convention)
        self.sim = VesselSimulation(parameter_set(plant.parameter_set), plant.step_s,
                                    plant.disturbance_scale, plant.initial_pose_ned,
                                    plant.initial_velocity)
        self.actuated = node.input_mode is InputMode.ACTUATORS
        if fault is not None and not self.actuated:
            raise ParamError("usv_simulator: fault.enabled needs input_mode actuators")
        self._fault, self._fault_reported = fault if fault is not None else (None, False)
        self._faults_pub = None
        if self.actuated:  # same hull, driven through the actuator servos and force model
            self.sim = ActuatedSimulation(self.sim, actuator_params,
                                          faults=() if fault is None else (fault[0],))
            if self._fault_reported:  # as a driver would: the failed unit, latched
                self._faults_pub = self.create_publisher(JointState, "actuator_faults",
                                                         FAULTS_QOS)
        self.period = 1.0 / node.odom_rate_hz
        steps = round(self.period / plant.step_s)
        if steps < 1 or abs(steps * plant.step_s - self.period) > 1e-9 * self.period:
            raise ParamError(f"usv_simulator: 1/odom_rate_hz = {self.period} s must be a "
                             f"multiple of step_s = {plant.step_s} s")
        self.lockstep = node.mode is SimMode.LOCKSTEP
        self.sensor = Sensor(sensor_params) if sensor_params is not None else None
        pose_only = sensor_params is not None and sensor_params.mode is SensorMode.POSE
        # measurements available and not yet published (the initial state's sample, if due)
        self._measurements: list[Measurement] = (
            [] if self.sensor is None else self.sensor.sample(0.0, self.sim.eta, self.sim.nu))
        self.owns_clock = node.publish_clock or self.lockstep
        self._wall = Clock(clock_type=ClockType.STEADY_TIME)
        self._odom_pub = (None if pose_only else
                          self.create_publisher(Odometry, node.odom_topic,
                                                ODOMETRY_PUBLISHER_QOS))
        self._pose_pub = (self.create_publisher(PoseWithCovarianceStamped, "pose",
                                                ODOMETRY_PUBLISHER_QOS) if pose_only else None)
        self._truth_pub = (analysis_publisher(self, Odometry, "ground_truth/odom", ANALYSIS_QOS)
                           if self.sensor is not None else None)
        # the state each lockstep step answers: odom, or with the sensor on the exact state on
        # ground_truth/odom (every step; the measurements go out as they become available)
        self._loop_pub = self._truth_pub if self.sensor is not None else self._odom_pub
        self._fu_pub = analysis_publisher(self, Vector3Stamped, "ground_truth/lumped_uncertainty",
                                             ANALYSIS_QOS)
        self._delta_pub = analysis_publisher(self, WrenchStamped, "ground_truth/disturbance",
                                                ANALYSIS_QOS)
        self._applied_pub = analysis_publisher(self, WrenchStamped, "ground_truth/applied_wrench",
                                                  ANALYSIS_QOS)
        self._clock_pub = (analysis_publisher(self, ClockMsg, "/clock", CLOCK_QOS)
                           if self.owns_clock else None)
        self._states_pub = None
        if self.actuated:
            self._states_pub = self.create_publisher(JointState, "actuator_states",
                                                     ODOMETRY_PUBLISHER_QOS)
            self._command_sub = self.create_subscription(
                JointState, "actuator_commands", self._on_actuator_command, COMMAND_QOS)
        else:
            self._command_sub = self.create_subscription(Wrench, node.command_topic,
                                                         self._on_command, COMMAND_QOS)
        self.max_recorder_lag = node.max_recorder_lag
        self.recorder_timeout_s = node.recorder_timeout_s
        self.recorder_timeouts = 0  # backpressure given up on a silent recorder
        self._progress_sub = None
        if self.lockstep and self.max_recorder_lag > 0:
            from usv_control.nodes.recorder import PROGRESS_QOS

            self._progress_sub = self.create_subscription(
                UInt64, "usv_recorder/progress", self._on_recorder_progress, PROGRESS_QOS)
        self._recorded = 0      # what the recorder last reported (messages per topic)
        self._progress_wall = -math.inf  # wall time the report last grew
        self._held = False      # lockstep: a command waits for the recorder
        self._held_since = 0.0
        self.holds = 0          # commands held for the recorder
        self.held_s = 0.0       # wall time [s] spent holding them
        self._last_command_wall = None  # wall time [s] of the last valid command
        self._awaiting = False          # lockstep: a state is out, its command not yet in
        self._published_wall = 0.0
        self._ready = False             # lockstep: the subscriber start gate passed
        self._measured = False          # the sensor has published a measurement
        self._next_progress = node.progress_period_s
        self._wall_start = time.monotonic()
        self.commands = 0
        self.rejected = 0
        self.watchdog_trips = 0
        self.done = False
        self.exit_code: int | None = None  # set when the run ends (run_node exits with it)
        self._start_time = 0.0  # stamp of simulated t = 0 (realtime: set on the first tick)
        self._final = False  # lockstep: the final state is out
        self._pace_origin: float | None = None  # realtime: wall time of simulated t = 0
        self.slipped_s = 0.0  # realtime: wall time simulated time fell behind and did not catch up
        if self.lockstep:
            self.create_timer(0.01, self._lockstep_tick, clock=self._wall)
        else:
            self.create_timer(self.period, self._realtime_tick, clock=self._wall)
        self.get_logger().info(
            f"{node.mode.value} simulation of the vessel model {plant.parameter_set}, "
            f"odometry at {node.odom_rate_hz:g} Hz, step {plant.step_s:g} s, watchdog "
            f"{node.watchdog_s:g} s{', publishing /clock' if self.owns_clock else ''}"
            + ("" if sensor_params is None else
               f"; sensor: {sensor_params.mode.value} at {sensor_params.rate_hz:g} Hz on "
               f"{'pose' if pose_only else 'odom'}, exact state on ground_truth/odom"))
        # the first state goes out on the first timer tick (realtime) or once the
        # subscribers are there (lockstep)

    # ----------------------------------------------------------------- time and state

    def _wall_now(self) -> float:
        return time.monotonic()

    def _ros_now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def stamp(self) -> float:
        """Stamp [s] of the current simulated state."""
        return self.sim.t + self._start_time

    def _publish_state(self) -> None:
        """Publish the current state, odometry first (the controller waits for it).

        Then /clock and the ground truth, skipping topics nobody subscribes to.
        """
        t = self.stamp()
        sim, cfg = self.sim, self.config
        state = None  # the exact state's Odometry bytes, built once for odom and ground truth
        if self.sensor is None:
            state = odometry_cdr(sim.eta, sim.nu, t, cfg.world_frame, cfg.body_frame,
                                 convention=self._frames)
            self._odom_pub.publish(state)  # bytes: no message object to convert
        else:
            self._publish_measurements()
            if self.lockstep:  # the loop's state, every step
                state = odometry_cdr(sim.eta, sim.nu, t, cfg.world_frame, cfg.body_frame,
                                     convention=self._frames)
                self._truth_pub.publish(state)
        if self._states_pub is not None:
            self._states_pub.publish(joint_state_from_actuators(sim.actuators, t,
                                                                convention=self._frames))
        if self._clock_pub is not None and listened(self._clock_pub):
            self._clock_pub.publish(clock_cdr(seconds_to_nanoseconds(t)))
        if round(sim.t / self.period) % cfg.ground_truth_decimation == 0:
            if listened(self._fu_pub):
                self._fu_pub.publish(vector3_stamped_from_array(
                    sim.lumped_uncertainty(), t, "world", cfg.world_frame, self._frames))
            if listened(self._delta_pub):
                self._delta_pub.publish(wrench_stamped_from_tau(
                    sim.current_disturbance(), t, cfg.body_frame, self._frames))
            if listened(self._applied_pub):
                self._applied_pub.publish(wrench_stamped_from_tau(sim.tau, t, cfg.body_frame,
                                                                  self._frames))
            if self._truth_pub is not None and not self.lockstep and listened(self._truth_pub):
                self._truth_pub.publish(state if state is not None else odometry_cdr(
                    sim.eta, sim.nu, t, cfg.world_frame, cfg.body_frame,
                    convention=self._frames))
        self._published_wall = self._wall_now()
        self._awaiting = True
        if cfg.progress_period_s > 0.0 and sim.t >= self._next_progress - 1e-9:
            self._next_progress += cfg.progress_period_s
            wall = max(self._wall_now() - self._wall_start, 1e-9)
            stop = cfg.stop_after_s
            self.get_logger().info(f"t = {sim.t:7.2f} s" + (f" of {stop:g} s" if stop else "")
                                   + f" ({sim.t / wall:4.2f}x real time, {self.commands} "
                                   "commands)")

    def _publish_measurements(self) -> None:
        """Publish the measurements now available, stamped with their sample times."""
        cfg, start = self.config, self._start_time
        for m in self._measurements:
            stamp = m.stamp + start
            if self._pose_pub is not None:
                self._pose_pub.publish(pose_with_covariance_from_pose(
                    m.pose, m.pose_covariance, stamp, cfg.world_frame,
                    convention=self._frames))
            else:
                self._odom_pub.publish(odometry_from_state(
                    m.pose, m.twist, stamp, cfg.world_frame, cfg.body_frame,
                    m.pose_covariance, m.twist_covariance, convention=self._frames))
            self._measured = True
        self._measurements = []

    def _advance(self, duration_s: float) -> None:
        """Integrate ``duration_s``; with the sensor step by step, feeding it every step."""
        sim, sensor = self.sim, self.sensor
        if sensor is None:
            sim.advance(duration_s)
            return
        for _ in range(round(duration_s / sim.step_s)):
            sim.advance(sim.step_s)
            self._measurements += sensor.sample(sim.t, sim.eta, sim.nu)

    def _subscribers_ready(self) -> bool:
        """Lockstep start gate: enough subscribers on odom and on the ground truth.

        With actuators and a gated odom (``min_odom_subscribers`` > 0) also an
        ``actuator_commands`` publisher (the allocator, whose first command steps the vessel)
        and ``min_ground_truth_subscribers`` on ``actuator_states``.
        """
        cfg = self.config
        if self._progress_sub is not None and self._progress_sub.get_publisher_count() < 1:
            return False  # backpressure: the recorder's progress must be heard from t = 0
        if self._loop_pub.get_subscription_count() < cfg.min_odom_subscribers:
            return False
        if self.sensor is not None and cfg.min_measurement_subscribers > 0:
            out = self._pose_pub if self._pose_pub is not None else self._odom_pub
            if out.get_subscription_count() < cfg.min_measurement_subscribers:
                return False
        if self.actuated and cfg.min_odom_subscribers > 0:
            if self._command_sub.get_publisher_count() < 1:
                return False
            return self._ground_truth_ready(self._states_pub)
        return self._ground_truth_ready()

    def _realtime_ready(self) -> bool:
        """Realtime start gate (``min_command_publishers``; 0: start at the first tick).

        The command subscription must have that many publishers, the state output (``pose``
        with the pose-only sensor, else ``odom``) a subscriber and every ground-truth topic
        ``min_ground_truth_subscribers`` subscribers, so the first states are neither
        integrated under a zero command nor lost only because discovery has not matched the
        controller, the observer or the recorder yet.
        """
        cfg = self.config
        if cfg.min_command_publishers == 0:
            return True
        if self._command_sub.get_publisher_count() < cfg.min_command_publishers:
            return False
        output = self._pose_pub if self._pose_pub is not None else self._odom_pub
        if output.get_subscription_count() < 1:
            return False
        return self._ground_truth_ready(self._truth_pub)

    def _ground_truth_ready(self, extra=None) -> bool:
        """Whether each ``ground_truth/*`` publisher (and ``extra``) has enough subscribers.

        Enough: ``min_ground_truth_subscribers``.
        """
        gated = [self._fu_pub, self._delta_pub, self._applied_pub]
        if extra is not None:
            gated.append(extra)
        return all(p.get_subscription_count() >= self.config.min_ground_truth_subscribers
                   for p in gated)

    def _step(self, periods: int = 1) -> None:
        stop = self.config.stop_after_s
        if stop > 0.0:
            periods = max(1, min(periods, round((stop - self.sim.t) / self.period)))
        self._advance(periods * self.period)
        self._report_fault()
        if not self.sim.healthy:
            self.get_logger().fatal(f"simulation diverged at t = {self.sim.t:.3f} s")
            self._finish(code=1)
            return
        if stop > 0.0 and self.sim.t >= stop - 1e-9:
            self._publish_state()
            if self.lockstep:
                self._final = True  # end once the command for the final state is in
            else:
                self._finish()
            return
        self._publish_state()

    def _report_fault(self) -> None:
        """Once the fault is in effect: say so, and report it on actuator_faults if told to."""
        f = self._fault
        if f is None or self.sim.t < f.at_s - 1e-12:
            return
        self._fault = None  # once
        value = 0.0 if f.kind is FaultKind.ZERO else float(self.sim.actuators[f.index])
        self.get_logger().warn(f"t = {self.sim.t:.3f} s: the {f.actuator} failed ({f.kind.value})"
                               + ("; reported on actuator_faults" if self._faults_pub else ""))
        if self._faults_pub is not None:
            self._faults_pub.publish(joint_state_from_faults({f.index: value}, self.stamp(),
                                                             self._frames))

    def _finish(self, code: int = 0) -> None:
        self.done = True
        wall = max(self._wall_now() - self._wall_start, 1e-9)
        self.get_logger().info(
            f"simulation ended at t = {self.sim.t:.3f} s: {self.commands} commands, "
            f"{self.rejected} rejected, {self.watchdog_trips} watchdog trips; "
            f"{wall:.3f} s wall time since the first state"
            + (f" ({self.slipped_s:.3f} s slipped)" if self.slipped_s else "") + ", "
            f"{round(self.sim.t / self.period) / wall:.1f} steps/s"
            + ("" if self._progress_sub is None else
               f"; held {self.holds} commands for the recorder ({self.held_s:.3f} s)"
               + (f", gave up on it {self.recorder_timeouts} time(s)"
                  if self.recorder_timeouts else ""))
            + ("" if self.sensor is None else
               f"; sensor: {self.sensor.samples} samples, {self.sensor.dropped} dropped"))
        self.exit_code = code  # run_node's spin loop ends after this callback

    # ------------------------------------------------------------------- callbacks

    def _on_command(self, msg: Wrench) -> None:
        if self.done:
            return
        try:
            tau = tau_from_wrench(msg, self._frames)
        except InvalidMessage as exc:
            self.rejected += 1
            self.get_logger().warn(f"ignoring command: {exc}", throttle_duration_sec=1.0)
            return
        self._take_command(tau)

    def _on_actuator_command(self, msg: JointState) -> None:
        if self.done:
            return
        try:
            command, _ = actuators_from_joint_state(msg, self._frames)
        except InvalidMessage as exc:
            self.rejected += 1
            self.get_logger().warn(f"ignoring actuator command: {exc}",
                                   throttle_duration_sec=1.0)
            return
        self._take_command(command)

    def _take_command(self, command: np.ndarray) -> None:
        """Hold a valid command (a wrench or actuator values); in lockstep, step with it."""
        self.commands += 1
        self._last_command_wall = self._wall_now()
        self.sim.set_command(command)
        if self.lockstep and self._awaiting:
            self._awaiting = False
            if self._final:
                self._finish()
                return
            if self._recorder_behind():
                self._held, self._held_since = True, self._last_command_wall
                self.holds += 1
                self.get_logger().info(
                    f"waiting for the recorder at t = {self.sim.t:.3f} s (it reported "
                    f"{self._recorded} messages per step topic)", throttle_duration_sec=5.0)
                return  # stepped by _on_recorder_progress once the recorder caught up
            self._step()

    def _recorder_behind(self) -> bool:
        """Backpressure: the next state would be more than ``max_recorder_lag`` steps ahead."""
        if self._progress_sub is None or self.recorder_timeouts:
            return False
        return round(self.sim.t / self.period) + 1 - self._recorded > self.max_recorder_lag

    def _on_recorder_progress(self, msg: UInt64) -> None:
        if int(msg.data) > self._recorded:  # news: the recorder wrote more
            self._progress_wall = self._wall_now()
        self._recorded = int(msg.data)
        if self._held and not self.done and not self._recorder_behind():
            self._release()

    def _release(self) -> None:
        """Step with the held command (the recorder caught up, or was given up on)."""
        self._held = False
        now = self._wall_now()
        self.held_s += now - self._held_since
        # the watchdog measures the commander's silence, not the recorder's
        self._last_command_wall = now
        self._step()

    def _recorder_silent(self, now: float) -> bool:
        """A held command has waited ``recorder_timeout_s`` with the recorder's count still."""
        last = max(self._held_since, self._progress_wall)
        return self._held and now - last > self.recorder_timeout_s

    def _watchdog_expired(self, now: float) -> bool:
        last = self._last_command_wall
        return last is None or now - last > self.config.watchdog_s

    def _zero_thrust(self) -> None:
        held = self.sim.command if self.actuated else self.sim.tau
        if np.any(held != 0.0):
            self.watchdog_trips += 1
            self.get_logger().warn(f"no command for {self.config.watchdog_s:g} s: zero "
                                   "thrust", throttle_duration_sec=1.0)
            self.sim.set_command(np.zeros_like(held))

    def _realtime_tick(self) -> None:
        """Integrate the periods that elapsed on the wall clock since the last tick.

        The stamps start at the node clock's time of the first tick, so odometry is never
        older than one period however long the start-up took, and a late tick is caught up
        with several integration periods instead of letting simulated time fall behind.
        """
        if self.done:
            return
        now = self._wall_now()
        if self._pace_origin is None and not self._realtime_ready():
            return  # start gate: time starts once the commander (and recorder) are matched
        if self._pace_origin is None:  # first tick: the initial state, stamped now
            self._pace_origin = now - self.sim.t
            if not self.owns_clock:
                self._start_time = self._ros_now() - self.sim.t
            self._publish_state()
            return
        periods = int((now - self._pace_origin - self.sim.t) / self.period + 1e-6)
        if periods < 1:
            return
        limit = self.config.max_catch_up_periods
        if limit and periods > limit and self.owns_clock:
            # behind the wall clock: let simulated time slip instead of integrating several
            # periods under one command (the nodes run on /clock, so they see no stall)
            self._pace_origin += (periods - limit) * self.period
            self.slipped_s += (periods - limit) * self.period
            periods = limit
        if self._watchdog_expired(now):
            self._zero_thrust()
        self._step(periods=periods)

    def _lockstep_tick(self) -> None:
        if self.done:
            return
        if not self._ready:
            if self._subscribers_ready():
                self._ready = True
                self._wall_start = self._wall_now()
                self._publish_state()
            return
        now = self._wall_now()
        if self._recorder_silent(now):
            self.recorder_timeouts += 1
            self.get_logger().error(
                f"the recorder reported nothing for {self.recorder_timeout_s:g} s while a step "
                f"waited for it (t = {self.sim.t:.3f} s, {self._recorded} messages per step "
                "topic recorded): running on without waiting for it; the bag misses the rest")
            self._release()
            return
        if not self._awaiting:
            return
        if self._last_command_wall is None:
            if self.config.run_up_to_measurement and not self._measured:
                self._awaiting = False  # nothing behind the sensor can answer yet
                self._step()
            elif now - self._published_wall > 0.1:  # waiting for the controller to start
                self._publish_state()
            return
        if self._final and self._watchdog_expired(now):
            self._finish()  # the command for the final state never came
            return
        behind = int((now - self._published_wall) / self.period)
        if self._watchdog_expired(now) and behind >= 1:
            self._zero_thrust()  # free-run at wall pace with zero thrust
            self._awaiting = False
            self._step(periods=behind)


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``usv_simulator`` (``ros2 run usv_control usv_simulator``)."""
    return run_node(SimulatorNode, argv)


if __name__ == "__main__":
    sys.exit(main())
