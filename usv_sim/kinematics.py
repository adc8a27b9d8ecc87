"""Planar kinematics in Fossen's convention (world NED, body FRD).

``eta = [x, y, psi]`` is the world-frame pose (x north [m], y east [m], psi clockwise from
north [rad]); ``nu = [u, v, r]`` is the body-frame velocity (surge [m/s], sway [m/s],
yaw rate [rad/s]).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["rotation", "skew_yaw", "wrap_angle"]


def rotation(psi: float) -> np.ndarray:
    """Rotation ``R(psi)`` mapping body velocities to world rates, ``eta_dot = R(psi) nu``."""
    c, s = math.cos(psi), math.sin(psi)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def skew_yaw(r: float) -> np.ndarray:
    """``S(r)`` with ``dR/dt = R S(r)``; it commutes with ``R`` in the plane."""
    return np.array([[0.0, -r, 0.0], [r, 0.0, 0.0], [0.0, 0.0, 0.0]])


_TWO_PI = 2.0 * math.pi


def wrap_angle(angle: float | np.ndarray) -> float | np.ndarray:
    """Wrap an angle [rad] to the half-open interval ``(-pi, pi]`` (exact for small angles)."""
    if type(angle) is float:  # scalar fast path, the same operations as below
        if not math.isfinite(angle):
            return math.nan
        w = angle - _TWO_PI * round(angle / _TWO_PI)
        if w <= -math.pi:
            w += _TWO_PI
        elif w > math.pi:
            w -= _TWO_PI
        return w
    a = np.asarray(angle, dtype=float)
    wrapped = a - 2.0 * np.pi * np.round(a / (2.0 * np.pi))
    wrapped = np.where(wrapped <= -np.pi, wrapped + 2.0 * np.pi, wrapped)
    wrapped = np.where(wrapped > np.pi, wrapped - 2.0 * np.pi, wrapped)
    return float(wrapped) if wrapped.ndim == 0 else wrapped
