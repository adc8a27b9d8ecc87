"""Planar 3x3 covariances (Fossen frames) <-> the 6x6 covariances of ROS messages (pure numpy).

The core's covariances are 3x3 over the planar state: pose ``[x north, y east, psi cw]``
(world NED) and twist ``[u, v starboard, r cw]`` (body FRD). ROS messages
(``geometry_msgs/PoseWithCovariance``, ``TwistWithCovariance``, hence ``nav_msgs/Odometry``)
carry a row-major 6x6 matrix over ``(x, y, z, rot x, rot y, rot z)`` of the message's frame
(world ENU for the pose, body FLU for the twist, REP-103).

Maps (``C_ros = J C J^T`` on the planar block, ``J`` is its own inverse, so reading uses it too):

* pose NED -> ENU: ``J = [[0, 1, 0], [1, 0, 0], [0, 0, -1]]`` (x and y swap, the heading
  changes sign: ``yaw = pi/2 - psi``); the block goes to the indices ``(0, 1, 5)``;
* twist FRD -> FLU: ``J = diag(1, -1, -1)``; the block goes to the indices ``(0, 1, 5)``;
* with :attr:`~usv_msgs_py.frames.FrameConvention.NED_FRD` on the wire both are the identity
  (the block goes to ``(0, 1, 5)`` as it is).

Unused axes (z, roll, pitch of a 3-DOF vessel) are written with :data:`UNOBSERVED_VARIANCE` on
the diagonal and zero cross terms: the message's z, roll and pitch are the planar model's
assumption (0), not a measurement, so a consumer that fuses in 3-D (``robot_localization``
without ``two_d_mode``) must not trust them; this is the large-variance practice of ROS drivers
for unmeasured axes (e.g. ``diff_drive_controller``'s 1e6; ``sensor_msgs/Imu``'s ``-1`` marks a
whole unknown block and does not fit a partial one). When read, the unused entries are ignored
(drivers write 0, -1 or large values there) and the planar block is returned as found: it is not
checked for symmetry, definiteness or finiteness (the observer checks those and counts
failures).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from usv_msgs_py.frames import FrameConvention

__all__ = [
    "PLANAR_INDICES",
    "UNOBSERVED_VARIANCE",
    "pose_covariance_from_ros",
    "pose_covariance_to_ros",
    "twist_covariance_from_ros",
    "twist_covariance_to_ros",
]

#: Indices of x, y and rot z in the 6x6 ROS covariance order (x, y, z, rot x, rot y, rot z).
PLANAR_INDICES = (0, 1, 5)
#: Variance written on the unused diagonal entries (z [m^2], roll and pitch [rad^2]).
UNOBSERVED_VARIANCE = 1e6

# J as a signed permutation: Fossen component k is ROS index _ROWS[k] times _SIGNS[k], so
# C_ros[_ROWS[i], _ROWS[j]] = _SIGNS[i] _SIGNS[j] C[i, j] (a product with J's zeros would spread a
# NaN of one entry over the whole block)
_POSE_ROWS, _POSE_SIGNS = np.array([1, 0, 5]), np.array([1.0, 1.0, -1.0])
_TWIST_ROWS, _TWIST_SIGNS = np.array([0, 1, 5]), np.array([1.0, -1.0, -1.0])
_IDENTITY_ROWS, _IDENTITY_SIGNS = np.array([0, 1, 5]), np.array([1.0, 1.0, 1.0])
_UNUSED = (2, 3, 4)
ENU = FrameConvention.ENU_FLU


def _pose_map(convention: FrameConvention) -> tuple[np.ndarray, np.ndarray]:
    if convention is ENU:
        return _POSE_ROWS, _POSE_SIGNS
    return _IDENTITY_ROWS, _IDENTITY_SIGNS


def _twist_map(convention: FrameConvention) -> tuple[np.ndarray, np.ndarray]:
    if convention is ENU:
        return _TWIST_ROWS, _TWIST_SIGNS
    return _IDENTITY_ROWS, _IDENTITY_SIGNS


def _planar_in(cov: Any, name: str) -> np.ndarray:
    c = np.asarray(cov, dtype=float)
    if c.shape != (3, 3):
        raise ValueError(f"{name} must have shape (3, 3), got {c.shape}")
    return c


def _to_ros(c: np.ndarray, rows: np.ndarray, signs: np.ndarray,
            unobserved: float) -> list[float]:
    full = np.zeros((6, 6))
    full[np.ix_(rows, rows)] = c * np.outer(signs, signs) + 0.0  # + 0.0: no -0.0 on the wire
    for i in _UNUSED:
        full[i, i] = unobserved
    return full.ravel().tolist()


def _from_ros(cov36: Any, rows: np.ndarray, signs: np.ndarray, name: str) -> np.ndarray:
    full = np.asarray(cov36, dtype=float)
    if full.size != 36:
        raise ValueError(f"{name} must have 36 elements, got {full.size}")
    return full.reshape(6, 6)[np.ix_(rows, rows)] * np.outer(signs, signs)


def pose_covariance_to_ros(cov_ned: Any, unobserved: float = UNOBSERVED_VARIANCE,
                           convention: FrameConvention = ENU) -> list[float]:
    """6x6 row-major ROS pose covariance (wire world frame) of a NED pose covariance.

    Args:
        cov_ned: (3, 3) covariance of ``[x, y, psi]`` (NED) [m^2, m^2, m rad, rad^2].
        unobserved: Variance written for z [m^2], roll and pitch [rad^2].
        convention: the frames of the wire.

    Returns:
        36 floats over ``(x, y, z, rot x, rot y, rot z)`` of the wire's world frame.

    Raises:
        ValueError: If ``cov_ned`` is not (3, 3).
    """
    return _to_ros(_planar_in(cov_ned, "pose covariance"), *_pose_map(convention), unobserved)


def pose_covariance_from_ros(cov36: Any, convention: FrameConvention = ENU) -> np.ndarray:
    """NED (3, 3) covariance of ``[x, y, psi]`` from a ROS 6x6 pose covariance (wire world).

    Only the planar entries ``(0, 1, 5) x (0, 1, 5)`` are read; the block is not validated.

    Raises:
        ValueError: If ``cov36`` does not have 36 elements.
    """
    return _from_ros(cov36, *_pose_map(convention), "pose covariance")


def twist_covariance_to_ros(cov_frd: Any, unobserved: float = UNOBSERVED_VARIANCE,
                            convention: FrameConvention = ENU) -> list[float]:
    """6x6 row-major ROS twist covariance (wire body frame) of an FRD twist covariance.

    Args:
        cov_frd: (3, 3) covariance of ``[u, v, r]`` (FRD) [(m/s)^2, (m/s)^2, (rad/s)^2].
        unobserved: Variance written for the z velocity and the roll and pitch rates.
        convention: the frames of the wire.

    Returns:
        36 floats over ``(vx, vy, vz, wx, wy, wz)`` of the wire's body frame.

    Raises:
        ValueError: If ``cov_frd`` is not (3, 3).
    """
    return _to_ros(_planar_in(cov_frd, "twist covariance"), *_twist_map(convention),
                   unobserved)


def twist_covariance_from_ros(cov36: Any, convention: FrameConvention = ENU) -> np.ndarray:
    """FRD (3, 3) covariance of ``[u, v, r]`` from a ROS 6x6 twist covariance (wire body).

    Only the planar entries are read; the block is not validated.

    Raises:
        ValueError: If ``cov36`` does not have 36 elements.
    """
    return _from_ros(cov36, *_twist_map(convention), "twist covariance")
