"""``nav_msgs/Odometry`` <-> Fossen state (world NED pose ``eta``, body FRD velocity ``nu``).

The pose is in the world frame (``odom``, ENU on the wire), the twist in the child frame
(``base_link``, FLU on the wire, REP-105); hence an empty ``child_frame_id`` is refused when
reading. Out-of-plane components are written as 0 and, when read, must be finite but are
otherwise ignored (see :mod:`usv_msgs_py.conventions`). Needs ``nav_msgs``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from nav_msgs.msg import Odometry

from usv_msgs_py.conventions import (
    BODY_FRAME,
    WORLD_FRAME,
    check_finite,
    check_frame,
    set_yaw,
    vec3_in,
    yaw_of,
)
from usv_msgs_py.frames import enu_pose_to_ned, flu_to_frd, frd_to_flu, ned_pose_to_enu
from usv_msgs_py.stamps import seconds_to_time, time_to_seconds

__all__ = [
    "odometry_from_state",
    "state_from_odometry",
]


def odometry_from_state(
    eta: Any,
    nu: Any,
    stamp_s: float,
    frame_id: str = WORLD_FRAME,
    child_frame_id: str = BODY_FRAME,
) -> Odometry:
    """Build a ``nav_msgs/Odometry`` from a Fossen state.

    The pose is written in ``frame_id`` (ENU): ``position = (y_east, x_north, 0)`` and the
    orientation is the yaw quaternion of ``pi/2 - psi``. The twist is written in
    ``child_frame_id`` (FLU): ``linear = (u, -v, 0)``, ``angular = (0, 0, -r)``.
    Covariances are left at zero.

    Args:
        eta: world NED pose ``[x m, y m, psi rad]``.
        nu: body FRD velocity ``[u m/s, v m/s, r rad/s]``.
        stamp_s: header stamp [s], non-negative.
        frame_id: world frame id of the pose.
        child_frame_id: body frame id of the twist.

    Returns:
        The Odometry message.

    Raises:
        ValueError: on a wrong shape, non-finite values or a negative stamp.
    """
    enu = ned_pose_to_enu(vec3_in(eta, "eta"))
    flu = frd_to_flu(vec3_in(nu, "nu"))
    msg = Odometry()
    msg.header.stamp = seconds_to_time(stamp_s)
    msg.header.frame_id = frame_id
    msg.child_frame_id = child_frame_id
    pos = msg.pose.pose.position
    pos.x, pos.y, pos.z = float(enu[0]), float(enu[1]), 0.0
    set_yaw(msg.pose.pose.orientation, float(enu[2]))
    lin, ang = msg.twist.twist.linear, msg.twist.twist.angular
    lin.x, lin.y, lin.z = float(flu[0]), float(flu[1]), 0.0
    ang.x, ang.y, ang.z = 0.0, 0.0, float(flu[2])
    return msg


def state_from_odometry(
    msg: Odometry,
    frame_id: str | None = WORLD_FRAME,
    child_frame_id: str | None = BODY_FRAME,
) -> tuple[np.ndarray, np.ndarray, float]:
    """Read a Fossen state from a ``nav_msgs/Odometry`` (pose ENU, twist FLU).

    Out-of-plane components must be finite and are ignored (see :mod:`usv_msgs_py.conventions`).

    Args:
        msg: the message.
        frame_id: expected ``header.frame_id`` (``None``: not checked).
        child_frame_id: expected ``child_frame_id`` (``None``: not checked; an empty one is
            refused otherwise).

    Returns:
        ``(eta, nu, stamp_s)``: world NED pose ``[x m, y m, psi rad]``, body FRD velocity
        ``[u m/s, v m/s, r rad/s]`` and header stamp [s].

    Raises:
        InvalidMessage: on a wrong or empty frame id, a NaN/inf anywhere in the pose or
            twist, a zero-norm (or x-axis-vertical) quaternion, or an invalid stamp.
    """
    check_frame(msg.header.frame_id, frame_id, "header.frame_id")
    check_frame(msg.child_frame_id, child_frame_id, "child_frame_id")
    stamp_s = time_to_seconds(msg.header.stamp)
    p = msg.pose.pose.position
    check_finite((p.x, p.y, p.z), "pose position")
    yaw = yaw_of(msg.pose.pose.orientation, "pose orientation")
    lin, ang = msg.twist.twist.linear, msg.twist.twist.angular
    check_finite((lin.x, lin.y, lin.z, ang.x, ang.y, ang.z), "twist")
    eta = enu_pose_to_ned([p.x, p.y, yaw])
    nu = flu_to_frd([lin.x, lin.y, ang.z])
    return eta, nu, stamp_s
