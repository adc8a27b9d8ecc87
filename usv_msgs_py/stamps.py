"""Conversions between seconds, integer nanoseconds and ``builtin_interfaces/Time``.

Stamps are non-negative (simulation or Unix time). Reading a stamp is exact in integer
nanoseconds; writing one rounds the exact binary value of the float seconds to the nearest
nanosecond. Needs ``builtin_interfaces``; the reader raises
:class:`~usv_msgs_py.conventions.InvalidMessage`.
"""

from __future__ import annotations

from builtin_interfaces.msg import Time

from usv_msgs_py.conventions import NS_PER_S, seconds_to_nanoseconds, stamp_nanoseconds

__all__ = [
    "NS_PER_S",
    "nanoseconds_to_time",
    "seconds_to_nanoseconds",
    "seconds_to_time",
    "time_to_nanoseconds",
    "time_to_seconds",
]


_INT32_MAX = 2**31 - 1


def time_to_nanoseconds(stamp: Time) -> int:
    """Exact integer nanoseconds of a ``builtin_interfaces/Time``.

    Args:
        stamp: the time stamp.

    Returns:
        ``sec * 1e9 + nanosec`` as a Python int [ns].

    Raises:
        InvalidMessage: if ``sec`` is negative or ``nanosec`` is not in ``[0, 1e9)``.
    """
    return stamp_nanoseconds(stamp.sec, stamp.nanosec)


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
    return time_to_nanoseconds(stamp) / NS_PER_S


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
    return nanoseconds_to_time(seconds_to_nanoseconds(t))


def nanoseconds_to_time(ns: int) -> Time:
    """Convert integer nanoseconds [ns] to a ``builtin_interfaces/Time``.

    Raises:
        ValueError: if ``ns`` is negative or beyond the int32 ``sec`` range.
    """
    if ns < 0:
        raise ValueError(f"time must be non-negative, got {ns} ns")
    sec, nsec = divmod(int(ns), NS_PER_S)
    if sec > _INT32_MAX:
        raise ValueError(f"time {ns / NS_PER_S} s overflows builtin_interfaces/Time.sec (int32)")
    return Time(sec=int(sec), nanosec=int(nsec))
