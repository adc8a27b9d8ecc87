"""``usv_observer``: the EKF of :mod:`usv_control.estimation` between a pose sensor and control.

Subscribes ``pose`` (``geometry_msgs/PoseWithCovarianceStamped``, world ENU: what motion-capture
and GNSS/INS drivers publish) or, with ``input: odometry``, noisy ``nav_msgs/Odometry`` on
``odom_measured`` (remap the source onto it), and the wrench the vessel is driven with:
``cmd_wrench`` (``geometry_msgs/Wrench``, unstamped: stamped with its arrival time on the node
clock), or with ``wrench_input`` the ``geometry_msgs/WrenchStamped`` of ``controller/command`` or
``ground_truth/applied_wrench`` (by their stamps). Publishes ``odom`` (``nav_msgs/Odometry``: the
filtered pose in ``odom`` ENU, the estimated body velocity in ``base_link`` FLU, both with the
filter's covariance) at ``publish_rate_hz`` on the node clock, after each fused measurement, or
(``publish_on: clock``, a lockstep simulation) at each ``/clock`` time, and a status on
``/diagnostics``.

Time: measurements are fused by their stamps (the sample time), never by arrival; each output is
the estimate predicted to the time it is published and stamped with it (with the timer: the
newest point ``k / publish_rate_hz`` of the node clock, so successive outputs are whole periods
apart however the timer jitters), so the sensor's latency is compensated and a controller
stepping on ``odom`` sees the present. With ``publish_on: clock`` the present is the newest
``/clock`` time (whatever ``use_sim_time``): measurements and wrenches wait until ``/clock``
has reached their stamps, are fused with it as the present, and the estimate at that time is
published once per new time, so a lockstep loop simulator -> pose -> observer -> odom ->
controller -> command steps on simulated time alone. Bad input (refused by
the message conversion, or by the filter: non-finite, covariance not symmetric positive
semi-definite, stamped in the future or before the retained history, an outlier by the
filter's innovation gate) is counted per reason and never reaches the estimate. An estimate
that is implausible (non-finite, faster than ``max_speed_m_s`` or ``max_yaw_rate_rad_s``, or a
position jump: :mod:`usv_control.estimation.plausibility`) is never published: it is counted
and the filter restarts from the next measurement. When the newest fused measurement is older than
``measurement_timeout_s`` the node stops publishing, so the controller's own input timeout sends
zero thrust; it resumes with the next valid measurement. The node drives no actuator, so it is a
plain (unmanaged) node.
"""

from __future__ import annotations

import math
import sys
import time
from collections.abc import Callable

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseWithCovarianceStamped, Wrench, WrenchStamped
from nav_msgs.msg import Odometry
from rclpy.node import Node
from rosgraph_msgs.msg import Clock

from usv_control.config.nodes import (
    EKF_PREFIX,
    MeasurementInput,
    ObserverNodeConfig,
    PublishOn,
    WrenchInput,
    observer_param_specs,
)
from usv_control.estimation import (
    MEASUREMENT_REASONS,
    PLAUSIBILITY_REASONS,
    WRENCH_REASONS,
    EkfObserver,
    Estimate,
    ObserverParams,
    PlausibilityCheck,
)
from usv_control.nodes.common import ParameterSet, analysis_publisher, run_node
from usv_control.params import build
from usv_msgs_py.conventions import InvalidMessage
from usv_msgs_py.frames import FrameConvention
from usv_msgs_py.odometry import covariances_from_odometry, odometry_from_state, state_from_odometry
from usv_msgs_py.pose_covariance import pose_from_pose_with_covariance
from usv_msgs_py.qos import (
    ANALYSIS_QOS,
    CLOCK_TICK_QOS,
    COMMAND_QOS,
    DIAGNOSTICS_QOS,
    MEASUREMENT_QOS,
    ODOMETRY_PUBLISHER_QOS,
)
from usv_msgs_py.stamps import seconds_to_time
from usv_msgs_py.wrench import tau_from_wrench, tau_from_wrench_stamped
from usv_sim.parameters import parameter_set

__all__ = ["ObserverNode", "main"]

#: publish_on clock: an input stamped this far [s] beyond the newest /clock is not held for
#: the clock to reach it (the filter refuses it as ``future``).
_CLOCK_AHEAD_S = 1.0
#: Topic of each WrenchStamped input.
_STAMPED_WRENCH_TOPICS = {WrenchInput.CONTROLLER_COMMAND: "controller/command",
                          WrenchInput.APPLIED_WRENCH: "ground_truth/applied_wrench"}


class ObserverNode(Node):
    """Runs one :class:`EkfObserver` on live measurements and wrenches (see the module text)."""

    def __init__(self) -> None:
        super().__init__("usv_observer")
        self._params = ParameterSet(self, observer_param_specs())
        values = self._params.values
        where = "usv_observer."
        ekf = build(ObserverParams, {k[len(EKF_PREFIX):]: v for k, v in values.items()
                                     if k.startswith(EKF_PREFIX)}, prefix=EKF_PREFIX,
                    where=where)
        cfg = build(ObserverNodeConfig, {k: v for k, v in values.items()
                                         if not k.startswith(EKF_PREFIX)
                                         and k != "nominal_model"}, where=where)
        self.config: ObserverNodeConfig = cfg
        self._frames = FrameConvention(cfg.frame_convention)
        self._ekf_params = ekf
        self._model = parameter_set(values["nominal_model"])
        self.observer = EkfObserver(ekf, self._model)
        self._plausible = PlausibilityCheck(cfg.max_speed_m_s, cfg.max_yaw_rate_rad_s,
                                            cfg.max_position_jump_m)
        #: Counters of filters replaced after a non-finite estimate (kept in the totals).
        self._carried: dict[str, int] = {}
        self.counters = {"invalid_measurements": 0, "invalid_wrenches": 0, "wrenches": 0,
                         "published": 0, "republished": 0, "timeouts": 0,
                         "non_finite_estimates": 0,
                         **{f"implausible_{k}": 0 for k in PLAUSIBILITY_REASONS
                            if k != "non_finite"}}
        self._seen_rejected = dict(self.observer.rejected)
        self._timed_out = False
        self._last_published = -math.inf
        self._last_estimate: Estimate | None = None
        self._update_cost = 0.0
        #: publish_on clock: the newest /clock time [s] and the inputs waiting for the next
        self._clock_now = -math.inf
        self._pending: list[tuple[float, Callable[[float], None]]] = []
        self._last_odom: Odometry | None = None
        self._odom_pub = self.create_publisher(Odometry, "odom", ODOMETRY_PUBLISHER_QOS)
        self._diag_pub = analysis_publisher(self, DiagnosticArray, "/diagnostics", DIAGNOSTICS_QOS)
        if cfg.input is MeasurementInput.POSE:
            self.create_subscription(PoseWithCovarianceStamped, "pose", self._on_pose,
                                     MEASUREMENT_QOS)
            source = "pose"
        else:
            self.create_subscription(Odometry, "odom_measured", self._on_odometry,
                                     MEASUREMENT_QOS)
            source = "odom_measured"
        if cfg.wrench_input is WrenchInput.CMD_WRENCH:
            self.create_subscription(Wrench, "cmd_wrench", self._on_wrench, COMMAND_QOS)
            wrench = "cmd_wrench (stamped on arrival)"
        else:
            wrench = _STAMPED_WRENCH_TOPICS[cfg.wrench_input]
            self.create_subscription(WrenchStamped, wrench, self._on_wrench_stamped,
                                     ANALYSIS_QOS)
        if cfg.publish_on is PublishOn.TIMER:
            self.create_timer(1.0 / cfg.publish_rate_hz, self._on_timer)
        elif cfg.publish_on is PublishOn.CLOCK:
            self.create_subscription(Clock, "/clock", self._on_clock, CLOCK_TICK_QOS)
        self.create_timer(cfg.diagnostics_period_s, self._publish_diagnostics)
        when = {PublishOn.TIMER: f"at {cfg.publish_rate_hz:g} Hz",
                PublishOn.MEASUREMENT: "after each measurement",
                PublishOn.CLOCK: "at each /clock time"}[cfg.publish_on]
        self.get_logger().info(
            f"EKF on {values['nominal_model']}: {source} and {wrench} in, odom out {when}; "
            f"silent after {cfg.measurement_timeout_s:g} s without a valid measurement")

    # ------------------------------------------------------------------------ inputs

    def _now(self) -> float:
        if self.config.publish_on is PublishOn.CLOCK:
            return self._clock_now
        return self.get_clock().now().nanoseconds * 1e-9

    def _take(self, stamp: float, fuse: Callable[[float], None]) -> None:
        """Fuse an input stamped ``stamp`` now, or with ``publish_on: clock`` at a /clock.

        With the clock: once /clock has reached its stamp (a reader behind the loop may hear
        a step's measurement before that step's /clock; before the first /clock everything
        waits). One stamped beyond :data:`_CLOCK_AHEAD_S` of the newest /clock goes to the
        filter at once, which refuses it as ``future``.
        """
        if self.config.publish_on is PublishOn.CLOCK and (
                self._clock_now == -math.inf or stamp <= self._clock_now + _CLOCK_AHEAD_S):
            self._pending.append((stamp, fuse))
        else:
            fuse(self._now())

    def _on_pose(self, msg: PoseWithCovarianceStamped) -> None:
        try:
            eta, cov, stamp = pose_from_pose_with_covariance(msg, self.config.world_frame,
                                                             self._frames)
        except InvalidMessage as exc:
            self._invalid(exc)
            return

        def fuse(now: float) -> None:
            start = time.perf_counter()
            self._fused(self.observer.add_pose(stamp, eta, cov, now), start, now)
        self._take(stamp, fuse)

    def _on_odometry(self, msg: Odometry) -> None:
        cfg = self.config
        try:
            eta, nu, stamp = state_from_odometry(msg, cfg.world_frame, cfg.body_frame,
                                                 self._frames)
            pose_cov, twist_cov = covariances_from_odometry(msg, self._frames)
        except InvalidMessage as exc:
            self._invalid(exc)
            return

        def fuse(now: float) -> None:
            start = time.perf_counter()
            ok = self.observer.add_odometry(stamp, eta, pose_cov, nu, twist_cov, now)
            self._fused(ok, start, now)
        self._take(stamp, fuse)

    def _invalid(self, exc: InvalidMessage) -> None:
        self.counters["invalid_measurements"] += 1
        self.get_logger().warn(f"ignoring measurement: {exc}", throttle_duration_sec=2.0)

    def _fused(self, ok: bool, start: float, now: float) -> None:
        """Bookkeeping after a measurement went to the filter (``ok``: it was fused)."""
        self._update_cost = time.perf_counter() - start
        if not ok:
            rejected = self.observer.rejected
            reason = next((k for k, v in rejected.items() if v != self._seen_rejected.get(k)),
                          "unknown")
            self._seen_rejected = dict(rejected)
            self.get_logger().warn(f"measurement rejected: {reason}", throttle_duration_sec=2.0)
            return
        if self.config.publish_on is PublishOn.MEASUREMENT:
            self._publish(now, now)

    def _on_wrench(self, msg: Wrench) -> None:
        try:
            tau = tau_from_wrench(msg, self._frames)
        except InvalidMessage as exc:
            self._invalid_wrench(exc)
            return
        # stamped on arrival: with publish_on clock the newest /clock time (before the first
        # one, the time of the first)
        if self.config.publish_on is PublishOn.CLOCK and self._clock_now == -math.inf:
            self._pending.append((-math.inf, lambda now: self._add_wrench(now, tau, now)))
            return
        now = self._now()
        self._add_wrench(now, tau, now)

    def _on_wrench_stamped(self, msg: WrenchStamped) -> None:
        try:
            tau, stamp = tau_from_wrench_stamped(msg, self.config.body_frame, self._frames)
        except InvalidMessage as exc:
            self._invalid_wrench(exc)
            return
        self._take(stamp, lambda now: self._add_wrench(stamp, tau, now))

    def _add_wrench(self, stamp: float, tau: np.ndarray, now: float) -> None:
        if self.observer.add_wrench(stamp, tau, now):
            self.counters["wrenches"] += 1

    def _invalid_wrench(self, exc: InvalidMessage) -> None:
        self.counters["invalid_wrenches"] += 1
        self.get_logger().warn(f"ignoring wrench: {exc}", throttle_duration_sec=2.0)

    # ------------------------------------------------------------------------ output

    def _on_clock(self, msg: Clock) -> None:
        """publish_on clock: fuse what came since the last /clock, then publish at its time."""
        t = msg.clock.sec + 1e-9 * msg.clock.nanosec
        repeat = t <= self._clock_now
        self._clock_now = max(self._clock_now, t)
        due = [f for st, f in self._pending if st <= self._clock_now]
        self._pending = [(st, f) for st, f in self._pending if st > self._clock_now]
        for fuse in due:
            fuse(self._clock_now)
        if (repeat and not due and self._last_odom is not None
                and self._last_published == self._clock_now):
            # a lockstep simulator re-publishing the state it waits on: so is its estimate
            # (a consumer that missed it answers now, one that has it ignores the duplicate)
            self._odom_pub.publish(self._last_odom)
            self.counters["republished"] += 1
            return
        self._publish(self._clock_now, self._clock_now)

    def _on_timer(self) -> None:
        # stamps on the grid k / publish_rate_hz of the node clock, so a consumer stepping on
        # odom (a controller with trigger odometry) sees states one period apart however the
        # timer jitters; a grid point the timer missed is skipped, one is never repeated
        now = self._now()
        rate = self.config.publish_rate_hz
        self._publish(math.floor(now * rate + 1e-6) / rate, now)

    def _publish(self, t: float, now: float) -> None:
        """Publish the estimate at ``t <= now`` unless there is none or the input timed out."""
        obs = self.observer
        if not obs.initialized:
            return
        age = obs.time_since_valid(now)
        if age > self.config.measurement_timeout_s:
            if not self._timed_out:
                self._timed_out = True
                self.counters["timeouts"] += 1
                self.get_logger().warn(f"no valid measurement for {age:.2f} s: odom stopped")
            return
        if self._timed_out:
            self._timed_out = False
            self.get_logger().info("valid measurements again: odom resumed")
        # a measurement stamped slightly ahead of this clock (within future_tolerance_s)
        # starts the history after ``t``: estimate from its start then
        t = max(t, obs.history_start)
        if t <= self._last_published:
            return  # one estimate per stamp
        est = obs.estimate(t)
        # judged against the last published output, also across restarts of the filter: a
        # restart (after an outage, or from a measurement the gate could not judge) may start
        # anywhere, and the allowed reach grows with the time since that output
        reason = self._plausible.check(t, est.eta, est.nu)
        if reason is None and not np.isfinite(est.covariance).all():
            reason = "non_finite"
        if reason is not None:
            key = ("non_finite_estimates" if reason == "non_finite"
                   else f"implausible_{reason}")
            self.counters[key] += 1
            self.get_logger().error(f"implausible estimate ({reason}): not published, filter "
                                    "restarted", throttle_duration_sec=2.0)
            self._restart_filter()
            return
        cfg = self.config
        self._last_odom = odometry_from_state(est.eta, est.nu, t, cfg.world_frame,
                                              cfg.body_frame, est.pose_covariance,
                                              est.twist_covariance, convention=self._frames)
        self._odom_pub.publish(self._last_odom)
        self._last_published = t
        self._last_estimate = est
        self.counters["published"] += 1

    def _restart_filter(self) -> None:
        """Replace the filter (it restarts from the next measurement), keeping its counters."""
        for key, value in self._filter_counters(self.observer).items():
            self._carried[key] = self._carried.get(key, 0) + value
        self.observer = EkfObserver(self._ekf_params, self._model)
        self._seen_rejected = dict(self.observer.rejected)

    @staticmethod
    def _filter_counters(obs: EkfObserver) -> dict[str, int]:
        out = {"accepted": obs.accepted, "replays": obs.replays,
               "replayed_updates": obs.replayed_updates,
               "reinitialisations": obs.reinitialisations,
               "lost_restarts": obs.lost_restarts}
        out.update({f"rejected_{k}": obs.rejected[k] for k in MEASUREMENT_REASONS})
        out.update({f"rejected_wrench_{k}": obs.rejected_wrench[k] for k in WRENCH_REASONS})
        return out

    # ------------------------------------------------------------------- diagnostics

    def _publish_diagnostics(self) -> None:
        now = self._now()
        obs, cfg = self.observer, self.config
        age = obs.time_since_valid(now)
        if not obs.initialized:
            health, level = "waiting", DiagnosticStatus.WARN
            message = "no valid measurement yet: odom not published"
        elif age > cfg.measurement_timeout_s:
            health, level = "timed_out", DiagnosticStatus.WARN
            message = f"no valid measurement for {age:.2f} s: odom not published"
        else:
            health, level, message = "ok", DiagnosticStatus.OK, "estimating"
        counts = self._filter_counters(obs)
        for key, value in self._carried.items():
            counts[key] += value
        values = {"health": health, "input": cfg.input.value,
                  "wrench_input": cfg.wrench_input.value, "publish_on": cfg.publish_on.value,
                  "publish_rate_hz": f"{cfg.publish_rate_hz:g}",
                  "measurement_timeout_s": f"{cfg.measurement_timeout_s:g}",
                  "time_since_measurement_s": "n/a" if not math.isfinite(age) else f"{age:.3f}",
                  "last_update_us": f"{1e6 * self._update_cost:.1f}",
                  **{k: str(v) for k, v in counts.items()},
                  **{k: str(v) for k, v in self.counters.items()}}
        est = self._last_estimate
        if health == "ok" and est is not None:  # the newest published estimate
            var = est.covariance.diagonal()
            values["position_sigma_m"] = f"{math.sqrt(max(var[0], var[1])):.3g}"
            values["heading_sigma_rad"] = f"{math.sqrt(var[2]):.3g}"
            values["velocity_sigma"] = np.array2string(np.sqrt(var[3:6]), precision=3)
            values["bias_frd"] = np.array2string(est.bias, precision=3)
        status = DiagnosticStatus(level=level, name=self.get_fully_qualified_name(),
                                  message=message, hardware_id=self.get_namespace(),
                                  values=[KeyValue(key=k, value=v) for k, v in values.items()])
        array = DiagnosticArray(status=[status])
        array.header.stamp = seconds_to_time(max(now, 0.0))
        self._diag_pub.publish(array)


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``usv_observer`` (``ros2 run usv_control usv_observer``)."""
    return run_node(ObserverNode, argv)


if __name__ == "__main__":
    sys.exit(main())
