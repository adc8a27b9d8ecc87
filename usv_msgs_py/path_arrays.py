"""The fields of a ``nav_msgs/Path`` held as arrays -> sampled NED reference (no ROS needed).

The one implementation of the rules a received reference path must satisfy, shared by the
message reader :func:`usv_msgs_py.path.reference_from_path` and the raw-CDR decoder
:func:`usv_msgs_py.cdr.reference_from_path_cdr`, so both accept the same paths, return
identical arrays and refuse with the same reason. The checks run vectorised; the first index
they flag is re-checked with the scalar rules of :mod:`usv_msgs_py.conventions`
(:func:`~usv_msgs_py.conventions.check_frame`,
:func:`~usv_msgs_py.conventions.stamp_nanoseconds`,
:func:`~usv_msgs_py.conventions.check_finite`, :func:`~usv_msgs_py.conventions.yaw_of`), which
decide and word the refusal. The vectorised quaternion test is deliberately wider than the
scalar one (twice the norm and verticality thresholds), so it can only flag too much, never
miss a refusal.
"""

from __future__ import annotations

from collections.abc import Mapping
from types import SimpleNamespace
from typing import Any

import numpy as np

from usv_msgs_py.conventions import (
    NS_PER_S,
    InvalidMessage,
    check_finite,
    check_frame,
    stamp_nanoseconds,
    yaw_of,
)
from usv_msgs_py.frames import QUATERNION_NORM_EPS, FrameConvention, world_pose_in
from usv_sim.kinematics import wrap_angle

__all__ = ["reference_from_arrays", "stamps_to_seconds"]

#: Vectorised thresholds: twice the scalar ones (flagged poses are re-checked exactly).
_NORM_FLAG = 2.0 * QUATERNION_NORM_EPS
_VERTICAL_FLAG = 2e-9


def stamps_to_seconds(ns: np.ndarray) -> np.ndarray:
    """Seconds [s] of integer nanosecond stamps, each the float nearest to ``ns / 1e9``.

    Exact like Python's ``int / int``, vectorised. Below 2**53 ns (104 days) the int64 ->
    float64 conversion is exact and one IEEE division is correctly rounded. Above (Unix
    times), ``sec + nanosec / 1e9`` is within an ulp; it is moved to a neighbour until the
    exact integer residual says it is the nearest (a tie cannot occur: ``ns / 1e9`` is never
    halfway between two floats of that size); the rare stamp on a power of two, where the
    ulp changes, is divided in Python.
    """
    ns = np.asarray(ns, dtype=np.int64)
    if ns.size == 0 or int(ns.max()) < 2**53:
        return ns.astype(np.float64) / float(NS_PER_S)
    if int(ns.min()) < 0:
        raise ValueError("stamps must be non-negative")
    sec, nsec = np.divmod(ns, NS_PER_S)
    whole = sec.astype(np.float64)
    t = whole + nsec.astype(np.float64) / float(NS_PER_S)
    big = ns >= 2**53  # below: exact division as above
    t[~big] = ns[~big].astype(np.float64) / float(NS_PER_S)
    idx = np.flatnonzero(big)
    half = NS_PER_S // 2
    for _ in range(4):
        c = t[idx]
        mant, exp = np.frexp(c)
        k = (53 - exp).astype(np.int64)  # ulp(c) = 2**-k; c in [2**23, 2**31]: k in [21, 29]
        # c - sec is exact (Sterbenz) and a multiple of the ulp: m ulps (|m| <= 2**30)
        m = np.ldexp(c - whole[idx], k).astype(np.int64)
        d = np.left_shift(nsec[idx], k) - m * NS_PER_S  # (exact - c) in units of 1e-9 ulp
        up, down = d > half, d < -half
        edge = mant == 0.5  # c is a power of two: the ulp below is half the ulp above
        if edge.any():
            t[idx[edge]] = [v / NS_PER_S for v in ns[idx[edge]].tolist()]
            up, down = up & ~edge, down & ~edge
        if not (up.any() or down.any()):
            return t
        t[idx[up]] = np.nextafter(c[up], np.inf)
        t[idx[down]] = np.nextafter(c[down], -np.inf)
        idx = idx[up | down]
    t[idx] = [v / NS_PER_S for v in ns[idx].tolist()]  # not reached: one step suffices
    return t


def _yaw_flagged(q: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Wire yaw [rad] of quaternions ``(N, 4)`` ``[x, y, z, w]`` and a mask of doubtful rows.

    The same operations as :func:`usv_msgs_py.frames.quaternion_to_yaw`, row by row.
    """
    with np.errstate(invalid="ignore", divide="ignore", over="ignore"):
        x, y, z, w = q[:, 0], q[:, 1], q[:, 2], q[:, 3]
        norm = np.sqrt(x * x + y * y + z * z + w * w)
        x, y, z, w = x / norm, y / norm, z / norm, w / norm
        r10 = 2.0 * (w * z + x * y)
        r00 = 1.0 - 2.0 * (y * y + z * z)
        flagged = ~np.isfinite(q).all(axis=1) | ~(norm >= _NORM_FLAG) \
            | ~(np.hypot(r00, r10) >= _VERTICAL_FLAG)
        yaw = wrap_angle(np.arctan2(r10, r00))
    return np.asarray(yaw, dtype=np.float64), flagged


def reference_from_arrays(
    path_frame: str,
    pose_frames: Mapping[str, int],
    sec: Any,
    nanosec: Any,
    position: Any,
    orientation: Any,
    frame_id: str | None,
    convention: FrameConvention = FrameConvention.ENU_FLU,
) -> tuple[np.ndarray, np.ndarray]:
    """Validate a Path's fields and return its sampled NED reference.

    Args:
        path_frame: the Path's ``header.frame_id``.
        pose_frames: every distinct pose ``header.frame_id`` -> index of its first pose.
        sec: pose stamps' ``sec``, shape ``(N,)`` (integers).
        nanosec: pose stamps' ``nanosec``, shape ``(N,)`` (integers).
        position: pose positions ``[x, y, z]`` (wire world frame) [m], shape ``(N, 3)``.
        orientation: pose quaternions ``[x, y, z, w]`` (wire world frame), shape ``(N, 4)``.
        frame_id: expected frame id (``None``: not checked); an empty pose frame id
            inherits the path's.
        convention: the frames of the wire.

    Returns:
        ``(stamps_s, poses_ned)``: desired times [s], shape ``(N,)``, strictly increasing,
        and NED poses ``[x m, y m, psi rad]``, shape ``(N, 3)``.

    Raises:
        InvalidMessage: as :func:`usv_msgs_py.path.reference_from_path` documents (the path
            frame, then an empty path, then for the first offending pose, in this order: its
            frame, stamp, stamp order, position, orientation).
    """
    check_frame(path_frame, frame_id, "path header.frame_id")
    sec = np.asarray(sec, dtype=np.int64).reshape(-1)
    nanosec = np.asarray(nanosec, dtype=np.int64).reshape(-1)
    n = sec.size
    if n == 0:
        raise InvalidMessage("path is empty")
    position = np.asarray(position, dtype=np.float64).reshape(n, 3)
    orientation = np.asarray(orientation, dtype=np.float64).reshape(n, 4)
    bad_frames = {k: f for f, k in pose_frames.items() if f and frame_id is not None
                  and not _frame_ok(f, frame_id)}
    stamp_bad = (sec < 0) | (nanosec < 0) | (nanosec >= NS_PER_S)
    ns = sec * NS_PER_S + nanosec  # int64: sec < 2**31
    order_bad = np.zeros(n, dtype=bool)
    order_bad[1:] = ns[1:] <= ns[:-1]
    position_bad = ~np.isfinite(position).all(axis=1)
    yaw, orientation_bad = _yaw_flagged(orientation)
    flagged = np.flatnonzero(stamp_bad | order_bad | position_bad | orientation_bad)
    for k in sorted({*bad_frames, *flagged.tolist()}):
        yaw[k] = _check_pose(k, bad_frames.get(k), frame_id, sec[k], nanosec[k],
                             ns[k - 1] if k else None, position[k], orientation[k])
    wire = np.column_stack([position[:, 0], position[:, 1], yaw])
    return stamps_to_seconds(ns), world_pose_in(wire, convention)


def _frame_ok(actual: str, expected: str) -> bool:
    try:
        check_frame(actual, expected, "")
    except InvalidMessage:
        return False
    return True


def _check_pose(k: int, bad_frame: str | None, frame_id: str | None, sec: int, nanosec: int,
                previous_ns: int | None, position: np.ndarray, orientation: np.ndarray
                ) -> float:
    """Scalar rules for pose ``k``: raise the first that fails, else return its wire yaw."""
    if bad_frame is not None:
        check_frame(bad_frame, frame_id, f"poses[{k}].header.frame_id")
    try:
        ns = stamp_nanoseconds(sec, nanosec)
    except InvalidMessage as exc:
        raise InvalidMessage(f"poses[{k}]: {exc}") from None
    if previous_ns is not None and ns <= previous_ns:
        kind = "duplicate" if ns == previous_ns else "decreasing"
        raise InvalidMessage(f"path stamps not strictly increasing: {kind} at index {k}")
    check_finite(position.tolist(), f"poses[{k}] position")
    x, y, z, w = orientation.tolist()
    return yaw_of(SimpleNamespace(x=x, y=y, z=z, w=w), f"poses[{k}] orientation")
