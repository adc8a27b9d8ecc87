"""QoS profiles of the project's topics (pure data: needs ``rclpy.qos``, no ``rclpy.init``).

Publisher and subscriber of a topic should use the same profile. DDS matching rules to keep
in mind when talking to outside nodes: a RELIABLE subscription does not match a BEST_EFFORT
publisher, and a TRANSIENT_LOCAL subscription does not match a VOLATILE publisher; the other
combinations match.
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

__all__ = ["ANALYSIS_QOS", "CLOCK_QOS", "CLOCK_TICK_QOS", "COMMAND_PUBLISHER_QOS",
           "COMMAND_QOS", "DIAGNOSTICS_QOS", "FAULTS_QOS", "MEASUREMENT_QOS",
           "ODOMETRY_PUBLISHER_QOS", "ODOMETRY_QOS", "PATH_QOS", "STREAM_HISTORY_DEPTH",
           "publisher_profile"]

# Odometry (plant -> controller): small, frequent, latest wins. Keep-last 1 so that a
# subscriber that stalls resumes on the newest state instead of working through a queue of
# stale ones; reliable so that in a lock-stepped simulation no sample is silently dropped on
# the loopback; volatile because a state older than the subscriber is of no use. (To listen to
# an outside driver that publishes best-effort, e.g. rclpy's qos_profile_sensor_data, the
# subscription must be made best-effort instead: reliable would not match.)
ODOMETRY_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

# Sensor measurements into the observer (pose or noisy odometry from a driver or the simulator):
# the subscription is best effort, which matches reliable and best-effort writers alike (motion
# capture and GNSS drivers often publish with rclpy's qos_profile_sensor_data), and keeps the
# last 10 so a burst is fused whole (the observer orders by stamp). The simulator publishes
# measurements with ODOMETRY_PUBLISHER_QOS (reliable).
MEASUREMENT_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)

# Wrench command (controller -> plant / thrust allocation): the same reasoning as odometry.
# Depth 1 in particular: a queued old command must never be applied after a newer one, and a
# late-joining plant must not act on a command computed for a past state (volatile).
COMMAND_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

# Reference path: published once (or rarely) and needed by whoever starts later, so
# transient-local ("latched") with keep-last 1: a late joiner gets the current reference and
# only that. Reliable, since a lost reference is never re-sent.
PATH_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)

# Actuator faults (driver -> allocator): the current set of failed units, latched like the
# path, so an allocator started or restarted after the report still gets it.
FAULTS_QOS = PATH_QOS

# Diagnostics (/diagnostics-style arrays and the Vector3Stamped debug topics): low rate,
# every message is a separate report worth keeping, so a small queue (10, the depth
# conventionally used for /diagnostics publishers and what diagnostic_aggregator / rqt expect
# to match: reliable, volatile).
DIAGNOSTICS_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

# /clock: exactly what rclpy's TimeSource subscribes with (rclpy/time_source.py:
# QoSProfile(depth=1, reliability=BEST_EFFORT), i.e. keep-last 1, best-effort, volatile; the
# same as rclcpp::ClockQoS). A /clock publisher with this profile matches every node's
# built-in clock subscription, and a stale time sample is worthless.
CLOCK_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)

#: ``/clock`` read as a sequence of ticks (``usv_observer`` with ``publish_on: clock``): every
#: time matters, so the reader keeps 100 where :data:`CLOCK_QOS` keeps the latest (a reader
#: slower than a lockstep loop would otherwise miss steps); best effort matches any writer.
CLOCK_TICK_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=100,
    reliability=ReliabilityPolicy.BEST_EFFORT,
    durability=DurabilityPolicy.VOLATILE,
)


#: History depth of the publishers of 1 kHz streams (odometry, commands, analysis topics):
#: a reliable keep-last writer drops samples a slow reader has not acknowledged once its
#: history is full, so a recorder that stalls for a moment (disk flush, garbage collection)
#: would lose messages with depth 1. 1000 samples = 1 s at 1 kHz. The control subscriptions
#: keep depth 1 (latest state, latest command); DDS delivers in order, so the deeper writer
#: history never makes an old command overtake a newer one.
STREAM_HISTORY_DEPTH = 1000


def publisher_profile(profile: QoSProfile, depth: int = STREAM_HISTORY_DEPTH) -> QoSProfile:
    """``profile`` with a deeper keep-last history, for the publisher side of a stream."""
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth,
                      reliability=profile.reliability, durability=profile.durability)


ODOMETRY_PUBLISHER_QOS = publisher_profile(ODOMETRY_QOS)
COMMAND_PUBLISHER_QOS = publisher_profile(COMMAND_QOS)
# Ground truth and controller internals: read by recorders and plotters that want every
# sample; the same deep, reliable, volatile profile on both sides.
ANALYSIS_QOS = publisher_profile(ODOMETRY_QOS)
