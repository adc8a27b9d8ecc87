"""QoS profiles of the project's topics (pure data: needs ``rclpy.qos``, no ``rclpy.init``).

Publisher and subscriber of a topic should use the same profile. DDS matching rules to keep
in mind when talking to outside nodes: a RELIABLE subscription does not match a BEST_EFFORT
publisher, and a TRANSIENT_LOCAL subscription does not match a VOLATILE publisher; the other
combinations match.
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

__all__ = ["CLOCK_QOS", "COMMAND_QOS", "DIAGNOSTICS_QOS", "ODOMETRY_QOS", "PATH_QOS"]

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
