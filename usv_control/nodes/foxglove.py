"""``usv_foxglove``: the live view, the stack's topics served over the Foxglove WebSocket protocol.

The ROS ``foxglove_bridge`` is a C++ package; this node serves the same protocol from Python
with the Foxglove SDK (``foxglove-sdk``), so Foxglove (desktop or web) connects to a running
vessel or simulation with no conversion:

* every ``discovery_period_s`` it looks for topics matching ``topic_whitelist`` whose type is a
  ROS 2 Jazzy standard message and advertises each as a channel with the type's ``ros2msg``
  schema; only while a client watches a channel does it subscribe to the topic (raw CDR, a QoS
  that matches its publishers), so an unwatched topic costs the stack nothing; the bytes go
  out unchanged, stamped with the node clock (``/clock`` with ``use_sim_time``);
* ``max_rate_hz`` is the display rate: the newest message of each watched topic goes out at
  most that often (wall clock; a 1 kHz ground truth becomes 30 Hz on the screen), taken from
  a subscription that keeps only the newest one, so the node's work is per displayed message,
  not per published one; the bag is recorded elsewhere and never decimated;
* it draws the vessel: a ``visualization_msgs/Marker`` hull outline to scale
  (``hull_length_m`` x ``hull_beam_m``) at the pose of ``hull_pose_topic``, published on
  ``hull_marker_topic`` (for RViz or a ``foxglove_bridge``) and served on the same channel,
  and its trail, a ``nav_msgs/Path`` of the last ``trail_length_s`` of those poses on
  ``trail_topic``.

The server binds ``host:port``, 127.0.0.1:8765 by default (this computer only; docs/live_view.md
says how to reach a robot through an SSH tunnel). Run ``usv_foxglove`` or
``usv bringup <scenario> --foxglove``; open ``ws://localhost:8765`` in Foxglove and load
``layouts/usv_control.foxglove.json``. It is a plain node (it drives nothing).
"""

from __future__ import annotations

import sys
import threading
from collections import deque
from collections.abc import Callable
from typing import Any

import foxglove
from foxglove import Capability, Channel, Schema, ServerListener
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Odometry
from nav_msgs.msg import Path as PathMsg
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import InvalidHandle
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.serialization import deserialize_message, serialize_message
from visualization_msgs.msg import Marker

from usv_control.bags.qos import choose_subscription_qos
from usv_control.config.nodes import FoxgloveNodeConfig, foxglove_param_specs
from usv_control.nodes.common import ParameterSet, run_node
from usv_control.nodes.recorder import offered_qos, subscription_profile
from usv_control.params import ParamError, build
from usv_control.viz.bridge import ros2msg_schema, served_topics
from usv_control.viz.hull import hull_outline
from usv_msgs_py.marker import hull_marker
from usv_msgs_py.registry import message_class

__all__ = ["FoxgloveNode", "main"]

NODE_NAME = "usv_foxglove"
#: QoS of the hull marker: the latest one is what matters.
MARKER_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.VOLATILE)


#: How often the ROS subscriptions follow what the clients watch [s, wall].
_SYNC_PERIOD_S = 0.05


def _stamp_ns(msg: PoseStamped) -> int:
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def _never(_data: bytes) -> None:
    """Callback of a sampled subscription (its node is never spun)."""


def _newest_only(profile: QoSProfile) -> QoSProfile:
    """``profile`` keeping only the newest message (the reliability and durability kept)."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                      reliability=profile.reliability, durability=profile.durability)


def _take(sub: Any) -> bytes | None:
    """The newest CDR message waiting in a sampled subscription, or None."""
    try:
        with sub.handle:
            got = sub.handle.take_message(sub.msg_type, True)
    except InvalidHandle:  # destroyed meanwhile
        return None
    return None if got is None else got[0]


class _Watched(ServerListener):
    """What the connected clients subscribe to (called from the server's thread)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._count: dict[str, int] = {}

    def on_subscribe(self, client: Any, channel: Any) -> None:
        with self._lock:
            self._count[channel.topic] = self._count.get(channel.topic, 0) + 1

    def on_unsubscribe(self, client: Any, channel: Any) -> None:
        with self._lock:
            left = self._count.get(channel.topic, 0) - 1
            if left > 0:
                self._count[channel.topic] = left
            else:
                self._count.pop(channel.topic, None)

    def topics(self) -> set[str]:
        """Topics at least one client watches."""
        with self._lock:
            return set(self._count)


class FoxgloveNode(Node):
    """Serves the discovered topics (and the hull marker) to Foxglove clients.

    Args:
        **kwargs: Passed to :class:`rclpy.node.Node` (``context``, ``parameter_overrides``).
    """

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(NODE_NAME, **kwargs)
        params = ParameterSet(self, foxglove_param_specs())
        values = {k: v for k, v in params.values.items() if k != "use_sim_time"}
        cfg: FoxgloveNodeConfig = build(FoxgloveNodeConfig, values, where=f"{NODE_NAME}.")
        self.config = cfg
        try:
            served_topics([], cfg.topic_whitelist)  # a bad pattern fails here, not later
        except ValueError as exc:
            raise ParamError(f"{NODE_NAME}.{exc}") from None
        self._sim_time = bool(self.get_parameter("use_sim_time").value)
        self._watched = _Watched()
        self._fox_context = foxglove.Context()
        try:
            self.server = foxglove.start_server(
                name=NODE_NAME, host=cfg.host, port=cfg.port, context=self._fox_context,
                server_listener=self._watched,
                capabilities=[Capability.Time] if self._sim_time else None)
        except (RuntimeError, OSError, ValueError) as exc:  # e.g. the port is taken
            raise ParamError(f"{NODE_NAME}: cannot serve on {cfg.host}:{cfg.port}: "
                             f"{exc}") from None
        # Subscriptions that are never spun: DDS keeps the newest message of each in its
        # reader, and a timer takes it at the display rate, so the cost is per displayed
        # message, not per published one (a lockstep loop publishes at the machine's pace)
        self._sampling = cfg.max_rate_hz > 0.0
        self._sampler = Node(f"{NODE_NAME}_taps", namespace=self.get_namespace(),
                             context=self.context, use_global_arguments=False,
                             enable_rosout=False, start_parameter_services=False)
        self._channels: dict[str, Channel] = {}
        self._types: dict[str, str] = {}    # served topic -> type (advertised channels)
        self._taps: dict[str, Any] = {}     # topic -> ROS subscription while a client watches
        self._refused: set[str] = set()
        self.forwarded = 0
        self._hull_topic: str | None = None
        self._hull_tap: Any = None
        if cfg.hull_marker:
            self._outline = hull_outline(cfg.hull_length_m, cfg.hull_beam_m)
            self._hull_topic = self.resolve_topic_name(cfg.hull_marker_topic)
            self._hull_pub = self.create_publisher(Marker, cfg.hull_marker_topic, MARKER_QOS)
            self._hull_channel = self._channel(self._hull_topic, "visualization_msgs/msg/Marker")
            self._trail_topic = self.resolve_topic_name(cfg.trail_topic)
            self._trail_pub = self.create_publisher(PathMsg, cfg.trail_topic, MARKER_QOS)
            self._trail_channel = self._channel(self._trail_topic, "nav_msgs/msg/Path")
            self._trail: deque[PoseStamped] = deque(
                maxlen=max(2, round(cfg.trail_length_s * cfg.hull_rate_hz)))
        steady = Clock(clock_type=ClockType.STEADY_TIME)  # no /clock needed for any of them
        self.create_timer(cfg.discovery_period_s, self.discover, clock=steady)
        self.create_timer(_SYNC_PERIOD_S, self.sync, clock=steady)
        if self._sampling:
            self.create_timer(1.0 / cfg.max_rate_hz, self._sample, clock=steady)
        if cfg.hull_marker:
            self.create_timer(1.0 / cfg.hull_rate_hz, self._draw_hull, clock=steady)
        self.get_logger().info(
            f"Foxglove WebSocket server on ws://{cfg.host}:{self.server.port} serving topics "
            f"matching {cfg.topic_whitelist!r} at most {cfg.max_rate_hz:g} Hz each"
            + (f", hull marker on {self._hull_topic}" if self._hull_topic else ""))

    # ------------------------------------------------------------------------- discovery

    def _channel(self, topic: str, msgtype: str) -> Channel:
        channel = Channel(topic, message_encoding="cdr", context=self._fox_context,
                          schema=Schema(name=msgtype, encoding="ros2msg",
                                        data=ros2msg_schema(msgtype).encode()))
        self._channels[topic] = channel
        self._types[topic] = msgtype
        return channel

    def discover(self) -> None:
        """Advertise the wanted topics that appeared since the last look."""
        served, refused = served_topics(self.get_topic_names_and_types(),
                                        self.config.topic_whitelist)
        for topic, reason in refused.items():
            if topic not in self._refused:
                self._refused.add(topic)
                self.get_logger().warning(f"not serving {topic}: {reason}")
        for topic, msgtype in served.items():
            if topic not in self._channels and topic not in self._drawn():
                self._channel(topic, msgtype)
                self.get_logger().info(f"serving {topic} [{msgtype}]")

    def sync(self) -> None:
        """Subscribe on ROS to what a client watches, unsubscribe from what none watches.

        A topic nobody looks at costs the stack nothing: no reader for its publishers, no
        callback here (as ``foxglove_bridge`` does).
        """
        watched = self._watched.topics()
        for topic in list(self._taps):
            if topic not in watched:
                sub = self._taps.pop(topic)
                sub_node = self._sampler if self._sampling else self
                sub_node.destroy_subscription(sub)
        for topic in watched:
            if topic in self._taps or topic not in self._types or topic in self._drawn():
                continue
            infos = self.get_publishers_info_by_topic(topic)
            if not infos:
                continue  # no publisher (any more) to learn the QoS from
            choice = choose_subscription_qos([offered_qos(i) for i in infos],
                                             self.config.queue_depth)
            msg_class = message_class(self._types[topic])
            if self._sampling:  # the newest message only, taken by _sample
                self._taps[topic] = self._sampler.create_subscription(
                    msg_class, topic, _never, _newest_only(subscription_profile(choice)),
                    raw=True)
            else:
                self._taps[topic] = self.create_subscription(
                    msg_class, topic, self._forwarder(self._channels[topic]),
                    subscription_profile(choice), raw=True)
        if self._hull_topic is not None:
            wanted = (self._hull_topic in watched or self._trail_topic in watched
                      or self._hull_pub.get_subscription_count() > 0
                      or self._trail_pub.get_subscription_count() > 0)
            if wanted and self._hull_tap is None:
                self._hull_tap = self._sampler.create_subscription(
                    Odometry, self.config.hull_pose_topic, _never,
                    QoSProfile(depth=1, reliability=ReliabilityPolicy.BEST_EFFORT), raw=True)
            elif not wanted and self._hull_tap is not None:
                self._sampler.destroy_subscription(self._hull_tap)
                self._hull_tap = None

    def _forwarder(self, channel: Channel) -> Callable[[bytes], None]:
        """Callback sending every message of a topic (``max_rate_hz: 0``)."""
        def forward(data: bytes) -> None:
            self._log(channel, data)

        return forward

    def _sample(self) -> None:
        """Display timer: send the newest message of each watched topic, if a new one came."""
        for topic, sub in list(self._taps.items()):
            data = _take(sub)
            if data is not None:
                self._log(self._channels[topic], data)

    def _log(self, channel: Channel, data: bytes) -> None:
        stamp = self.get_clock().now().nanoseconds
        channel.log(data, log_time=stamp)
        self.forwarded += 1
        if self._sim_time:
            self.server.broadcast_time(stamp)

    # ------------------------------------------------------------------------------ hull

    def _drawn(self) -> tuple[str, ...]:
        """Topics this node draws itself (not taken from the graph)."""
        return () if self._hull_topic is None else (self._hull_topic, self._trail_topic)

    def _draw_hull(self) -> None:
        """Hull timer: the newest odometry (if a new one came) as a hull marker and a trail."""
        data = None if self._hull_tap is None else _take(self._hull_tap)
        if data is None:
            return
        odometry = deserialize_message(data, Odometry)
        try:
            marker = hull_marker(odometry, self._outline)
        except ValueError:
            return
        self._hull_pub.publish(marker)
        self._log(self._hull_channel, serialize_message(marker))
        point = PoseStamped(header=odometry.header, pose=odometry.pose.pose)
        if self._trail and _stamp_ns(point) < _stamp_ns(self._trail[-1]):
            self._trail.clear()  # time went back: a new run
        self._trail.append(point)
        trail = PathMsg(header=odometry.header, poses=list(self._trail))
        self._trail_pub.publish(trail)
        self._log(self._trail_channel, serialize_message(trail))

    def destroy_node(self) -> None:
        """Stop the server (clients are disconnected), then the nodes."""
        self.server.stop()
        self._sampler.destroy_node()
        super().destroy_node()


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``usv_foxglove`` (``ros2 run usv_control usv_foxglove``)."""
    return run_node(FoxgloveNode, argv)


if __name__ == "__main__":
    sys.exit(main())
