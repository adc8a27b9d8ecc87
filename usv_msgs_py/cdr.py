"""Raw CDR ``nav_msgs/Path`` -> sampled NED reference, without building message objects.

A controller subscribing with ``raw=True`` gets the serialized sample; converting it to
Python objects (one per pose, header, stamp, point and quaternion) costs tens of
milliseconds for a 2 400-pose path. :func:`reference_from_path_cdr` reads the same fields
straight into arrays and applies the rules of :func:`usv_msgs_py.path.reference_from_path`
(one implementation: :func:`usv_msgs_py.path_arrays.reference_from_arrays`), returning
identical arrays and refusals. Pure numpy and :mod:`struct`; no ROS needed.

Layout (XCDR1, "plain" CDR, as rmw_fastrtps and rmw_cyclonedds write ROS 2 messages): a
4-byte encapsulation header (``00 01`` little endian, ``00 00`` big endian, then two option
bytes), then the body, every primitive aligned to its size from the body start::

    Path:        Header header, uint32 n, PoseStamped[n] poses
    Header:      int32 sec, uint32 nanosec, uint32 len, char[len] frame_id (len counts the NUL)
    PoseStamped: Header header, float64[3] position, float64[4] orientation (8-aligned)

Every pose ends 8-aligned (after its doubles), so from the second pose on each starts at an
8-aligned offset: when all of them carry frame ids of one length (the common case) they
form a fixed-stride array that numpy reads in one view; any other path is read pose by pose.
Other encapsulations (XCDR2, parameter lists) are refused as :class:`MalformedCdr`.
"""

from __future__ import annotations

import struct
from typing import NamedTuple

import numpy as np

from usv_msgs_py.conventions import WORLD_FRAME, InvalidMessage
from usv_msgs_py.frames import FrameConvention
from usv_msgs_py.path_arrays import reference_from_arrays

__all__ = ["MAX_TRAILING_BYTES", "MalformedCdr", "PathFields", "frame_text", "open_cdr",
           "path_fields_from_cdr", "reference_from_path_cdr"]

_ENCAPSULATIONS = {b"\x00\x01": "<", b"\x00\x00": ">"}
_POSE_BYTES = 56  # 7 float64: position xyz, orientation xyzw
#: Smallest serialized PoseStamped: stamp and length field (12 bytes) and the 56 bytes of
#: doubles, when an empty frame id comes without its NUL and no padding is needed.
_MIN_POSE_BYTES = 68
#: Bytes a serialized payload may carry after the message (padding to a multiple of 4).
MAX_TRAILING_BYTES = 3


class MalformedCdr(InvalidMessage):
    """The bytes are no XCDR1 ``nav_msgs/Path`` (truncated, inconsistent, other encoding)."""


class PathFields(NamedTuple):
    """The fields of a Path that the reference needs, as arrays (wire frame, ENU)."""

    frame_id: str
    #: every distinct pose ``header.frame_id`` -> index of the first pose carrying it
    pose_frames: dict[str, int]
    sec: np.ndarray          #: (N,) int64
    nanosec: np.ndarray      #: (N,) int64
    position: np.ndarray     #: (N, 3) float64 [m]
    orientation: np.ndarray  #: (N, 4) float64 quaternion x, y, z, w


def _align(pos: int, size: int) -> int:
    return (pos + size - 1) & -size


def open_cdr(data: bytes | bytearray | memoryview) -> _Reader:
    """A reader past the encapsulation header of an XCDR1 sample (either byte order).

    Raises:
        MalformedCdr: on fewer than 4 bytes or another encapsulation.
    """
    view = memoryview(data).cast("B")
    if len(view) < 4:
        raise MalformedCdr(f"malformed CDR: {len(view)} bytes, no encapsulation header")
    order = _ENCAPSULATIONS.get(bytes(view[:2]))
    if order is None:
        raise MalformedCdr(f"unsupported CDR encapsulation 0x{bytes(view[:2]).hex()} "
                           "(XCDR1 expected: 0x0001 little or 0x0000 big endian)")
    return _Reader(view, order)


class _Reader:
    """Sequential reader of the CDR body (offsets from the body start, bounds checked)."""

    def __init__(self, data: memoryview, order: str) -> None:
        self.order = order
        self.data = data
        self.end = len(data)
        self.pos = 4
        self._stamp = struct.Struct(order + "iII")  # sec, nanosec, frame_id length
        self._u32 = struct.Struct(order + "I")
        self._pose = struct.Struct(order + "7d")

    def _need(self, n: int, what: str) -> None:
        if self.pos + n > self.end:
            raise MalformedCdr(f"malformed CDR: truncated in {what} at byte {self.pos}")

    def _body_align(self, size: int) -> None:
        self.pos = 4 + _align(self.pos - 4, size)

    def u32(self, what: str) -> int:
        self._body_align(4)
        self._need(4, what)
        (value,) = self._u32.unpack_from(self.data, self.pos)
        self.pos += 4
        return value

    def header(self, what: str) -> tuple[int, int, bytes]:
        """``(sec, nanosec, frame_id bytes)`` of a ``std_msgs/Header``."""
        self._body_align(4)
        self._need(12, what)
        sec, nanosec, length = self._stamp.unpack_from(self.data, self.pos)
        self.pos += 12
        return sec, nanosec, self.string_body(length, what)

    def string_body(self, length: int, what: str) -> bytes:
        if length == 0:  # some writers send an empty string without its NUL
            return b""
        self._need(length, what)
        raw = bytes(self.data[self.pos:self.pos + length])
        self.pos += length
        if raw[-1] != 0:
            raise MalformedCdr(f"malformed CDR: {what} frame_id is not NUL-terminated")
        return raw[:-1]

    def pose(self, what: str) -> tuple[float, ...]:
        self._body_align(8)
        self._need(_POSE_BYTES, what)
        values = self._pose.unpack_from(self.data, self.pos)
        self.pos += _POSE_BYTES
        return values


def frame_text(raw: bytes, what: str) -> str:
    """A frame id's raw bytes (without its NUL) as text; MalformedCdr if not UTF-8 or NUL."""
    if b"\x00" in raw:
        raise MalformedCdr(f"malformed CDR: {what} frame_id contains a NUL character")
    try:
        return raw.decode()
    except UnicodeDecodeError:
        raise MalformedCdr(f"malformed CDR: {what} frame_id is not UTF-8") from None


def path_fields_from_cdr(data: bytes | bytearray | memoryview) -> PathFields:
    """Read the fields of a serialized ``nav_msgs/Path`` (XCDR1, either byte order).

    Raises:
        MalformedCdr: on another encapsulation, truncated or inconsistent data, more than
            3 bytes after the message, or a frame id that is no NUL-terminated UTF-8 text.
    """
    r = open_cdr(data)
    order = r.order
    _, _, frame = r.header("path header")
    n = r.u32("path poses length")
    if n * _MIN_POSE_BYTES > r.end - r.pos:
        raise MalformedCdr(f"malformed CDR: {n} poses cannot fit in the {r.end - r.pos} bytes "
                           "left")
    sec = np.empty(n, dtype=np.int64)
    nanosec = np.empty(n, dtype=np.int64)
    values = np.empty((n, 7))
    raw_frames: dict[bytes, int] = {}
    if n:
        s, ns, f = r.header("poses[0].header")
        sec[0], nanosec[0], values[0] = s, ns, r.pose("poses[0].pose")
        raw_frames[f] = 0
    if n > 1 and _read_uniform(r, order, n, sec, nanosec, values, raw_frames) < n:
        _read_gathered(r, order, n, sec, nanosec, values, raw_frames)
    trailing = r.end - r.pos
    if trailing > MAX_TRAILING_BYTES:
        raise MalformedCdr(f"malformed CDR: {trailing} bytes after the end of the Path")
    frames = {frame_text(f, f"poses[{k}].header"): k for f, k in raw_frames.items()}
    return PathFields(frame_text(frame, "path header"), frames, sec, nanosec,
                      values[:, :3], values[:, 3:])


def _read_uniform(r: _Reader, order: str, n: int, sec: np.ndarray, nanosec: np.ndarray,
                  values: np.ndarray, raw_frames: dict[bytes, int]) -> int:
    """Read poses 1..n-1 as one fixed-stride view if their frame ids share one length.

    Returns the number of poses read: ``n``, or 1 (nothing read, ``r`` unmoved) when the
    poses do not form such an array.
    """
    start = r.pos  # pose 0 ended 8-aligned from the body start: so does every pose
    if start + 12 > r.end:
        return 1
    (length,) = struct.unpack_from(order + "I", r.data, start + 8)
    doubles = _align(12 + length, 8)
    stride = doubles + _POSE_BYTES
    if start + (n - 1) * stride > r.end:
        return 1
    fields = {"sec": (order + "i4", 0), "nanosec": (order + "u4", 4),
              "length": (order + "u4", 8), "pose": ((order + "f8", 7), doubles)}
    if length:
        fields["frame"] = (("u1", length), 12)
    dtype = np.dtype({"names": list(fields), "formats": [f for f, _ in fields.values()],
                      "offsets": [o for _, o in fields.values()], "itemsize": stride})
    rows = np.frombuffer(r.data, dtype=dtype, count=n - 1, offset=start)
    if not (rows["length"] == length).all():
        return 1
    sec[1:] = rows["sec"]
    nanosec[1:] = rows["nanosec"]
    values[1:] = rows["pose"]
    _add_frames(rows["frame"] if length else None, np.arange(1, n), raw_frames)
    r.pos = start + (n - 1) * stride
    return n


def _add_frames(chars: np.ndarray | None, index: np.ndarray,
                raw_frames: dict[bytes, int]) -> None:
    """Record the distinct frame ids of poses ``index`` whose ids share one length.

    ``chars`` holds each id with its NUL, shape ``(len(index), length)``; ``None``: empty ids
    sent without a NUL.
    """
    if chars is None:
        raw_frames.setdefault(b"", int(index[0]))
        return
    if not (chars[:, -1] == 0).all():
        k = int(index[np.flatnonzero(chars[:, -1] != 0)[0]])
        raise MalformedCdr(f"malformed CDR: poses[{k}].header frame_id is not NUL-terminated")
    if (chars == chars[0]).all():
        distinct, first = chars[:1], np.zeros(1, dtype=np.intp)
    else:
        distinct, first = np.unique(chars, axis=0, return_index=True)
    for row, i in zip(distinct, first.tolist()):
        k = int(index[i])
        if raw_frames.get(bytes(row[:-1]), k) >= k:
            raw_frames[bytes(row[:-1])] = k


def _read_gathered(r: _Reader, order: str, n: int, sec: np.ndarray, nanosec: np.ndarray,
                   values: np.ndarray, raw_frames: dict[bytes, int]) -> None:
    """Read poses 1..n-1 whose frame ids differ in length: locate each, then gather.

    Only the walk from one pose to the next (one length field each) is a Python loop; the
    fields are then gathered with numpy, one group per frame id length.
    """
    u32 = struct.Struct(order + "I")
    starts = np.empty(n - 1, dtype=np.int64)
    lengths = np.empty(n - 1, dtype=np.int64)
    pos, end, data = r.pos, r.end, r.data
    for k in range(n - 1):
        if pos + 12 > end:
            raise MalformedCdr(f"malformed CDR: truncated in poses[{k + 1}].header at byte "
                               f"{pos}")
        (length,) = u32.unpack_from(data, pos + 8)
        starts[k], lengths[k] = pos, length
        pos += ((12 + length + 7) & -8) + _POSE_BYTES
    if pos > end:
        raise MalformedCdr(f"malformed CDR: truncated in poses[{n - 1}] at byte {end}")
    body = np.frombuffer(data, dtype=np.uint8)

    def gather(offsets: np.ndarray, size: int) -> np.ndarray:
        return body[offsets[:, None] + np.arange(size)]

    sec[1:] = gather(starts, 4).view(order + "i4").reshape(-1)
    nanosec[1:] = gather(starts + 4, 4).view(order + "u4").reshape(-1)
    doubles = starts + ((12 + lengths + 7) & -8)
    values[1:] = gather(doubles, _POSE_BYTES).view(order + "f8").reshape(-1, 7)
    index = np.arange(1, n)
    for length in np.unique(lengths).tolist():
        group = lengths == length
        _add_frames(gather(starts[group] + 12, length) if length else None, index[group],
                    raw_frames)
    r.pos = pos


def reference_from_path_cdr(
    data: bytes | bytearray | memoryview, frame_id: str | None = WORLD_FRAME,
    convention: FrameConvention = FrameConvention.ENU_FLU,
) -> tuple[np.ndarray, np.ndarray]:
    """:func:`usv_msgs_py.path.reference_from_path` of a serialized ``nav_msgs/Path``.

    Args:
        data: the serialized message (XCDR1, with its 4-byte encapsulation header), e.g.
            what a ``raw=True`` subscription delivers.
        frame_id: expected frame id (``None``: not checked).
        convention: the frames of the wire.

    Returns:
        ``(stamps_s, poses_ned)`` exactly as :func:`~usv_msgs_py.path.reference_from_path`
        returns them for the deserialized message.

    Raises:
        InvalidMessage: for the same reasons, with the same text, as
            :func:`~usv_msgs_py.path.reference_from_path`; :class:`MalformedCdr` (an
            ``InvalidMessage``) when the bytes are no XCDR1 Path.
    """
    f = path_fields_from_cdr(data)
    return reference_from_arrays(f.frame_id, f.pose_frames, f.sec, f.nanosec, f.position,
                                 f.orientation, frame_id, convention)
