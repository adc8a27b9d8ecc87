"""``geometry_msgs/Vector3`` and ``Vector3Stamped`` <-> Fossen-frame 3-vectors (diagnostics).

Vector3 diagnostics rule (:func:`vector3_from_array`): a *world*-frame 3-vector that is a
rate of, or a difference between, NED poses ``[x, y, psi]`` (tracking error, lumped
uncertainty in world coordinates, ``eta_dot``) goes through
:func:`~usv_msgs_py.frames.ned_rate_to_enu` and is stamped in ``odom``; a *body*-frame
3-vector (``[u, v, r]``-like, ``[X, Y, N]``-like) goes through
:func:`~usv_msgs_py.frames.frd_to_flu` and is stamped in ``base_link``. Vector3 ``x, y, z``
then carries ``[first, second, angular]`` components. With
:attr:`~usv_msgs_py.frames.FrameConvention.NED_FRD` on the wire both pass as they are.
Needs ``geometry_msgs``.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
from geometry_msgs.msg import Vector3, Vector3Stamped

from usv_msgs_py.conventions import BODY_FRAME, WORLD_FRAME, check_finite, check_frame, vec3_in
from usv_msgs_py.frames import (
    FrameConvention,
    body_in,
    body_out,
    world_rate_in,
    world_rate_out,
)
from usv_msgs_py.stamps import seconds_to_time, time_to_seconds

__all__ = [
    "VectorKind",
    "array_from_vector3",
    "array_from_vector3_stamped",
    "vector3_from_array",
    "vector3_stamped_from_array",
]


#: Which frame a diagnostics 3-vector is in: world NED (rate/difference) or body FRD.
VectorKind = Literal["world", "body"]
ENU = FrameConvention.ENU_FLU


def _kind_maps(kind: VectorKind):
    if kind == "world":
        return world_rate_out, world_rate_in, WORLD_FRAME
    if kind == "body":
        return body_out, body_in, BODY_FRAME
    raise ValueError(f"kind must be 'world' or 'body', got {kind!r}")


def vector3_from_array(v: Any, kind: VectorKind, convention: FrameConvention = ENU) -> Vector3:
    """Build a ``geometry_msgs/Vector3`` on the wire from a Fossen-frame 3-vector.

    Args:
        v: the 3-vector. ``kind="world"``: NED rate/difference ``[north, east, cw]``,
            converted with :func:`~usv_msgs_py.frames.ned_rate_to_enu`. ``kind="body"``:
            FRD ``[forward, starboard, cw]``, converted with
            :func:`~usv_msgs_py.frames.frd_to_flu`.
        kind: ``"world"`` or ``"body"``.
        convention: the frames of the wire.

    Returns:
        The Vector3 (``x, y`` linear-like components, ``z`` the angular one).

    Raises:
        ValueError: on a wrong shape, non-finite values or an unknown ``kind``.
    """
    to_wire, _, _ = _kind_maps(kind)
    w = to_wire(vec3_in(v, "v"), convention)
    return Vector3(x=float(w[0]), y=float(w[1]), z=float(w[2]))


def array_from_vector3(msg: Vector3, kind: VectorKind, convention: FrameConvention = ENU
                       ) -> np.ndarray:
    """Read a Fossen-frame 3-vector from a wire ``geometry_msgs/Vector3``.

    The inverse of :func:`vector3_from_array`.

    Args:
        msg: the message.
        kind: ``"world"`` (ENU -> NED rate map) or ``"body"`` (FLU -> FRD).
        convention: the frames of the wire.

    Returns:
        The 3-vector in NED (world) or FRD (body).

    Raises:
        InvalidMessage: on non-finite components.
        ValueError: on an unknown ``kind``.
    """
    _, from_wire, _ = _kind_maps(kind)
    check_finite((msg.x, msg.y, msg.z), "vector3")
    return from_wire([msg.x, msg.y, msg.z], convention)


def vector3_stamped_from_array(
    v: Any, stamp_s: float, kind: VectorKind, frame_id: str | None = None,
    convention: FrameConvention = ENU,
) -> Vector3Stamped:
    """Build a ``geometry_msgs/Vector3Stamped`` from a Fossen-frame 3-vector.

    Args:
        v: the 3-vector (see :func:`vector3_from_array`).
        stamp_s: header stamp [s], non-negative.
        kind: ``"world"`` or ``"body"``.
        frame_id: header frame id; defaults to ``"odom"`` (world) or ``"base_link"`` (body).
        convention: the frames of the wire.

    Returns:
        The Vector3Stamped message.

    Raises:
        ValueError: on a wrong shape, non-finite values, a negative stamp or unknown kind.
    """
    _, _, default_frame = _kind_maps(kind)
    msg = Vector3Stamped()
    msg.header.stamp = seconds_to_time(stamp_s)
    msg.header.frame_id = default_frame if frame_id is None else frame_id
    msg.vector = vector3_from_array(v, kind, convention)
    return msg


def array_from_vector3_stamped(
    msg: Vector3Stamped, kind: VectorKind, frame_id: str | None = None,
    convention: FrameConvention = ENU,
) -> tuple[np.ndarray, float]:
    """Read a Fossen-frame 3-vector and its stamp from a ``geometry_msgs/Vector3Stamped``.

    Args:
        msg: the message.
        kind: ``"world"`` or ``"body"``.
        frame_id: expected frame id; defaults to ``"odom"`` (world) or ``"base_link"`` (body).
        convention: the frames of the wire.

    Returns:
        ``(v, stamp_s)``: the 3-vector in NED (world) or FRD (body), and the stamp [s].

    Raises:
        InvalidMessage: on a wrong frame id, non-finite components or an invalid stamp.
        ValueError: on an unknown ``kind``.
    """
    _, _, default_frame = _kind_maps(kind)
    check_frame(msg.header.frame_id, default_frame if frame_id is None else frame_id,
                 "header.frame_id")
    return array_from_vector3(msg.vector, kind, convention), time_to_seconds(msg.header.stamp)
