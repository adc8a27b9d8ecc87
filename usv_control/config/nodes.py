"""Node configurations: typed parameters of the simulator, trajectory and controller nodes.

Each field carries its declaration (description, valid range) for the nodes.

Positions and headings here are in the world NED frame of the paper (x north, y east, psi
clockwise from north); the messages on the wire are ENU/FLU by default and NED/FRD with
``frame_convention: ned`` (see ``usv_msgs_py.frames``).
"""

from __future__ import annotations

import dataclasses
import enum
from collections.abc import Callable, Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np

from usv_control.control.allocation import AllocatorConfig
from usv_control.control.controllers import controller_param_specs
from usv_control.control.excitation import ExcitationConfig
from usv_control.control.trajectories import (
    Circle,
    FigureEight,
    Reference,
    StraightLine,
    waypoint_reference,
)
from usv_control.estimation import ObserverParams
from usv_control.params import ParamError, ParamSpec, build, param, specs_of
from usv_sim.actuators import ACTUATOR_NAMES, CS2_ACTUATORS, CyberShip2ActuatorParams
from usv_sim.faults import ActuatorFault, FaultKind
from usv_sim.parameters import PARAMETER_SETS, VESSEL_FILE_SUFFIXES
from usv_sim.sensors import SensorParams

__all__ = [
    "ACTUATOR_PREFIX", "ALLOCATION_PREFIX", "CONVENTIONS", "AVAILABLE_PREFIX",
    "ActuatorLimitsConfig",
    "AllocatorNodeConfig", "available_param_specs",
    "InputMode", "actuators_from_values", "allocator_param_specs", "allocator_settings",
    "simulator_actuator_param_specs",
    "EKF_PREFIX", "FAULT_PREFIX", "SENSOR_PREFIX", "ControllerNodeConfig", "MeasurementInput",
    "ExciteNodeConfig", "FoxgloveNodeConfig", "ObserverNodeConfig", "PublishOn",
    "excite_param_specs",
    "NODE_PARAMETERS", "ROS_BUILTIN_PARAMETERS", "SHAPES", "SimMode",
    "SimulatorConfig", "SimulatorNodeConfig", "TrajectoryConfig", "TrajectoryNodeConfig",
    "Trigger", "WrenchInput", "controller_node_param_specs", "make_reference",
    "fault_from_values", "foxglove_param_specs", "observer_param_specs", "sensor_from_values",
    "simulator_fault_param_specs", "simulator_node_param_specs", "simulator_param_specs",
    "simulator_sensor_param_specs", "split_build", "trajectory_param_specs",
]

#: The values of ``frame_convention`` (those of ``usv_msgs_py.frames.FrameConvention``; the
#: core names them, the nodes convert).
CONVENTIONS = ("enu", "ned")
#: What ``frame_convention`` means, the same on every node.
CONVENTION_HELP = ("frames of the messages: enu (REP-103: world ENU, body FLU) or ned "
                   "(marine: world NED, body FRD, quaternion of the heading)")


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

    rate_hz: float = param(100.0, "control rate [Hz]; the control period is 1/rate_hz",
                           0.1, 10000.0)
    trigger: Trigger = param(Trigger.TIMER, "timer (fixed rate) or odometry (lockstep)")
    input_timeout_s: float = param(0.5, "zero thrust after this long without a valid state "
                                   "or reference [s]", 0.0, 60.0, open_low=True)
    world_frame: str = param("odom", "expected header.frame_id of odometry and path")
    frame_convention: str = param("enu", CONVENTION_HELP, choices=CONVENTIONS)
    body_frame: str = param("base_link", "expected child_frame_id of odometry")
    odom_topic: str = param("odom", "topic of the vessel's nav_msgs/Odometry (remappable)")
    path_topic: str = param("reference_path", "topic of the nav_msgs/Path reference")
    command_topic: str = param("cmd_wrench", "topic of the geometry_msgs/Wrench command")
    diagnostics_period_s: float = param(1.0, "period of /diagnostics status [s]", 0.01, 60.0)
    diagnostics_decimation: int = param(1, "publish controller/* vectors every n-th step",
                                        1, 10000)
    min_command_subscribers: int = param(0, "send the first command only when cmd_wrench has "
                                         "this many subscribers (vessel, recorder), all that "
                                         "the graph knows matched (lockstep)", 0, 100)
    min_diagnostics_subscribers: int = param(0, "and when every controller/* topic has this "
                                             "many", 0, 100)
    autostart: bool = param(False, "configure and activate at start (simulation); false on a "
                            "real vessel: commands start only when an operator activates")
    achieved_wrench_feedback: bool = param(False, "feed allocator/achieved_wrench back to the "
                                           "law's anti-windup (see anti_windup)")
    achieved_wrench_timeout_s: float = param(0.5, "odometry trigger with the feedback: a step "
                                             "waiting longer than this for the achieved wrench "
                                             "of the last command runs without it (wall time; "
                                             "long in a lockstep run) [s]", 0.0, 3600.0,
                                             open_low=True)
    command_bound: tuple[float, float, float] = param(
        (1e4, 1e4, 1e4), "largest |X| N, |Y| N, |N| N m ever sent on cmd_wrench, whatever the "
        "law computes (with finite saturation the smaller counts); set it for the vessel", 0.0,
        1e9, open_low=True)
    absurd_factor: float = param(100.0, "an unsaturated command beyond absurd_factor x "
                                 "command_bound resets the law (its memories are nonsense)",
                                 1.0, 1e9)


class InputMode(enum.Enum):
    """What the simulator node takes as its command (docs/actuators.md)."""

    BODY_WRENCH = "body_wrench"  # geometry_msgs/Wrench on cmd_wrench, applied exactly
    ACTUATORS = "actuators"      # sensor_msgs/JointState on actuator_commands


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
    world_frame: str = param("odom", "header.frame_id of the odometry")
    frame_convention: str = param("enu", CONVENTION_HELP, choices=CONVENTIONS)
    odom_topic: str = param("odom", "topic of the nav_msgs/Odometry out (a lab stack's name)")
    command_topic: str = param("cmd_wrench", "topic of the geometry_msgs/Wrench command in "
                               "(input_mode body_wrench)")
    body_frame: str = param("base_link", "child_frame_id of the odometry")
    ground_truth_decimation: int = param(1, "publish ground_truth/* with every n-th state",
                                         1, 10000)
    min_odom_subscribers: int = param(0, "lockstep: publish the first state only when odom "
                                      "has this many subscribers (controller, recorder)",
                                      0, 100)
    min_ground_truth_subscribers: int = param(0, "lockstep: and when every ground_truth/* "
                                              "topic has this many", 0, 100)
    min_measurement_subscribers: int = param(0, "lockstep with the sensor: and when its "
                                             "measurement topic (pose or odom) has this many "
                                             "(an observer)", 0, 100)
    run_up_to_measurement: bool = param(False, "lockstep with the sensor: until the first "
                                        "command, step at zero thrust without waiting while "
                                        "no measurement is out (a stack behind an observer "
                                        "cannot answer before its first measurement)")
    min_command_publishers: int = param(0, "realtime: start the simulated time only when the "
                                        "command topic (cmd_wrench or actuator_commands) has "
                                        "this many publishers, the state output (pose or "
                                        "odom) a subscriber and every ground_truth/* topic "
                                        "min_ground_truth_subscribers subscribers (0 = start "
                                        "at once)", 0, 100)
    max_catch_up_periods: int = param(0, "realtime with publish_clock: integrate at most this "
                                      "many periods per timer tick; when further behind, "
                                      "simulated time slips (real-time factor < 1) instead of "
                                      "jumping under one command (0 = always catch up)", 0, 1000)
    progress_period_s: float = param(10.0, "log progress every this many simulated seconds "
                                     "(0 = never)", 0.0, 1e6)
    max_recorder_lag: int = param(0, "lockstep: hold a command while the next state would be "
                                  "more than this many steps ahead of what the recorder "
                                  "reports on usv_recorder/progress (0 = never wait for the "
                                  "recorder)", 0, 100000)
    recorder_timeout_s: float = param(30.0, "lockstep backpressure: after this long [s, wall] "
                                      "holding a command for a silent recorder, stop waiting "
                                      "for it (logged, counted)", 0.1, 3600.0)
    input_mode: InputMode = param(InputMode.BODY_WRENCH, "body_wrench (cmd_wrench applied "
                                  "exactly) or actuators (actuator_commands through the "
                                  "actuator dynamics and force model)")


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
    world_frame: str = param("odom", "header.frame_id of the path")
    frame_convention: str = param("enu", CONVENTION_HELP, choices=CONVENTIONS)
    path_topic: str = param("reference_path", "topic of the nav_msgs/Path out")


def simulator_param_specs() -> list[ParamSpec]:
    """Declarations of every ``usv_simulator`` parameter."""
    return [ParamSpec("parameter_set", "B_completed", "vessel model: a CyberShip II preset "
                      "or a vessel file", choices=tuple(PARAMETER_SETS),
                      file_suffixes=VESSEL_FILE_SUFFIXES)] + specs_of(SimulatorConfig) + \
        specs_of(SimulatorNodeConfig)


#: Prefix of the simulator's sensor-model parameters (``sensor.enabled``, ``sensor.rate_hz``...).
SENSOR_PREFIX = "sensor."


def simulator_sensor_param_specs() -> list[ParamSpec]:
    """Declarations of the ``usv_simulator`` sensor model, prefixed ``sensor.``.

    ``sensor.enabled`` and the fields of :class:`usv_sim.sensors.SensorParams` (docs/sensing.md).
    """
    return [ParamSpec(SENSOR_PREFIX + "enabled", False,
                      "publish the sensor model's measurements instead of the exact state "
                      "(realtime mode only; false = the exact state on odom)")] + \
        specs_of(SensorParams, SENSOR_PREFIX)


def sensor_from_values(values: Mapping[str, Any], where: str = "") -> SensorParams | None:
    """The sensor of the ``sensor.*`` keys of ``values`` (other keys ignored), None if disabled.

    Raises:
        ParamError: A bad value (one line naming the parameter).
    """
    sub = {k[len(SENSOR_PREFIX):]: v for k, v in values.items() if k.startswith(SENSOR_PREFIX)}
    if not sub.pop("enabled", False):
        return None
    return build(SensorParams, sub, prefix=SENSOR_PREFIX, where=where)


#: Prefix of the simulator's actuator fault (``fault.enabled``, ``fault.actuator`` ...).
FAULT_PREFIX = "fault."


def simulator_fault_param_specs() -> list[ParamSpec]:
    """Declarations of the ``usv_simulator`` actuator fault, prefixed ``fault.``.

    One fault of :class:`usv_sim.faults.ActuatorFault` (input_mode actuators only).
    """
    return [
        ParamSpec(FAULT_PREFIX + "enabled", False, "fail an actuator at fault.at_s "
                  "(input_mode actuators only)"),
        ParamSpec(FAULT_PREFIX + "actuator", "bow_thruster", "the actuator that fails",
                  choices=ACTUATOR_NAMES),
        ParamSpec(FAULT_PREFIX + "at_s", 30.0, "simulated time of the fault [s]", 0.0, 1e9),
        ParamSpec(FAULT_PREFIX + "kind", FaultKind.ZERO.value, "zero (switched off: runs "
                  "down), stuck (held where it was) or drift (moves at fault.drift_rate)",
                  choices=tuple(k.value for k in FaultKind)),
        ParamSpec(FAULT_PREFIX + "drift_rate", 0.0, "rate of a drift fault [rad/s per s for a "
                  "propeller, rad/s for a rudder]", -1e4, 1e4),
        ParamSpec(FAULT_PREFIX + "reported", True, "the driver reports the failed unit to the "
                  "allocator (actuator_faults) the moment it fails"),
    ]


def fault_from_values(values: Mapping[str, Any], where: str = ""
                      ) -> tuple[ActuatorFault, bool] | None:
    """The fault of the ``fault.*`` keys of ``values`` and whether it is reported; None if off.

    Raises:
        ParamError: A bad value (one line naming the parameter).
    """
    specs = {s.name: s for s in simulator_fault_param_specs()}
    got = {k: specs[k].validate(v, where) for k, v in values.items() if k in specs}
    unknown = sorted(k for k in values if k.startswith(FAULT_PREFIX) and k not in specs)
    if unknown:
        raise ParamError(f"{where}{unknown[0]}: unknown parameter; valid: "
                         + ", ".join(sorted(specs)))
    cfg = {name: got.get(name, spec.default) for name, spec in specs.items()}
    if not cfg[FAULT_PREFIX + "enabled"]:
        return None
    fault = ActuatorFault(cfg[FAULT_PREFIX + "actuator"], float(cfg[FAULT_PREFIX + "at_s"]),
                          FaultKind(cfg[FAULT_PREFIX + "kind"]),
                          float(cfg[FAULT_PREFIX + "drift_rate"]))
    return fault, bool(cfg[FAULT_PREFIX + "reported"])


def trajectory_param_specs() -> list[ParamSpec]:
    """Declarations of every ``usv_trajectory`` parameter."""
    return [ParamSpec("shape", "circle", "reference shape", choices=SHAPES)] + \
        specs_of(TrajectoryConfig) + specs_of(TrajectoryNodeConfig)


@dataclass(frozen=True)
class ExciteNodeConfig:
    """Settings of the identification manoeuvre's node (section ``usv_excite``)."""

    trigger: Trigger = param(Trigger.ODOMETRY, "odometry (one command per state: lockstep, "
                             "or a vessel's own rate) or timer (rate_hz)")
    rate_hz: float = param(50.0, "command rate with the timer trigger [Hz]", 0.1, 1000.0)
    input_timeout_s: float = param(0.5, "zero thrust after this long without odometry [s]",
                                   0.0, 60.0, open_low=True)
    max_distance_m: float = param(20.0, "zero thrust and stop when the vessel is this far "
                                  "from where the manoeuvre started [m]", 0.0, 1e5,
                                  open_low=True)
    odom_topic: str = param("odom", "topic of the vessel's nav_msgs/Odometry (the "
                            "manoeuvre's clock and the distance check)")
    command_topic: str = param("cmd_wrench", "topic of the geometry_msgs/Wrench command")
    world_frame: str = param("odom", "expected header.frame_id of odometry")
    frame_convention: str = param("enu", CONVENTION_HELP, choices=CONVENTIONS)
    body_frame: str = param("base_link", "expected child_frame_id of odometry")
    autostart: bool = param(False, "configure and activate at start (simulation); false on a "
                            "real vessel: the manoeuvre starts only when an operator "
                            "activates the node")


def excite_param_specs() -> list[ParamSpec]:
    """Declarations of every ``usv_excite`` parameter (the manoeuvre and the node)."""
    return specs_of(ExcitationConfig) + specs_of(ExciteNodeConfig)


@dataclass(frozen=True)
class FoxgloveNodeConfig:
    """Settings of the live view (section ``usv_foxglove``): a Foxglove WebSocket server."""

    host: str = param("127.0.0.1", "address the server binds (default: this computer only; "
                      "reach a robot through an SSH tunnel, docs/live_view.md)")
    port: int = param(8765, "TCP port of the server (0 = any free port, logged)", 0, 65535)
    topic_whitelist: str = param(".*", "regular expression of the topics served (full "
                                 "match); hidden topics and /rosout only when named")
    max_rate_hz: float = param(30.0, "display rate: the newest message of each watched "
                               "topic is sent at most this often [Hz, wall] (0 = every "
                               "message; the bag is never decimated)", 0.0, 1e4)
    discovery_period_s: float = param(0.5, "how often new topics are looked for [s, wall]",
                                      0.01, 60.0)
    queue_depth: int = param(10, "keep-last depth of each subscription", 1, 10000)
    hull_marker: bool = param(True, "draw the vessel: a hull outline marker at its pose")
    hull_pose_topic: str = param("odom", "nav_msgs/Odometry the hull marker follows")
    hull_marker_topic: str = param("hull_marker", "topic of the visualization_msgs/Marker "
                                   "hull outline (also served to Foxglove)")
    hull_rate_hz: float = param(10.0, "hull markers (and trail points) a second at most [Hz, "
                                "wall]", 0.1, 1000.0)
    trail_topic: str = param("vessel_trail", "topic of the nav_msgs/Path of the vessel's recent "
                             "poses (also served to Foxglove)")
    trail_length_s: float = param(30.0, "how much of the vessel's track the trail keeps [s, at "
                                  "hull_rate_hz]", 0.1, 3600.0)
    hull_length_m: float = param(1.255, "hull length overall [m] (CyberShip II)", 0.0, 1e3,
                                 open_low=True)
    hull_beam_m: float = param(0.29, "hull beam [m] (CyberShip II)", 0.0, 1e3, open_low=True)


def foxglove_param_specs() -> list[ParamSpec]:
    """Declarations of every ``usv_foxglove`` parameter."""
    return specs_of(FoxgloveNodeConfig)


def controller_node_param_specs() -> list[ParamSpec]:
    """Declarations of every ``usv_controller`` parameter (node settings and the law)."""
    return specs_of(ControllerNodeConfig) + controller_param_specs()


class MeasurementInput(enum.Enum):
    """What the observer node is fed."""

    POSE = "pose"          # geometry_msgs/PoseWithCovarianceStamped on ``pose``
    ODOMETRY = "odometry"  # noisy nav_msgs/Odometry on ``odom_measured``


class WrenchInput(enum.Enum):
    """Which wrench the observer node takes as the input of its model."""

    CMD_WRENCH = "cmd_wrench"                  # Wrench, stamped with its arrival time
    CONTROLLER_COMMAND = "controller_command"  # WrenchStamped ``controller/command``
    APPLIED_WRENCH = "applied_wrench"          # WrenchStamped ``ground_truth/applied_wrench``


class PublishOn(enum.Enum):
    """When the observer node publishes its estimate."""

    TIMER = "timer"              # at publish_rate_hz on the node clock
    MEASUREMENT = "measurement"  # after each fused measurement
    CLOCK = "clock"              # on each /clock message: a lockstep simulation's steps


@dataclass(frozen=True)
class ObserverNodeConfig:
    """Settings of the observer node beyond the filter tuning (section ``usv_observer``)."""

    input: MeasurementInput = param(MeasurementInput.POSE, "pose (PoseWithCovarianceStamped "
                                    "on pose) or odometry (noisy Odometry on odom_measured)")
    wrench_input: WrenchInput = param(WrenchInput.CMD_WRENCH, "model input: cmd_wrench "
                                      "(stamped on arrival), controller_command or "
                                      "applied_wrench (WrenchStamped, by stamp)")
    publish_on: PublishOn = param(PublishOn.TIMER, "publish odom at publish_rate_hz (timer), "
                                  "after each fused measurement, or at each /clock time "
                                  "(clock: a lockstep simulator's steps; measurements are "
                                  "fused at the next /clock, which is then the present)")
    publish_rate_hz: float = param(100.0, "rate of odom with publish_on timer [Hz]", 0.1,
                                   10000.0)
    measurement_timeout_s: float = param(0.5, "stop publishing odom when the newest fused "
                                         "measurement is older than this [s]", 0.0, 60.0,
                                         open_low=True)
    world_frame: str = param("odom", "header.frame_id of the measurements and of odom")
    frame_convention: str = param("enu", CONVENTION_HELP, choices=CONVENTIONS)
    body_frame: str = param("base_link", "child_frame_id of the odometry in and out")
    diagnostics_period_s: float = param(1.0, "period of /diagnostics status [s]", 0.01, 60.0)
    max_speed_m_s: float = param(10.0, "an estimate faster than this over ground is "
                                 "implausible: not published, the filter restarts [m/s]", 0.0,
                                 1000.0, open_low=True)
    max_yaw_rate_rad_s: float = param(3.0, "an estimate turning faster than this is "
                                      "implausible [rad/s]", 0.0, 100.0, open_low=True)
    max_position_jump_m: float = param(1.0, "an estimate this much further from the previous "
                                       "output than max_speed_m_s allows is implausible [m]",
                                       0.0, 1e6, open_low=True)


#: Prefix of the observer node's filter tuning (the fields of ``ObserverParams``).
EKF_PREFIX = "ekf."


def observer_param_specs() -> list[ParamSpec]:
    """Declarations of every ``usv_observer`` parameter (node settings and filter tuning)."""
    return [ParamSpec("nominal_model", "B_completed", "vessel parameter set of the observer's "
                      "model", choices=tuple(PARAMETER_SETS),
                      file_suffixes=VESSEL_FILE_SUFFIXES)] + \
        specs_of(ObserverNodeConfig) + specs_of(ObserverParams, EKF_PREFIX)


#: Prefix of the actuator limits and dynamics (``actuators.n_main_max`` ...), in the
#: ``usv_simulator`` and ``usv_allocator`` sections alike.
ACTUATOR_PREFIX = "actuators."
#: Prefix of the allocator's weights (the fields of ``AllocatorConfig``).
ALLOCATION_PREFIX = "allocation."
_A = CS2_ACTUATORS
_RPM = "(2000 rpm = 209.44 rad/s)"


@dataclass(frozen=True)
class ActuatorLimitsConfig:
    """Limits and dynamics of the CyberShip II actuators (``actuators.*``; docs/actuators.md).

    The defaults are those of :data:`usv_sim.actuators.CS2_ACTUATORS`. The ranges declare the
    signs (ROS shows them); the rules themselves (each limit pair ``min < 0 < max``, rates
    and time constants > 0) are that dataclass's, checked by :meth:`params` when the set is
    built, so a scenario file and a node refuse alike, in one line naming the field.
    """

    n_main_min: float = param(_A.n_main_min, "main propeller speed, lower limit (< 0) [rad/s] "
                              + _RPM, -1e4, 0.0)
    n_main_max: float = param(_A.n_main_max, "main propeller speed, upper limit [rad/s]",
                              0.0, 1e4, open_low=True)
    n_bow_min: float = param(_A.n_bow_min, "bow thruster speed, lower limit (< 0) [rad/s]",
                             -1e4, 0.0)
    n_bow_max: float = param(_A.n_bow_max, "bow thruster speed, upper limit [rad/s]", 0.0,
                             1e4, open_low=True)
    delta_min: float = param(_A.delta_min, "rudder angle, lower limit (< 0) [rad] (model "
                             "sign)", -1.5707, 0.0)
    delta_max: float = param(_A.delta_max, "rudder angle, upper limit [rad] (model sign)",
                             0.0, 1.5707, open_low=True)
    n_main_rate: float = param(_A.n_main_rate, "main propeller acceleration limit [rad/s^2]",
                               0.0, 1e6, open_low=True)
    n_bow_rate: float = param(_A.n_bow_rate, "bow thruster acceleration limit [rad/s^2]",
                              0.0, 1e6, open_low=True)
    delta_rate: float = param(_A.delta_rate, "rudder rate limit [rad/s]", 0.0, 1e3,
                              open_low=True)
    tau_main: float = param(_A.tau_main, "main propeller time constant [s]", 0.0, 1e3,
                            open_low=True)
    tau_bow: float = param(_A.tau_bow, "bow thruster time constant [s]", 0.0, 1e3,
                           open_low=True)
    tau_rudder: float = param(_A.tau_rudder, "rudder servo time constant [s]", 0.0, 1e3,
                              open_low=True)

    def __post_init__(self) -> None:
        """Refuse a set :class:`usv_sim.actuators.CyberShip2ActuatorParams` refuses."""
        self.params()

    def params(self) -> CyberShip2ActuatorParams:
        """The full actuator set: the 2004 figures with these limits and dynamics.

        Raises:
            ValueError: A limit pair not ordered ``min < 0 < max`` or a rate or time
                constant not > 0 (one line naming the field).
        """
        return dataclasses.replace(
            CS2_ACTUATORS, **{f.name: getattr(self, f.name)
                              for f in dataclasses.fields(self)})


def simulator_actuator_param_specs() -> list[ParamSpec]:
    """Declarations of the ``usv_simulator`` actuator model, prefixed ``actuators.``."""
    return specs_of(ActuatorLimitsConfig, ACTUATOR_PREFIX)


def actuators_from_values(values: Mapping[str, Any], where: str = ""
                          ) -> CyberShip2ActuatorParams:
    """The actuator set of the ``actuators.*`` keys of ``values`` (other keys ignored).

    Raises:
        ParamError: A bad value or an unordered limit pair (one line naming the parameter).
    """
    sub = {k[len(ACTUATOR_PREFIX):]: v for k, v in values.items()
           if k.startswith(ACTUATOR_PREFIX)}
    return build(ActuatorLimitsConfig, sub, prefix=ACTUATOR_PREFIX, where=where).params()


@dataclass(frozen=True)
class AllocatorNodeConfig:
    """Settings of the thrust-allocation node (section ``usv_allocator``; docs/nodes.md)."""

    input_timeout_s: float = param(0.5, "command zero (rate-limited) after this long without "
                                   "a wrench request [s]", 0.0, 60.0, open_low=True)
    rate_window_s: float = param(0.01, "a new command moves at most rate * max(this, time "
                                 "since the last command) from the last one; also the period "
                                 "of the zero commands after an input timeout. Set it to the "
                                 "controller's period [s]", 1e-4, 1.0)
    world_frame: str = param("odom", "expected header.frame_id of odometry")
    frame_convention: str = param("enu", CONVENTION_HELP, choices=CONVENTIONS)
    body_frame: str = param("base_link", "expected child_frame_id of odometry and frame_id "
                            "of the achieved wrench")
    diagnostics_period_s: float = param(1.0, "period of /diagnostics status [s]", 0.01, 60.0)
    autostart: bool = param(False, "configure and activate at start (simulation); false on a "
                            "real vessel: commands start only when an operator activates")
    lockstep: bool = param(False, "lockstep simulation: pair each request with the next new "
                           "odometry stamp (waiting for it), allocate at its surge speed over "
                           "the stamp gap and stamp the outputs with it (docs/nodes.md)")
    odometry_timeout_s: float = param(0.5, "allocate at zero surge speed (no rudder lift "
                                      "counted on) when the newest valid odometry arrived "
                                      "longer ago than this [s, node clock]", 0.0, 60.0,
                                      open_low=True)


def allocator_param_specs() -> list[ParamSpec]:
    """Declarations of every ``usv_allocator`` parameter.

    The node settings, the weights (``allocation.*``, :class:`AllocatorConfig`) and the
    actuator limits (``actuators.*``, :class:`ActuatorLimitsConfig`; the time constants are
    declared so that one block fits both sections, the allocator does not use them).
    """
    return specs_of(AllocatorNodeConfig) + specs_of(AllocatorConfig, ALLOCATION_PREFIX) + \
        specs_of(ActuatorLimitsConfig, ACTUATOR_PREFIX) + available_param_specs()


#: Prefix of the allocator's actuator availability (``available.bow_thruster`` ...).
AVAILABLE_PREFIX = "available."


def available_param_specs() -> list[ParamSpec]:
    """``available.<actuator>``: whether the allocator may use it (changeable while active)."""
    return [ParamSpec(AVAILABLE_PREFIX + name, True, f"the {name.replace('_', ' ')} is in "
                      "service (false: allocated as switched off, at zero); may change while "
                      "active") for name in ACTUATOR_NAMES]


def allocator_settings(values: Mapping[str, Any], where: str = ""
                       ) -> tuple[AllocatorNodeConfig, AllocatorConfig,
                                  CyberShip2ActuatorParams]:
    """Node settings, weights and actuator set of the ``usv_allocator`` parameters.

    Raises:
        ParamError: An unknown key or a bad value (one line naming the parameter).
    """
    values = {k: v for k, v in values.items() if k not in ROS_BUILTIN_PARAMETERS}
    weights = {k[len(ALLOCATION_PREFIX):]: v for k, v in values.items()
               if k.startswith(ALLOCATION_PREFIX)}
    rest = {k: v for k, v in values.items()
            if not k.startswith((ALLOCATION_PREFIX, ACTUATOR_PREFIX, AVAILABLE_PREFIX))}
    available = {s.name: s for s in available_param_specs()}
    for k, v in values.items():
        if k.startswith(AVAILABLE_PREFIX):
            if k not in available:
                raise ParamError(f"{where}{k}: unknown actuator; valid: "
                                 + ", ".join(sorted(available)))
            available[k].validate(v, where)
    node = build(AllocatorNodeConfig, rest, where=where)
    config = build(AllocatorConfig, weights, prefix=ALLOCATION_PREFIX, where=where)
    return node, config, actuators_from_values(values, where)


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


def simulator_node_param_specs() -> list[ParamSpec]:
    """Every parameter ``usv_simulator`` declares: plant and node, sensor, actuators, fault."""
    return (simulator_param_specs() + simulator_sensor_param_specs()
            + simulator_actuator_param_specs() + simulator_fault_param_specs())


#: The declarations of each node with a declared parameter set, by node name: what the nodes
#: declare and what docs/nodes.md's parameter tables are generated from (``make docs``).
NODE_PARAMETERS: dict[str, Callable[[], list[ParamSpec]]] = {
    "usv_simulator": simulator_node_param_specs,
    "usv_allocator": allocator_param_specs,
    "usv_observer": observer_param_specs,
    "usv_trajectory": trajectory_param_specs,
    "usv_excite": excite_param_specs,
    "usv_controller": controller_node_param_specs,
    "usv_foxglove": foxglove_param_specs,
}
