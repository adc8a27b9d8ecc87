"""``nav_msgs/Path`` <-> sampled NED reference trajectory (desired times and poses).

Each ``PoseStamped`` of the path is stamped with the time at which its pose is desired; the
stamps are strictly increasing. Poses are world ENU on the wire (``odom``; NED with
:attr:`~usv_msgs_py.frames.FrameConvention.NED_FRD`) and NED in the core (see
:mod:`usv_msgs_py.conventions`). Needs ``nav_msgs`` and ``geometry_msgs``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from geometry_msgs.msg import PoseStamped
from nav_msgs.msg import Path

from usv_msgs_py.conventions import WORLD_FRAME
from usv_msgs_py.frames import FrameConvention
from usv_msgs_py.path_arrays import reference_from_arrays
from usv_msgs_py.stamps import nanoseconds_to_time, seconds_to_time
from usv_msgs_py.wire import path_fields_from_reference

__all__ = [
    "path_from_reference",
    "reference_from_path",
]


def path_from_reference(
    stamps_s: Any,
    poses_ned: Any,
    frame_id: str = WORLD_FRAME,
    header_stamp_s: float | None = None,
    convention: FrameConvention = FrameConvention.ENU_FLU,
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
        convention: the frames of the wire.

    Returns:
        The Path message.

    Raises:
        ValueError: on inconsistent shapes, an empty reference, non-finite values, negative
            or non-increasing stamps.
    """
    ns, position, orientation = path_fields_from_reference(stamps_s, poses_ned, convention)
    msg = Path()
    msg.header.frame_id = frame_id
    msg.header.stamp = (nanoseconds_to_time(ns[0]) if header_stamp_s is None
                        else seconds_to_time(header_stamp_s))
    out = []
    for k, t_ns in enumerate(ns):
        ps = PoseStamped()
        ps.header.frame_id = frame_id
        ps.header.stamp = nanoseconds_to_time(t_ns)
        p, q = ps.pose.position, ps.pose.orientation
        p.x, p.y, p.z = (float(c) for c in position[k])
        q.x, q.y, q.z, q.w = (float(c) for c in orientation[k])
        out.append(ps)
    msg.poses = out
    return msg


def reference_from_path(
    msg: Path, frame_id: str | None = WORLD_FRAME,
    convention: FrameConvention = FrameConvention.ENU_FLU,
) -> tuple[np.ndarray, np.ndarray]:
    """Read a sampled NED reference trajectory from a ``nav_msgs/Path`` in world ENU.

    Each pose's own ``header.frame_id`` must equal the expected frame or be empty (empty
    inherits the Path's frame). Pose z and roll/pitch are ignored (must be finite). The rules
    are :func:`usv_msgs_py.path_arrays.reference_from_arrays`'s, shared with the raw-CDR
    decoder :func:`usv_msgs_py.cdr.reference_from_path_cdr` (the fast way for a node).

    Args:
        msg: the message.
        frame_id: expected frame id (``None``: not checked).
        convention: the frames of the wire.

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
                                 orientation, frame_id, convention)
