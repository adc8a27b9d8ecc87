"""Reference trajectories ``x_r(t) = [x, y, psi]`` (world NED) with two time derivatives.

The paper never gives its trajectory (docs/paper.md#reference-trajectory). The default is a
circle entered from rest with the heading along the tangent, so ``x_r(0) = [0.1, 0.1, 0]`` and
``x_r_dot(0) = 0`` as the paper's §4 requires. Every shape is a planar curve ``p(theta)``
travelled with the ramped phase ``theta(t) = w (t - t_c (1 - exp(-t/t_c)))``; the heading is
the tangent direction ``atan2(p_y', p_x')`` (well defined at rest, from the curve itself),
unwrapped, and its derivatives follow from the curvature. All derivatives are analytic.

:class:`SampledReference` turns a time-stamped pose sequence (what a ``nav_msgs/Path``
carries) back into position, velocity and acceleration with cubic splines, so the ROS
controller and the offline runner can use the same reference pipeline.
"""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

__all__ = [
    "Circle", "FigureEight", "RampedPhase", "Reference", "ReferenceSample", "SampledReference",
    "StraightLine", "sample_poses", "waypoint_reference",
]


@dataclass(frozen=True)
class ReferenceSample:
    """Reference at one instant (world NED): pose, rate and acceleration, each shape (3,)."""

    x_r: np.ndarray
    x_r_dot: np.ndarray
    x_r_ddot: np.ndarray


class Reference(abc.ABC):
    """A reference trajectory defined for ``t >= 0`` [s]."""

    @abc.abstractmethod
    def sample(self, t: float) -> ReferenceSample:
        """Pose [m, m, rad], rate and acceleration at time ``t``."""

    def sample_many(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(x_r, x_r_dot, x_r_ddot)``, each ``(N, 3)``, at the times ``(N,)`` [s].

        Equal, sample by sample, to :meth:`sample`; subclasses vectorise it.
        """
        rows = [self.sample(float(t)) for t in np.asarray(times, dtype=float)]
        return (np.array([r.x_r for r in rows]).reshape(-1, 3),
                np.array([r.x_r_dot for r in rows]).reshape(-1, 3),
                np.array([r.x_r_ddot for r in rows]).reshape(-1, 3))

    @property
    def duration(self) -> float:
        """Time [s] up to which the reference is defined (inf for analytic shapes)."""
        return math.inf


@dataclass(frozen=True)
class RampedPhase:
    """``theta(t) = w (t - t_c (1 - exp(-t/t_c)))``: starts at rest, reaches rate ``w``.

    Attributes:
        rate: Steady phase rate ``w`` [curve units/s].
        ramp_time: Time constant ``t_c`` [s] (0 = no ramp, constant rate from t = 0).
    """

    rate: float
    ramp_time: float

    def __call__(self, t):
        """Return ``theta, theta_dot, theta_ddot, theta_dddot`` at ``t`` [s] (float or array)."""
        w, tc = self.rate, self.ramp_time
        if tc <= 0.0:
            zero = 0.0 * t
            return w * t, w + zero, zero, zero
        ex = np.exp(-t / tc)
        return w * (t - tc * (1.0 - ex)), w * (1.0 - ex), w / tc * ex, -w / tc**2 * ex


class _CurveReference(Reference):
    """Planar curve ``p(theta)`` with tangent heading, travelled with a ramped phase."""

    def __init__(self, origin: tuple[float, float], phase: RampedPhase) -> None:
        self.origin = np.asarray(origin, dtype=float)
        self.phase = phase

    @abc.abstractmethod
    def _curve(self, theta: np.ndarray) -> tuple[np.ndarray, ...]:
        """Return ``p`` and its first three derivatives in ``theta``, each (2, N)."""

    def _heading(self, theta: np.ndarray, d1: np.ndarray) -> np.ndarray:
        return np.arctan2(d1[1], d1[0])

    def sample_many(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Vectorised :meth:`sample` (chain rule on the curve, tangent heading)."""
        t = np.asarray(times, dtype=float).reshape(-1)
        th, th1, th2, _ = self.phase(t)
        p, d1, d2, d3 = self._curve(th)
        vel = d1 * th1
        acc = d2 * th1**2 + d1 * th2
        # heading along the tangent; k = dpsi/dtheta = (x'y'' - y'x'') / |p'|^2
        n2 = d1[0] ** 2 + d1[1] ** 2
        cross = d1[0] * d2[1] - d1[1] * d2[0]
        k = cross / n2
        dk = ((d1[0] * d3[1] - d1[1] * d3[0]) * n2
              - cross * 2.0 * (d1[0] * d2[0] + d1[1] * d2[1])) / n2**2
        psi = self._heading(th, d1) + 0.0 * t
        x_r = np.column_stack([self.origin[0] + p[0], self.origin[1] + p[1], psi])
        x_r_dot = np.column_stack([vel[0], vel[1], k * th1])
        x_r_ddot = np.column_stack([acc[0], acc[1], k * th2 + dk * th1**2])
        return x_r, x_r_dot, x_r_ddot

    def sample(self, t: float) -> ReferenceSample:
        """Pose, rate and acceleration at ``t`` [s] (one row of :meth:`sample_many`)."""
        x_r, x_r_dot, x_r_ddot = self.sample_many(np.array([t]))
        return ReferenceSample(x_r[0], x_r_dot[0], x_r_ddot[0])


class Circle(_CurveReference):
    """Circle of radius ``radius`` [m] started at ``origin`` heading north.

    Derivation: docs/paper.md#ramped-circle.

    ``p = origin + R [sin theta, 1 - cos theta]``, heading ``psi = theta`` (unwrapped), so
    the vessel turns clockwise seen from above in NED (towards east). Defaults: ``R = 2 m``,
    ``w = 0.1 rad/s`` (0.2 m/s, one lap in 62.8 s), ``t_c = 2 s``, origin ``(0.1, 0.1)``.
    """

    def __init__(self, radius: float = 2.0, rate: float = 0.1, ramp_time: float = 2.0,
                 origin: tuple[float, float] = (0.1, 0.1)) -> None:
        if radius <= 0.0:
            raise ValueError(f"circle radius must be > 0, got {radius}")
        super().__init__(origin, RampedPhase(rate, ramp_time))
        self.radius = radius

    def _curve(self, theta):
        r, c, s = self.radius, np.cos(theta), np.sin(theta)
        return (np.array([r * s, r * (1.0 - c)]), np.array([r * c, r * s]),
                np.array([-r * s, r * c]), np.array([-r * c, -r * s]))

    def _heading(self, theta, d1):
        return theta  # unwrapped tangent direction


class StraightLine(_CurveReference):
    """Straight line from ``origin`` along heading ``heading`` [rad], ramped speed [m/s]."""

    def __init__(self, speed: float = 0.2, heading: float = 0.0, ramp_time: float = 2.0,
                 origin: tuple[float, float] = (0.1, 0.1)) -> None:
        super().__init__(origin, RampedPhase(speed, ramp_time))
        self.direction = np.array([math.cos(heading), math.sin(heading)])
        self.heading = heading

    def _curve(self, theta):
        theta = np.asarray(theta, dtype=float)
        zero = np.zeros((2, *theta.shape))
        d = self.direction[:, None] if theta.ndim else self.direction
        return d * theta, d * np.ones_like(theta), zero, zero

    def _heading(self, theta, d1):
        return self.heading


class FigureEight(_CurveReference):
    """Lemniscate of Gerono with its long axis along east, through ``origin``.

    ``p = [-B sin theta cos theta, A sin theta]`` (north, east): ``A`` [m] is the half-length
    along east, ``B`` [m] the half-width along north; one lap takes ``2 pi / rate`` seconds.
    The tangent ``p' = [-B cos 2theta, A cos theta]`` points south only if ``cos theta = 0``,
    where it points north, so ``atan2`` never wraps and the heading stays in (-pi, pi): it
    starts at ``atan2(A, -B)`` (south-east for ``A = B``).
    """

    def __init__(self, length: float = 3.0, width: float = 3.0, rate: float = 0.05,
                 ramp_time: float = 2.0, origin: tuple[float, float] = (0.1, 0.1)) -> None:
        if length <= 0.0 or width <= 0.0:
            raise ValueError("figure-eight length and width must be > 0")
        super().__init__(origin, RampedPhase(rate, ramp_time))
        self.a, self.b = length, width

    def _curve(self, theta):
        a, b = self.a, self.b
        s, c = np.sin(theta), np.cos(theta)
        s2, c2 = np.sin(2 * theta), np.cos(2 * theta)
        return (np.array([-0.5 * b * s2, a * s]), np.array([-b * c2, a * c]),
                np.array([2.0 * b * s2, -a * s]), np.array([4.0 * b * c2, -a * c]))


def waypoint_reference(points: np.ndarray, speed: float) -> SampledReference:
    """Smooth reference through planar waypoints ``(N, 2)`` [m] (NED) at ``speed`` [m/s].

    Each waypoint is reached at the time its path length (along straight segments) takes at
    ``speed``; a cubic spline through them gives position, velocity and acceleration, and the
    heading is the direction of the spline's velocity (unwrapped).
    """
    points = np.asarray(points, dtype=float)
    if points.ndim != 2 or points.shape[1] != 2 or points.shape[0] < 2:
        raise ValueError("waypoints must have shape (N >= 2, 2)")
    if speed <= 0.0 or not np.isfinite(points).all():
        raise ValueError("waypoint speed must be > 0 and waypoints finite")
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    if (seg <= 0.0).any():
        raise ValueError("consecutive waypoints must differ")
    stamps = np.concatenate([[0.0], np.cumsum(seg) / speed])
    xy = CubicSpline(stamps, points, axis=0, bc_type="natural" if len(points) > 2 else
                     "not-a-knot")
    dense = np.linspace(0.0, stamps[-1], max(8, int(stamps[-1] / 0.05) + 1))
    vel = xy(dense, 1)
    psi = np.unwrap(np.arctan2(vel[:, 1], vel[:, 0]))
    return SampledReference(dense, np.column_stack([xy(dense), psi]))


def sample_poses(reference: Reference, t0: float, t1: float, period: float
                 ) -> tuple[np.ndarray, np.ndarray]:
    """Sample ``reference`` into stamps [s] and poses ``(N, 3)`` on ``[t0, t1]``.

    This is what the trajectory node publishes as a ``nav_msgs/Path``.
    """
    if period <= 0.0 or t1 < t0:
        raise ValueError("need period > 0 and t1 >= t0")
    n = int(math.floor((t1 - t0) / period + 1e-9)) + 1
    stamps = t0 + period * np.arange(n)
    return stamps, reference.sample_many(stamps)[0]


class SampledReference(Reference):
    """Reference rebuilt from time-stamped poses with cubic splines.

    Args:
        stamps: Strictly increasing times [s], at least 4.
        poses: ``(N, 3)`` poses ``[x, y, psi]`` (world NED); the heading may be wrapped, it
            is unwrapped here.

    Raises:
        ValueError: On fewer than 4 poses, non-finite values, or stamps that are not strictly
            increasing.
    """

    def __init__(self, stamps: np.ndarray, poses: np.ndarray) -> None:
        stamps = np.asarray(stamps, dtype=float)
        poses = np.array(poses, dtype=float)
        if poses.ndim != 2 or poses.shape[1] != 3 or poses.shape[0] != stamps.shape[0]:
            raise ValueError("poses must have shape (N, 3) matching the stamps")
        if stamps.shape[0] < 4:
            raise ValueError(f"a reference path needs at least 4 poses, got {stamps.shape[0]}")
        if not (np.isfinite(stamps).all() and np.isfinite(poses).all()):
            raise ValueError("reference path contains non-finite values")
        if not (np.diff(stamps) > 0.0).all():
            raise ValueError("reference path stamps must be strictly increasing")
        poses[:, 2] = np.unwrap(poses[:, 2])
        self._spline = CubicSpline(stamps, poses, axis=0, bc_type="not-a-knot")
        self._d1 = self._spline.derivative(1)
        self._d2 = self._spline.derivative(2)
        self.start = float(stamps[0])
        self.end = float(stamps[-1])

    @property
    def duration(self) -> float:
        """Last stamp [s]."""
        return self.end

    def covers(self, t: float) -> bool:
        """True when ``t`` lies within the stamped interval."""
        return self.start <= t <= self.end

    def sample_many(self, times: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Vectorised :meth:`sample` (held at rest outside the stamped interval)."""
        t = np.asarray(times, dtype=float).reshape(-1)
        tc = np.clip(t, self.start, self.end)
        inside = (tc == t)[:, None]
        return (self._spline(tc), np.where(inside, self._d1(tc), 0.0),
                np.where(inside, self._d2(tc), 0.0))

    def sample(self, t: float) -> ReferenceSample:
        """Spline value and derivatives at ``t``, clamped to the stamped interval."""
        tc = min(max(t, self.start), self.end)
        x_r = self._spline(tc)
        if tc != t:  # hold the last (or first) pose at rest outside the interval
            return ReferenceSample(x_r, np.zeros(3), np.zeros(3))
        return ReferenceSample(x_r, self._d1(tc), self._d2(tc))
