"""Rules shared by every message converter of :mod:`usv_msgs_py` (no ROS needed).

This module holds the default frame ids, :class:`InvalidMessage` and the input checks that the
converters (:mod:`~usv_msgs_py.stamps`, :mod:`~usv_msgs_py.odometry`,
:mod:`~usv_msgs_py.wrench`, :mod:`~usv_msgs_py.path`, :mod:`~usv_msgs_py.vector3`) apply. They
are where the Fossen frames of the core (world NED, body FRD; see :mod:`usv_msgs_py.frames`)
meet the REP-103/REP-105 wire frames (world ``odom`` ENU, body ``base_link`` FLU). The
converters need the ROS message packages (``nav_msgs``, ``geometry_msgs``,
``builtin_interfaces``) but not a running rclpy context; this module needs neither, so that
``InvalidMessage`` can be caught where ROS is not installed.

Conventions:

* ``eta = [x north m, y east m, psi rad cw from north]``,
  ``nu = [u m/s, v m/s starboard, r rad/s cw]``, ``tau = [X N, Y N starboard, N N m cw]``.
* The vessel is 3-DOF. On the way *out* the out-of-plane components (z position, roll/pitch,
  z velocity, roll/pitch rates, z force, roll/pitch moments) are written as 0. On the way
  *in* they are required to be finite but otherwise ignored: they are expected to be ~0 and
  no tolerance is enforced (a tilted orientation contributes only the heading of its body x
  axis projected on the plane). Covariances are written as zeros and ignored when read,
  except by the converters that carry them on purpose (:mod:`~usv_msgs_py.covariance`:
  the planar block at indices (0, 1, 5), a large variance on the unused axes).
* Frame ids are compared strictly, except that a single leading ``'/'`` (ROS 1 style) on
  either side is ignored. An empty ``child_frame_id`` is *refused*: REP-105 puts the
  Odometry twist in the child frame, so without it the sign of sway and yaw rate is
  unknown. Passing ``None`` as the expected frame id disables that check.
* Every ``*_from_msg``-style reader raises :class:`InvalidMessage` (a ``ValueError``) with a
  short reason; the writers raise a plain ``ValueError`` on bad numpy input.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from fractions import Fraction
from typing import Any

import numpy as np

from usv_msgs_py.frames import quaternion_to_yaw

__all__ = [
    "BODY_FRAME",
    "WORLD_FRAME",
    "InvalidMessage",
    "check_finite",
    "check_frame",
    "seconds_to_nanoseconds",
    "stamp_nanoseconds",
    "vec3_in",
    "yaw_of",
    "yaw_of_xyzw",
]


#: Default world frame (ENU on the wire).
WORLD_FRAME = "odom"
#: Default body frame (FLU on the wire).
BODY_FRAME = "base_link"


class InvalidMessage(ValueError):
    """A received message cannot be converted; ``str(exc)`` is a short reason."""

    @property
    def reason(self) -> str:
        """The short reason text."""
        return str(self.args[0]) if self.args else ""


def _frame_matches(actual: str, expected: str) -> bool:
    return actual.removeprefix("/") == expected.removeprefix("/")


def check_frame(actual: str, expected: str | None, what: str) -> None:
    """Raise :class:`InvalidMessage` unless frame id ``actual`` matches ``expected``.

    ``expected=None`` disables the check; otherwise an empty ``actual`` is refused. ``what``
    names the field in the reason.
    """
    if expected is None:
        return
    if not actual:
        raise InvalidMessage(f"{what} is empty, expected {expected!r}")
    if not _frame_matches(actual, expected):
        raise InvalidMessage(f"{what} is {actual!r}, expected {expected!r}")


#: Nanoseconds per second.
NS_PER_S = 1_000_000_000


def stamp_nanoseconds(sec: int, nanosec: int) -> int:
    """Exact integer nanoseconds [ns] of a stamp's ``(sec, nanosec)`` fields.

    The rule of every stamp reader (``builtin_interfaces/Time`` and raw CDR alike).

    Raises:
        InvalidMessage: if ``sec`` is negative or ``nanosec`` is not in ``[0, 1e9)``.
    """
    sec, nanosec = int(sec), int(nanosec)
    if sec < 0:
        raise InvalidMessage(f"negative time stamp sec={sec}")
    if not 0 <= nanosec < NS_PER_S:
        raise InvalidMessage(f"time stamp nanosec={nanosec} not in [0, 1e9)")
    return sec * NS_PER_S + nanosec


def seconds_to_nanoseconds(t: float) -> int:
    """Exact integer nanoseconds of ``t`` [s], rounded half-even on its binary value.

    Raises:
        ValueError: if ``t`` is negative or not finite.
    """
    t_f = float(t)
    if not math.isfinite(t_f):
        raise ValueError(f"time must be finite, got {t_f}")
    if t_f < 0.0:
        raise ValueError(f"time must be non-negative, got {t_f}")
    # Exact: Fraction holds the binary value of t; round() is round-half-even on it.
    return round(Fraction(t_f) * NS_PER_S)


def check_finite(values: Sequence[float], what: str) -> None:
    """Raise :class:`InvalidMessage` if any of ``values`` is NaN or infinite."""
    if not all(math.isfinite(v) for v in values):
        raise InvalidMessage(f"non-finite {what}: {tuple(values)}")


def vec3_in(value: Any, name: str) -> np.ndarray:
    """Return ``value`` as a finite float array of shape (3,) (writers' input check).

    Raises:
        ValueError: on a wrong shape or non-finite values.
    """
    arr = np.asarray(value, dtype=float)
    if arr.shape != (3,):
        raise ValueError(f"{name} must have shape (3,), got {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be finite, got {arr}")
    return arr


def yaw_of(q: Any, what: str) -> float:
    """ENU yaw [rad] of a ``geometry_msgs/Quaternion``-like ``q``.

    Raises:
        InvalidMessage: on a non-finite, zero-norm or x-axis-vertical quaternion.
    """
    return yaw_of_xyzw((q.x, q.y, q.z, q.w), what)


def yaw_of_xyzw(comps: Sequence[float], what: str) -> float:
    """ENU yaw [rad] of quaternion components ``(x, y, z, w)`` (:func:`yaw_of`'s rule).

    Raises:
        InvalidMessage: on a non-finite, zero-norm or x-axis-vertical quaternion.
    """
    check_finite(comps, what)
    try:
        return quaternion_to_yaw(*comps)
    except ValueError as exc:
        raise InvalidMessage(f"{what}: {exc}") from None
