"""What the nodes' messages make of a state and a path, without ROS (the wire's arithmetic).

A controller node never sees the simulator's floats; it sees what a ``nav_msgs/Odometry`` and
a ``nav_msgs/Path`` carry:

* a heading goes out as the ENU yaw quaternion ``(0, 0, sin(yaw/2), cos(yaw/2))`` and comes
  back through ``atan2`` (:func:`usv_msgs_py.frames.quaternion_to_yaw`): about 1e-16 rad off;
* a time goes out rounded to the nearest integer nanosecond and comes back as the float
  nearest ``ns / 1e9``, not as the sender's float;
* positions, velocities and wrenches only change sign (NED/FRD <-> ENU/FLU), which is exact.

Every piece takes the stack's :class:`~usv_msgs_py.frames.FrameConvention` (REP-103 ENU/FLU
by default; NED/FRD on a marine stack, where positions and vectors pass unchanged and the
quaternion is the yaw quaternion of the heading itself).

The message writers and readers (:func:`usv_msgs_py.odometry.odometry_from_state`,
:func:`~usv_msgs_py.odometry.state_from_odometry`, :func:`usv_msgs_py.path.path_from_reference`
and :func:`usv_msgs_py.path_arrays.reference_from_arrays`, which the raw-CDR path decoder of
the controller node uses) are built on the pieces below, so an offline loop that passes its
state and reference through :func:`state_through_odometry` and :func:`reference_through_path`
gives its controller bit for bit the inputs a node gets over DDS. A saturated closed loop
amplifies 1e-16 into visible differences over a lap; with these it does not have to.
"""

from __future__ import annotations

from collections.abc import Sequence
from types import SimpleNamespace
from typing import Any

import numpy as np

from usv_msgs_py.conventions import (
    NS_PER_S,
    WORLD_FRAME,
    check_finite,
    check_frame,
    seconds_to_nanoseconds,
    stamp_nanoseconds,
    vec3_in,
    yaw_of_xyzw,
)
from usv_msgs_py.frames import (
    FrameConvention,
    body_in,
    body_out,
    world_pose_in,
    world_pose_out,
    yaw_to_quaternion,
)
from usv_msgs_py.path_arrays import reference_from_arrays

__all__ = [
    "path_fields_from_reference",
    "pose_from_fields",
    "pose_from_wire",
    "pose_to_wire",
    "read_pose",
    "reference_through_path",
    "seconds_through_stamp",
    "state_from_fields",
    "state_through_odometry",
    "write_pose",
]

Quaternion = tuple[float, float, float, float]
ENU = FrameConvention.ENU_FLU


def pose_to_wire(eta: Any, convention: FrameConvention = ENU
                 ) -> tuple[float, float, Quaternion]:
    """Wire position ``(x, y)`` [m] and yaw quaternion ``(x, y, z, w)`` of a NED pose.

    ENU: ``(x east, y north)`` and the quaternion of ``pi/2 - psi``; NED: ``(x north, y east)``
    and the quaternion of ``psi``.

    Raises:
        ValueError: on a wrong shape or non-finite values.
    """
    wire = world_pose_out(vec3_in(eta, "eta"), convention)
    return float(wire[0]), float(wire[1]), yaw_to_quaternion(float(wire[2]))


def pose_from_wire(x: float, y: float, yaw: float, convention: FrameConvention = ENU
                   ) -> np.ndarray:
    """NED pose ``[x m, y m, psi rad]`` of a wire position and the yaw read from a quaternion."""
    return world_pose_in([x, y, yaw], convention)


def write_pose(pose: Any, eta: Any, convention: FrameConvention = ENU) -> None:
    """Write a NED pose into a ``geometry_msgs/Pose``-like ``pose`` (wire frame, z = 0) in place.

    Raises:
        ValueError: on a wrong shape or non-finite values.
    """
    x, y, q = pose_to_wire(eta, convention)
    pose.position.x, pose.position.y, pose.position.z = x, y, 0.0
    o = pose.orientation
    o.x, o.y, o.z, o.w = q


def read_pose(pose: Any, convention: FrameConvention = ENU) -> np.ndarray:
    """NED pose ``[x m, y m, psi rad]`` of a ``geometry_msgs/Pose``-like ``pose`` (wire world).

    z and roll/pitch are ignored but must be finite.

    Raises:
        InvalidMessage: on a non-finite position, a non-finite, zero-norm or
            x-axis-vertical quaternion.
    """
    p, q = pose.position, pose.orientation
    return pose_from_fields((p.x, p.y, p.z), (q.x, q.y, q.z, q.w), convention)


def pose_from_fields(position: Sequence[float], orientation: Sequence[float],
                     convention: FrameConvention = ENU) -> np.ndarray:
    """NED pose of a Pose's fields: wire ``position (x, y, z)`` [m], ``orientation (x, y, z, w)``.

    Raises:
        InvalidMessage: as :func:`read_pose`.
    """
    check_finite(position, "pose position")
    return pose_from_wire(position[0], position[1],
                          yaw_of_xyzw(orientation, "pose orientation"), convention)


def state_from_fields(frame: str, child_frame: str, sec: int, nanosec: int,
                      position: Sequence[float], orientation: Sequence[float],
                      linear: Sequence[float], angular: Sequence[float],
                      frame_id: str | None, child_frame_id: str | None,
                      convention: FrameConvention = ENU
                      ) -> tuple[np.ndarray, np.ndarray, float]:
    """The rules of :func:`usv_msgs_py.odometry.state_from_odometry` on an Odometry's fields.

    Shared by the message reader and the raw-CDR reader
    (:func:`usv_msgs_py.cdr_control.state_from_odometry_cdr`), which therefore return the
    same floats and refuse with the same reasons, in the same order.

    Args:
        frame: ``header.frame_id``.
        child_frame: ``child_frame_id``.
        sec: stamp seconds.
        nanosec: stamp nanoseconds.
        position: pose position [m] (wire world frame).
        orientation: its quaternion ``(x, y, z, w)``.
        linear: twist linear [m/s] (wire body frame).
        angular: twist angular [rad/s] (wire body frame).
        frame_id: expected frame id (``None``: not checked).
        child_frame_id: expected child frame id (``None``: not checked).
        convention: the frames of the wire.

    Returns:
        ``(eta, nu, stamp_s)`` as :func:`~usv_msgs_py.odometry.state_from_odometry`.

    Raises:
        InvalidMessage: as :func:`~usv_msgs_py.odometry.state_from_odometry`.
    """
    check_frame(frame, frame_id, "header.frame_id")
    check_frame(child_frame, child_frame_id, "child_frame_id")
    stamp_s = stamp_nanoseconds(sec, nanosec) / NS_PER_S
    eta = pose_from_fields(position, orientation, convention)
    check_finite((*linear, *angular), "twist")
    return eta, body_in([linear[0], linear[1], angular[2]], convention), stamp_s


def seconds_through_stamp(t: float) -> float:
    """The time [s] a receiver reads from a stamp written at ``t`` [s] (nearest nanosecond)."""
    return seconds_to_nanoseconds(t) / NS_PER_S


def state_through_odometry(eta: Any, nu: Any, t: float, convention: FrameConvention = ENU
                           ) -> tuple[np.ndarray, np.ndarray, float]:
    """``(eta, nu, t)`` as a controller reads them back from the Odometry written of them.

    Args:
        eta: world NED pose ``[x m, y m, psi rad]``.
        nu: body FRD velocity ``[u m/s, v m/s, r rad/s]``.
        t: stamp [s], non-negative.
        convention: the frames of the wire.
    """
    pose = SimpleNamespace(position=SimpleNamespace(), orientation=SimpleNamespace())
    write_pose(pose, eta, convention)
    wire = body_out(vec3_in(nu, "nu"), convention)
    eta_in = read_pose(pose, convention)
    nu_in = body_in([float(wire[0]), float(wire[1]), float(wire[2])], convention)
    return eta_in, nu_in, seconds_through_stamp(t)


def path_fields_from_reference(stamps_s: Any, poses_ned: Any,
                               convention: FrameConvention = ENU
                               ) -> tuple[list[int], np.ndarray, np.ndarray]:
    """The fields of a Path of a sampled NED reference: stamps, wire positions, quaternions.

    Args:
        stamps_s: desired times [s], shape ``(N,)``, N >= 1, non-negative and strictly
            increasing (also after rounding to nanoseconds).
        poses_ned: desired NED poses ``[x m, y m, psi rad]``, shape ``(N, 3)``.
        convention: the frames of the wire.

    Returns:
        ``(ns, position, orientation)``: integer nanosecond stamps, wire positions
        ``(N, 3)`` [m] (z = 0) and yaw quaternions ``(N, 4)`` ``[x, y, z, w]``.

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
    wire = world_pose_out(poses, convention)
    position = np.zeros((stamps.size, 3))
    position[:, :2] = wire[:, :2]
    orientation = np.array([yaw_to_quaternion(float(yaw)) for yaw in wire[:, 2]])
    return ns, position, orientation


def reference_through_path(stamps_s: Any, poses_ned: Any, frame_id: str = WORLD_FRAME,
                           convention: FrameConvention = ENU
                           ) -> tuple[np.ndarray, np.ndarray]:
    """``(stamps_s, poses_ned)`` as a controller node reads them from the Path written of them.

    The Path is built as :func:`usv_msgs_py.path.path_from_reference` builds it and read as
    the node's raw-CDR decoder reads it (:func:`usv_msgs_py.path_arrays.reference_from_arrays`).
    """
    ns, position, orientation = path_fields_from_reference(stamps_s, poses_ned, convention)
    sec, nanosec = np.divmod(np.asarray(ns, dtype=np.int64), NS_PER_S)
    return reference_from_arrays(frame_id, {frame_id: 0}, sec, nanosec, position, orientation,
                                 frame_id, convention)
