"""``usv_controller``: RBF-FTFOSMC (or a baseline) at a fixed rate behind standard messages.

Subscribes ``odom`` (``nav_msgs/Odometry``) and ``reference_path`` (``nav_msgs/Path``, each pose
stamped with the time it is desired); publishes ``cmd_wrench`` (``geometry_msgs/Wrench``, body
FLU), the same command stamped with the state time it was computed for on
``controller/command`` (``geometry_msgs/WrenchStamped``, for analysis), the diagnostics
vectors ``controller/tracking_error``, ``controller/sliding_surface`` and
``controller/uncertainty_estimate`` (``geometry_msgs/Vector3Stamped``, world ENU with z the
heading component counter-clockwise) and a status on ``/diagnostics``.

All maths is the core controller object; this node converts messages, holds parameters and
guards the inputs: invalid or stale odometry and invalid or ended paths are counted and
warned about (throttled), a non-finite command (or an overflow inside the law, e.g. from a
finite but huge state) is never published: the law is reset and zero thrust sent, counted as
``non_finite_commands``; and the node commands zero thrust when it has had no valid state or
reference for ``input_timeout_s``.
"""

from __future__ import annotations

import sys
import time

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import Vector3Stamped, Wrench, WrenchStamped
from nav_msgs.msg import Odometry, Path
from rclpy.node import Node

from usv_control.bags.typestore import jazzy_typestore
from usv_control.config.nodes import ControllerNodeConfig, Trigger, controller_node_param_specs
from usv_control.control.controllers import controller_config, make_controller
from usv_control.control.trajectories import SampledReference
from usv_control.nodes.common import ParameterSet, analysis_publisher, listened, run_node
from usv_control.params import build, specs_of
from usv_msgs_py.conventions import InvalidMessage
from usv_msgs_py.odometry import state_from_odometry
from usv_msgs_py.path import reference_from_path
from usv_msgs_py.qos import (
    ANALYSIS_QOS,
    COMMAND_PUBLISHER_QOS,
    DIAGNOSTICS_QOS,
    ODOMETRY_QOS,
    PATH_QOS,
)
from usv_msgs_py.stamps import seconds_to_time
from usv_msgs_py.vector3 import vector3_stamped_from_array
from usv_msgs_py.wrench import wrench_from_tau, wrench_stamped_from_tau

__all__ = ["ControllerNode", "main"]

_NODE_KEYS = {s.name for s in specs_of(ControllerNodeConfig)}
_ZERO = np.zeros(3)


class ControllerNode(Node):
    """Runs one core controller object on live odometry and reference paths."""

    def __init__(self) -> None:
        super().__init__("usv_controller")
        specs = controller_node_param_specs()
        dynamic = [s.name for s in specs if s.name not in _NODE_KEYS and s.name != "controller"]
        self._params = ParameterSet(self, specs, dynamic=dynamic, on_change=self._reconfigure)
        values = self._params.values
        self.config: ControllerNodeConfig = build(
            ControllerNodeConfig, {k: v for k, v in values.items() if k in _NODE_KEYS},
            where="usv_controller.")
        self.period = 1.0 / self.config.rate_hz
        self._law = self._make_law(values)
        self._cmd_pub = self.create_publisher(Wrench, "cmd_wrench", COMMAND_PUBLISHER_QOS)
        self._stamped_pub = analysis_publisher(self, WrenchStamped, "controller/command",
                                                  ANALYSIS_QOS)
        self._err_pub = analysis_publisher(self, Vector3Stamped, "controller/tracking_error",
                                              ANALYSIS_QOS)
        self._surf_pub = analysis_publisher(self, Vector3Stamped, "controller/sliding_surface",
                                               ANALYSIS_QOS)
        self._est_pub = analysis_publisher(self, Vector3Stamped, "controller/uncertainty_estimate",
                                              ANALYSIS_QOS)
        self._diag_pub = analysis_publisher(self, DiagnosticArray, "/diagnostics", DIAGNOSTICS_QOS)
        # raw CDR, decoded by rosbags' deserializer: about 3x faster than rclpy's conversion
        # of the Odometry covariances into Python objects, on every control step
        self._decode = jazzy_typestore().deserialize_cdr
        self.create_subscription(Odometry, "odom", self._on_odometry_cdr, ODOMETRY_QOS,
                                 raw=True)
        self.create_subscription(Path, "reference_path", self._on_path, PATH_QOS)
        self._state = None          # (eta, nu, stamp_s) of the last valid odometry
        self._reference: SampledReference | None = None
        self._last_stamp = None
        self.counters = {"steps": 0, "fallback_steps": 0, "invalid_odometry": 0,
                         "duplicate_odometry": 0, "stale_odometry": 0, "invalid_path": 0,
                         "ended_path": 0, "overruns": 0, "resets": 0,
                         "non_finite_commands": 0}
        self._answered_stamp = None  # odometry trigger: stamp of the last state answered
        self._status = ("starting", DiagnosticStatus.WARN)
        self._step_cost = 0.0
        self._ready = False  # subscriber start gate passed
        if self.config.trigger is Trigger.TIMER:
            self.create_timer(self.period, self._on_timer)
        self.create_timer(self.config.diagnostics_period_s, self._publish_diagnostics)
        self.get_logger().info(
            f"{self._law.name} at {self.config.rate_hz:g} Hz ({self.config.trigger.value} "
            f"trigger), input timeout {self.config.input_timeout_s:g} s")

    # ------------------------------------------------------------------ configuration

    def _make_law(self, values: dict):
        law = {k: v for k, v in values.items() if k not in _NODE_KEYS}
        return make_controller(controller_config(law, where="usv_controller."), self.period)

    def _reconfigure(self, values: dict) -> None:
        """Validate and apply run-time gain changes (the controller restarts from rest)."""
        self._law = self._make_law(values)  # raises ParamError on a bad combination
        self.counters["resets"] += 1
        self.get_logger().warn("gains changed: controller state reset")

    # ------------------------------------------------------------------------ inputs

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_odometry_cdr(self, data: bytes) -> None:
        try:
            msg = self._decode(data, "nav_msgs/msg/Odometry")
        except Exception as exc:  # a malformed sample must not stop the node
            self.counters["invalid_odometry"] += 1
            self.get_logger().warn(f"ignoring odometry: undecodable CDR ({exc})",
                                   throttle_duration_sec=2.0)
            return
        self._on_odometry(msg)

    def _on_odometry(self, msg: Odometry) -> None:
        odometry_trigger = self.config.trigger is Trigger.ODOMETRY
        try:
            eta, nu, stamp = state_from_odometry(msg, self.config.world_frame,
                                                 self.config.body_frame)
        except InvalidMessage as exc:
            self.counters["invalid_odometry"] += 1
            self.get_logger().warn(f"ignoring odometry: {exc}", throttle_duration_sec=2.0)
            if odometry_trigger:
                self._control()  # no new state: only the input timeout may act
            return
        if odometry_trigger and stamp == self._answered_stamp:
            # the same state again (a lockstep simulator re-publishing while it waits): a
            # second step would answer it twice and shift the fractional operators' memory
            self.counters["duplicate_odometry"] += 1
            return
        last = self._last_stamp
        if last is not None and (stamp < last or stamp - last > self.config.input_timeout_s):
            self._law.reset()  # time went back or a long gap: start afresh
            self.counters["resets"] += 1
            self.get_logger().info(f"odometry time jumped {last:.3f} s -> {stamp:.3f} s: "
                                   "controller reset")
        self._last_stamp = stamp
        self._state = (eta, nu, stamp)
        if odometry_trigger:
            self._control(stamp_hint=stamp)

    def _on_path(self, msg: Path) -> None:
        try:
            stamps, poses = reference_from_path(msg, self.config.world_frame)
            self._reference = SampledReference(stamps, poses)
        except (InvalidMessage, ValueError) as exc:
            self.counters["invalid_path"] += 1
            self.get_logger().warn(f"ignoring reference path: {exc}", throttle_duration_sec=2.0)
            return
        self.get_logger().info(f"reference path: {len(stamps)} poses over "
                               f"[{stamps[0]:.2f}, {stamps[-1]:.2f}] s")

    def _on_timer(self) -> None:
        start = time.perf_counter()
        self._control()
        cost = time.perf_counter() - start
        self._step_cost = cost
        if cost > self.period:
            self.counters["overruns"] += 1

    # ----------------------------------------------------------------------- control

    def _valid_inputs(self, t: float) -> str | None:
        """None when state and reference are usable at time ``t``, else the reason."""
        if self._state is None:
            return "no valid odometry yet"
        if t - self._state[2] > self.config.input_timeout_s:
            self.counters["stale_odometry"] += 1
            return f"odometry is {t - self._state[2]:.2f} s old"
        if self._reference is None:
            return "no valid reference path yet"
        if not self._reference.covers(t):
            self.counters["ended_path"] += 1
            return (f"reference path covers [{self._reference.start:.2f}, "
                    f"{self._reference.end:.2f}] s, not t = {t:.2f} s")
        return None

    def _subscribers_ready(self) -> bool:
        """Start gate: enough subscribers on cmd_wrench and on the diagnostics vectors."""
        cfg = self.config
        if self._cmd_pub.get_subscription_count() < cfg.min_command_subscribers:
            return False
        return all(p.get_subscription_count() >= cfg.min_diagnostics_subscribers
                   for p in (self._stamped_pub, self._err_pub, self._surf_pub, self._est_pub))

    def _control(self, stamp_hint: float | None = None) -> None:
        t = stamp_hint if stamp_hint is not None else self._now()
        if not self._ready:
            if not self._subscribers_ready():
                self._status = ("waiting for subscribers", DiagnosticStatus.WARN)
                return
            self._ready = True
        problem = self._valid_inputs(t)
        if problem is not None:
            self._status = (problem, DiagnosticStatus.WARN)
            if self.config.trigger is Trigger.ODOMETRY and self.counters["steps"] == 0:
                return  # lockstep start-up: the simulator waits until we are ready
            self.get_logger().warn(f"zero thrust: {problem}", throttle_duration_sec=2.0)
            self.counters["fallback_steps"] += 1
            self._cmd_pub.publish(wrench_from_tau(_ZERO))
            self._answered_stamp = stamp_hint
            return
        eta, nu, _ = self._state
        ref = self._reference.sample(t)
        try:
            tau = self._law.step(t, eta, nu, ref.x_r, ref.x_r_dot, ref.x_r_ddot)
        except ArithmeticError:  # e.g. a power of a huge (but finite) error overflows
            tau = np.full(3, np.nan)
        if not np.isfinite(tau).all():
            self.counters["non_finite_commands"] += 1
            self._law.reset()
            self._status = ("non-finite command: controller reset", DiagnosticStatus.ERROR)
            self.get_logger().error("controller produced a non-finite command; zero thrust "
                                    "and reset", throttle_duration_sec=2.0)
            tau = _ZERO
        else:
            self._status = ("tracking", DiagnosticStatus.OK)
        self.counters["steps"] += 1
        self._cmd_pub.publish(wrench_from_tau(tau))  # first: the vessel waits for it
        self._answered_stamp = stamp_hint
        if listened(self._stamped_pub):
            self._stamped_pub.publish(wrench_stamped_from_tau(tau, t, self.config.body_frame))
        if (self.counters["steps"] - 1) % self.config.diagnostics_decimation:
            return
        st = self._law.state
        if st is None:  # just reset after a non-finite command: nothing to report
            return
        frame = self.config.world_frame
        if listened(self._err_pub):
            self._err_pub.publish(vector3_stamped_from_array(st.error, t, "world", frame))
        if listened(self._surf_pub):
            self._surf_pub.publish(vector3_stamped_from_array(
                np.nan_to_num(st.surface), t, "world", frame))
        if listened(self._est_pub) and np.isfinite(st.f_hat).all():
            self._est_pub.publish(vector3_stamped_from_array(st.f_hat, t, "world", frame))

    # ------------------------------------------------------------------- diagnostics

    def _publish_diagnostics(self) -> None:
        message, level = self._status
        values = {"controller": self._law.name, "rate_hz": f"{self.config.rate_hz:g}",
                  "trigger": self.config.trigger.value,
                  "last_step_cost_ms": f"{1e3 * self._step_cost:.3f}",
                  **{k: str(v) for k, v in self.counters.items()}}
        st = self._law.state
        if st is not None:
            values["tracking_error_ned"] = np.array2string(st.error, precision=4)
            values["saturated_axes"] = str(int(np.count_nonzero(st.saturated)))
        status = DiagnosticStatus(level=level, name=f"{self.get_fully_qualified_name()}",
                                  message=message, hardware_id=self.get_namespace(),
                                  values=[KeyValue(key=k, value=v) for k, v in values.items()])
        array = DiagnosticArray(status=[status])
        array.header.stamp = seconds_to_time(max(self._now(), 0.0))
        self._diag_pub.publish(array)


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``usv_controller`` (``ros2 run usv_control usv_controller``)."""
    return run_node(ControllerNode, argv)


if __name__ == "__main__":
    sys.exit(main())

