"""``nav_msgs/Path`` <-> sampled NED reference trajectory (desired times and poses).

Each ``PoseStamped`` of the path is stamped with the time at which its pose is desired; the
stamps are strictly increasing. Poses are world ENU on the wire (``odom``) and NED in the
core (see :mod:`usv_msgs_py.conventions`). Needs ``nav_msgs`` and ``geometry_msgs``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path

from usv_msgs_py.conventions import WORLD_FRAME, set_yaw
from usv_msgs_py.frames import ned_pose_to_enu
from usv_msgs_py.path_arrays import reference_from_arrays
from usv_msgs_py.stamps import seconds_to_nanoseconds, seconds_to_time

__all__ = [
    "path_from_reference",
    "reference_from_path",
]


def path_from_reference(
    stamps_s: Any,
    poses_ned: Any,
    frame_id: str = WORLD_FRAME,
    header_stamp_s: float | None = None,
) -> Path:
    """Build a ``nav_msgs/Path`` (world ENU) from a sampled NED reference trajectory.

    Each ``PoseStamped`` is stamped with the time at which that pose is desired and carries
    ``frame_id``; its z is 0.

    Args:
        stamps_s: desired times [s], shape ``(N,)``, N >= 1, non-negative and strictly
            increasing (also after rounding to nanoseconds).
        poses_ned: desired NED poses ``[x m, y m, psi rad]``, shape ``(N, 3)``.
        frame_id: world frame id of the path and of every pose.
        header_stamp_s: stamp [s] of the Path header; defaults to ``stamps_s[0]``.

    Returns:
        The Path message.

    Raises:
        ValueError: on inconsistent shapes, an empty reference, non-finite values, negative
            or non-increasing stamps.
    """
    stamps = np.asarray(stamps_s, dtype=float)
    poses = np.asarray(poses_ned, dtype=float)
    if stamps.ndim != 1 or stamps.size == 0:
        raise ValueError(f"stamps_s must have shape (N,), N >= 1, got {stamps.shape}")
    if poses.shape != (stamps.size, 3):
        raise ValueError(f"poses_ned must have shape ({stamps.size}, 3), got {poses.shape}")
    if not np.all(np.isfinite(poses)):
        raise ValueError("poses_ned must be finite")
    ns = [seconds_to_nanoseconds(t) for t in stamps]
    for k in range(1, len(ns)):
        if ns[k] <= ns[k - 1]:
            raise ValueError(f"stamps_s not strictly increasing at index {k}")
    enu = ned_pose_to_enu(poses)
    msg = Path()
    msg.header.frame_id = frame_id
    msg.header.stamp = seconds_to_time(stamps[0] if header_stamp_s is None else header_stamp_s)
    out = []
    for t, (x, y, yaw) in zip(stamps, enu):
        ps = PoseStamped()
        ps.header.frame_id = frame_id
        ps.header.stamp = seconds_to_time(float(t))
        ps.pose.position.x, ps.pose.position.y, ps.pose.position.z = float(x), float(y), 0.0
        set_yaw(ps.pose.orientation, float(yaw))
        out.append(ps)
    msg.poses = out
    return msg


def reference_from_path(
    msg: Path, frame_id: str | None = WORLD_FRAME
) -> tuple[np.ndarray, np.ndarray]:
    """Read a sampled NED reference trajectory from a ``nav_msgs/Path`` in world ENU.

    Each pose's own ``header.frame_id`` must equal the expected frame or be empty (empty
    inherits the Path's frame). Pose z and roll/pitch are ignored (must be finite). The rules
    are :func:`usv_msgs_py.path_arrays.reference_from_arrays`'s, shared with the raw-CDR
    decoder :func:`usv_msgs_py.cdr.reference_from_path_cdr` (the fast way for a node).

    Args:
        msg: the message.
        frame_id: expected frame id (``None``: not checked).

    Returns:
        ``(stamps_s, poses_ned)``: desired times [s], shape ``(N,)``, strictly increasing,
        and NED poses ``[x m, y m, psi rad]``, shape ``(N, 3)``.

    Raises:
        InvalidMessage: on an empty path, a wrong frame id (path or pose), non-finite values,
            a zero-norm quaternion, an invalid stamp, or stamps not strictly increasing
            (the reason names the first offending index).
    """
    poses = msg.poses
    n = len(poses)
    sec = np.empty(n, dtype=np.int64)
    nanosec = np.empty(n, dtype=np.int64)
    position = np.empty((n, 3))
    orientation = np.empty((n, 4))
    frames: dict[str, int] = {}
    for k, ps in enumerate(poses):
        stamp, p, q = ps.header.stamp, ps.pose.position, ps.pose.orientation
        frames.setdefault(ps.header.frame_id, k)
        sec[k], nanosec[k] = stamp.sec, stamp.nanosec
        position[k] = (p.x, p.y, p.z)
        orientation[k] = (q.x, q.y, q.z, q.w)
    return reference_from_arrays(msg.header.frame_id, frames, sec, nanosec, position,
                                 orientation, frame_id)
