"""The minimum time of each start: what a tune's settling ratio divides by.

* An actuated scenario: the capability-box bound of
  :func:`usv_control.analysis.fixed_time.minimum_time_s` with the actuators' capability at
  rest (a lower bound), computed once per start and kept in the study's storage.
* A body-wrench scenario with force limits on all three axes: the box bound of those limits.
* Without limits there is no minimum time: the objective is the settling time itself [s].
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from usv_control.analysis.actuated import capability
from usv_control.analysis.fixed_time import max_accelerations, minimum_time_s
from usv_control.control.trajectories import Reference
from usv_control.studies.tuning.spec import Start, TuneSpec
from usv_sim.actuators import CyberShip2ActuatorParams
from usv_sim.cybership2 import CyberShip2
from usv_sim.parameters import parameter_set

__all__ = ["MinimumTimeItem", "MinimumTimeResult", "kind_of", "minimum_time_items",
           "start_minimum_time"]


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
    x_r = item.reference.sample(0.0).x_r
    d = math.hypot(s.eta0[0] - x_r[0], s.eta0[1] - x_r[1])
    dpsi = abs(math.remainder(s.eta0[2] - x_r[2], 2.0 * math.pi))
    a_xy, a_psi = max_accelerations(CyberShip2(parameter_set(item.plant_set)).M, item.limits)
    box = float(minimum_time_s(max(0.0, d - item.position_band_m),
                               max(0.0, dpsi - item.heading_band_rad), a_xy, a_psi))
    return MinimumTimeResult(box, "box", box)
