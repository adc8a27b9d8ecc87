"""Actuator faults of the simulated vessel: a unit that stops, sticks or drifts at a given time.

An :class:`ActuatorFault` names one actuator of ``(n1, n2, n3, delta1, delta2)``
(:data:`usv_sim.actuators.ACTUATOR_NAMES`) and from ``at_s`` on replaces what its servo does:

* ``zero``: the unit is switched off: its command is taken as zero, so a propeller spins down
  and a rudder returns to the centre at the servo's own lag and rate;
* ``stuck``: the unit stays where it was at ``at_s``, whatever it is commanded;
* ``drift``: the unit moves at ``drift_rate`` [rad/s per s for a propeller, rad/s for a rudder],
  within its position limits, whatever it is commanded.

Pure Python; what the allocator is told of a fault is the driver's business
(``usv_allocator``'s ``unavailable_actuators``, docs/nodes.md).
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass

from usv_sim.actuators import ACTUATOR_NAMES

__all__ = ["ActuatorFault", "FaultKind"]


class FaultKind(enum.Enum):
    """What a failed actuator does."""

    ZERO = "zero"
    STUCK = "stuck"
    DRIFT = "drift"


@dataclass(frozen=True)
class ActuatorFault:
    """One actuator fault (see the module text).

    Attributes:
        actuator: Name, one of :data:`usv_sim.actuators.ACTUATOR_NAMES`.
        at_s: Simulated time of the fault [s].
        kind: What the unit does from then on.
        drift_rate: Rate of a ``drift`` fault [rad/s per s, or rad/s].
    """

    actuator: str
    at_s: float
    kind: FaultKind = FaultKind.ZERO
    drift_rate: float = 0.0

    def __post_init__(self) -> None:
        if self.actuator not in ACTUATOR_NAMES:
            raise ValueError(f"unknown actuator {self.actuator!r}; valid: "
                             + ", ".join(ACTUATOR_NAMES))
        if not (math.isfinite(self.at_s) and self.at_s >= 0.0 and math.isfinite(self.drift_rate)):
            raise ValueError("fault time must be finite and >= 0, drift rate finite")

    @property
    def index(self) -> int:
        """Position of the actuator in ``(n1, n2, n3, delta1, delta2)``."""
        return ACTUATOR_NAMES.index(self.actuator)
