"""Can the vessel hold the reference against the disturbance? The largest feasible scale.

On the reference, the hull moves with the reference's body velocity ``nu_r = R(psi_r)^T
x_r_dot`` and acceleration; the wrench the actuators must give is the model's inverse
dynamics less the disturbance (body FRD)::

    tau_req(t) = M nu_r_dot + C(nu_r) nu_r + D(nu_r) nu_r - s d(t)

with ``d`` the eq. 48 disturbance at scale 1 and ``s`` its scale. The reference can be
tracked only where ``tau_req`` is attainable at every time: inside a force box ``|tau_i| <=
limit_i`` (a body-wrench vessel with force limits), or met exactly by the thrust allocator
at the reference's surge speed (the CyberShip II actuators; static allocation, no rate
limits). :func:`largest_feasible_scale` bisects for the largest ``s`` for which the whole
record is attainable: a controller compared on the real actuators at a larger scale is judged
on a reference no vessel could follow (docs/practical.md#feasible-disturbance).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass

import numpy as np

from usv_control.analysis.metrics import body_reference_velocity
from usv_control.control.allocation import AllocatorConfig, ThrustAllocator
from usv_control.control.trajectories import Reference
from usv_sim.actuators import CyberShip2ActuatorParams, CyberShip2Actuators
from usv_sim.cybership2 import CyberShip2
from usv_sim.disturbance import PaperDisturbance
from usv_sim.parameters import CyberShip2Params

__all__ = ["FeasibleScale", "allocator_attainable", "box_attainable", "largest_feasible_scale",
           "reference_wrench"]


def reference_wrench(reference: Reference, plant: CyberShip2Params, times: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
    """``(tau_ref, nu_r)`` per time: the wrench that moves the hull along the reference.

    ``tau_ref`` [N, N, N m] in calm water and ``nu_r`` [m/s, m/s, rad/s], both body FRD.
    """
    x_r, x_r_dot, x_r_ddot = reference.sample_many(np.asarray(times, dtype=float))
    nu = body_reference_velocity(x_r, x_r_dot)
    psi, r = x_r[:, 2], x_r_dot[:, 2]
    c, s = np.cos(psi), np.sin(psi)
    # nu_dot = R^T (x_ddot - S(r) x_dot), S(r) x_dot = [-r y_dot, r x_dot, 0]
    ax = x_r_ddot[:, 0] + r * x_r_dot[:, 1]
    ay = x_r_ddot[:, 1] - r * x_r_dot[:, 0]
    nu_dot = np.column_stack((c * ax + s * ay, -s * ax + c * ay, x_r_ddot[:, 2]))
    model = CyberShip2(plant)
    cd = model.coriolis(nu) + model.damping(nu)
    tau = nu_dot @ model.M.T + np.einsum("kij,kj->ki", cd, nu)
    return tau, nu


def box_attainable(limits: Sequence[float]) -> Callable[[np.ndarray, float], bool]:
    """An attainability test: ``|tau_i| <= limit_i`` on every axis (0: unlimited)."""
    lim = np.asarray(limits, dtype=float)
    lim = np.where(lim > 0.0, lim, np.inf)

    def attainable(tau: np.ndarray, u: float) -> bool:
        return bool(np.all(np.abs(tau) <= lim))
    return attainable


def allocator_attainable(actuators: CyberShip2ActuatorParams,
                         config: AllocatorConfig | None = None,
                         unavailable: Mapping[int, float] | None = None
                         ) -> Callable[[np.ndarray, float], bool]:
    """An attainability test: the allocator meets ``tau`` exactly at surge speed ``u``.

    ``unavailable``: actuators out of service (:meth:`ThrustAllocator.set_unavailable`).
    """
    alloc = ThrustAllocator(CyberShip2Actuators(actuators), config)
    alloc.set_unavailable(unavailable or {})

    def attainable(tau: np.ndarray, u: float) -> bool:
        return alloc.allocate(tau, u).feasible
    return attainable


@dataclass(frozen=True)
class FeasibleScale:
    """The largest disturbance scale the vessel can hold the reference against.

    Attributes:
        scale: The largest feasible scale (bisection, to ``tolerance``).
        times: The record checked [s].
        worst_time_s: Where the first infeasible sample lies just above ``scale``.
        peak_wrench: Per axis, the largest ``|tau_req|`` at ``scale`` [N, N, N m].
    """

    scale: float
    times: np.ndarray
    worst_time_s: float
    peak_wrench: np.ndarray


def largest_feasible_scale(reference: Reference, plant: CyberShip2Params,
                           attainable: Callable[[np.ndarray, float], bool], duration_s: float,
                           start_s: float = 0.0, step_s: float = 0.1, upper: float = 4.0,
                           tolerance: float = 1e-3) -> FeasibleScale:
    """Bisect for the largest eq. 48 scale at which ``tau_req`` is attainable throughout.

    Args:
        reference: The reference (world NED).
        plant: The hull.
        attainable: ``attainable(tau, u)`` (:func:`box_attainable`, :func:`allocator_attainable`).
        duration_s: End of the record [s].
        start_s: Its start [s] (e.g. after the reference's speed ramp, whose acceleration
            a vessel that starts off the reference never has to follow).
        step_s: Sample spacing [s].
        upper: Largest scale tried.
        tolerance: Bisection tolerance on the scale.

    Returns:
        The result; ``scale`` is 0 if even calm water is not attainable somewhere, and
        ``upper`` if the whole range is.
    """
    times = np.arange(start_s, duration_s + 0.5 * step_s, step_s)
    tau_ref, nu = reference_wrench(reference, plant, times)
    dist = np.array([PaperDisturbance(1.0)(t) for t in times])

    def first_miss(s: float) -> float:
        for k, t in enumerate(times):
            if not attainable(tau_ref[k] - s * dist[k], float(nu[k, 0])):
                return float(t)
        return math.nan

    lo, hi = 0.0, upper
    if not math.isnan(first_miss(0.0)):
        return FeasibleScale(0.0, times, first_miss(0.0), np.abs(tau_ref).max(axis=0))
    if math.isnan(first_miss(hi)):
        return FeasibleScale(hi, times, math.nan, np.abs(tau_ref - hi * dist).max(axis=0))
    while hi - lo > tolerance:
        mid = 0.5 * (lo + hi)
        lo, hi = (mid, hi) if math.isnan(first_miss(mid)) else (lo, mid)
    return FeasibleScale(lo, times, first_miss(hi), np.abs(tau_ref - lo * dist).max(axis=0))
