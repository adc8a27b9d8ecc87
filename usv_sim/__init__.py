"""usv_sim: the plant, the 3-DOF model of a surface vessel and what acts on it (pure numpy).

:mod:`~usv_sim.parameters` (CyberShip II's parameter sets, vessel files, the physical check),
:mod:`~usv_sim.cybership2` (Fossen's model in NED / body FRD), :mod:`~usv_sim.kinematics`,
:mod:`~usv_sim.disturbance` (the paper's eq. 48 disturbance), :mod:`~usv_sim.simulation` (RK4
and the true lumped uncertainty), :mod:`~usv_sim.actuators` and :mod:`~usv_sim.actuated`
(CyberShip II's propellers, bow thruster and rudders), :mod:`~usv_sim.sensors` (the
measurement model) and :mod:`~usv_sim.faults` (actuator faults). It never imports
``usv_control`` nor ``usv_msgs_py`` (test/test_layering.py).
"""

from usv_sim.actuators import (
    CS2_ACTUATORS,
    ActuatorServos,
    CyberShip2ActuatorParams,
    CyberShip2Actuators,
)
from usv_sim.cybership2 import CyberShip2
from usv_sim.disturbance import Disturbance, NoDisturbance, PaperDisturbance
from usv_sim.kinematics import rotation, skew_yaw, wrap_angle
from usv_sim.parameters import (
    PARAMETER_SETS,
    SET_A,
    SET_B_COMPLETED,
    CyberShip2Params,
    parameter_set,
)

__all__ = [
    "CS2_ACTUATORS",
    "PARAMETER_SETS",
    "SET_A",
    "SET_B_COMPLETED",
    "ActuatorServos",
    "CyberShip2",
    "CyberShip2ActuatorParams",
    "CyberShip2Actuators",
    "CyberShip2Params",
    "Disturbance",
    "NoDisturbance",
    "PaperDisturbance",
    "parameter_set",
    "rotation",
    "skew_yaw",
    "wrap_angle",
]
