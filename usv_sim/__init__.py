"""usv_sim."""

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
