"""``usv_excite``: the identification manoeuvre, open loop, within force limits (managed node).

Sends the body-force steps of :class:`usv_control.control.excitation.ExcitationSequence` on
``cmd_wrench`` (``geometry_msgs/Wrench``) so a vessel moves in all three axes and a bag of it
can be fitted (``usv identify``). The manoeuvre's time starts at the first odometry after
activation; with ``trigger: odometry`` each new odometry stamp is answered by one command (a
lockstep simulator, or a vessel whose state comes at its control rate), with ``trigger:
timer`` commands go out at ``rate_hz``. The same command, stamped with the state time it was
sent for, goes to ``excite/command`` (``geometry_msgs/WrenchStamped``), which ``usv identify``
reads. Safety: every value is within ``limits``; zero thrust when the odometry is older than
``input_timeout_s``, after ``duration_s``, and for good once the vessel is ``max_distance_m``
from where it started (logged). Managed like the controller: nothing is sent before an
operator activates it (or ``autostart``); deactivate sends zero thrust.
"""

from __future__ import annotations

import math
import sys

import numpy as np
from geometry_msgs.msg import Wrench, WrenchStamped
from nav_msgs.msg import Odometry

from usv_control.config.nodes import ExciteNodeConfig, Trigger, excite_param_specs
from usv_control.control.excitation import ExcitationConfig, ExcitationSequence
from usv_control.nodes.common import ParameterSet, run_node
from usv_control.nodes.managed import ManagedNode
from usv_control.params import ParamError, build, specs_of
from usv_msgs_py.conventions import InvalidMessage
from usv_msgs_py.frames import FrameConvention
from usv_msgs_py.odometry import state_from_odometry
from usv_msgs_py.qos import ANALYSIS_QOS, COMMAND_PUBLISHER_QOS, ODOMETRY_QOS
from usv_msgs_py.wrench import wrench_from_tau, wrench_stamped_from_tau

__all__ = ["ExciteNode", "main"]

_ZERO = np.zeros(3)
_MANOEUVRE_KEYS = {s.name for s in specs_of(ExcitationConfig)}
_NODE_KEYS = {s.name for s in specs_of(ExciteNodeConfig)}


class ExciteNode(ManagedNode):
    """Publishes the identification manoeuvre (see the module text)."""

    def __init__(self) -> None:
        super().__init__("usv_excite")
        self._params = ParameterSet(self, excite_param_specs(), defer_errors=True)
        self.config: ExciteNodeConfig | None = None
        self._sequence: ExcitationSequence | None = None
        self._pubs: list = []
        self._subs: list = []
        self._timer = None
        self._reset()

    def _reset(self) -> None:
        self._active = False
        self._state: tuple[np.ndarray, float] | None = None  # (eta, stamp)
        self._origin: np.ndarray | None = None
        self._t0: float | None = None
        self._answered: float | None = None
        self._stopped = False
        self._finished = False
        self.commands = 0

    # ------------------------------------------------------------------ lifecycle

    def _configure(self) -> None:
        if self._params.problems:
            raise ParamError(next(iter(self._params.problems.values())))
        values = self._params.values
        manoeuvre = build(ExcitationConfig, {k: v for k, v in values.items()
                                             if k in _MANOEUVRE_KEYS}, where="usv_excite.")
        config = build(ExciteNodeConfig, {k: v for k, v in values.items() if k in _NODE_KEYS},
                       where="usv_excite.")
        self.config, self._sequence = config, ExcitationSequence(manoeuvre)
        self._frames = FrameConvention(config.frame_convention)
        self._cmd_pub = self.create_lifecycle_publisher(Wrench, config.command_topic,
                                                        COMMAND_PUBLISHER_QOS)
        self._stamped_pub = self.create_lifecycle_publisher(WrenchStamped, "excite/command",
                                                            ANALYSIS_QOS)
        self._pubs = [self._cmd_pub, self._stamped_pub]
        self._subs = [self.create_subscription(Odometry, config.odom_topic, self._on_odometry,
                                               ODOMETRY_QOS)]
        self.get_logger().info(
            f"configured: steps of {manoeuvre.hold_s:g} s within +-{manoeuvre.limits} "
            f"(N, N, N m) for {manoeuvre.duration_s:g} s, seed {manoeuvre.seed}, "
            f"{config.trigger.value} trigger, stop beyond {config.max_distance_m:g} m")

    def _activate(self) -> None:
        self._reset()
        self._active = True
        self.get_logger().info("active: the manoeuvre starts at the next odometry")
        if self.config.trigger is Trigger.TIMER:
            self._timer = self.create_timer(1.0 / self.config.rate_hz, self._on_timer)

    def _deactivate(self) -> None:
        self._active = False
        if self._timer is not None:
            self.destroy_timer(self._timer)
            self._timer = None
        self._cmd_pub.publish(wrench_from_tau(_ZERO, self._frames))
        self.get_logger().info(f"stopped: zero thrust sent after {self.commands} commands")

    def _cleanup(self) -> None:
        for p in self._pubs:
            self.destroy_publisher(p)
        for s in self._subs:
            self.destroy_subscription(s)
        self._pubs, self._subs = [], []
        self.config = None

    # ------------------------------------------------------------------ callbacks

    def _now(self) -> float:
        return self.get_clock().now().nanoseconds * 1e-9

    def _on_odometry(self, msg: Odometry) -> None:
        cfg = self.config
        try:
            eta, _, stamp = state_from_odometry(msg, cfg.world_frame, cfg.body_frame,
                                                self._frames)
        except InvalidMessage as exc:
            self.get_logger().warn(f"ignoring odometry: {exc}", throttle_duration_sec=2.0)
            return
        self._state = (eta, stamp)
        if self._active and cfg.trigger is Trigger.ODOMETRY and stamp != self._answered:
            self._answered = stamp
            self._command(stamp)

    def _on_timer(self) -> None:
        self._command(self._now())

    def _command(self, t: float) -> None:
        """Send the manoeuvre's wrench for time ``t`` [s] of the node's clock (or a stamp)."""
        tau = _ZERO
        state = self._state
        if state is None:
            return  # nothing to start from yet
        eta, stamp = state
        if self._t0 is None:
            self._t0, self._origin = stamp, eta[:2].copy()
        distance = math.hypot(*(eta[:2] - self._origin))
        if self._stopped:
            pass
        elif distance > self.config.max_distance_m:
            self._stopped = True
            self.get_logger().error(f"{distance:.1f} m from the start (limit "
                                    f"{self.config.max_distance_m:g} m): zero thrust from now")
        elif t - stamp > self.config.input_timeout_s:
            self.get_logger().warn(f"zero thrust: odometry is {t - stamp:.2f} s old",
                                   throttle_duration_sec=2.0)
        else:
            elapsed = t - self._t0
            if elapsed >= self._sequence.config.duration_s and not self._finished:
                self._finished = True
                self.get_logger().info(f"manoeuvre complete after {elapsed:.1f} s: zero thrust")
            tau = self._sequence(elapsed)
        self._cmd_pub.publish(wrench_from_tau(tau, self._frames))
        self._stamped_pub.publish(wrench_stamped_from_tau(tau, max(t, 0.0),
                                                          self.config.body_frame,
                                                          self._frames))
        self.commands += 1


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``usv_excite`` (``ros2 run usv_control usv_excite``)."""
    return run_node(ExciteNode, argv)


if __name__ == "__main__":
    sys.exit(main())
