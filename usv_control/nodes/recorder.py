"""``usv_recorder``: record ROS 2 topics into a rosbag2 bag with MCAP storage.

A small, self-contained stand-in for ``ros2 bag record`` (which the PyPI ROS wheels lack):

* discovers topics every ``discovery_period_s`` and subscribes to each wanted topic once it
  has a publisher, with a QoS that matches every offering publisher (see
  :func:`usv_control.bags.qos.choose_subscription_qos`); re-subscribes if a publisher that the
  subscription cannot match appears later;
* subscribes with ``raw=True`` and writes the CDR bytes unchanged, stamped with the node
  clock's ``now()`` at reception (ROS time: wall clock, or ``/clock`` with ``use_sim_time``);
* writes MCAP chunks of ``chunk_size_bytes`` and flushes at least every ``flush_period_s``, so
  a SIGKILL loses only the messages received since the last flush;
* with ``progress_topics``, publishes on ``~/progress`` (``std_msgs/UInt64``) the fewest
  messages written on any of those topics, at least every ``progress_period_s`` and every
  ``progress_every`` messages of each: a lockstep simulator with ``max_recorder_lag`` waits
  on it, so the recorder never falls a subscription depth behind (docs/performance.md);
* on SIGINT/SIGTERM stops discovering, takes the messages already delivered to it (up to
  ``drain_timeout_s``), closes the bag (summary, ``metadata.yaml``) and prints a summary.

Run it as ``usv_recorder --ros-args -p output:=runs/my_bag`` or
``python -m usv_control.nodes.recorder --ros-args ...``. See ``docs/recording.md``.
"""

from __future__ import annotations

import signal
import sys
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import rclpy
from rcl_interfaces.msg import (
    FloatingPointRange,
    IntegerRange,
    ParameterDescriptor,
)
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterUninitializedException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter
from rclpy.qos import (
    DurabilityPolicy,
    HistoryPolicy,
    QoSProfile,
    ReliabilityPolicy,
)
from rclpy.signals import SignalHandlerOptions
from rclpy.subscription import Subscription
from rclpy.topic_endpoint_info import TopicEndpointInfo
from rosbags.interfaces import (
    Qos,
    QosDurability,
    QosHistory,
    QosLiveliness,
    QosReliability,
    QosTime,
)
from std_msgs.msg import UInt64

from usv_control.bags.qos import (
    SubscriptionQos,
    choose_subscription_qos,
    incompatible_offers,
    qos_to_yaml,
)
from usv_control.bags.topics import select_topics
from usv_control.bags.writer import DEFAULT_CHUNK_SIZE, MAX_CHUNK_SIZE, MIN_CHUNK_SIZE, BagWriter
from usv_msgs_py.registry import message_class

__all__ = ["PROGRESS_QOS", "Recorder", "main", "offered_qos", "subscription_profile"]

NODE_NAME = "usv_recorder"
_EXECUTORS = ("events", "single_threaded")
#: QoS of ``~/progress``: only the latest count matters, and it is published at least every
#: ``progress_period_s``. Best effort: a lost sample is replaced by the next one, where a
#: reliable reader would hold every later one until a heartbeat repairs the gap.
PROGRESS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=1,
                          reliability=ReliabilityPolicy.BEST_EFFORT,
                          durability=DurabilityPolicy.VOLATILE)


def _default_output() -> str:
    return "runs/bag_" + datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%SZ")


def _time(duration: Any) -> QosTime:
    ns = int(duration.nanoseconds)
    return QosTime(ns // 1_000_000_000, ns % 1_000_000_000)


def offered_qos(info: TopicEndpointInfo) -> Qos:
    """Convert the QoS of a discovered endpoint into plain rosbags data.

    Args:
        info: One entry of ``Node.get_publishers_info_by_topic``.

    Returns:
        The profile as a :class:`rosbags.interfaces.Qos` (what the bag stores).
    """
    p = info.qos_profile
    return Qos(
        history=QosHistory.__members__.get(p.history.name, QosHistory.UNKNOWN),
        depth=int(p.depth),
        reliability=QosReliability.__members__.get(p.reliability.name, QosReliability.UNKNOWN),
        durability=QosDurability.__members__.get(p.durability.name, QosDurability.UNKNOWN),
        deadline=_time(p.deadline),
        lifespan=_time(p.lifespan),
        liveliness=QosLiveliness.__members__.get(p.liveliness.name, QosLiveliness.UNKNOWN),
        liveliness_lease_duration=_time(p.liveliness_lease_duration),
        avoid_ros_namespace_conventions=bool(p.avoid_ros_namespace_conventions),
    )


def subscription_profile(choice: SubscriptionQos) -> QoSProfile:
    """Build the rclpy QoS profile of a recorder subscription.

    Args:
        choice: Result of :func:`usv_control.bags.qos.choose_subscription_qos`.

    Returns:
        A keep-last profile with the chosen depth, reliability and durability.
    """
    return QoSProfile(
        history=HistoryPolicy.KEEP_LAST,
        depth=choice.depth,
        reliability=(
            ReliabilityPolicy.RELIABLE
            if choice.reliability == QosReliability.RELIABLE
            else ReliabilityPolicy.BEST_EFFORT
        ),
        durability=(
            DurabilityPolicy.TRANSIENT_LOCAL
            if choice.durability == QosDurability.TRANSIENT_LOCAL
            else DurabilityPolicy.VOLATILE
        ),
    )


@dataclass
class _Recorded:
    """A topic being recorded."""

    msgtype: str
    qos: SubscriptionQos
    subscription: Subscription
    n_publishers: int


class Recorder(Node):
    """Node that records topics into one rosbag2/MCAP bag.

    Args:
        context: rclpy context (default: the global one).
        parameter_overrides: Parameter values that replace the declared defaults (tests).

    Raises:
        FileExistsError: The ``output`` folder exists.
    """

    def __init__(
        self,
        *,
        context: rclpy.context.Context | None = None,
        parameter_overrides: list[Parameter] | None = None,
    ) -> None:
        super().__init__(NODE_NAME, context=context, parameter_overrides=parameter_overrides)
        self._declare_parameters()
        gp = self.get_parameter
        self.output = Path(gp("output").value or _default_output()).expanduser().absolute()
        try:
            requested = gp("topics").value or []
        except ParameterUninitializedException:
            requested = []
        self.requested = {self.resolve_topic_name(t) for t in requested if t}
        self.include_hidden = bool(gp("include_hidden").value)
        self.queue_depth = int(gp("queue_depth").value)
        self.executor_kind = str(gp("executor").value)
        if self.executor_kind not in _EXECUTORS:
            raise ValueError(f"executor must be one of {_EXECUTORS}, got {self.executor_kind!r}")
        self.drain_timeout_s = float(gp("drain_timeout_s").value)
        try:
            progress = gp("progress_topics").value or []
        except ParameterUninitializedException:
            progress = []
        #: messages written per progress topic (resolved names)
        self.progress_counts = {self.resolve_topic_name(t): 0 for t in progress if t}
        self._progress_every = int(gp("progress_every").value)
        self._progress_pub = (self.create_publisher(UInt64, "~/progress", PROGRESS_QOS)
                              if self.progress_counts else None)
        self._progress_msg = UInt64()

        self.bag = BagWriter(
            self.output,
            chunk_size=int(gp("chunk_size_bytes").value),
            custom_data={
                "recorder": NODE_NAME,
                "time_base": "ros_time_at_reception_ns",
                "use_sim_time": str(bool(gp("use_sim_time").value)).lower(),
            },
        )
        self.received = 0
        self._recorded: dict[str, _Recorded] = {}
        self._warned: set[str] = set()
        self._clock_now = self.get_clock().now
        # Housekeeping runs on the steady clock: with use_sim_time and no /clock yet (or a
        # paused simulation) a node-clock timer would never fire.
        steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._discovery_timer = self.create_timer(
            float(gp("discovery_period_s").value), self.discover, clock=steady
        )
        self._flush_timer = self.create_timer(
            float(gp("flush_period_s").value), self.bag.flush, clock=steady
        )
        if self._progress_pub is not None:
            self.create_timer(float(gp("progress_period_s").value), self.report_progress,
                              clock=steady)

    def _declare_parameters(self) -> None:
        def desc(text: str, *, frange: tuple[float, float] | None = None,
                 irange: tuple[int, int] | None = None) -> ParameterDescriptor:
            d = ParameterDescriptor(description=text, read_only=True)
            if frange is not None:
                d.floating_point_range = [
                    FloatingPointRange(from_value=frange[0], to_value=frange[1])
                ]
            if irange is not None:
                d.integer_range = [IntegerRange(from_value=irange[0], to_value=irange[1])]
            return d

        self.declare_parameter("output", "", desc(
            "Bag folder to create (must not exist); empty: runs/bag_<UTC timestamp>"))
        self.declare_parameter("topics", Parameter.Type.STRING_ARRAY, desc(
            "Topics to record (relative names resolve in the node namespace); "
            "empty: every discovered topic"))
        self.declare_parameter("include_hidden", False, desc(
            "With an empty topic list, also record hidden topics, /rosout and "
            "/parameter_events"))
        self.declare_parameter("discovery_period_s", 0.2, desc(
            "How often to look for new topics and publishers [s]", frange=(0.01, 10.0)))
        self.declare_parameter("queue_depth", 1000, desc(
            "Minimum keep-last depth of each subscription", irange=(1, 100000)))
        self.declare_parameter("chunk_size_bytes", DEFAULT_CHUNK_SIZE, desc(
            "Uncompressed MCAP chunk size [bytes]", irange=(MIN_CHUNK_SIZE, MAX_CHUNK_SIZE)))
        self.declare_parameter("flush_period_s", 0.5, desc(
            "Close the pending chunk and flush the file at least this often [s] "
            "(bounds what a SIGKILL loses)", frange=(0.01, 60.0)))
        self.declare_parameter("drain_timeout_s", 1.0, desc(
            "On SIGINT/SIGTERM, keep taking already-delivered messages for at most this "
            "long [s]", frange=(0.0, 30.0)))
        self.declare_parameter("progress_topics", Parameter.Type.STRING_ARRAY, desc(
            "Publish on ~/progress (std_msgs/UInt64) the fewest messages written on any of "
            "these topics; empty: no ~/progress"))
        self.declare_parameter("progress_every", 50, desc(
            "Publish ~/progress after every this many messages of each progress topic",
            irange=(1, 100000)))
        self.declare_parameter("progress_period_s", 0.05, desc(
            "And at least this often [s]", frange=(0.001, 10.0)))
        self.declare_parameter("executor", "events", desc(
            "Executor: 'events' (rclpy.experimental.EventsExecutor) or 'single_threaded'"))

    # ------------------------------------------------------------------------- discovery

    def _warn_once(self, key: str, text: str) -> None:
        if key not in self._warned:
            self._warned.add(key)
            self.get_logger().warning(text)

    def discover(self) -> None:
        """Subscribe to new wanted topics and adapt to publishers that appeared."""
        selected, rejected = select_topics(
            self.get_topic_names_and_types(), self.requested, self.include_hidden
        )
        for topic, reason in rejected.items():
            if topic not in self._recorded:
                self._warn_once(f"reject:{topic}", f"not recording {topic}: {reason}")
        for topic, msgtype in selected.items():
            rec = self._recorded.get(topic)
            if rec is None:
                self._start(topic, msgtype)
            elif rec.msgtype == msgtype and self.count_publishers(topic) != rec.n_publishers:
                self._adapt(topic, rec)

    def _start(self, topic: str, msgtype: str) -> None:
        if f"skip:{topic}" in self._warned:
            return
        infos = self.get_publishers_info_by_topic(topic)
        if not infos:
            return  # only subscribers so far: wait for a publisher to learn the QoS
        if not self.bag.has_type(msgtype):
            self._warn_once(f"skip:{topic}", f"not recording {topic}: type {msgtype} is not "
                            "a ROS 2 Jazzy standard message (unknown to the typestore)")
            return
        try:
            msg_class = message_class(msgtype)
        except (ImportError, AttributeError, ValueError) as exc:
            self._warn_once(f"skip:{topic}", f"not recording {topic}: cannot import "
                            f"{msgtype}: {exc}")
            return
        expected = self.bag.type_hash(msgtype)
        offered = {str(i.topic_type_hash) for i in infos} - {"", expected}
        if any(h.startswith("RIHS01_") and set(h[7:]) != {"0"} for h in offered):
            self.get_logger().warning(
                f"{topic}: publisher type hash {', '.join(sorted(offered))} differs from "
                f"Jazzy's {expected} for {msgtype}; recording anyway, but the bag's message "
                "definition may not match the data"
            )
        offers = [offered_qos(i) for i in infos]
        choice = choose_subscription_qos(offers, self.queue_depth)
        for note in choice.notes:
            self.get_logger().warning(f"{topic}: {note}")
        self.bag.add_topic(topic, msgtype, qos_to_yaml(offers))
        sub = self.create_subscription(
            msg_class, topic, self._writer_for(topic), subscription_profile(choice), raw=True
        )
        self._recorded[topic] = _Recorded(msgtype, choice, sub, len(infos))
        self.get_logger().info(
            f"recording {topic} [{msgtype}] {choice.reliability.name.lower()}, "
            f"{choice.durability.name.lower()}, depth {choice.depth}"
        )

    def _adapt(self, topic: str, rec: _Recorded) -> None:
        infos = self.get_publishers_info_by_topic(topic)
        rec.n_publishers = len(infos)
        offers = [offered_qos(i) for i in infos]
        if not incompatible_offers(rec.qos, offers):
            return
        choice = choose_subscription_qos(offers, self.queue_depth)
        self.get_logger().warning(
            f"{topic}: a new publisher does not match the subscription "
            f"({rec.qos.reliability.name.lower()}, {rec.qos.durability.name.lower()}); "
            f"re-subscribing {choice.reliability.name.lower()}, "
            f"{choice.durability.name.lower()} (messages in the switch may be lost)"
        )
        self.destroy_subscription(rec.subscription)
        rec.subscription = self.create_subscription(
            message_class(rec.msgtype), topic, self._writer_for(topic),
            subscription_profile(choice), raw=True,
        )
        rec.qos = choice

    def report_progress(self) -> None:
        """Publish the fewest messages written on any progress topic (``~/progress``)."""
        if self._progress_pub is not None:
            self._progress_msg.data = min(self.progress_counts.values())
            self._progress_pub.publish(self._progress_msg)

    def _writer_for(self, topic: str) -> Callable[[bytes], None]:
        write = self.bag.write
        now = self._clock_now
        if topic not in self.progress_counts:
            def on_message(data: bytes) -> None:
                write(topic, now().nanoseconds, data)
                self.received += 1

            return on_message
        counts, every = self.progress_counts, self._progress_every

        def on_progress_message(data: bytes) -> None:
            write(topic, now().nanoseconds, data)
            self.received += 1
            counts[topic] += 1
            if counts[topic] % every == 0:
                self.report_progress()

        return on_progress_message

    # ---------------------------------------------------------------------------- close

    def stop_discovery(self) -> None:
        """Stop looking for new topics (first step of a shutdown)."""
        self._discovery_timer.cancel()

    def close(self) -> dict[str, int]:
        """Destroy the subscriptions and close the bag.

        Returns:
            Messages recorded per topic.
        """
        for rec in self._recorded.values():
            self.destroy_subscription(rec.subscription)
        self._recorded.clear()
        self._flush_timer.cancel()
        self._discovery_timer.cancel()
        self.bag.close()
        return self.bag.counts


class _Stop:
    """SIGINT/SIGTERM state: the first signal asks for a stop, the second for a fast one."""

    def __init__(self) -> None:
        self.requested = False
        self.forced = False

    def __call__(self, signum: int, frame: Any) -> None:
        if self.requested:
            self.forced = True
        self.requested = True


def _make_executor(kind: str, context: Any) -> Any:
    if kind == "events":
        from rclpy.experimental import EventsExecutor

        return EventsExecutor(context=context)
    return SingleThreadedExecutor(context=context)


def _drain(executor: Any, recorder: Recorder, stop: _Stop) -> None:
    """Take messages already delivered, until 50 ms pass without one or the timeout."""
    deadline = time.monotonic() + recorder.drain_timeout_s
    quiet_since = time.monotonic()
    while not stop.forced and time.monotonic() < deadline:
        before = recorder.received
        executor.spin_once(timeout_sec=0.01)
        now = time.monotonic()
        if recorder.received != before:
            quiet_since = now
        elif now - quiet_since >= 0.05:
            return


def _summary(recorder: Recorder, counts: dict[str, int]) -> str:
    total = sum(counts.values())
    lines = [f"{NODE_NAME}: closed {recorder.output}: {total} messages on {len(counts)} topics"]
    width = max((len(t) for t in counts), default=0)
    types = recorder.bag.topics
    for topic in sorted(counts):
        lines.append(f"  {topic:<{width}}  {counts[topic]:>8}  {types[topic]}")
    return "\n".join(lines)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the recorder until SIGINT/SIGTERM (console script ``usv_recorder``).

    Args:
        argv: Command line (``--ros-args ...``); default ``sys.argv``.

    Returns:
        Exit code: 0 after a clean close, 1 if the bag cannot be created, 2 for bad arguments.
    """
    try:
        rclpy.init(
            args=list(argv) if argv is not None else None,
            signal_handler_options=SignalHandlerOptions.NO,
        )
    except Exception as exc:  # RCLError from a bad --ros-args / params file
        print(f"{NODE_NAME}: cannot initialise ROS: {exc}", file=sys.stderr)
        return 2
    stop = _Stop()
    previous = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM)}
    recorder: Recorder | None = None
    try:
        try:
            recorder = Recorder()
        except FileExistsError as exc:
            print(f"{NODE_NAME}: {exc}", file=sys.stderr)
            return 1
        except Exception as exc:  # invalid parameter values
            print(f"{NODE_NAME}: {type(exc).__name__}: {exc}", file=sys.stderr)
            return 2
        executor = _make_executor(recorder.executor_kind, recorder.context)
        executor.add_node(recorder)
        print(f"{NODE_NAME}: recording to {recorder.output}", flush=True)
        recorder.discover()
        try:
            while not stop.requested:
                executor.spin_once(timeout_sec=0.1)
            recorder.stop_discovery()
            _drain(executor, recorder, stop)
        except (KeyboardInterrupt, ExternalShutdownException):
            pass
        counts = recorder.close()
        print(_summary(recorder, counts), flush=True)
        return 0
    finally:
        if recorder is not None:
            if not recorder.bag.closed:
                recorder.bag.close()
            recorder.destroy_node()
        rclpy.try_shutdown()
        for s, handler in previous.items():
            signal.signal(s, handler)


if __name__ == "__main__":
    sys.exit(main())
