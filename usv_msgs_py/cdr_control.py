"""Raw CDR of the control loop's messages: Odometry, Wrench and Clock, without message objects.

The simulator publishes an Odometry and the controller answers with a Wrench at every step;
building those as rclpy message objects and letting rclpy serialise them costs several times
what publishing the bytes costs (docs/performance.md). These functions write and read the
bytes directly with :mod:`struct`, with the conversions and rules of
:mod:`usv_msgs_py.odometry` and :mod:`usv_msgs_py.wrench` (one implementation of each: the
pose, stamp and state pieces of :mod:`usv_msgs_py.wire`), so rclpy reads back the message it
would have written (the bytes equal its own but for padding, which it leaves uninitialised
and these write as zeros) and the values read equal
:func:`~usv_msgs_py.odometry.state_from_odometry`'s (tests compare both).
Pure :mod:`struct` and numpy; no ROS needed. XCDR1 little endian out; either byte order in.

Odometry layout (from the body start, each primitive aligned to its size)::

    int32 sec, uint32 nanosec, uint32 len, char[len] frame_id      (header; len counts the NUL)
    uint32 len, char[len] child_frame_id
    float64[7] pose (position xyz, orientation xyzw), float64[36] pose covariance
    float64[6] twist (linear xyz, angular xyz),        float64[36] twist covariance
"""

from __future__ import annotations

import struct
from functools import lru_cache
from typing import Any

import numpy as np

from usv_msgs_py.cdr import MAX_TRAILING_BYTES, MalformedCdr, frame_text, open_cdr
from usv_msgs_py.conventions import BODY_FRAME, WORLD_FRAME, seconds_to_nanoseconds, vec3_in
from usv_msgs_py.frames import FrameConvention, body_out
from usv_msgs_py.wire import pose_to_wire, state_from_fields

__all__ = ["clock_cdr", "odometry_cdr", "state_from_odometry_cdr", "wrench_cdr"]

_HEADER_LE = b"\x00\x01\x00\x00"  # XCDR1 little endian, no options
_WRENCH = struct.Struct("<6d")
_CLOCK = struct.Struct("<iI")
_ZEROS36 = (0.0,) * 36
_COVARIANCE_BYTES = 36 * 8


def _align(pos: int, size: int) -> int:
    return (pos + size - 1) & -size


@lru_cache(maxsize=16)
def _odometry_struct(frame_id: str, child_frame_id: str) -> struct.Struct:
    """The packer of an Odometry with these frame ids (the strings fix the padding)."""
    frame, child = frame_id.encode() + b"\x00", child_frame_id.encode() + b"\x00"
    pos = 12 + len(frame)
    pad1 = _align(pos, 4) - pos
    pos += pad1 + 4 + len(child)
    pad2 = _align(pos, 8) - pos
    return struct.Struct(f"<iII{len(frame)}s{pad1}xI{len(child)}s{pad2}x7d36d6d36d")


def odometry_cdr(eta: Any, nu: Any, stamp_s: float, frame_id: str = WORLD_FRAME,
                 child_frame_id: str = BODY_FRAME, pose_covariance_ros: Any = None,
                 twist_covariance_ros: Any = None,
                 convention: FrameConvention = FrameConvention.ENU_FLU) -> bytes:
    """The serialised ``nav_msgs/Odometry`` of a Fossen state, as rclpy serialises the message.

    The bytes :func:`rclpy.serialization.serialize_message` writes of
    :func:`usv_msgs_py.odometry.odometry_from_state` with the same arguments, but for the
    padding (zeros here).

    Args:
        eta: as :func:`~usv_msgs_py.odometry.odometry_from_state` (so ``nu``, ``stamp_s``,
            ``frame_id`` and ``child_frame_id``).
        nu: body FRD velocity [m/s, m/s, rad/s].
        stamp_s: header stamp [s].
        frame_id: world frame id.
        child_frame_id: body frame id.
        pose_covariance_ros: the 36 row-major ROS covariance values of the pose (wire world
            frame) as :func:`usv_msgs_py.covariance.pose_covariance_to_ros` makes them, or
            None (zeros).
        twist_covariance_ros: the same for the twist (wire body frame), or None (zeros).
        convention: the frames of the wire.

    Raises:
        ValueError: on a wrong shape, non-finite values or a negative stamp.
    """
    x, y, q = pose_to_wire(eta, convention)
    flu = body_out(vec3_in(nu, "nu"), convention).tolist()
    sec, nanosec = divmod(seconds_to_nanoseconds(stamp_s), 1_000_000_000)
    frame, child = frame_id.encode() + b"\x00", child_frame_id.encode() + b"\x00"
    pose_cov = _ZEROS36 if pose_covariance_ros is None else tuple(
        float(v) for v in pose_covariance_ros)
    twist_cov = _ZEROS36 if twist_covariance_ros is None else tuple(
        float(v) for v in twist_covariance_ros)
    body = _odometry_struct(frame_id, child_frame_id).pack(
        sec, nanosec, len(frame), frame, len(child), child, x, y, 0.0, *q, *pose_cov,
        flu[0], flu[1], 0.0, 0.0, 0.0, flu[2], *twist_cov)
    return _HEADER_LE + body


def state_from_odometry_cdr(data: bytes | bytearray | memoryview,
                            frame_id: str | None = WORLD_FRAME,
                            child_frame_id: str | None = BODY_FRAME,
                            convention: FrameConvention = FrameConvention.ENU_FLU
                            ) -> tuple[np.ndarray, np.ndarray, float]:
    """:func:`usv_msgs_py.odometry.state_from_odometry` of a serialised ``nav_msgs/Odometry``.

    Returns:
        ``(eta, nu, stamp_s)``, the same floats as the message reader.

    Raises:
        InvalidMessage: for the same reasons, with the same text, as the message reader;
            :class:`usv_msgs_py.cdr.MalformedCdr` (an ``InvalidMessage``) when the bytes are
            no XCDR1 Odometry.
    """
    r = open_cdr(data)
    sec, nanosec, frame = r.header("odometry header")
    child = r.string_body(r.u32("child_frame_id length"), "child_frame_id")
    pose = r.pose("pose")
    r._need(_COVARIANCE_BYTES + 48 + _COVARIANCE_BYTES, "twist")
    twist = struct.unpack_from(r.order + "6d", r.data, r.pos + _COVARIANCE_BYTES)
    r.pos += 2 * _COVARIANCE_BYTES + 48
    trailing = r.end - r.pos
    if trailing > MAX_TRAILING_BYTES:
        raise MalformedCdr(f"malformed CDR: {trailing} bytes after the end of the Odometry")
    return state_from_fields(frame_text(frame, "odometry header"),
                             frame_text(child, "child_frame_id"),
                             sec, nanosec, pose[:3], pose[3:], twist[:3], twist[3:],
                             frame_id, child_frame_id, convention)


def clock_cdr(t_ns: int) -> bytes:
    """The serialised ``rosgraph_msgs/Clock`` of a time [ns] (int32 sec, uint32 nanosec)."""
    sec, nanosec = divmod(int(t_ns), 1_000_000_000)
    return _HEADER_LE + _CLOCK.pack(sec, nanosec)


def wrench_cdr(tau: Any, convention: FrameConvention = FrameConvention.ENU_FLU) -> bytes:
    """The serialised ``geometry_msgs/Wrench`` (wire body frame) of a Fossen FRD wrench.

    Byte for byte the serialisation of :func:`usv_msgs_py.wrench.wrench_from_tau`:
    ``force = (X, -Y, 0)``, ``torque = (0, 0, -N)`` in FLU, ``(X, Y, 0)``, ``(0, 0, N)`` in FRD.

    Raises:
        ValueError: on a wrong shape or non-finite values.
    """
    x, y, n = body_out(vec3_in(tau, "tau"), convention).tolist()
    return _HEADER_LE + _WRENCH.pack(x, y, 0.0, 0.0, 0.0, n)
