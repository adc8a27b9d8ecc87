"""``geometry_msgs/Wrench`` and ``WrenchStamped`` <-> Fossen body FRD wrench ``tau``.

On the wire the wrench is in the body frame (``base_link``, FLU): ``force = (X, -Y, 0)``, ``torque
= (0, 0, -N)``; with :attr:`~usv_msgs_py.frames.FrameConvention.NED_FRD` it is FRD, ``force = (X,
Y, 0)``, ``torque = (0, 0, N)``. The out-of-plane components are written as 0 and, when read, must
be finite but are otherwise ignored (see :mod:`usv_msgs_py.conventions`). Needs ``geometry_msgs``.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from geometry_msgs.msg import Wrench, WrenchStamped

from usv_msgs_py.conventions import BODY_FRAME, check_finite, check_frame, vec3_in
from usv_msgs_py.frames import FrameConvention, body_in, body_out
from usv_msgs_py.stamps import seconds_to_time, time_to_seconds

ENU = FrameConvention.ENU_FLU

__all__ = [
    "tau_from_wrench",
    "tau_from_wrench_stamped",
    "wrench_from_tau",
    "wrench_stamped_from_tau",
]


def wrench_from_tau(tau: Any, convention: FrameConvention = ENU) -> Wrench:
    """Build a ``geometry_msgs/Wrench`` (body FLU) from a Fossen FRD wrench.

    ``force = (X, -Y, 0)``, ``torque = (0, 0, -N)``.

    Args:
        tau: body FRD wrench ``[X N, Y N, N N m]``.
        convention: the frames of the wire.

    Returns:
        The Wrench message.

    Raises:
        ValueError: on a wrong shape or non-finite values.
    """
    flu = body_out(vec3_in(tau, "tau"), convention)
    msg = Wrench()
    msg.force.x, msg.force.y, msg.force.z = float(flu[0]), float(flu[1]), 0.0
    msg.torque.x, msg.torque.y, msg.torque.z = 0.0, 0.0, float(flu[2])
    return msg


def tau_from_wrench(msg: Wrench, convention: FrameConvention = ENU) -> np.ndarray:
    """Read a Fossen FRD wrench from a ``geometry_msgs/Wrench`` in body FLU.

    ``force.z`` and ``torque.x/y`` must be finite and are ignored.

    Args:
        msg: the message.
        convention: the frames of the wire.

    Returns:
        ``tau = [X N, Y N, N N m]`` in body FRD.

    Raises:
        InvalidMessage: on a NaN/inf in any of the six components.
    """
    f, t = msg.force, msg.torque
    check_finite((f.x, f.y, f.z, t.x, t.y, t.z), "wrench")
    return body_in([f.x, f.y, t.z], convention)


def wrench_stamped_from_tau(
    tau: Any, stamp_s: float, frame_id: str = BODY_FRAME, convention: FrameConvention = ENU
) -> WrenchStamped:
    """Build a ``geometry_msgs/WrenchStamped`` (body FLU) from a Fossen FRD wrench.

    Args:
        tau: body FRD wrench ``[X N, Y N, N N m]``.
        stamp_s: header stamp [s], non-negative.
        frame_id: body frame id.
        convention: the frames of the wire.

    Returns:
        The WrenchStamped message.

    Raises:
        ValueError: on a wrong shape, non-finite values or a negative stamp.
    """
    msg = WrenchStamped()
    msg.header.stamp = seconds_to_time(stamp_s)
    msg.header.frame_id = frame_id
    msg.wrench = wrench_from_tau(tau, convention)
    return msg


def tau_from_wrench_stamped(
    msg: WrenchStamped, frame_id: str | None = BODY_FRAME,
    convention: FrameConvention = ENU,
) -> tuple[np.ndarray, float]:
    """Read a Fossen FRD wrench and its stamp from a ``geometry_msgs/WrenchStamped``.

    Args:
        msg: the message.
        frame_id: expected body frame id (``None``: not checked).
        convention: the frames of the wire.

    Returns:
        ``(tau, stamp_s)``: body FRD wrench ``[X N, Y N, N N m]`` and stamp [s].

    Raises:
        InvalidMessage: on a wrong frame id, non-finite values or an invalid stamp.
    """
    check_frame(msg.header.frame_id, frame_id, "header.frame_id")
    return tau_from_wrench(msg.wrench, convention), time_to_seconds(msg.header.stamp)
