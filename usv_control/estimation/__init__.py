"""State estimation: an EKF of pose, body velocity and force bias on the CyberShip II model.

Pure numpy. Method, tuning and time handling: ``docs/observer.md``.

Its place in the layering: docs/architecture.md (checked by test/test_layering.py).
"""

from usv_control.estimation.model import NX, ProcessModel
from usv_control.estimation.observer import (
    MEASUREMENT_REASONS,
    WRENCH_REASONS,
    EkfObserver,
    Estimate,
    ObserverParams,
)
from usv_control.estimation.plausibility import PLAUSIBILITY_REASONS, PlausibilityCheck

__all__ = [
    "MEASUREMENT_REASONS",
    "NX",
    "PLAUSIBILITY_REASONS",
    "WRENCH_REASONS",
    "EkfObserver",
    "Estimate",
    "ObserverParams",
    "PlausibilityCheck",
    "ProcessModel",
]
