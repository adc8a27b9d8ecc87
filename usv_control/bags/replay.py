"""``usv bag replay``: publish a bag's messages over DDS with their recorded timing.

The CDR bytes are published unchanged (``Publisher.publish(bytes)``), topic by topic with the
QoS the original publishers offered (from ``metadata.yaml``; reliable/volatile otherwise),
at the recorded log-time spacing divided by ``rate``. With ``clock`` a ``/clock`` message with
the recorded log time precedes each message, so nodes with ``use_sim_time`` follow the bag.
SIGINT/SIGTERM stop it cleanly. No parameters file: options come from the command line.

Schedule: message ``i`` of a pass is due at ``(t_i - t_0) / rate`` seconds after the pass
started (absolute, so a late message never delays the ones after it). The replay sleeps
until just before that target and spins on the clock for the last :data:`SPIN_S` (an OS sleep
overshoots by about 0.1 ms, more than the gap between messages of a fast bag), so it is never
early; how late each publication was is summed up in the
closing line (median, p99, max) and, with ``schedule_csv``, written message by message.
When it falls more than ``behind_ms`` behind, it says so while it runs (at most once a
second: how far behind, at which bag time) and counts those spells in the closing line,
rather than drifting silently.
"""

from __future__ import annotations

import csv
import os
import signal
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import rclpy
import yaml
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from rosbags.interfaces import QosDurability, QosReliability
from rosgraph_msgs.msg import Clock as ClockMsg

from usv_control.bags.info import open_bag_file
from usv_control.bags.layout import metadata_topics
from usv_control.bags.qos import qos_from_yaml
from usv_control.bags.scan import scan_mcap
from usv_msgs_py.cdr_control import clock_cdr
from usv_msgs_py.qos import CLOCK_QOS
from usv_msgs_py.registry import message_class

__all__ = ["LatenessStats", "ReplayOptions", "offered_profiles", "replay"]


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
        ack_timeout_s: At the end, wait at most this long [s] for every reliable reader to
            acknowledge the messages (a writer that goes away loses the unacknowledged ones).
        schedule_csv: Write one row per publication to this CSV file: ``pass``, ``index``
            (in the bag's log-time order), ``topic``, ``log_time_ns``, ``target_s`` and
            ``sent_s`` (seconds after the start of the pass on the monotonic clock; ``sent_s``
            is taken just before the message, or its ``/clock``, is published). None: no file.
        behind_ms: Report while running when a publication is this late [ms] or more (at
            most once a second), > 0.
    """

    rate: float = 1.0
    topics: tuple[str, ...] = ()
    clock: bool = False
    loop: bool = False
    wait_subscribers: int = 0
    wait_timeout_s: float = 30.0
    ack_timeout_s: float = 10.0
    schedule_csv: Path | None = None
    behind_ms: float = 10.0


#: The last part of a wait spent spinning on the clock instead of sleeping [s].
SPIN_S = 2e-4

class LatenessStats:
    """Lateness of publications against their targets [s], over any number of passes.

    Count, minimum and maximum are exact; median and p99 are exact up to ``cap`` values and
    come from a uniform random sample of ``cap`` values beyond that (bounded memory in a loop).
    """

    def __init__(self, cap: int = 1_000_000, seed: int = 0) -> None:
        self.count = 0
        self.min = float("inf")
        self.max = float("-inf")
        self._cap = cap
        self._sample = np.empty(min(cap, 4096))
        self._filled = 0
        self._rng = np.random.default_rng(seed)

    def add(self, late: np.ndarray) -> None:
        """Add the lateness of some publications [s]."""
        late = np.asarray(late, dtype=float).ravel()
        if late.size == 0:
            return
        self.min = min(self.min, float(late.min()))
        self.max = max(self.max, float(late.max()))
        take = min(self._cap - self._filled, late.size)
        if take:
            if self._filled + take > self._sample.size:  # grow by doubling, up to cap
                size = min(self._cap, max(2 * self._sample.size, self._filled + take))
                self._sample = np.concatenate((self._sample[:self._filled],
                                               np.empty(size - self._filled)))
            self._sample[self._filled:self._filled + take] = late[:take]
            self._filled += take
        tail = late[take:]
        if tail.size:  # reservoir sampling (algorithm R), vectorised
            seen = self.count + take + np.arange(tail.size)
            slot = self._rng.integers(0, seen + 1)
            keep = slot < self._cap
            self._sample[slot[keep]] = tail[keep]
        self.count += int(late.size)

    def quantile(self, q: float) -> float:
        """Quantile ``q`` in [0, 1] of the lateness [s] (nan without data)."""
        if not self._filled:
            return float("nan")
        return float(np.quantile(self._sample[:self._filled], q))

    def summary_ms(self) -> str:
        """``median x, p99 y, max z`` in milliseconds (``none`` without data)."""
        if not self.count:
            return "none"
        return (f"median {self.quantile(0.5) * 1e3:.3f}, p99 {self.quantile(0.99) * 1e3:.3f}, "
                f"max {self.max * 1e3:.3f}")


def offered_profiles(folder: Path) -> dict[str, QoSProfile]:
    """Per-topic publisher QoS from ``metadata.yaml`` (empty if there is none)."""
    out = {}
    for topic, meta in (metadata_topics(folder) or {}).items():
        profiles = meta["offered_qos_profiles"]  # metadata v9: a list; v8: a YAML string
        offers = qos_from_yaml(profiles if isinstance(profiles, str) else
                               yaml.safe_dump(profiles))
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


class _Behind:
    """Reports of a replay that cannot keep its schedule: at most one a second, counted."""

    def __init__(self, limit_s: float, bag_times_s: list[float], log) -> None:
        self.limit_s = limit_s
        self._bag_times = bag_times_s
        self._log = log
        self._next_report = -1.0
        self.reports = 0
        self.worst_s = 0.0

    def late(self, i: int, lateness_s: float, now: float) -> None:
        """Publication ``i`` is ``lateness_s`` late (above the limit) at ``now`` [s]."""
        self.worst_s = max(self.worst_s, lateness_s)
        if now >= self._next_report:
            self._next_report = now + 1.0
            self.reports += 1
            self._log(f"usv bag replay: falling behind: {1e3 * lateness_s:.1f} ms late at bag "
                      f"time {self._bag_times[i]:.3f} s (the machine does not keep this rate)")

    def summary(self) -> str:
        if not self.reports:
            return f"never {1e3 * self.limit_s:g} ms behind"
        return (f"fell {1e3 * self.limit_s:g} ms or more behind ({self.reports} report"
                f"{'s' if self.reports != 1 else ''}, worst {1e3 * self.worst_s:.1f} ms)")


def _one_pass(plan: list, clocks: list[bytes] | None, clock_pub, sent: list[float],
              stop: dict, behind: _Behind) -> int:
    """Publish one pass on schedule, each message at its target, never before.

    Fills ``sent`` [s after the pass start]; returns the number of messages published (fewer
    than all if a stop was requested). Publications ``behind.limit_s`` or more late go to
    ``behind``.
    """
    clock = time.perf_counter
    sleep = time.sleep
    yield_cpu = os.sched_yield
    limit = behind.limit_s
    start = clock()
    for i, (target, publish, data) in enumerate(plan):
        if stop["requested"]:
            return i
        now = clock() - start
        if target > now:
            # the OS sleep overshoots by ~0.1 ms: sleep to SPIN_S before the target, then
            # spin on the clock (at high rates the gaps are shorter than a sleep's overshoot)
            if target - now > SPIN_S:
                sleep(target - now - SPIN_S)
            end = start + target
            while clock() < end:
                yield_cpu()  # let the middleware's threads run meanwhile
            now = clock() - start
        elif now - target >= limit:
            behind.late(i, now - target, now)
        sent[i] = now
        if clocks is not None:
            clock_pub.publish(clocks[i])
        publish(data)
    return len(plan)


class _ScheduleFile:
    """The optional per-publication CSV of :attr:`ReplayOptions.schedule_csv`."""

    def __init__(self, path: Path | None, messages: list, targets: np.ndarray) -> None:
        self._file = None
        if path is None:
            return
        self._file = Path(path).open("w", newline="")
        self._csv = csv.writer(self._file)
        self._csv.writerow(("pass", "index", "topic", "log_time_ns", "target_s", "sent_s"))
        self._rows = [(i, m.topic, m.t_ns, f"{t:.9f}") for i, (m, t) in
                      enumerate(zip(messages, targets.tolist()))]

    def write(self, pass_no: int, sent: list[float]) -> None:
        if self._file is not None:
            self._csv.writerows((pass_no, *row, f"{s:.9f}") for row, s in zip(self._rows, sent))

    def close(self) -> None:
        if self._file is not None:
            self._file.close()


def replay(bag: str | Path, options: ReplayOptions = ReplayOptions(),
           args: Sequence[str] | None = None, log=print) -> int:
    """Replay a bag; returns the exit code (0 at the end or on SIGINT/SIGTERM)."""
    if options.rate <= 0:
        raise ValueError(f"rate must be > 0, got {options.rate}")
    if not options.behind_ms > 0:
        raise ValueError(f"behind_ms must be > 0, got {options.behind_ms}")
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
        qos = offered_profiles(folder)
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
        # Everything the loop needs, prepared once: per message its target [s after the pass
        # start], its publisher's bound publish method, its bytes and its /clock bytes.
        t0 = messages[0].t_ns
        n = len(messages)
        offsets = (np.array([m.t_ns for m in messages], dtype=np.int64) - t0) * 1e-9  # bag s
        targets = offsets / options.rate
        plan = list(zip(targets.tolist(), [pubs[m.topic].publish for m in messages],
                        [m.data for m in messages]))
        clocks = [clock_cdr(m.t_ns) for m in messages] if clock_pub is not None else None
        sent = [0.0] * n
        stats = LatenessStats()
        behind = _Behind(options.behind_ms * 1e-3, offsets.tolist(), log)
        schedule = _ScheduleFile(options.schedule_csv, messages, targets)
        passes = published = 0
        try:
            while not stop["requested"]:
                done = _one_pass(plan, clocks, clock_pub, sent, stop, behind)
                if not done:  # stopped before the first message of a pass
                    break
                passes += 1
                published += done
                stats.add(np.asarray(sent[:done]) - targets[:done])
                schedule.write(passes, sent[:done])
                if not options.loop or done < n:
                    break
        finally:
            schedule.close()
        # let reliable readers take the last messages before the writers go away
        # (a slow reader may need a while for a burst: its unacknowledged messages are lost
        # once the writer is gone)
        ack_deadline = time.monotonic() + options.ack_timeout_s
        unacked = [t for t, p in pubs.items() if not p.wait_for_all_acked(
            rclpy.duration.Duration(seconds=max(ack_deadline - time.monotonic(), 0.0)))]
        if unacked:
            log(f"usv bag replay: not every reader acknowledged {', '.join(sorted(unacked))} "
                f"within {options.ack_timeout_s:g} s; the last messages may be lost")
        log(f"usv bag replay: done ({passes} pass{'es' if passes != 1 else ''}, {published} "
            f"messages); lateness behind schedule [ms]: {stats.summary_ms()}; "
            f"{behind.summary()}")
        return 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
        for s, h in previous.items():
            signal.signal(s, h)
