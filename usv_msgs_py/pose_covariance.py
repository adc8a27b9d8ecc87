"""``geometry_msgs/PoseWithCovarianceStamped`` <-> stamped NED pose with its 3x3 covariance.

What a motion-capture or GNSS/INS driver publishes: a pose in the world frame (``odom``, ENU on
the wire, REP-103) with a 6x6 covariance. Here it is the planar pose ``eta = [x north m, y east
m, psi rad]`` (NED) and the 3x3 covariance of ``eta``; the index and sign maps, and what the
unused z, roll and pitch entries hold, are those of :mod:`usv_msgs_py.covariance`. z and roll /
pitch of the pose are written as 0 and, when read, must be finite but are otherwise ignored
(:mod:`usv_msgs_py.conventions`). Needs ``geometry_msgs``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from geometry_msgs.msg import PoseWithCovarianceStamped

from usv_msgs_py.conventions import WORLD_FRAME, check_frame
from usv_msgs_py.covariance import (
    UNOBSERVED_VARIANCE,
    pose_covariance_from_ros,
    pose_covariance_to_ros,
)
from usv_msgs_py.frames import FrameConvention
from usv_msgs_py.stamps import seconds_to_time, time_to_seconds
from usv_msgs_py.wire import read_pose, write_pose

__all__ = ["pose_from_pose_with_covariance", "pose_with_covariance_from_pose"]


def pose_with_covariance_from_pose(
    eta: Any,
    covariance: Any,
    stamp_s: float,
    frame_id: str = WORLD_FRAME,
    unobserved: float = UNOBSERVED_VARIANCE,
    convention: FrameConvention = FrameConvention.ENU_FLU,
) -> PoseWithCovarianceStamped:
    """Build a ``geometry_msgs/PoseWithCovarianceStamped`` (world ENU) from a NED pose.

    ``position = (y_east, x_north, 0)``, orientation the yaw quaternion of ``pi/2 - psi``; the
    covariance is ``J C J^T`` at the indices (0, 1, 5) with ``unobserved`` on the z, roll and
    pitch diagonal (:mod:`usv_msgs_py.covariance`).

    Args:
        eta: World NED pose ``[x m, y m, psi rad]``.
        covariance: (3, 3) covariance of ``eta`` [m^2, m^2, m rad, rad^2].
        stamp_s: Header stamp [s] (the sample time of the pose), non-negative.
        frame_id: World frame id.
        unobserved: Variance written for z [m^2], roll and pitch [rad^2].
        convention: The frames of the wire (NED: the pose and covariance as they are).

    Raises:
        ValueError: On a wrong shape, a non-finite pose or a negative stamp.
    """
    msg = PoseWithCovarianceStamped()
    msg.header.stamp = seconds_to_time(stamp_s)
    msg.header.frame_id = frame_id
    write_pose(msg.pose.pose, eta, convention)
    msg.pose.covariance = pose_covariance_to_ros(covariance, unobserved, convention)
    return msg


def pose_from_pose_with_covariance(
    msg: PoseWithCovarianceStamped,
    frame_id: str | None = WORLD_FRAME,
    convention: FrameConvention = FrameConvention.ENU_FLU,
) -> tuple[np.ndarray, np.ndarray, float]:
    """Read a NED pose, its 3x3 covariance and the stamp from a ``PoseWithCovarianceStamped``.

    The covariance is returned as found (not checked for finiteness, symmetry or
    definiteness: :class:`usv_control.estimation.EkfObserver` checks and counts those).

    Args:
        msg: The message (pose in world ENU).
        frame_id: Expected ``header.frame_id`` (``None``: not checked).
        convention: The frames of the wire.

    Returns:
        ``(eta, covariance, stamp_s)``: NED pose ``[x m, y m, psi rad]`` (psi wrapped to
        ``(-pi, pi]``), (3, 3) covariance of ``eta`` and the header stamp [s].

    Raises:
        InvalidMessage: On a wrong or empty frame id, a NaN/inf in the pose, a zero-norm (or
            x-axis-vertical) quaternion, or an invalid stamp.
    """
    check_frame(msg.header.frame_id, frame_id, "header.frame_id")
    stamp_s = time_to_seconds(msg.header.stamp)
    eta = read_pose(msg.pose.pose, convention)
    return eta, pose_covariance_from_ros(msg.pose.covariance, convention), stamp_s
