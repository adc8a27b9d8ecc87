"""``nav_msgs/Odometry`` <-> Fossen state (world NED pose ``eta``, body FRD velocity ``nu``).

The pose is in the world frame (``odom``, ENU on the wire), the twist in the child frame
(``base_link``, FLU on the wire, REP-105), or NED / FRD with
:attr:`~usv_msgs_py.frames.FrameConvention.NED_FRD`; hence an empty ``child_frame_id`` is refused
when reading. Out-of-plane components are written as 0 and, when read, must be finite but are
otherwise ignored (see :mod:`usv_msgs_py.conventions`). Covariances are zero unless given
(:func:`odometry_from_state`) and read separately (:func:`covariances_from_odometry`), with the
index and sign maps of :mod:`usv_msgs_py.covariance`. Needs ``nav_msgs``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from nav_msgs.msg import Odometry

from usv_msgs_py.conventions import (
    BODY_FRAME,
    WORLD_FRAME,
    vec3_in,
)
from usv_msgs_py.covariance import (
    UNOBSERVED_VARIANCE,
    pose_covariance_from_ros,
    pose_covariance_to_ros,
    twist_covariance_from_ros,
    twist_covariance_to_ros,
)
from usv_msgs_py.frames import FrameConvention, body_out
from usv_msgs_py.stamps import seconds_to_time
from usv_msgs_py.wire import state_from_fields, write_pose

__all__ = [
    "covariances_from_odometry",
    "odometry_from_state",
    "state_from_odometry",
]


def odometry_from_state(
    eta: Any,
    nu: Any,
    stamp_s: float,
    frame_id: str = WORLD_FRAME,
    child_frame_id: str = BODY_FRAME,
    pose_covariance: Any = None,
    twist_covariance: Any = None,
    unobserved: float = UNOBSERVED_VARIANCE,
    convention: FrameConvention = FrameConvention.ENU_FLU,
) -> Odometry:
    """Build a ``nav_msgs/Odometry`` from a Fossen state.

    The pose is written in ``frame_id`` (ENU): ``position = (y_east, x_north, 0)`` and the
    orientation is the yaw quaternion of ``pi/2 - psi``. The twist is written in
    ``child_frame_id`` (FLU): ``linear = (u, -v, 0)``, ``angular = (0, 0, -r)``.
    Each covariance is left at zero unless given; a given one is mapped to ENU / FLU at the
    indices (0, 1, 5) with ``unobserved`` on the unused diagonal
    (:mod:`usv_msgs_py.covariance`).

    Args:
        eta: world NED pose ``[x m, y m, psi rad]``.
        nu: body FRD velocity ``[u m/s, v m/s, r rad/s]``.
        stamp_s: header stamp [s], non-negative.
        frame_id: world frame id of the pose.
        child_frame_id: body frame id of the twist.
        pose_covariance: (3, 3) covariance of ``eta`` (NED), or None.
        twist_covariance: (3, 3) covariance of ``nu`` (FRD), or None.
        unobserved: variance written for the unused axes of a given covariance.
        convention: the frames of the wire (NED/FRD: pose, twist and covariances as they are;
            the quaternion is the yaw quaternion of ``psi``).

    Returns:
        The Odometry message.

    Raises:
        ValueError: on a wrong shape, non-finite values or a negative stamp.
    """
    flu = body_out(vec3_in(nu, "nu"), convention)
    msg = Odometry()
    msg.header.stamp = seconds_to_time(stamp_s)
    msg.header.frame_id = frame_id
    msg.child_frame_id = child_frame_id
    write_pose(msg.pose.pose, eta, convention)
    lin, ang = msg.twist.twist.linear, msg.twist.twist.angular
    lin.x, lin.y, lin.z = float(flu[0]), float(flu[1]), 0.0
    ang.x, ang.y, ang.z = 0.0, 0.0, float(flu[2])
    if pose_covariance is not None:
        msg.pose.covariance = pose_covariance_to_ros(pose_covariance, unobserved, convention)
    if twist_covariance is not None:
        msg.twist.covariance = twist_covariance_to_ros(twist_covariance, unobserved,
                                                       convention)
    return msg


def state_from_odometry(
    msg: Odometry,
    frame_id: str | None = WORLD_FRAME,
    child_frame_id: str | None = BODY_FRAME,
    convention: FrameConvention = FrameConvention.ENU_FLU,
) -> tuple[np.ndarray, np.ndarray, float]:
    """Read a Fossen state from a ``nav_msgs/Odometry`` (pose ENU, twist FLU).

    Out-of-plane components must be finite and are ignored (see :mod:`usv_msgs_py.conventions`).

    Args:
        msg: the message.
        frame_id: expected ``header.frame_id`` (``None``: not checked).
        child_frame_id: expected ``child_frame_id`` (``None``: not checked; an empty one is
            refused otherwise).
        convention: the frames of the wire.

    Returns:
        ``(eta, nu, stamp_s)``: world NED pose ``[x m, y m, psi rad]``, body FRD velocity
        ``[u m/s, v m/s, r rad/s]`` and header stamp [s].

    Raises:
        InvalidMessage: on a wrong or empty frame id, a NaN/inf anywhere in the pose or
            twist, a zero-norm (or x-axis-vertical) quaternion, or an invalid stamp.
    """
    stamp, p, q = msg.header.stamp, msg.pose.pose.position, msg.pose.pose.orientation
    lin, ang = msg.twist.twist.linear, msg.twist.twist.angular
    return state_from_fields(msg.header.frame_id, msg.child_frame_id, stamp.sec,
                             stamp.nanosec, (p.x, p.y, p.z), (q.x, q.y, q.z, q.w),
                             (lin.x, lin.y, lin.z), (ang.x, ang.y, ang.z), frame_id,
                             child_frame_id, convention)


def covariances_from_odometry(msg: Odometry,
                              convention: FrameConvention = FrameConvention.ENU_FLU
                              ) -> tuple[np.ndarray, np.ndarray]:
    """The planar covariances of a ``nav_msgs/Odometry``, in Fossen frames.

    Only the x, y, rot z entries are read; the blocks are returned as found (not validated).

    Returns:
        ``(pose_covariance, twist_covariance)``: (3, 3) covariance of ``[x, y, psi]`` (NED) and
        of ``[u, v, r]`` (FRD).
    """
    return (pose_covariance_from_ros(msg.pose.covariance, convention),
            twist_covariance_from_ros(msg.twist.covariance, convention))
