"""Conversions between the control core's numpy arrays and ROS 2 messages.

This is the one place where the Fossen frames of the core (world NED, body FRD; see
:mod:`usv_msgs_py.frames`) meet the REP-103/REP-105 wire frames (world ``odom`` ENU, body
``base_link`` FLU). It needs the ROS message packages (``nav_msgs``, ``geometry_msgs``,
``builtin_interfaces``) but not a running rclpy context.

Conventions:

* ``eta = [x north m, y east m, psi rad cw from north]``,
  ``nu = [u m/s, v m/s starboard, r rad/s cw]``, ``tau = [X N, Y N starboard, N N m cw]``.
* The vessel is 3-DOF. On the way *out* the out-of-plane components (z position, roll/pitch,
  z velocity, roll/pitch rates, z force, roll/pitch moments) are written as 0. On the way
  *in* they are required to be finite but otherwise ignored: they are expected to be ~0 and
  no tolerance is enforced (a tilted orientation contributes only the heading of its body x
  axis projected on the plane). Covariances are written as zeros and ignored when read.
* Frame ids are compared strictly, except that a single leading ``'/'`` (ROS 1 style) on
  either side is ignored. An empty ``child_frame_id`` is *refused*: REP-105 puts the
  Odometry twist in the child frame, so without it the sign of sway and yaw rate is
  unknown. Passing ``None`` as the expected frame id disables that check.
* Every ``*_from_msg``-style reader raises :class:`InvalidMessage` (a ``ValueError``) with a
  short reason; the writers raise a plain ``ValueError`` on bad numpy input.

Vector3 diagnostics rule (:func:`vector3_from_array`): a *world*-frame 3-vector that is a
rate of, or a difference between, NED poses ``[x, y, psi]`` (tracking error, lumped
uncertainty in world coordinates, ``eta_dot``) goes through
:func:`~usv_msgs_py.frames.ned_rate_to_enu` and is stamped in ``odom``; a *body*-frame
3-vector (``[u, v, r]``-like, ``[X, Y, N]``-like) goes through
:func:`~usv_msgs_py.frames.frd_to_flu` and is stamped in ``base_link``. Vector3 ``x, y, z``
then carries ``[first, second, angular]`` components.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from fractions import Fraction
from typing import Any, Literal

import numpy as np
from builtin_interfaces.msg import Time
from geometry_msgs.msg import PoseStamped, Vector3, Vector3Stamped, Wrench, WrenchStamped
from nav_msgs.msg import Odometry, Path

from usv_msgs_py.frames import (
    enu_pose_to_ned,
    enu_rate_to_ned,
    flu_to_frd,
    frd_to_flu,
    ned_pose_to_enu,
    ned_rate_to_enu,
    quaternion_to_yaw,
    yaw_to_quaternion,
)

__all__ = [
    "BODY_FRAME",
    "WORLD_FRAME",
    "InvalidMessage",
    "array_from_vector3",
    "array_from_vector3_stamped",
    "odometry_from_state",
    "path_from_reference",
    "reference_from_path",
    "seconds_to_time",
    "state_from_odometry",
    "tau_from_wrench",
    "tau_from_wrench_stamped",
    "time_to_nanoseconds",
    "time_to_seconds",
    "vector3_from_array",
    "vector3_stamped_from_array",
    "wrench_from_tau",
    "wrench_stamped_from_tau",
]

#: Default world frame (ENU on the wire).
WORLD_FRAME = "odom"
#: Default body frame (FLU on the wire).
BODY_FRAME = "base_link"

_NS_PER_S = 1_000_000_000
_INT32_MAX = 2**31 - 1

VectorKind = Literal["world", "body"]


class InvalidMessage(ValueError):
    """A received message cannot be converted; ``str(exc)`` is a short reason."""

    @property
    def reason(self) -> str:
        """The short reason text."""
        return str(self.args[0]) if self.args else ""


# --------------------------------------------------------------------------- time


def time_to_nanoseconds(stamp: Time) -> int:
    """Exact integer nanoseconds of a ``builtin_interfaces/Time``.

    Args:
        stamp: the time stamp.

    Returns:
        ``sec * 1e9 + nanosec`` as a Python int [ns].

    Raises:
        InvalidMessage: if ``sec`` is negative or ``nanosec`` is not in ``[0, 1e9)``.
    """
    sec, nsec = int(stamp.sec), int(stamp.nanosec)
    if sec < 0:
        raise InvalidMessage(f"negative time stamp sec={sec}")
    if not 0 <= nsec < _NS_PER_S:
        raise InvalidMessage(f"time stamp nanosec={nsec} not in [0, 1e9)")
    return sec * _NS_PER_S + nsec


def time_to_seconds(stamp: Time) -> float:
    """Seconds of a ``builtin_interfaces/Time`` as the float nearest to the exact value.

    Note that a float holds ~0.24 us resolution at Unix-epoch times (~1.7e9 s); simulation
    times near 0 are exact to the nanosecond.

    Args:
        stamp: the time stamp.

    Returns:
        Time [s].

    Raises:
        InvalidMessage: if ``sec`` is negative or ``nanosec`` is not in ``[0, 1e9)``.
    """
    # int / int true division is correctly rounded in Python.
    return time_to_nanoseconds(stamp) / _NS_PER_S


def _seconds_to_nanoseconds(t: float) -> int:
    t_f = float(t)
    if not math.isfinite(t_f):
        raise ValueError(f"time must be finite, got {t_f}")
    if t_f < 0.0:
        raise ValueError(f"time must be non-negative, got {t_f}")
    # Exact: Fraction holds the binary value of t; round() is round-half-even on it.
    return round(Fraction(t_f) * _NS_PER_S)


def seconds_to_time(t: float) -> Time:
    """Convert seconds to a ``builtin_interfaces/Time``, rounded to the nearest nanosecond.

    The rounding is done on the exact binary value of ``t`` (no ``t * 1e9`` float product),
    so e.g. ``1e9 + 0.25`` gives ``sec=1000000000, nanosec=250000000``.

    Args:
        t: time [s], finite and non-negative.

    Returns:
        The stamp, with ``0 <= nanosec < 1e9``.

    Raises:
        ValueError: if ``t`` is negative, not finite, or beyond the int32 ``sec`` range.
    """
    total = _seconds_to_nanoseconds(t)
    sec, nsec = divmod(total, _NS_PER_S)
    if sec > _INT32_MAX:
        raise ValueError(f"time {t} s overflows builtin_interfaces/Time.sec (int32)")
    return Time(sec=int(sec), nanosec=int(nsec))


# ------------------------------------------------------------------------- helpers


def _frame_matches(actual: str, expected: str) -> bool:
    return actual.removeprefix("/") == expected.removeprefix("/")


def _check_frame(actual: str, expected: str | None, what: str) -> None:
    if expected is None:
        return
    if not actual:
        raise InvalidMessage(f"{what} is empty, expected {expected!r}")
    if not _frame_matches(actual, expected):
        raise InvalidMessage(f"{what} is {actual!r}, expected {expected!r}")


def _finite(values: Sequence[float], what: str) -> None:
    if not all(math.isfinite(v) for v in values):
        raise InvalidMessage(f"non-finite {what}: {tuple(values)}")


def _vec3_in(value: Any, name: str) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape != (3,):
        raise ValueError(f"{name} must have shape (3,), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr}")
    return arr


def _yaw_of(q: Any, what: str) -> float:
    comps = (q.x, q.y, q.z, q.w)
    _finite(comps, what)
    try:
        return quaternion_to_yaw(*comps)
    except ValueError as exc:
        raise InvalidMessage(f"{what}: {exc}") from None


def _set_yaw(q: Any, yaw: float) -> None:
    q.x, q.y, q.z, q.w = yaw_to_quaternion(yaw)


# ------------------------------------------------------------------------ odometry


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
    enu = ned_pose_to_enu(_vec3_in(eta, "eta"))
    flu = frd_to_flu(_vec3_in(nu, "nu"))
    msg = Odometry()
    msg.header.stamp = seconds_to_time(stamp_s)
    msg.header.frame_id = frame_id
    msg.child_frame_id = child_frame_id
    pos = msg.pose.pose.position
    pos.x, pos.y, pos.z = float(enu[0]), float(enu[1]), 0.0
    _set_yaw(msg.pose.pose.orientation, float(enu[2]))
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

    Out-of-plane components must be finite and are ignored (see the module docstring).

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
    _check_frame(msg.header.frame_id, frame_id, "header.frame_id")
    _check_frame(msg.child_frame_id, child_frame_id, "child_frame_id")
    stamp_s = time_to_seconds(msg.header.stamp)
    p = msg.pose.pose.position
    _finite((p.x, p.y, p.z), "pose position")
    yaw = _yaw_of(msg.pose.pose.orientation, "pose orientation")
    lin, ang = msg.twist.twist.linear, msg.twist.twist.angular
    _finite((lin.x, lin.y, lin.z, ang.x, ang.y, ang.z), "twist")
    eta = enu_pose_to_ned([p.x, p.y, yaw])
    nu = flu_to_frd([lin.x, lin.y, ang.z])
    return eta, nu, stamp_s


# -------------------------------------------------------------------------- wrench


def wrench_from_tau(tau: Any) -> Wrench:
    """Build a ``geometry_msgs/Wrench`` (body FLU) from a Fossen FRD wrench.

    ``force = (X, -Y, 0)``, ``torque = (0, 0, -N)``.

    Args:
        tau: body FRD wrench ``[X N, Y N, N N m]``.

    Returns:
        The Wrench message.

    Raises:
        ValueError: on a wrong shape or non-finite values.
    """
    flu = frd_to_flu(_vec3_in(tau, "tau"))
    msg = Wrench()
    msg.force.x, msg.force.y, msg.force.z = float(flu[0]), float(flu[1]), 0.0
    msg.torque.x, msg.torque.y, msg.torque.z = 0.0, 0.0, float(flu[2])
    return msg


def tau_from_wrench(msg: Wrench) -> np.ndarray:
    """Read a Fossen FRD wrench from a ``geometry_msgs/Wrench`` in body FLU.

    ``force.z`` and ``torque.x/y`` must be finite and are ignored.

    Args:
        msg: the message.

    Returns:
        ``tau = [X N, Y N, N N m]`` in body FRD.

    Raises:
        InvalidMessage: on a NaN/inf in any of the six components.
    """
    f, t = msg.force, msg.torque
    _finite((f.x, f.y, f.z, t.x, t.y, t.z), "wrench")
    return flu_to_frd([f.x, f.y, t.z])


def wrench_stamped_from_tau(
    tau: Any, stamp_s: float, frame_id: str = BODY_FRAME
) -> WrenchStamped:
    """Build a ``geometry_msgs/WrenchStamped`` (body FLU) from a Fossen FRD wrench.

    Args:
        tau: body FRD wrench ``[X N, Y N, N N m]``.
        stamp_s: header stamp [s], non-negative.
        frame_id: body frame id.

    Returns:
        The WrenchStamped message.

    Raises:
        ValueError: on a wrong shape, non-finite values or a negative stamp.
    """
    msg = WrenchStamped()
    msg.header.stamp = seconds_to_time(stamp_s)
    msg.header.frame_id = frame_id
    msg.wrench = wrench_from_tau(tau)
    return msg


def tau_from_wrench_stamped(
    msg: WrenchStamped, frame_id: str | None = BODY_FRAME
) -> tuple[np.ndarray, float]:
    """Read a Fossen FRD wrench and its stamp from a ``geometry_msgs/WrenchStamped``.

    Args:
        msg: the message.
        frame_id: expected body frame id (``None``: not checked).

    Returns:
        ``(tau, stamp_s)``: body FRD wrench ``[X N, Y N, N N m]`` and stamp [s].

    Raises:
        InvalidMessage: on a wrong frame id, non-finite values or an invalid stamp.
    """
    _check_frame(msg.header.frame_id, frame_id, "header.frame_id")
    return tau_from_wrench(msg.wrench), time_to_seconds(msg.header.stamp)


# ---------------------------------------------------------------------------- path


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
    ns = [_seconds_to_nanoseconds(t) for t in stamps]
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
        _set_yaw(ps.pose.orientation, float(yaw))
        out.append(ps)
    msg.poses = out
    return msg


def reference_from_path(
    msg: Path, frame_id: str | None = WORLD_FRAME
) -> tuple[np.ndarray, np.ndarray]:
    """Read a sampled NED reference trajectory from a ``nav_msgs/Path`` in world ENU.

    Each pose's own ``header.frame_id`` must equal the expected frame or be empty (empty
    inherits the Path's frame). Pose z and roll/pitch are ignored (must be finite).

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
    _check_frame(msg.header.frame_id, frame_id, "path header.frame_id")
    n = len(msg.poses)
    if n == 0:
        raise InvalidMessage("path is empty")
    ns = np.empty(n, dtype=np.int64)
    enu = np.empty((n, 3))
    for k, ps in enumerate(msg.poses):
        if ps.header.frame_id and frame_id is not None:
            _check_frame(ps.header.frame_id, frame_id, f"poses[{k}].header.frame_id")
        try:
            ns[k] = time_to_nanoseconds(ps.header.stamp)
        except InvalidMessage as exc:
            raise InvalidMessage(f"poses[{k}]: {exc}") from None
        if k > 0 and ns[k] <= ns[k - 1]:
            kind = "duplicate" if ns[k] == ns[k - 1] else "decreasing"
            raise InvalidMessage(f"path stamps not strictly increasing: {kind} at index {k}")
        p = ps.pose.position
        _finite((p.x, p.y, p.z), f"poses[{k}] position")
        yaw = _yaw_of(ps.pose.orientation, f"poses[{k}] orientation")
        enu[k] = (p.x, p.y, yaw)
    stamps = np.array([int(v) / _NS_PER_S for v in ns])
    return stamps, enu_pose_to_ned(enu)


# ------------------------------------------------------------------ vector3 helpers


def _kind_maps(kind: VectorKind):
    if kind == "world":
        return ned_rate_to_enu, enu_rate_to_ned, WORLD_FRAME
    if kind == "body":
        return frd_to_flu, flu_to_frd, BODY_FRAME
    raise ValueError(f"kind must be 'world' or 'body', got {kind!r}")


def vector3_from_array(v: Any, kind: VectorKind) -> Vector3:
    """Build a ``geometry_msgs/Vector3`` on the wire from a Fossen-frame 3-vector.

    Args:
        v: the 3-vector. ``kind="world"``: NED rate/difference ``[north, east, cw]``,
            converted with :func:`~usv_msgs_py.frames.ned_rate_to_enu`. ``kind="body"``:
            FRD ``[forward, starboard, cw]``, converted with
            :func:`~usv_msgs_py.frames.frd_to_flu`.
        kind: ``"world"`` or ``"body"``.

    Returns:
        The Vector3 (``x, y`` linear-like components, ``z`` the angular one).

    Raises:
        ValueError: on a wrong shape, non-finite values or an unknown ``kind``.
    """
    to_wire, _, _ = _kind_maps(kind)
    w = to_wire(_vec3_in(v, "v"))
    return Vector3(x=float(w[0]), y=float(w[1]), z=float(w[2]))


def array_from_vector3(msg: Vector3, kind: VectorKind) -> np.ndarray:
    """Read a Fossen-frame 3-vector from a wire ``geometry_msgs/Vector3``.

    The inverse of :func:`vector3_from_array`.

    Args:
        msg: the message.
        kind: ``"world"`` (ENU -> NED rate map) or ``"body"`` (FLU -> FRD).

    Returns:
        The 3-vector in NED (world) or FRD (body).

    Raises:
        InvalidMessage: on non-finite components.
        ValueError: on an unknown ``kind``.
    """
    _, from_wire, _ = _kind_maps(kind)
    _finite((msg.x, msg.y, msg.z), "vector3")
    return from_wire([msg.x, msg.y, msg.z])


def vector3_stamped_from_array(
    v: Any, stamp_s: float, kind: VectorKind, frame_id: str | None = None
) -> Vector3Stamped:
    """Build a ``geometry_msgs/Vector3Stamped`` from a Fossen-frame 3-vector.

    Args:
        v: the 3-vector (see :func:`vector3_from_array`).
        stamp_s: header stamp [s], non-negative.
        kind: ``"world"`` or ``"body"``.
        frame_id: header frame id; defaults to ``"odom"`` (world) or ``"base_link"`` (body).

    Returns:
        The Vector3Stamped message.

    Raises:
        ValueError: on a wrong shape, non-finite values, a negative stamp or unknown kind.
    """
    _, _, default_frame = _kind_maps(kind)
    msg = Vector3Stamped()
    msg.header.stamp = seconds_to_time(stamp_s)
    msg.header.frame_id = default_frame if frame_id is None else frame_id
    msg.vector = vector3_from_array(v, kind)
    return msg


def array_from_vector3_stamped(
    msg: Vector3Stamped, kind: VectorKind, frame_id: str | None = None
) -> tuple[np.ndarray, float]:
    """Read a Fossen-frame 3-vector and its stamp from a ``geometry_msgs/Vector3Stamped``.

    Args:
        msg: the message.
        kind: ``"world"`` or ``"body"``.
        frame_id: expected frame id; defaults to ``"odom"`` (world) or ``"base_link"`` (body).

    Returns:
        ``(v, stamp_s)``: the 3-vector in NED (world) or FRD (body), and the stamp [s].

    Raises:
        InvalidMessage: on a wrong frame id, non-finite components or an invalid stamp.
        ValueError: on an unknown ``kind``.
    """
    _, _, default_frame = _kind_maps(kind)
    _check_frame(msg.header.frame_id, default_frame if frame_id is None else frame_id,
                 "header.frame_id")
    return array_from_vector3(msg.vector, kind), time_to_seconds(msg.header.stamp)
