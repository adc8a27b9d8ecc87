"""Node configurations: typed parameters of the simulator, trajectory and controller nodes.

Each field carries its declaration (description, valid range) for the nodes.

Positions and headings here are in the world NED frame of the paper (x north, y east, psi
clockwise from north); the messages on the wire are ENU (see ``usv_msgs_py``).
"""

from __future__ import annotations

import dataclasses
import enum
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from usv_control.control.controllers import controller_param_specs
from usv_control.control.trajectories import (
    Circle,
    FigureEight,
    Reference,
    StraightLine,
    waypoint_reference,
)
from usv_control.params import ParamError, ParamSpec, build, param, specs_of
from usv_sim.parameters import PARAMETER_SETS

__all__ = [
    "ControllerNodeConfig", "ROS_BUILTIN_PARAMETERS", "SHAPES", "SimMode", "SimulatorConfig",
    "SimulatorNodeConfig", "TrajectoryConfig", "TrajectoryNodeConfig", "Trigger",
    "controller_node_param_specs", "make_reference", "simulator_param_specs", "split_build",
    "trajectory_param_specs",
]


@dataclass(frozen=True)
class SimulatorConfig:
    """Plant, disturbance and integration settings (node ``usv_simulator``)."""

    parameter_set: str = "B_completed"
    disturbance_scale: float = param(1.0, "multiplier of the eq. 48 disturbance (0 = off)",
                                     0.0, 100.0)
    initial_pose_ned: tuple[float, float, float] = param(
        (0.0, 0.0, 0.0), "initial [x north m, y east m, psi rad] (NED)", -1e6, 1e6)
    initial_velocity: tuple[float, float, float] = param(
        (0.0, 0.0, 0.0), "initial body [u m/s, v m/s, r rad/s] (FRD)", -100.0, 100.0)
    step_s: float = param(0.001, "integration step = control period [s]", 1e-5, 0.1)


@dataclass(frozen=True)
class TrajectoryConfig:
    """Reference trajectory settings (node ``usv_trajectory``)."""

    shape: str = "circle"
    waypoints_ned: tuple[float, ...] = param((), "waypoints [x0, y0, x1, y1, ...] (NED, m) "
                                             "for shape waypoints", -1e6, 1e6)
    waypoint_speed_m_s: float = param(0.2, "speed along the waypoints [m/s]", 0.0, 20.0,
                                      open_low=True)
    origin_ned: tuple[float, float] = param((0.1, 0.1), "start point [x north m, y east m]",
                                            -1e6, 1e6)
    ramp_time_s: float = param(2.0, "time constant of the start-from-rest ramp [s]", 0.0, 1e3)
    circle_radius_m: float = param(2.0, "circle radius [m]", 0.0, 1e4, open_low=True)
    circle_rate_rad_s: float = param(0.1, "circle angular rate [rad/s]", -10.0, 10.0)
    line_speed_m_s: float = param(0.2, "straight-line speed [m/s]", 0.0, 20.0)
    line_heading_rad: float = param(0.0, "straight-line heading, NED [rad]", -7.0, 7.0)
    eight_length_m: float = param(3.0, "figure-eight half-length along east [m]", 0.0, 1e4,
                                  open_low=True)
    eight_width_m: float = param(3.0, "figure-eight half-width along north [m]", 0.0, 1e4,
                                 open_low=True)
    eight_rate_rad_s: float = param(0.05, "figure-eight phase rate [rad/s]", 0.0, 10.0)
    path_period_s: float = param(0.05, "spacing of the published path poses [s]", 1e-3, 10.0)


SHAPES = ("circle", "line", "figure_eight", "waypoints")


def make_reference(config: TrajectoryConfig) -> Reference:
    """Build the analytic reference of ``config``."""
    origin = tuple(config.origin_ned)
    if config.shape == "circle":
        return Circle(config.circle_radius_m, config.circle_rate_rad_s, config.ramp_time_s,
                      origin)
    if config.shape == "line":
        return StraightLine(config.line_speed_m_s, config.line_heading_rad,
                            config.ramp_time_s, origin)
    if config.shape == "figure_eight":
        return FigureEight(config.eight_length_m, config.eight_width_m,
                           config.eight_rate_rad_s, config.ramp_time_s, origin)
    if config.shape == "waypoints":
        points = np.asarray(config.waypoints_ned, dtype=float)
        if points.size < 4 or points.size % 2:
            raise ParamError("waypoints_ned: give at least 2 points as a flat list "
                             "[x0, y0, x1, y1, ...] (NED, m)")
        return waypoint_reference(points.reshape(-1, 2), config.waypoint_speed_m_s)
    raise ParamError(f"shape: {config.shape!r} is not one of " + ", ".join(SHAPES))


class Trigger(enum.Enum):
    """What starts a control step in the controller node."""

    TIMER = "timer"        # a timer at rate_hz on the node clock (real vessels, realtime sim)
    ODOMETRY = "odometry"  # one step per odometry message (lockstep simulation)


@dataclass(frozen=True)
class ControllerNodeConfig:
    """Settings of the controller node that are not gains (section ``usv_controller``)."""

    rate_hz: float = param(1000.0, "control rate [Hz]; the control period is 1/rate_hz",
                           0.1, 10000.0)
    trigger: Trigger = param(Trigger.TIMER, "timer (fixed rate) or odometry (lockstep)")
    input_timeout_s: float = param(0.5, "zero thrust after this long without a valid state "
                                   "or reference [s]", 0.0, 60.0, open_low=True)
    world_frame: str = param("odom", "expected header.frame_id of odometry and path (ENU)")
    body_frame: str = param("base_link", "expected child_frame_id of odometry (FLU)")
    diagnostics_period_s: float = param(1.0, "period of /diagnostics status [s]", 0.01, 60.0)
    diagnostics_decimation: int = param(1, "publish controller/* vectors every n-th step",
                                        1, 10000)
    min_command_subscribers: int = param(0, "send the first command only when cmd_wrench has "
                                         "this many subscribers (vessel, recorder)", 0, 100)
    min_diagnostics_subscribers: int = param(0, "and when every controller/* topic has this "
                                             "many", 0, 100)
    autostart: bool = param(False, "configure and activate at start (simulation); false on a "
                            "real vessel: commands start only when an operator activates")


class SimMode(enum.Enum):
    """How the simulator node advances time."""

    REALTIME = "realtime"  # wall-clock rate
    LOCKSTEP = "lockstep"  # one control period per received command, as fast as possible


@dataclass(frozen=True)
class SimulatorNodeConfig:
    """Settings of the simulator node beyond the plant (section ``usv_simulator``)."""

    mode: SimMode = param(SimMode.REALTIME, "realtime or lockstep")
    odom_rate_hz: float = param(100.0, "odometry rate [Hz]; lockstep advances 1/odom_rate_hz "
                                "per command", 0.1, 10000.0)
    publish_clock: bool = param(False, "publish /clock (the simulator owns time); always on "
                                "in lockstep")
    watchdog_s: float = param(0.5, "zero thrust when no command arrived for this long "
                              "(wall time) [s]", 0.0, 60.0, open_low=True)
    stop_after_s: float = param(0.0, "end the simulation at this simulated time [s]; "
                                "0 = run until stopped", 0.0, 1e7)
    world_frame: str = param("odom", "header.frame_id of the odometry (ENU)")
    body_frame: str = param("base_link", "child_frame_id of the odometry (FLU)")
    ground_truth_decimation: int = param(1, "publish ground_truth/* with every n-th state",
                                         1, 10000)
    min_odom_subscribers: int = param(0, "lockstep: publish the first state only when odom "
                                      "has this many subscribers (controller, recorder)",
                                      0, 100)
    min_ground_truth_subscribers: int = param(0, "lockstep: and when every ground_truth/* "
                                              "topic has this many", 0, 100)
    progress_period_s: float = param(10.0, "log progress every this many simulated seconds "
                                     "(0 = never)", 0.0, 1e6)


@dataclass(frozen=True)
class TrajectoryNodeConfig:
    """Settings of the trajectory node beyond the shape (section ``usv_trajectory``)."""

    horizon_s: float = param(70.0, "time span covered by each published path [s]", 0.1, 1e5)
    republish_period_s: float = param(0.0, "publish a new window every this many seconds "
                                      "(0 = publish once, latched)", 0.0, 1e4)
    start_at_now: bool = param(True, "the reference starts when the node starts; false: at "
                               "start_time_s")
    start_time_s: float = param(0.0, "start time of the reference on the node clock [s]",
                                0.0, 1e12)
    world_frame: str = param("odom", "header.frame_id of the path (ENU)")


def simulator_param_specs() -> list[ParamSpec]:
    """Declarations of every ``usv_simulator`` parameter."""
    return [ParamSpec("parameter_set", "B_completed", "CyberShip II parameter set",
                      choices=tuple(PARAMETER_SETS))] + specs_of(SimulatorConfig) + \
        specs_of(SimulatorNodeConfig)


def trajectory_param_specs() -> list[ParamSpec]:
    """Declarations of every ``usv_trajectory`` parameter."""
    return [ParamSpec("shape", "circle", "reference shape", choices=SHAPES)] + \
        specs_of(TrajectoryConfig) + specs_of(TrajectoryNodeConfig)


def controller_node_param_specs() -> list[ParamSpec]:
    """Declarations of every ``usv_controller`` parameter (node settings and the law)."""
    return specs_of(ControllerNodeConfig) + controller_param_specs()


#: Parameters ROS 2 itself declares on every node; accepted in any section.
ROS_BUILTIN_PARAMETERS = ("use_sim_time",)


def split_build(values: Mapping[str, Any], classes: tuple[type, ...],
                choice_specs: tuple[ParamSpec, ...] = (), where: str = "") -> list[Any]:
    """Build each dataclass of ``classes`` from its own keys of ``values``.

    ``choice_specs`` are string parameters with choices that a dataclass holds as a plain
    ``str`` field (e.g. ``shape``). Keys nobody owns are refused.
    """
    values = {k: v for k, v in values.items() if k not in ROS_BUILTIN_PARAMETERS}
    owned: set[str] = set()
    out = []
    for cls in classes:
        names = {spec.name for spec in specs_of(cls)}
        choices = [spec for spec in choice_specs
                   if spec.name in {f.name for f in dataclasses.fields(cls)}]
        names |= {spec.name for spec in choices}
        owned |= names
        sub = {k: v for k, v in values.items() if k in names}
        extra = {spec.name: spec.validate(sub.pop(spec.name), where)
                 for spec in choices if spec.name in sub}
        out.append(dataclasses.replace(build(cls, sub, where=where), **extra))
    unknown = sorted(set(values) - owned)
    if unknown:
        raise ParamError(f"{where}{unknown[0]}: unknown parameter")
    return out
