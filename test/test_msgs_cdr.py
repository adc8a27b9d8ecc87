"""The raw-CDR Path decoder (usv_msgs_py.cdr) against rclpy's serializer and the message reader.

Every accepted path must give arrays identical to ``reference_from_path`` of the deserialized
message, and every refused one the same reason; malformed bytes raise ``MalformedCdr`` (an
``InvalidMessage``), never another exception.
"""

from __future__ import annotations

import math
import struct

import numpy as np
import pytest

pytest.importorskip("nav_msgs.msg")
pytest.importorskip("rclpy.serialization")

from nav_msgs.msg import Path  # noqa: E402
from rclpy.serialization import deserialize_message, serialize_message  # noqa: E402

from usv_msgs_py.cdr import (  # noqa: E402
    MalformedCdr,
    path_fields_from_cdr,
    reference_from_path_cdr,
)
from usv_msgs_py.conventions import InvalidMessage  # noqa: E402
from usv_msgs_py.frames import quaternion_to_yaw  # noqa: E402
from usv_msgs_py.path import path_from_reference, reference_from_path  # noqa: E402
from usv_msgs_py.path_arrays import _yaw_flagged, stamps_to_seconds  # noqa: E402


def _reference(n: int, t0: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    t = t0 + 0.05 * np.arange(n)
    a = 0.3 * np.arange(n)
    return t, np.column_stack([3.0 * np.sin(a), 2.0 * np.cos(0.7 * a), 2.9 * a])


def _path(n: int, t0: float = 0.0, frame: str = "odom") -> Path:
    return path_from_reference(*_reference(n, t0), frame_id=frame)


def _both(msg: Path, frame_id: str | None = "odom"):
    """``(reader result or error text, decoder result or error text)`` of one message."""
    data = serialize_message(msg)
    out = []
    for read in (lambda: reference_from_path(deserialize_message(data, Path), frame_id),
                 lambda: reference_from_path_cdr(data, frame_id)):
        try:
            out.append(read())
        except InvalidMessage as exc:
            assert not isinstance(exc, MalformedCdr), exc
            out.append(str(exc))
    return out


def _assert_same(msg: Path, frame_id: str | None = "odom") -> tuple[np.ndarray, np.ndarray]:
    a, b = _both(msg, frame_id)
    assert not isinstance(a, str), a
    assert not isinstance(b, str), b
    assert a[0].dtype == b[0].dtype == np.float64 and a[1].shape == b[1].shape
    assert np.array_equal(a[0], b[0]) and np.array_equal(a[1], b[1])  # bit for bit
    return b


# ------------------------------------------------------------------------ round trips


@pytest.mark.parametrize("n", [1, 2, 3, 100, 2401])
@pytest.mark.parametrize("t0", [0.0, 1.7e9])
def test_round_trip_identical_to_the_reader(n, t0):
    t, poses = _reference(n, t0)
    stamps, ned = _assert_same(_path(n, t0))
    assert stamps.shape == (n,) and ned.shape == (n, 3)
    np.testing.assert_allclose(stamps, t, rtol=0, atol=1e-6)
    np.testing.assert_allclose(ned[:, :2], poses[:, :2], rtol=0, atol=1e-12)


@pytest.mark.parametrize("path_frame", ["", "a", "od", "odo", "odom", "abcdefg", "abcdefgh",
                                        "abcdefghi"])
@pytest.mark.parametrize("pose_frame", ["", "b", "abc", "abcdefgh", "abcdefghijk"])
def test_odd_frame_lengths_and_alignments(path_frame, pose_frame):
    """Each string length shifts the next fields' alignment (4 vs 8) differently."""
    msg = _path(7, 3.0, frame=pose_frame)
    msg.header.frame_id = path_frame
    _assert_same(msg, None)
    fields = path_fields_from_cdr(serialize_message(msg))
    assert fields.frame_id == path_frame and fields.pose_frames == {pose_frame: 0}


@pytest.mark.parametrize("pattern", [
    ["", "odom"], ["odom", ""], ["odom", "/odom"], ["", "", "odom", "/odom", "odom"],
    ["/odom", "odom", "odom", "odom"],
])
def test_mixed_pose_frames(pattern):
    msg = _path(60, 10.0)
    for k, ps in enumerate(msg.poses):
        ps.header.frame_id = pattern[k % len(pattern)]
    _assert_same(msg)
    frames = path_fields_from_cdr(serialize_message(msg)).pose_frames
    assert frames == {f: pattern.index(f) for f in pattern}


def test_first_pose_frame_differs_from_the_rest():
    msg = _path(20)
    msg.poses[0].header.frame_id = ""
    _assert_same(msg)
    msg.poses[0].header.frame_id = "/odom"
    msg.poses[1].header.frame_id = ""
    _assert_same(msg)


def test_big_endian_and_rosbags_encodings():
    from usv_control.bags.typestore import jazzy_typestore

    ts = jazzy_typestore()
    msg = _path(50, 1.7e9)
    msg.poses[7].header.frame_id = ""
    le = serialize_message(msg)
    rb = ts.deserialize_cdr(le, "nav_msgs/msg/Path")
    be = bytes(ts.serialize_cdr(rb, "nav_msgs/msg/Path", little_endian=False))
    assert be[:2] == b"\x00\x00" and be != le
    expected = reference_from_path(deserialize_message(le, Path))
    for data in (be, bytes(ts.serialize_cdr(rb, "nav_msgs/msg/Path"))):
        got = reference_from_path_cdr(data)
        assert np.array_equal(got[0], expected[0]) and np.array_equal(got[1], expected[1])
    # the message reader takes rosbags' objects too (the bag tools use it)
    got = reference_from_path(rb)
    assert np.array_equal(got[0], expected[0]) and np.array_equal(got[1], expected[1])


def _raw_path(frames: list[bytes | None], header_frame: bytes = b"odom") -> bytes:
    """A little-endian Path written by hand; ``None``: an empty id sent without its NUL."""
    out = bytearray(b"\x00\x01\x00\x00")

    def align(size):
        out.extend(b"\xee" * ((-(len(out) - 4)) % size))  # padding of any value

    def string(s):
        align(4)
        if s is None:
            out.extend(struct.pack("<I", 0))
        else:
            out.extend(struct.pack("<I", len(s) + 1) + s + b"\x00")

    out.extend(struct.pack("<iI", 1, 0))
    string(header_frame)
    align(4)
    out.extend(struct.pack("<I", len(frames)))
    for k, f in enumerate(frames):
        align(4)
        out.extend(struct.pack("<iI", 2 + k, 0))
        string(f)
        align(8)
        out.extend(struct.pack("<7d", k, -k, 0.0, 0.0, 0.0, 0.0, 1.0))
    return bytes(out)


@pytest.mark.parametrize("frames", [[None] * 5, [None, b"odom", None, b"", b"odom"],
                                    [b"odom"] + [None] * 4])
def test_empty_frame_without_nul_and_any_padding(frames):
    stamps, ned = reference_from_path_cdr(_raw_path(frames))
    np.testing.assert_array_equal(stamps, 2.0 + np.arange(5))
    np.testing.assert_array_equal(ned[:, 0], -np.arange(5))  # north = ENU y
    np.testing.assert_array_equal(ned[:, 1], np.arange(5))
    assert set(path_fields_from_cdr(_raw_path(frames)).pose_frames) == {
        "" if f is None else f.decode() for f in frames}


def test_stamps_to_seconds_is_correctly_rounded():
    """Equal to Python's correctly rounded ``int / int``, also across powers of two."""
    rng = np.random.default_rng(1)
    edges = [int(2.0**p * 1e9) + d for p in range(20, 32) for d in range(-400, 400)]
    ns = np.concatenate([[0, 1, 2**53 - 1, 2**53, 2**53 + 1], edges,
                         rng.integers(0, 2**31 * 10**9, 20000),
                         rng.integers(1_700_000_000 * 10**9, 1_700_000_001 * 10**9, 20000)])
    ns = ns[ns < 2**31 * 10**9].astype(np.int64)
    assert stamps_to_seconds(ns).tolist() == [v / 10**9 for v in ns.tolist()]
    small = ns[ns < 2**53]
    assert stamps_to_seconds(small).tolist() == [v / 10**9 for v in small.tolist()]


def test_vectorised_yaw_agrees_with_the_scalar_rule():
    rng = np.random.default_rng(2)
    q = rng.normal(size=(2000, 4)) * rng.choice([1e-3, 1.0, 1e3], size=(2000, 1))
    yaw, flagged = _yaw_flagged(q)
    assert not flagged.any()
    scalar = np.array([quaternion_to_yaw(*row) for row in q])
    np.testing.assert_allclose(yaw, scalar, rtol=0, atol=1e-15)  # numpy's atan2: +-1 ulp


# ------------------------------------------------------------------- the same refusals


def _mutated(kind: str) -> tuple[Path, str]:
    """A 6-pose path with one defect and the text the refusal must contain."""
    msg = _path(6, 2.0)
    p = msg.poses
    if kind == "path frame":
        msg.header.frame_id = "map"
        return msg, "path header.frame_id is 'map'"
    if kind == "path frame empty":
        msg.header.frame_id = ""
        return msg, "path header.frame_id is empty"
    if kind == "empty":
        msg.poses = []
        return msg, "path is empty"
    if kind == "pose frame":
        p[3].header.frame_id = "base_link"
        return msg, "poses[3].header.frame_id is 'base_link'"
    if kind == "duplicate":
        p[4].header.stamp = p[3].header.stamp
        return msg, "duplicate at index 4"
    if kind == "decreasing":
        p[2].header.stamp, p[3].header.stamp = p[3].header.stamp, p[2].header.stamp
        return msg, "decreasing at index 3"
    if kind == "negative sec":
        p[0].header.stamp.sec = -1
        return msg, "poses[0]: negative time stamp"
    if kind == "nanosec":
        p[5].header.stamp.nanosec = 1_500_000_000
        return msg, "poses[5]: time stamp nanosec=1500000000"
    if kind.startswith("position"):
        setattr(p[2].pose.position, kind[-1], math.nan)
        return msg, "non-finite poses[2] position"
    if kind == "orientation inf":
        p[1].pose.orientation.w = math.inf
        return msg, "non-finite poses[1] orientation"
    if kind == "zero quaternion":
        q = p[4].pose.orientation
        q.x = q.y = q.z = q.w = 0.0
        return msg, "poses[4] orientation: quaternion norm"
    if kind == "tiny quaternion":
        q = p[4].pose.orientation
        q.x, q.y, q.z, q.w = 0.0, 0.0, 0.0, 0.9e-9
        return msg, "poses[4] orientation: quaternion norm"
    if kind == "vertical":
        q = p[2].pose.orientation
        q.x, q.y, q.z, q.w = 0.0, math.sqrt(0.5), 0.0, math.sqrt(0.5)
        return msg, "poses[2] orientation: quaternion points the body x axis vertically"
    if kind == "frame before nan":  # one pose, two defects: the frame is named first
        p[2].header.frame_id = "map"
        p[2].pose.position.x = math.nan
        return msg, "poses[2].header.frame_id is 'map'"
    if kind == "stamp before nan":
        p[2].header.stamp.nanosec = 2_000_000_000
        p[2].pose.position.x = math.nan
        return msg, "poses[2]: time stamp nanosec"
    if kind == "first index wins":
        p[4].header.frame_id = "map"
        p[3].pose.orientation.z = math.nan
        p[5].header.stamp = p[4].header.stamp
        return msg, "non-finite poses[3] orientation"
    raise AssertionError(kind)


_KINDS = ["path frame", "path frame empty", "empty", "pose frame", "duplicate", "decreasing",
          "negative sec", "nanosec", "position x", "position y", "position z",
          "orientation inf", "zero quaternion", "tiny quaternion", "vertical",
          "frame before nan", "stamp before nan", "first index wins"]


@pytest.mark.parametrize("kind", _KINDS)
def test_the_same_refusal_with_the_same_reason(kind):
    msg, text = _mutated(kind)
    a, b = _both(msg)
    assert isinstance(a, str) and text in a, a
    assert b == a


def test_pose_frames_unchecked_without_an_expected_frame():
    msg, _ = _mutated("pose frame")
    msg.header.frame_id = "map"
    _assert_same(msg, None)


@pytest.mark.parametrize("scale", [1.0000001e-9, 1.5e-9, 1.999e-9])
def test_quaternions_near_the_norm_threshold(scale):
    """Flagged by the (wider) vectorised test, accepted by the scalar rule: kept, same yaw."""
    msg = _path(5)
    q = msg.poses[2].pose.orientation
    q.x, q.y, q.z, q.w = 0.0, 0.0, 0.6 * scale, 0.8 * scale
    stamps, ned = _assert_same(msg)
    yaw = quaternion_to_yaw(0.0, 0.0, 0.6 * scale, 0.8 * scale)
    assert ned[2, 2] == pytest.approx(math.pi / 2 - yaw, abs=1e-15)


# ------------------------------------------------------------------------ bad bytes


def test_other_encapsulations_refused():
    data = serialize_message(_path(4))
    for head in (b"\x00\x07", b"\x00\x03", b"\x00\x0b"):
        with pytest.raises(MalformedCdr, match="unsupported CDR encapsulation"):
            reference_from_path_cdr(head + data[2:])
    with pytest.raises(MalformedCdr, match="no encapsulation header"):
        reference_from_path_cdr(b"\x00")


def test_truncations_and_trailing_bytes_refused():
    msg = _path(9)
    msg.poses[4].header.frame_id = ""
    for frames in ("odom", "mixed"):
        if frames == "odom":
            msg.poses[4].header.frame_id = "odom"
        data = serialize_message(msg)
        for cut in range(0, len(data) - 3):
            with pytest.raises(MalformedCdr):
                reference_from_path_cdr(data[:cut])
        reference_from_path_cdr(data + b"\x00" * 3)  # padding to a multiple of 4
        with pytest.raises(MalformedCdr, match="4 bytes after the end"):
            reference_from_path_cdr(data + b"\x00" * 4)


def test_other_messages_and_missing_nul_refused():
    from usv_msgs_py.odometry import odometry_from_state

    odom = serialize_message(odometry_from_state(np.zeros(3), np.zeros(3), 1.0))
    with pytest.raises(MalformedCdr):
        reference_from_path_cdr(odom)
    data = bytearray(serialize_message(_path(4)))
    nul = data.index(b"odom\x00", 8) + 4  # header frame's NUL
    data[nul] = ord("x")
    with pytest.raises(MalformedCdr, match="NUL"):
        reference_from_path_cdr(bytes(data))


def test_corrupted_bytes_raise_only_invalid_message():
    rng = np.random.default_rng(3)
    msg = _path(12)
    msg.poses[5].header.frame_id = ""
    for base in (serialize_message(_path(12)), serialize_message(msg)):
        for _ in range(400):
            data = bytearray(base)
            for i in rng.integers(4, len(data), size=int(rng.integers(1, 4))):
                data[i] = int(rng.integers(0, 256))
            try:
                reference_from_path_cdr(bytes(data))
            except InvalidMessage:
                pass


def test_decoder_needs_no_ros():
    """usv_msgs_py.cdr (and path_arrays) import and decode with every ROS module blocked."""
    import subprocess
    import sys

    data = _raw_path([b"odom", None, b""])
    blocked = ("rclpy", "builtin_interfaces", "nav_msgs", "geometry_msgs", "std_msgs",
               "rosidl_runtime_py", "rosbags")
    code = ("import sys\n"
            f"for m in {blocked!r}:\n    sys.modules[m] = None\n"
            "from usv_msgs_py.cdr import reference_from_path_cdr\n"
            f"stamps, poses = reference_from_path_cdr({data!r})\n"
            "print(stamps.tolist())\n")
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == "[2.0, 3.0, 4.0]"
