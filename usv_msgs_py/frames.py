"""Frame conversions between Fossen's model frames and the ROS wire frames (pure numpy).

The control core and the plant use Fossen's convention:

* world **NED** pose ``eta = [x, y, psi]``: x north [m], y east [m], psi heading [rad]
  measured clockwise from north;
* body **FRD** velocity ``nu = [u, v, r]``: surge [m/s], sway [m/s] (positive to starboard),
  yaw rate [rad/s] (positive clockwise seen from above);
* body **FRD** wrench ``tau = [X, Y, N]``: surge force [N], sway force [N] (starboard),
  yaw moment [N m] (clockwise).

On the wire (REP-103 / REP-105) the world frame ``odom`` is **ENU** (x east, y north, yaw
counter-clockwise from east) and the body frame ``base_link`` is **FLU** (forward, left, up).
The maps are

* pose NED -> ENU: ``(x, y, psi) -> (y, x, pi/2 - psi)`` (and the same map back);
* body vector FRD <-> FLU: ``(a, b, c) -> (a, -b, -c)`` for velocities ``(u, v, r)`` and
  wrenches ``(X, Y, N)`` alike;
* world-frame *rate* (or difference / acceleration) NED <-> ENU:
  ``(xd, yd, psid) -> (yd, xd, -psid)``. The pi/2 heading offset of the pose map cancels
  in a derivative or a difference, which is why rates use a different map than poses.

A stack that speaks the marine convention on the wire (world NED, body FRD, as NTNU's
CyberShip Software Suite does) needs no map at all: :class:`FrameConvention` names the two
conventions and :func:`world_pose_out` / :func:`world_pose_in`, :func:`body_out` /
:func:`body_in` and :func:`world_rate_out` / :func:`world_rate_in` apply the right map for
either (identity for ``NED_FRD``; the heading is still wrapped). Every converter of
:mod:`usv_msgs_py` takes a ``convention`` argument and goes through these six.

All angles returned are wrapped to ``(-pi, pi]`` with :func:`usv_sim.kinematics.wrap_angle`.
Every function accepting a 3-vector also accepts an array of shape ``(N, 3)`` (any leading
shape ``(..., 3)``) and converts each row. This module must not import ROS: it is used and
tested where rclpy is unavailable.
"""

from __future__ import annotations

import enum
import math
from typing import Any

import numpy as np

from usv_sim.kinematics import wrap_angle

__all__ = [
    "QUATERNION_NORM_EPS",
    "FrameConvention",
    "body_in",
    "body_out",
    "world_pose_in",
    "world_pose_out",
    "world_rate_in",
    "world_rate_out",
    "enu_pose_to_ned",
    "enu_rate_to_ned",
    "enu_yaw_to_ned_heading",
    "flu_to_frd",
    "frd_to_flu",
    "ned_heading_to_enu_yaw",
    "ned_pose_to_enu",
    "ned_rate_to_enu",
    "quaternion_to_yaw",
    "yaw_to_quaternion",
]

#: Quaternions whose Euclidean norm is below this are refused as degenerate.
QUATERNION_NORM_EPS = 1e-9

_HALF_PI = 0.5 * math.pi


def _as_vec3(value: Any, name: str) -> np.ndarray:
    """Return ``value`` as a new float array of shape ``(..., 3)`` or raise ValueError."""
    arr = np.array(value, dtype=float)
    if arr.ndim == 0 or arr.shape[-1] != 3:
        raise ValueError(f"{name} must have shape (3,) or (N, 3), got {arr.shape}")
    return arr


def ned_heading_to_enu_yaw(psi: float | np.ndarray) -> float | np.ndarray:
    """Convert a NED heading to an ENU yaw.

    Args:
        psi: heading [rad], clockwise from north (scalar or array).

    Returns:
        Yaw [rad], counter-clockwise from east, ``pi/2 - psi`` wrapped to ``(-pi, pi]``.
    """
    if type(psi) is float:
        return wrap_angle(_HALF_PI - psi)
    return wrap_angle(_HALF_PI - np.asarray(psi, dtype=float))


def enu_yaw_to_ned_heading(yaw: float | np.ndarray) -> float | np.ndarray:
    """Convert an ENU yaw to a NED heading.

    Args:
        yaw: yaw [rad], counter-clockwise from east (scalar or array).

    Returns:
        Heading [rad], clockwise from north, ``pi/2 - yaw`` wrapped to ``(-pi, pi]``.
    """
    if type(yaw) is float:
        return wrap_angle(_HALF_PI - yaw)
    return wrap_angle(_HALF_PI - np.asarray(yaw, dtype=float))


def ned_pose_to_enu(eta: Any) -> np.ndarray:
    """Convert a world pose from NED to ENU.

    Args:
        eta: ``[x north m, y east m, psi rad cw from north]``, shape ``(3,)`` or ``(N, 3)``.

    Returns:
        ``[x east m, y north m, yaw rad ccw from east]`` with the same shape; yaw wrapped to
        ``(-pi, pi]``.

    Raises:
        ValueError: if the last dimension is not 3.
    """
    eta = _as_vec3(eta, "eta")
    if eta.ndim == 1:  # one pose: scalar arithmetic
        return np.array([eta[1], eta[0], ned_heading_to_enu_yaw(float(eta[2]))])
    out = np.empty_like(eta)
    out[..., 0] = eta[..., 1]
    out[..., 1] = eta[..., 0]
    out[..., 2] = ned_heading_to_enu_yaw(eta[..., 2])
    return out


def enu_pose_to_ned(pose: Any) -> np.ndarray:
    """Convert a world pose from ENU to NED.

    Args:
        pose: ``[x east m, y north m, yaw rad ccw from east]``, shape ``(3,)`` or ``(N, 3)``.

    Returns:
        ``eta = [x north m, y east m, psi rad cw from north]`` with the same shape; psi
        wrapped to ``(-pi, pi]``.

    Raises:
        ValueError: if the last dimension is not 3.
    """
    pose = _as_vec3(pose, "pose")
    if pose.ndim == 1:  # one pose: scalar arithmetic
        return np.array([pose[1], pose[0], enu_yaw_to_ned_heading(float(pose[2]))])
    out = np.empty_like(pose)
    out[..., 0] = pose[..., 1]
    out[..., 1] = pose[..., 0]
    out[..., 2] = enu_yaw_to_ned_heading(pose[..., 2])
    return out


def frd_to_flu(v3: Any) -> np.ndarray:
    """Convert a planar body vector from FRD to FLU: ``[a, b, c] -> [a, -b, -c]``.

    Used for velocities ``nu = [u m/s, v m/s, r rad/s]`` -> ``[linear.x, linear.y,
    angular.z]`` and for wrenches ``tau = [X N, Y N, N N m]`` -> ``[force.x, force.y,
    torque.z]``.

    Args:
        v3: body vector in FRD, shape ``(3,)`` or ``(N, 3)``.

    Returns:
        The same vector in FLU, same shape (a new array).

    Raises:
        ValueError: if the last dimension is not 3.
    """
    out = _as_vec3(v3, "v3")
    out[..., 1:] *= -1.0
    return out


def flu_to_frd(v3: Any) -> np.ndarray:
    """Convert a planar body vector from FLU to FRD: ``[a, b, c] -> [a, -b, -c]``.

    The inverse of :func:`frd_to_flu` (the map is its own inverse).

    Args:
        v3: body vector in FLU, shape ``(3,)`` or ``(N, 3)``.

    Returns:
        The same vector in FRD, same shape (a new array).

    Raises:
        ValueError: if the last dimension is not 3.
    """
    return frd_to_flu(v3)


def ned_rate_to_enu(x_dot: Any) -> np.ndarray:
    """Convert a world-frame rate from NED to ENU: ``[xd, yd, psid] -> [yd, xd, -psid]``.

    Applies to anything that is a derivative of, or a difference between, world poses:
    velocities ``eta_dot`` [m/s, m/s, rad/s], accelerations, tracking errors
    ``eta - eta_d`` [m, m, rad]. Not for absolute poses (use :func:`ned_pose_to_enu`).

    Args:
        x_dot: ``[north, east, clockwise]`` components, shape ``(3,)`` or ``(N, 3)``.

    Returns:
        ``[east, north, counter-clockwise]`` components, same shape (a new array).

    Raises:
        ValueError: if the last dimension is not 3.
    """
    x_dot = _as_vec3(x_dot, "x_dot")
    out = np.empty_like(x_dot)
    out[..., 0] = x_dot[..., 1]
    out[..., 1] = x_dot[..., 0]
    out[..., 2] = -x_dot[..., 2]
    return out


def enu_rate_to_ned(x_dot: Any) -> np.ndarray:
    """Convert a world-frame rate from ENU to NED: ``[xd, yd, yawd] -> [yd, xd, -yawd]``.

    The inverse of :func:`ned_rate_to_enu` (the map is its own inverse).

    Args:
        x_dot: ``[east, north, counter-clockwise]`` components, shape ``(3,)`` or ``(N, 3)``.

    Returns:
        ``[north, east, clockwise]`` components, same shape (a new array).

    Raises:
        ValueError: if the last dimension is not 3.
    """
    return ned_rate_to_enu(x_dot)


def yaw_to_quaternion(yaw: float) -> tuple[float, float, float, float]:
    """Unit quaternion of a pure rotation about +z by ``yaw``.

    Args:
        yaw: rotation [rad] about the world z axis (counter-clockwise in ENU).

    Returns:
        ``(x, y, z, w) = (0, 0, sin(yaw/2), cos(yaw/2))``.

    Raises:
        ValueError: if ``yaw`` is not finite.
    """
    yaw = float(yaw)
    if not math.isfinite(yaw):
        raise ValueError(f"yaw must be finite, got {yaw}")
    half = 0.5 * yaw
    return (0.0, 0.0, math.sin(half), math.cos(half))


def quaternion_to_yaw(x: float, y: float, z: float, w: float) -> float:
    """Yaw [rad] of a quaternion ``(x, y, z, w)``, about +z, wrapped to ``(-pi, pi]``.

    The quaternion is normalised first, so any non-zero scaling is accepted. For a quaternion
    with roll or pitch the result is the heading of the body x axis projected on the world
    xy plane, ``atan2(R[1, 0], R[0, 0])`` (equal to the ZYX Euler yaw); roll and pitch are
    discarded.

    Args:
        x: quaternion x component.
        y: quaternion y component.
        z: quaternion z component.
        w: quaternion w (scalar) component.

    Returns:
        Yaw [rad] in ``(-pi, pi]``.

    Raises:
        ValueError: if a component is not finite, the norm is below
            :data:`QUATERNION_NORM_EPS`, or the body x axis is (numerically) vertical so
            that no heading is defined.
    """
    q = (float(x), float(y), float(z), float(w))
    if not all(math.isfinite(c) for c in q):
        raise ValueError(f"quaternion has non-finite components: {q}")
    norm = math.sqrt(sum(c * c for c in q))
    if norm < QUATERNION_NORM_EPS:
        raise ValueError(f"quaternion norm {norm:.3g} is below {QUATERNION_NORM_EPS:g}")
    x, y, z, w = (c / norm for c in q)
    r10 = 2.0 * (w * z + x * y)
    r00 = 1.0 - 2.0 * (y * y + z * z)
    if math.hypot(r00, r10) < 1e-9:
        raise ValueError("quaternion points the body x axis vertically: heading undefined")
    return float(wrap_angle(math.atan2(r10, r00)))


class FrameConvention(enum.Enum):
    """The frames a stack's messages are in (the core is always world NED, body FRD).

    ``ENU_FLU`` (``"enu"``, the default): REP-103 / REP-105, world ENU and body FLU.
    ``NED_FRD`` (``"ned"``): the marine convention, world NED (z down) and body FRD; the
    orientation quaternion is the NED attitude, so its yaw about +z (down) is the heading psi.
    """

    ENU_FLU = "enu"
    NED_FRD = "ned"


def world_pose_out(eta: Any, convention: FrameConvention = FrameConvention.ENU_FLU) -> np.ndarray:
    """A NED pose ``[x, y, psi]`` in the wire's world frame: ``[x m, y m, yaw rad]``.

    ENU: :func:`ned_pose_to_enu`; NED: the same pose, heading wrapped to ``(-pi, pi]``.
    The yaw is about the wire frame's +z axis (up in ENU, down in NED).

    Raises:
        ValueError: if the last dimension is not 3.
    """
    if convention is FrameConvention.ENU_FLU:
        return ned_pose_to_enu(eta)
    return _wrapped_heading(_as_vec3(eta, "eta"))


def world_pose_in(pose: Any, convention: FrameConvention = FrameConvention.ENU_FLU) -> np.ndarray:
    """The NED pose ``[x north m, y east m, psi rad]`` of a pose in the wire's world frame.

    The inverse of :func:`world_pose_out` (up to the wrap of the heading).

    Raises:
        ValueError: if the last dimension is not 3.
    """
    if convention is FrameConvention.ENU_FLU:
        return enu_pose_to_ned(pose)
    return _wrapped_heading(_as_vec3(pose, "pose"))


def body_out(v3: Any, convention: FrameConvention = FrameConvention.ENU_FLU) -> np.ndarray:
    """An FRD body vector (velocity ``[u, v, r]`` or wrench ``[X, Y, N]``) in the wire's body frame.

    ENU: :func:`frd_to_flu`; NED: a copy (FRD on the wire). Raises ValueError unless ``(..., 3)``.
    """
    return _on_wire(v3, convention, frd_to_flu)


def body_in(v3: Any, convention: FrameConvention = FrameConvention.ENU_FLU) -> np.ndarray:
    """The FRD body vector of one in the wire's body frame (inverse of :func:`body_out`)."""
    return _on_wire(v3, convention, flu_to_frd)


def world_rate_out(x_dot: Any, convention: FrameConvention = FrameConvention.ENU_FLU
                   ) -> np.ndarray:
    """A NED world rate or difference ``[north, east, cw]`` in the wire's world frame.

    ENU: :func:`ned_rate_to_enu`; NED: a copy. Raises ValueError unless ``(..., 3)``.
    """
    return _on_wire(x_dot, convention, ned_rate_to_enu)


def world_rate_in(x_dot: Any, convention: FrameConvention = FrameConvention.ENU_FLU
                  ) -> np.ndarray:
    """The NED world rate of one in the wire's world frame (inverse of :func:`world_rate_out`)."""
    return _on_wire(x_dot, convention, enu_rate_to_ned)


def _on_wire(value: Any, convention: FrameConvention, enu_map: Any) -> np.ndarray:
    """``enu_map(value)`` for ENU/FLU on the wire, a checked copy for NED/FRD (the core's)."""
    if convention is FrameConvention.ENU_FLU:
        return enu_map(value)
    return _as_vec3(value, "value")


def _wrapped_heading(eta: np.ndarray) -> np.ndarray:
    """``eta`` (a new array) with its heading wrapped to ``(-pi, pi]``."""
    if eta.ndim == 1:  # one pose: scalar arithmetic, as the ENU map
        eta[2] = wrap_angle(float(eta[2]))
    else:
        eta[..., 2] = wrap_angle(eta[..., 2])
    return eta
