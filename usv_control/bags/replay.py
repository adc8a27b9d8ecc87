"""``usv bag replay``: publish a bag's messages over DDS with their recorded timing.

The CDR bytes are published unchanged (``Publisher.publish(bytes)``), topic by topic with the
QoS the original publishers offered (from ``metadata.yaml``; reliable/volatile otherwise),
at the recorded log-time spacing divided by ``rate``. With ``clock`` a ``/clock`` message with
the recorded log time precedes each message, so nodes with ``use_sim_time`` follow the bag.
SIGINT/SIGTERM stop it cleanly. No parameters file: options come from the command line.
"""

from __future__ import annotations

import signal
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import rclpy
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rosbags.interfaces import QosDurability, QosReliability
from rosgraph_msgs.msg import Clock as ClockMsg

from usv_control.bags.bagio import metadata_topics, qos_from_yaml, scan_mcap
from usv_control.bags.info import open_bag_file
from usv_msgs_py.qos import CLOCK_QOS
from usv_msgs_py.registry import message_class

__all__ = ["ReplayOptions", "replay"]


@dataclass(frozen=True)
class ReplayOptions:
    """Options of one replay.

    Attributes:
        rate: Speed factor (2.0 plays twice as fast), > 0.
        topics: Only these topics (empty: all).
        clock: Publish ``/clock`` from the recorded log times.
        loop: Start again at the end (until stopped).
        wait_subscribers: Before the first message, wait until every replayed topic has this
            many subscribers (0: do not wait).
        wait_timeout_s: Give up waiting after this long [s].
    """

    rate: float = 1.0
    topics: tuple[str, ...] = ()
    clock: bool = False
    loop: bool = False
    wait_subscribers: int = 0
    wait_timeout_s: float = 30.0


def _offered(folder: Path) -> dict[str, QoSProfile]:
    """Per-topic publisher QoS from ``metadata.yaml`` (empty if there is none)."""
    out = {}
    for topic, meta in (metadata_topics(folder) or {}).items():
        offers = qos_from_yaml(meta["offered_qos_profiles"])
        if not offers:
            continue
        q = offers[0]
        out[topic] = QoSProfile(
            history=HistoryPolicy.KEEP_LAST, depth=max(int(q.depth or 0), 1000),
            reliability=(ReliabilityPolicy.BEST_EFFORT if q.reliability ==
                         QosReliability.BEST_EFFORT else ReliabilityPolicy.RELIABLE),
            durability=(DurabilityPolicy.TRANSIENT_LOCAL if q.durability ==
                        QosDurability.TRANSIENT_LOCAL else DurabilityPolicy.VOLATILE))
    return out


def replay(bag: str | Path, options: ReplayOptions = ReplayOptions(),
           args: Sequence[str] | None = None, log=print) -> int:
    """Replay a bag; returns the exit code (0 at the end or on SIGINT/SIGTERM)."""
    if options.rate <= 0:
        raise ValueError(f"rate must be > 0, got {options.rate}")
    folder, mcap = open_bag_file(bag)
    wanted = set(options.topics)
    messages = [m for m in scan_mcap(mcap) if not wanted or m.topic in wanted]
    if not messages:
        raise ValueError(f"{folder}: nothing to replay" + (f" on {sorted(wanted)}" if wanted
                                                          else ""))
    messages.sort(key=lambda m: m.t_ns)
    stop = {"requested": False}

    def on_signal(signum: int, frame: object) -> None:
        stop["requested"] = True

    previous = {s: signal.signal(s, on_signal) for s in (signal.SIGINT, signal.SIGTERM)}
    rclpy.init(args=list(args or []), signal_handler_options=SignalHandlerOptions.NO)
    node = rclpy.create_node("usv_replay")
    try:
        qos = _offered(folder)
        types = {m.topic: m.msgtype for m in messages}
        pubs = {t: node.create_publisher(message_class(ty), t,
                                         qos.get(t, QoSProfile(depth=1000)))
                for t, ty in types.items()}
        clock_pub = node.create_publisher(ClockMsg, "/clock", CLOCK_QOS) if options.clock \
            else None
        if options.wait_subscribers > 0:
            deadline = time.monotonic() + options.wait_timeout_s
            while not stop["requested"] and any(
                    p.get_subscription_count() < options.wait_subscribers for p in pubs.values()):
                if time.monotonic() > deadline:
                    log(f"usv bag replay: no {options.wait_subscribers} subscribers after "
                        f"{options.wait_timeout_s:g} s; replaying anyway")
                    break
                time.sleep(0.01)
        log(f"usv bag replay: {len(messages)} messages on {len(pubs)} topics, "
            f"{(messages[-1].t_ns - messages[0].t_ns) * 1e-9:.3f} s at rate {options.rate:g}"
            + (", publishing /clock" if clock_pub else ""))
        t0 = messages[0].t_ns
        passes = 0
        while not stop["requested"]:
            start = time.perf_counter()
            for m in messages:
                if stop["requested"]:
                    break
                target = start + (m.t_ns - t0) * 1e-9 / options.rate
                while (left := target - time.perf_counter()) > 0:
                    time.sleep(left - 5e-4 if left > 1e-3 else 0)
                if clock_pub is not None:
                    clock = ClockMsg()
                    clock.clock.sec, clock.clock.nanosec = divmod(m.t_ns, 1_000_000_000)
                    clock_pub.publish(clock)
                pubs[m.topic].publish(m.data)
            passes += 1
            if not options.loop:
                break
        # let reliable readers take the last messages before the writers go away
        for p in pubs.values():
            p.wait_for_all_acked(rclpy.duration.Duration(seconds=2.0))
        log(f"usv bag replay: done ({passes} pass{'es' if passes != 1 else ''})")
        return 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        for s, h in previous.items():
            signal.signal(s, h)
