"""``usv_controller``: RBF-FTFOSMC (or a baseline) at a fixed rate behind standard messages.

Subscribes ``odom`` (``nav_msgs/Odometry``) and ``reference_path`` (``nav_msgs/Path``, each pose
stamped with the time it is desired); publishes ``cmd_wrench`` (``geometry_msgs/Wrench``, body
FLU), the same command stamped with the state time it was computed for on
``controller/command`` (``geometry_msgs/WrenchStamped``, for analysis), the diagnostics
vectors ``controller/tracking_error``, ``controller/sliding_surface`` and
``controller/uncertainty_estimate`` (``geometry_msgs/Vector3Stamped``, world ENU with z the
heading component counter-clockwise) and a status on ``/diagnostics``. The three topic names
are parameters (``odom_topic``, ``path_topic``, ``command_topic``) and so are the frames
(``frame_convention``: REP-103 ENU/FLU by default, or NED/FRD; ``world_frame``, ``body_frame``),
so a parameter file alone fits the node into a lab stack (``config/cybership_suite.yaml``).

All maths is the core controller object; this node converts messages, holds parameters and
guards the inputs: invalid or stale odometry and invalid or ended paths are counted and
warned about (throttled), a non-finite command (or an overflow inside the law, e.g. from a
finite but huge state) is never published: the law is reset and zero thrust sent, counted as
``non_finite_commands``; and the node commands zero thrust when it has had no valid state or
reference for ``input_timeout_s``. Every command is bounded
(:class:`usv_control.control.command_guard.CommandGuard`): never beyond ``command_bound`` (or
the law's own ``saturation`` when smaller), clipped and counted as ``clipped_commands``; a law
whose unsaturated command exceeds ``absurd_factor`` times the bound is reset
(``absurd_resets``) and the clipped command is sent.

Reference paths are taken in off the control thread: the subscription delivers raw CDR,
which a thread of its own (:class:`_LatestWork`) decodes straight into arrays
(:func:`usv_msgs_py.cdr.reference_from_path_cdr`) and turns into a spline; the new reference
replaces the old one in one assignment, between two control steps, and a step reads it once.
A path that arrives while the previous one is still being taken in replaces it in the queue
(``superseded_paths``), so a planner publishing faster than the intake never builds a
backlog. ``/diagnostics`` reports the longest gap between control steps of each window
(``max_step_gap_ms``), the cost of the last intake (``path_intake_ms``) and the commands sent
while a path was being taken in (``steps_during_intake``: control went on meanwhile).

Achieved-wrench feedback (``achieved_wrench_feedback``): each ``allocator/achieved_wrench``
is fed to the law (:meth:`feed_achieved`) as the wrench the last command produced. With the
odometry trigger (lockstep) the order matters and DDS gives none across topics: the
allocator's answer to command k and the simulator's state k+1 (stepped by the allocator's
actuator command) race. So in lockstep with feedback the node owes one achieved wrench per
command it sent, and the step for a new state waits until every owed one has come
(``deferred_steps``): exactly the offline loop, step k, feed achieved k, step k+1. The
allocator answers every request once (a refused one too), so the wait ends with the answer;
should it not come within ``achieved_wrench_timeout_s`` of wall time the step runs without
it (``achieved_timeouts``; a lockstep run sets it long, so that a slow machine does not change
the result). Without feedback, or with the timer trigger, nothing waits.
"""

from __future__ import annotations

import sys
import threading
import time
from collections.abc import Callable

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import Vector3Stamped, Wrench, WrenchStamped
from nav_msgs.msg import Odometry, Path
from rclpy.clock import Clock, ClockType

from usv_control.config.nodes import ControllerNodeConfig, Trigger, controller_node_param_specs
from usv_control.control.command_guard import CommandGuard
from usv_control.control.controllers import controller_config, make_controller
from usv_control.control.trajectories import SampledReference
from usv_control.nodes.common import (
    ParameterSet,
    analysis_publisher,
    heard_by_all,
    listened,
    publish_status,
    run_node,
)
from usv_control.nodes.managed import ManagedNode
from usv_control.params import ParamError, build, specs_of
from usv_msgs_py.cdr import reference_from_path_cdr
from usv_msgs_py.cdr_control import state_from_odometry_cdr, wrench_cdr
from usv_msgs_py.conventions import InvalidMessage
from usv_msgs_py.frames import FrameConvention
from usv_msgs_py.qos import (
    ANALYSIS_QOS,
    COMMAND_PUBLISHER_QOS,
    COMMAND_QOS,
    DIAGNOSTICS_QOS,
    ODOMETRY_QOS,
    PATH_QOS,
)
from usv_msgs_py.vector3 import vector3_stamped_from_array
from usv_msgs_py.wrench import tau_from_wrench, wrench_stamped_from_tau

__all__ = ["ControllerNode", "main"]

_NODE_KEYS = {s.name for s in specs_of(ControllerNodeConfig)}
#: Parameters only an unconfigured node takes (the law's kind and the node settings).
_READ_AT_CONFIGURE = (_NODE_KEYS | {"controller"}) - {"autostart"}
_ZERO = np.zeros(3)
#: Longest wait [s] for the path intake thread when the node is destroyed.
_INTAKE_JOIN_S = 2.0
#: Period [s] of the wall-clock check of a step deferred for an achieved wrench.
_OWED_CHECK_S = 0.05


class _LatestWork:
    """Runs ``work(item)`` on a thread of its own for the newest submitted item only.

    :meth:`submit` never blocks on the work: an item still waiting when a newer one comes is
    dropped and counted in :attr:`superseded`. ``work`` must not raise (after :meth:`stop`,
    an error of a work still running is swallowed).
    """

    def __init__(self, work: Callable[[bytes], None], name: str) -> None:
        self._work = work
        self._cond = threading.Condition()
        self._item: bytes | None = None
        self._stopped = False
        self.superseded = 0
        #: A work is running now (read by other threads: a plain flag, set around the work).
        self.busy = False
        self._thread = threading.Thread(target=self._run, name=name, daemon=True)
        self._thread.start()

    def submit(self, item: bytes) -> None:
        """Queue ``item``, replacing one not yet started."""
        with self._cond:
            if self._item is not None:
                self.superseded += 1
            self._item = item
            self._cond.notify()

    def stop(self, timeout_s: float) -> None:
        """Drop what is queued, let the running work end (at most ``timeout_s``), stop."""
        with self._cond:
            self._stopped = True
            self._item = None
            self._cond.notify()
        self._thread.join(timeout_s)

    def _run(self) -> None:
        while True:
            with self._cond:
                while self._item is None and not self._stopped:
                    self._cond.wait()
                if self._stopped:
                    return
                item, self._item = self._item, None
            self.busy = True
            try:
                self._work(item)
            except Exception:
                if not self._stopped:  # a bug: let it show
                    raise
                return  # the node went away under a long work (e.g. its logger)
            finally:
                self.busy = False


class ControllerNode(ManagedNode):
    """Runs one core controller object on live odometry and reference paths (managed node).

    Parameters are declared at start; configure validates them and builds the law, the
    publishers and subscriptions; only an active node publishes commands (see
    :mod:`usv_control.nodes.managed`). Gains may change in any state (a configured law is
    rebuilt from rest); the node settings and the law's kind only while unconfigured.
    """

    def __init__(self) -> None:
        super().__init__("usv_controller")
        specs = controller_node_param_specs()
        self._params = ParameterSet(self, specs, dynamic=[s.name for s in specs],
                                    on_change=self._on_parameters, defer_errors=True)
        self.config: ControllerNodeConfig | None = None  # set by configure
        self.period = 0.0
        self._law = None
        self._guard: CommandGuard | None = None
        self._active = False
        self._own_pubs: list = []
        self._own_subs: list = []
        self._intake: _LatestWork | None = None
        self._control_timer = None
        # /diagnostics in every state (it reports the state); the rest is built by configure
        self._diag_pub = analysis_publisher(self, DiagnosticArray, "/diagnostics", DIAGNOSTICS_QOS)
        self._diag_timer = None
        period = self._params.values["diagnostics_period_s"]
        self._set_diagnostics_period(period)
        self.counters = {"steps": 0, "fallback_steps": 0, "invalid_odometry": 0,
                         "duplicate_odometry": 0, "stale_odometry": 0, "invalid_path": 0,
                         "ended_path": 0, "overruns": 0, "resets": 0,
                         "non_finite_commands": 0, "clipped_commands": 0,
                         "absurd_resets": 0, "paths": 0, "activations": 0,
                         "achieved_wrenches": 0, "invalid_achieved": 0,
                         "deferred_steps": 0, "achieved_timeouts": 0,
                         "steps_during_intake": 0}
        self._sync_achieved = False  # lockstep with feedback: a step waits for the answer
        self._achieved_sub = None
        self._owed_timer = None
        self._forget_inputs()
        self._status = ("unconfigured: commanding nothing", DiagnosticStatus.WARN)
        self._step_cost = 0.0
        self._path_intake_s: float | None = None  # cost of the last accepted path's intake
        self._last_step_wall: float | None = None  # time.monotonic() of the last command
        self._max_step_gap = 0.0  # longest gap between commands in this diagnostics window
        self._active_since: float | None = None  # node-clock time of the last activation

    def _forget_inputs(self) -> None:
        self._state = None          # (eta, nu, stamp_s) of the last valid odometry
        # replaced whole by the intake thread; a control step reads it once
        self._reference: SampledReference | None = None
        self._last_stamp = None
        self._answered_stamp = None  # odometry trigger: stamp of the last state answered
        self._ready = False  # subscriber start gate passed
        self._forget_owed()

    def _forget_owed(self) -> None:
        self._owed = 0  # lockstep feedback: commands sent whose achieved wrench is still due
        self._deferred: float | None = None  # stamp of the state whose step waits for it
        self._deferred_wall = 0.0  # time.monotonic() when that step was deferred

    def _set_diagnostics_period(self, period_s: float) -> None:
        if self._diag_timer is not None:
            self.destroy_timer(self._diag_timer)
        self._diag_timer = self.create_timer(period_s, self._publish_diagnostics)

    # ------------------------------------------------------------------ configuration

    def _make_law(self, values: dict, period: float):
        """The law of ``values`` and the guard of its commands (raises ParamError)."""
        law = {k: v for k, v in values.items() if k not in _NODE_KEYS}
        cfg = controller_config(law, where="usv_controller.")
        guard = CommandGuard(cfg.common.saturation, values["command_bound"],
                             values["absurd_factor"])
        return make_controller(cfg, period), guard

    def _on_parameters(self, values: dict, changed: set[str]) -> None:
        """Validate a run-time change; a configured law is rebuilt from rest on new gains."""
        fixed = sorted(changed & _READ_AT_CONFIGURE)
        if fixed and self.config is not None:
            raise ParamError(f"usv_controller.{fixed[0]}: read at configure; change it while "
                             f"unconfigured (deactivate, cleanup, set, configure)")
        if self.config is not None and changed - _READ_AT_CONFIGURE - {"autostart"}:
            self._law, self._guard = self._make_law(values, self.period)  # raises if bad
            self.counters["resets"] += 1
            self.get_logger().warn("gains changed: controller state reset")

    def _configure(self) -> None:
        if self._params.problems:
            raise ParamError(next(iter(self._params.problems.values())))
        values = self._params.values
        config = build(ControllerNodeConfig,
                       {k: v for k, v in values.items() if k in _NODE_KEYS},
                       where="usv_controller.")
        period = 1.0 / config.rate_hz
        self._law, self._guard = self._make_law(values, period)  # raises ParamError if bad
        self.config, self.period = config, period
        # for the intake thread, beyond a cleanup
        self._world_frame, self._frames = config.world_frame, FrameConvention(
            config.frame_convention)
        self._forget_inputs()
        self._cmd_pub = self.create_lifecycle_publisher(Wrench, config.command_topic,
                                                        COMMAND_PUBLISHER_QOS)
        self._stamped_pub = analysis_publisher(self, WrenchStamped, "controller/command",
                                               ANALYSIS_QOS, managed=True)
        self._err_pub = analysis_publisher(self, Vector3Stamped, "controller/tracking_error",
                                           ANALYSIS_QOS, managed=True)
        self._surf_pub = analysis_publisher(self, Vector3Stamped, "controller/sliding_surface",
                                            ANALYSIS_QOS, managed=True)
        self._est_pub = analysis_publisher(self, Vector3Stamped,
                                           "controller/uncertainty_estimate", ANALYSIS_QOS,
                                           managed=True)
        self._own_pubs = [self._cmd_pub, self._stamped_pub, self._err_pub, self._surf_pub,
                            self._est_pub]
        # paths: raw CDR too, taken in on their own thread (see the module docstring)
        self._intake = _LatestWork(self._take_path, "usv_controller_path_intake")
        self._own_subs = [
            self.create_subscription(Odometry, config.odom_topic, self._on_odometry_cdr,
                                     ODOMETRY_QOS, raw=True),
            self.create_subscription(Path, config.path_topic, self._intake.submit, PATH_QOS,
                                     raw=True)]
        self._achieved_sub = None
        self._sync_achieved = (config.achieved_wrench_feedback
                               and config.trigger is Trigger.ODOMETRY)
        if config.achieved_wrench_feedback:  # anti-windup: what the actuators can deliver
            self._achieved_sub = self.create_subscription(
                WrenchStamped, "allocator/achieved_wrench", self._on_achieved, COMMAND_QOS)
            self._own_subs.append(self._achieved_sub)
        if self._sync_achieved:  # wall clock: a stalled loop is what it watches for
            self._owed_timer = self.create_timer(_OWED_CHECK_S, self._check_owed,
                                                 clock=Clock(clock_type=ClockType.STEADY_TIME))
        self._set_diagnostics_period(config.diagnostics_period_s)
        self._status = ("inactive: commanding nothing", DiagnosticStatus.OK)
        self.get_logger().info(
            f"configured: {self._law.name} at {config.rate_hz:g} Hz ({config.trigger.value} "
            f"trigger), input timeout {config.input_timeout_s:g} s"
            + ("; each step waits for the achieved wrench of the last command"
               if self._sync_achieved else ""))

    def _activate(self) -> None:
        self._law.reset()  # no stale history from before a deactivation
        self._answered_stamp = None
        self._forget_owed()
        self._last_step_wall = None
        self._active = True
        self._active_since = self._now()
        self.counters["activations"] += 1
        self._status = ("active", DiagnosticStatus.OK)
        self.get_logger().info("active: commanding thrust")
        if self.config.trigger is Trigger.TIMER:
            self._control_timer = self.create_timer(self.period, self._on_timer)
            self._on_timer()  # the first command now, not one period later

    def _deactivate(self) -> None:
        self._active = False
        if self._control_timer is not None:
            self.destroy_timer(self._control_timer)
            self._control_timer = None
        self._cmd_pub.publish(wrench_cdr(_ZERO))  # the last command: zero thrust
        self._status = ("inactive: commanding nothing", DiagnosticStatus.OK)
        self.get_logger().info("stopped commanding: zero thrust sent")

    def _cleanup(self) -> None:
        self._active = False
        if self._control_timer is not None:
            self.destroy_timer(self._control_timer)
            self._control_timer = None
        if self._owed_timer is not None:
            self.destroy_timer(self._owed_timer)
            self._owed_timer = None
        self._sync_achieved, self._achieved_sub = False, None
        for sub in self._own_subs:
            self.destroy_subscription(sub)
        for pub in self._own_pubs:
            self.destroy_lifecycle_publisher(pub)
        self._own_subs, self._own_pubs = [], []
        if self._intake is not None:
            self._intake.stop(_INTAKE_JOIN_S)
            self._intake = None
        self.config, self._law = None, None
        self._forget_inputs()
        self._status = ("unconfigured: commanding nothing", DiagnosticStatus.WARN)

    # ------------------------------------------------------------------------ inputs

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_odometry_cdr(self, data: bytes) -> None:
        """Raw odometry, read straight from its CDR: no message objects on the control path.

        The rules and floats of :func:`usv_msgs_py.odometry.state_from_odometry`.
        """
        odometry_trigger = self._active and self.config.trigger is Trigger.ODOMETRY
        try:
            eta, nu, stamp = state_from_odometry_cdr(data, self.config.world_frame,
                                                     self.config.body_frame, self._frames)
        except InvalidMessage as exc:  # malformed bytes included: the node goes on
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
            if self._sync_achieved and self._owed > 0:
                # the achieved wrench of the last command is still on its way: step on it
                # once it is in (_on_achieved), as the offline loop feeds it before the next
                if self._deferred is None:
                    self.counters["deferred_steps"] += 1
                    self._deferred_wall = time.monotonic()
                self._deferred = stamp
                return
            self._control(stamp_hint=stamp)

    def _on_achieved(self, msg: WrenchStamped) -> None:
        """The wrench the allocator could deliver for the last command (body FLU)."""
        if not self._active or self._law is None:
            return
        try:
            tau = tau_from_wrench(msg.wrench, self._frames)
        except InvalidMessage as exc:
            self.counters["invalid_achieved"] += 1
            self.get_logger().warn(f"ignoring achieved wrench: {exc}", throttle_duration_sec=2.0)
            return
        self._law.feed_achieved(tau)
        self.counters["achieved_wrenches"] += 1
        if self._sync_achieved:
            self._owed = max(self._owed - 1, 0)
            if self._owed == 0:
                self._run_deferred()

    def _run_deferred(self) -> None:
        """Take the step that waited for an achieved wrench (lockstep with feedback)."""
        stamp, self._deferred = self._deferred, None
        if stamp is not None and self._active:
            self._control(stamp_hint=stamp)

    def _check_owed(self) -> None:
        """Wall timer: a step deferred beyond ``achieved_wrench_timeout_s`` runs without it."""
        if self._deferred is None or not self._active:
            return
        waited = time.monotonic() - self._deferred_wall
        if waited <= self.config.achieved_wrench_timeout_s:
            return
        self.counters["achieved_timeouts"] += 1
        self.get_logger().warn(f"no achieved wrench for the last command after {waited:.2f} s: "
                               "stepping without it", throttle_duration_sec=2.0)
        self._owed = 0
        self._run_deferred()

    def _take_path(self, data: bytes) -> None:
        """Intake thread: decode a raw ``nav_msgs/Path``, build and swap in its reference."""
        start = time.perf_counter()
        try:
            stamps, poses = reference_from_path_cdr(data, self._world_frame, self._frames)
            reference = SampledReference(stamps, poses)
        except (InvalidMessage, ValueError) as exc:
            self.counters["invalid_path"] += 1
            self.get_logger().warn(f"ignoring reference path: {exc}", throttle_duration_sec=2.0)
            return
        except Exception as exc:  # a bug must not end the intake thread silently
            self.counters["invalid_path"] += 1
            self.get_logger().error(f"ignoring reference path: {type(exc).__name__}: {exc}",
                                    throttle_duration_sec=2.0)
            return
        self._reference = reference  # one assignment: a step sees the old or the new one
        self._path_intake_s = time.perf_counter() - start
        self.counters["paths"] += 1
        self.get_logger().info(f"reference path: {len(stamps)} poses over "
                               f"[{stamps[0]:.2f}, {stamps[-1]:.2f}] s, taken in in "
                               f"{1e3 * self._path_intake_s:.1f} ms",
                               throttle_duration_sec=10.0)

    def destroy_node(self) -> None:
        """Stop the path intake thread, then destroy the node."""
        if self._intake is not None:
            self._intake.stop(_INTAKE_JOIN_S)
        super().destroy_node()

    def _on_timer(self) -> None:
        start = time.perf_counter()
        self._control()
        cost = time.perf_counter() - start
        self._step_cost = cost
        if cost > self.period:
            self.counters["overruns"] += 1

    # ----------------------------------------------------------------------- control

    def _valid_inputs(self, t: float, reference: SampledReference | None) -> str | None:
        """None when state and ``reference`` are usable at time ``t``, else the reason."""
        if self._state is None:
            return "no valid odometry yet"
        if t - self._state[2] > self.config.input_timeout_s:
            self.counters["stale_odometry"] += 1
            return f"odometry is {t - self._state[2]:.2f} s old"
        if reference is None:
            return "no valid reference path yet"
        if not reference.covers(t):
            self.counters["ended_path"] += 1
            return (f"reference path covers [{reference.start:.2f}, "
                    f"{reference.end:.2f}] s, not t = {t:.2f} s")
        return None

    def _stepped(self) -> None:
        """Note a command sent now (``max_step_gap_ms``, ``steps_during_intake``)."""
        if self._intake is not None and self._intake.busy:
            self.counters["steps_during_intake"] += 1  # the intake did not hold control up
        now = time.monotonic()
        if self._last_step_wall is not None:
            self._max_step_gap = max(self._max_step_gap, now - self._last_step_wall)
        self._last_step_wall = now

    def _subscribers_ready(self) -> bool:
        """Start gate: enough subscribers on cmd_wrench and on the diagnostics vectors.

        In lockstep with feedback also an achieved-wrench publisher (every step waits for it).
        """
        cfg = self.config
        if cfg.min_command_subscribers > 0 and not heard_by_all(
                self, self._cmd_pub, cfg.min_command_subscribers):
            return False  # every cmd_wrench subscriber the graph knows, matched too
        if self._sync_achieved and self._achieved_sub.get_publisher_count() < 1:
            return False
        return all(p.get_subscription_count() >= cfg.min_diagnostics_subscribers
                   for p in (self._stamped_pub, self._err_pub, self._surf_pub, self._est_pub))

    def _publish_command(self, tau: np.ndarray) -> None:
        """Send ``tau`` on cmd_wrench; in lockstep with feedback its answer is then owed."""
        if self._sync_achieved:
            self._owed += 1
        self._cmd_pub.publish(wrench_cdr(tau, self._frames))  # bytes: no message object

    def _control(self, stamp_hint: float | None = None) -> None:
        t = stamp_hint if stamp_hint is not None else self._now()
        if not self._ready:
            if not self._subscribers_ready():
                self._status = ("waiting for subscribers", DiagnosticStatus.WARN)
                return
            self._ready = True
        reference = self._reference  # read once: the intake thread may swap it any time
        problem = self._valid_inputs(t, reference)
        if problem is not None:
            self._status = (problem, DiagnosticStatus.WARN)
            if self.config.trigger is Trigger.ODOMETRY and self.counters["steps"] == 0:
                return  # lockstep start-up: the simulator waits until we are ready
            self.get_logger().warn(f"zero thrust: {problem}", throttle_duration_sec=2.0)
            self.counters["fallback_steps"] += 1
            self._publish_command(_ZERO)
            self._stepped()
            self._answered_stamp = stamp_hint
            return
        eta, nu, _ = self._state
        ref = reference.sample(t)
        try:
            tau = self._law.step(t, eta, nu, ref.x_r, ref.x_r_dot, ref.x_r_ddot)
            raw = None if self._law.state is None else self._law.state.tau_unsaturated
        except ArithmeticError:  # e.g. a power of a huge (but finite) error overflows
            tau, raw = np.full(3, np.nan), None
        verdict = self._guard.check(tau, raw)
        tau = verdict.tau
        if verdict.clipped:
            self.counters["clipped_commands"] += 1
            self.get_logger().warn("command beyond command_bound: clipped",
                                   throttle_duration_sec=2.0)
        if verdict.reset == "non_finite":
            self.counters["non_finite_commands"] += 1
            self._law.reset()
            self._status = ("non-finite command: controller reset", DiagnosticStatus.ERROR)
            self.get_logger().error("controller produced a non-finite command; zero thrust "
                                    "and reset", throttle_duration_sec=2.0)
        elif verdict.reset == "absurd":
            self.counters["absurd_resets"] += 1
            self._law.reset()
            self._status = ("absurd command: clipped, controller reset",
                            DiagnosticStatus.ERROR)
            self.get_logger().error(
                f"controller computed an absurd command (beyond {self.config.absurd_factor:g} "
                "x command_bound): sent clipped, controller reset", throttle_duration_sec=2.0)
        else:
            self._status = ("tracking", DiagnosticStatus.OK)
        self.counters["steps"] += 1
        self._publish_command(tau)  # first: the vessel waits for it
        self._stepped()
        self._answered_stamp = stamp_hint
        if listened(self._stamped_pub):
            self._stamped_pub.publish(wrench_stamped_from_tau(tau, t, self.config.body_frame,
                                                              self._frames))
        if (self.counters["steps"] - 1) % self.config.diagnostics_decimation:
            return
        st = self._law.state
        if st is None:  # just reset after a non-finite command: nothing to report
            return
        frame = self.config.world_frame
        if listened(self._err_pub):
            self._err_pub.publish(vector3_stamped_from_array(st.error, t, "world", frame,
                                                             self._frames))
        if listened(self._surf_pub):
            self._surf_pub.publish(vector3_stamped_from_array(
                np.nan_to_num(st.surface), t, "world", frame, self._frames))
        if listened(self._est_pub) and np.isfinite(st.f_hat).all():
            self._est_pub.publish(vector3_stamped_from_array(st.f_hat, t, "world", frame,
                                                             self._frames))

    # ------------------------------------------------------------------- diagnostics

    def _step_gap_text(self) -> str:
        """Longest gap [ms] between commands in the window now ending; starts a new one.

        A gap still open (no command since the last one) counts with its length so far, so a
        controller that stopped stepping shows it; ``n/a`` before the first command.
        """
        if self._last_step_wall is None:
            return "n/a"
        gap = max(self._max_step_gap, time.monotonic() - self._last_step_wall)
        self._max_step_gap = 0.0
        return f"{1e3 * gap:.1f}"

    def _publish_diagnostics(self) -> None:
        message, level = self._status
        values = {"lifecycle_state": self.lifecycle_state}
        if self.configure_error is not None:
            values["configure_error"] = self.configure_error
        config, law = self.config, self._law
        if config is not None:
            values.update({"controller": law.name, "rate_hz": f"{config.rate_hz:g}",
                           "trigger": config.trigger.value})
        values.update({"last_step_cost_ms": f"{1e3 * self._step_cost:.3f}",
                       "max_step_gap_ms": self._step_gap_text(),
                       "path_intake_ms": "n/a" if self._path_intake_s is None
                       else f"{1e3 * self._path_intake_s:.3f}",
                       "active_since_s": "n/a" if self._active_since is None
                       else f"{self._active_since:.6f}",
                       **{k: str(v) for k, v in self.counters.items()}})
        if self._intake is not None:
            values["superseded_paths"] = str(self._intake.superseded)
        st = law.state if law is not None else None
        if st is not None:
            values["tracking_error_ned"] = np.array2string(st.error, precision=4)
            values["saturated_axes"] = str(int(np.count_nonzero(st.saturated)))
        publish_status(self, self._diag_pub, message, level, values, self._now())


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``usv_controller`` (``ros2 run usv_control usv_controller``)."""
    return run_node(ControllerNode, argv)


if __name__ == "__main__":
    sys.exit(main())

