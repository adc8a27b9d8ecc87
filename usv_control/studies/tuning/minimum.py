"""The minimum time of each start: what a tune's settling ratio divides by.

* An actuated scenario: the time-optimal manoeuvre through the actuators
  (:func:`usv_control.analysis.minimum_time.minimum_time_actuated`, docs/minimum_time.md),
  computed once per start and kept in the study's storage; where IPOPT does not converge, the
  capability-box bound of :func:`usv_control.analysis.fixed_time.minimum_time_s` (a lower
  bound) stands in, and the report says for how many starts.
* A body-wrench scenario with force limits on all three axes: the box bound of those limits.
* Without limits there is no minimum time: the objective is the settling time itself [s].
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

import numpy as np

from usv_control.analysis.actuated import capability
from usv_control.analysis.minimum_time import (
    TerminalTolerances,
    capability_box_time,
    minimum_time_actuated,
)
from usv_control.control.trajectories import Reference
from usv_control.studies.tuning.evaluate import scaled_lags
from usv_control.studies.tuning.spec import Start, TuneSpec
from usv_sim.actuators import CS2_ACTUATORS, CyberShip2ActuatorParams

__all__ = ["MinimumTimeItem", "MinimumTimeResult", "fingerprint", "kind_of",
           "minimum_time_items", "start_minimum_time"]


@dataclass(frozen=True)
class MinimumTimeItem:
    """One start's minimum-time problem (picklable work item).

    Attributes:
        start: The start.
        plant_set: Hull parameter set.
        reference: Reference (world NED).
        limits: Force box [N, N, N m] of the box bound.
        actuators: Actuators of the optimal-control problem (None: box bound only).
        position_band_m, heading_band_rad: The settling bands [m], [rad].
    """

    start: Start
    plant_set: str
    reference: Reference
    limits: tuple[float, float, float]
    actuators: CyberShip2ActuatorParams | None
    position_band_m: float
    heading_band_rad: float


@dataclass(frozen=True)
class MinimumTimeResult:
    """A start's minimum time [s] and how it was found (``optimal`` or ``box``)."""

    time_s: float
    kind: str
    box_s: float


def kind_of(spec: TuneSpec) -> str:
    """``actuated``, ``box`` or ``none``: what the minimum times of ``spec`` are."""
    if spec.actuators is not None:
        return "actuated"
    if all(math.isfinite(x) for x in spec.command_limit):
        return "box"
    return "none"


def minimum_time_items(spec: TuneSpec, starts: tuple[Start, ...]) -> list[MinimumTimeItem]:
    """One item per start (empty when the scenario has no limits)."""
    kind = kind_of(spec)
    if kind == "none":
        return []
    limits = (tuple(float(x) for x in capability(spec.actuators)) if kind == "actuated"
              else spec.command_limit)
    st = spec.settings
    return [MinimumTimeItem(s, spec.scenario.simulator.parameter_set, spec.reference,
                            limits, spec.actuators, st.position_band_m,  # type: ignore[arg-type]
                            st.heading_band_rad) for s in starts]


def start_minimum_time(item: MinimumTimeItem) -> MinimumTimeResult:
    """The minimum time of one start: optimal through the actuators, else the box bound."""
    s = item.start
    x_r0 = item.reference.sample(0.0).x_r
    tol = dataclasses.replace(TerminalTolerances(), position_m=item.position_band_m,
                              heading_rad=item.heading_band_rad)
    box = capability_box_time(np.asarray(s.eta0), x_r0, item.plant_set,
                              item.actuators or CS2_ACTUATORS, tol, limits=item.limits)
    if item.actuators is None:
        return MinimumTimeResult(box, "box", box)
    sol = minimum_time_actuated(item.reference, s.eta0, s.nu0, plant=item.plant_set,
                                actuators=scaled_lags(item.actuators, s.lag_scale),
                                disturbance_scale=s.disturbance_scale, tolerances=tol,
                                box_time_s=box)
    if sol.success and math.isfinite(sol.time_s):
        return MinimumTimeResult(float(sol.time_s), "optimal", box)
    return MinimumTimeResult(box, "box", box)


def fingerprint(items: list[MinimumTimeItem]) -> str:
    """A digest of what the minimum times of ``items`` depend on (to reuse stored ones).

    The starts, the hull, the limits, the actuator set, the bands and the reference sampled
    every second over a minute.
    """
    import hashlib

    h = hashlib.sha256()
    for item in items:
        h.update(repr((item.start, item.plant_set, item.limits, item.actuators,
                       item.position_band_m, item.heading_band_rad)).encode())
    if items:
        x_r, x_r_dot, _ = items[0].reference.sample_many(np.arange(0.0, 61.0))
        h.update(np.ascontiguousarray(np.round(np.hstack((x_r, x_r_dot)), 12)).tobytes())
    return h.hexdigest()
