"""What a vessel can do, whatever the law: accelerations, bang-bang time, actuator capability.

The acceleration box at rest, the rest-to-rest bang-bang time over it, and the static force
capability of the CyberShip II actuators: the lower references the studies divide settling
times by (docs/fixed_time.md, docs/minimum_time.md). The laws' own fixed-time bounds are
:mod:`usv_control.control.bounds`.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Mapping, Sequence

import numpy as np

from usv_control.control.allocation import ThrustAllocator
from usv_sim.actuators import CyberShip2ActuatorParams, CyberShip2Actuators

__all__ = ["capability", "max_accelerations", "minimum_time_s"]


def max_accelerations(M: np.ndarray, limits: Sequence[float]) -> tuple[float, float]:
    """Largest planar [m/s^2] and yaw [rad/s^2] acceleration at rest under ``|tau| <= limits``.

    At rest the body acceleration is ``M^-1 tau`` (no Coriolis, no damping); both magnitudes are
    convex in ``tau``, so their maxima over the box lie at its corners. The planar magnitude is
    frame-independent (the rotation to NED keeps it).

    Args:
        M: Inertia matrix (rigid body plus added mass), ``(3, 3)``.
        limits: ``[X_max N, Y_max N, N_max N m]``, each > 0.
    """
    lim = np.asarray(limits, dtype=float)
    if lim.shape != (3,) or not np.all(lim > 0):
        raise ValueError(f"limits must be 3 positive numbers, got {limits}")
    inv = np.linalg.inv(np.asarray(M, dtype=float))
    a_xy = a_psi = 0.0
    for signs in itertools.product((-1.0, 1.0), repeat=3):
        acc = inv @ (lim * np.array(signs))
        a_xy = max(a_xy, math.hypot(acc[0], acc[1]))
        a_psi = max(a_psi, abs(acc[2]))
    return a_xy, a_psi


def minimum_time_s(distance_m: np.ndarray | float, heading_rad: np.ndarray | float,
                   a_xy: float, a_psi: float) -> np.ndarray:
    """Rest-to-rest bang-bang time: ``max(2 sqrt(d / a_xy), 2 sqrt(|dpsi| / a_psi))`` [s].

    A point mass that starts and ends at rest and may accelerate by at most ``a`` covers ``d``
    fastest by accelerating for half the time and braking for the other half:
    ``d = 2 (a/2) (T/2)^2``, so ``T = 2 sqrt(d / a)``; translation and rotation may overlap, so
    the larger of the two. Damping, the disturbance, the time to turn the hull and the moving
    reference are ignored, so this is an idealised lower reference, not the plant's exact
    minimum time.

    Args:
        distance_m: Planar distance(s) to cover [m].
        heading_rad: Heading change(s) [rad].
        a_xy: Largest planar acceleration [m/s^2] (:func:`max_accelerations`).
        a_psi: Largest yaw acceleration [rad/s^2].
    """
    d = np.maximum(np.asarray(distance_m, dtype=float), 0.0)
    p = np.abs(np.asarray(heading_rad, dtype=float))
    return np.maximum(2.0 * np.sqrt(d / a_xy), 2.0 * np.sqrt(p / a_psi))


def capability(actuators: CyberShip2ActuatorParams, u: float = 0.0,
               unavailable: Mapping[int, float] | None = None) -> np.ndarray:
    """Largest ``|X|, |Y|, |N|`` [N, N, N m] met exactly alone at surge speed ``u`` (static).

    Per axis the larger of both signs of the largest request along that axis alone (the other
    components zero) that the static allocation meets (bisection to 1e-4 relative), as in
    docs/actuators.md's capability table; ``unavailable``: actuators out of service, pinned at
    their values (:meth:`ThrustAllocator.set_unavailable`).
    """
    alloc = ThrustAllocator(CyberShip2Actuators(actuators))
    alloc.set_unavailable(unavailable or {})
    out = np.zeros(3)
    for i in range(3):
        for sign in (1.0, -1.0):
            lo, hi = 0.0, 50.0
            while hi - lo > 1e-4 * hi:
                mid = 0.5 * (lo + hi)
                request = np.zeros(3)
                request[i] = sign * mid
                lo, hi = (mid, hi) if alloc.allocate(request, u).feasible else (lo, mid)
            out[i] = max(out[i], lo)
    return out
