"""usv_sim."""

from usv_sim.cybership2 import (
    PARAMETER_SETS,
    SET_A,
    SET_B_COMPLETED,
    CyberShip2,
    CyberShip2Params,
    parameter_set,
)
from usv_sim.disturbance import Disturbance, NoDisturbance, PaperDisturbance
from usv_sim.kinematics import rotation, skew_yaw, wrap_angle

__all__ = [
    "PARAMETER_SETS",
    "SET_A",
    "SET_B_COMPLETED",
    "CyberShip2",
    "CyberShip2Params",
    "Disturbance",
    "NoDisturbance",
    "PaperDisturbance",
    "parameter_set",
    "rotation",
    "skew_yaw",
    "wrap_angle",
]
