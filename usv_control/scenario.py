"""Scenario files: one YAML in the ROS 2 parameter-file layout feeds every node and the runner.

A scenario has a ``node_name: ros__parameters:`` section per node (``usv_simulator``,
``usv_trajectory``, ``usv_controller``) plus ``usv_experiment`` for the offline/DDS runner,
so the same file is a ``--params-file`` for ``ros2 run`` and the input of ``usv experiment``.
Nested keys are dotted parameter names (``ftfosmc.alpha_s``), as ROS 2 flattens them.
Positions and headings in these files are in the world NED frame of the paper (x north,
y east, psi clockwise from north); the messages on the wire are ENU (see ``usv_msgs_py``).
"""

from __future__ import annotations

import dataclasses
import enum
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from usv_control.controllers import (
    CONTROLLER_NAMES,
    ControllerConfig,
    controller_config,
    controller_param_specs,
)
from usv_control.params import ParamError, ParamSpec, build, flatten, param, specs_of
from usv_control.trajectories import (
    Circle,
    FigureEight,
    Reference,
    StraightLine,
    waypoint_reference,
)
from usv_sim.cybership2 import PARAMETER_SETS

__all__ = [
    "ABLATIONS", "Ablation", "ControllerNodeConfig", "ExperimentConfig", "ReferencePipeline",
    "Scenario", "SimulatorConfig", "TrajectoryConfig", "load_scenario", "make_reference",
    "SimMode", "SimulatorNodeConfig", "Trigger", "TrajectoryNodeConfig",
    "controller_node_param_specs", "simulator_param_specs", "split_build",
    "trajectory_param_specs",
]


class ReferencePipeline(enum.Enum):
    """How the offline runner feeds the reference to the controller."""

    ANALYTIC = "analytic"  # exact x_r, x_r_dot, x_r_ddot of the shape
    PATH = "path"          # sampled into a stamped path and rebuilt, as the ROS nodes do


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


@dataclass(frozen=True)
class Ablation:
    """A variant run: a controller with parameter overrides (and simulator overrides)."""

    controller: str
    description: str
    controller_overrides: Mapping[str, Any] = field(default_factory=dict)
    simulator_overrides: Mapping[str, Any] = field(default_factory=dict)


ABLATIONS: dict[str, Ablation] = {
    "reading_r2": Ablation("rbf_ftfosmc", "RBF-FTFOSMC with reading R2 (d = vartheta)",
                           {"ftfosmc_options.reading": "R2"}),
    "rl_init": Ablation("rbf_ftfosmc", "RBF-FTFOSMC with literal RL initialisation",
                        {"ftfosmc_options.initialisation": "rl"}),
    "model_mismatch": Ablation("rbf_ftfosmc", "plant set A, controller nominal set B",
                               {"nominal_model": "B_completed"}, {"parameter_set": "A"}),
    "saturation": Ablation("rbf_ftfosmc", "RBF-FTFOSMC with |tau| <= [2 N, 2 N, 1.5 N m]",
                           {"saturation": [2.0, 2.0, 1.5]}),
    "full_memory": Ablation("rbf_ftfosmc", "RBF-FTFOSMC with full-memory GL operators",
                            {"ftfosmc_options.memory": "full"}),
    "afntsmc_rbf": Ablation("afntsmc", "AFNTSMC plus the same RBF estimate",
                            {"compensation": "rbf"}),
    "nftsmc_rbf": Ablation("nftsmc", "NFTSMC plus the same RBF estimate",
                           {"compensation": "rbf"}),
    "model_comp": Ablation("ftfosmc", "FTFOSMC with nominal-model compensation",
                           {"compensation": "model"}),
}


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


@dataclass(frozen=True)
class ExperimentConfig:
    """Runner settings (section ``usv_experiment``)."""

    duration_s: float = param(63.0, "length of each run [s]", 0.0, 1e6, open_low=True)
    reference_pipeline: ReferencePipeline = param(ReferencePipeline.ANALYTIC,
                                                  "reference fed to the controller")
    position_band_m: float = param(0.01, "settling band of the planar error [m]", 0.0, 10.0,
                                   open_low=True)
    heading_band_rad: float = param(0.01, "settling band of the heading error [rad]", 0.0,
                                    3.2, open_low=True)
    steady_window_s: float = param(10.0, "window at the end for steady metrics [s]", 0.0,
                                   1e6, open_low=True)


@dataclass(frozen=True)
class Scenario:
    """A parsed scenario file."""

    name: str
    simulator: SimulatorConfig
    simulator_node: SimulatorNodeConfig
    trajectory: TrajectoryConfig
    trajectory_node: TrajectoryNodeConfig
    controller_values: Mapping[str, Any]
    controller_node: ControllerNodeConfig
    experiment: ExperimentConfig
    controllers: tuple[str, ...]
    ablations: tuple[str, ...]
    source: Path | None = None

    def controller(self, kind: str, overrides: Mapping[str, Any] | None = None
                   ) -> ControllerConfig:
        """Controller configuration of ``kind`` with the file's gains and ``overrides``."""
        values = {**self.controller_values, **dict(overrides or {}), "controller": kind}
        return controller_config(values, where=self._where("usv_controller"))

    def _where(self, section: str) -> str:
        return f"{self.source or self.name}: {section}."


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


def _section(doc: Mapping[str, Any], node: str, where: str) -> dict[str, Any]:
    block = doc.get(node, {}) or {}
    if not isinstance(block, Mapping) or not isinstance(block.get("ros__parameters", {}),
                                                         Mapping):
        raise ParamError(f"{where}: section {node} must be a mapping with ros__parameters")
    unknown = sorted(set(block) - {"ros__parameters"})
    if unknown:
        raise ParamError(f"{where}: {node}.{unknown[0]}: expected only ros__parameters")
    return flatten(block.get("ros__parameters", {}) or {})


def load_scenario(path: str | Path) -> Scenario:
    """Parse and validate a scenario file; errors name the file and parameter.

    Raises:
        ParamError: On a missing or malformed file, an unknown section or parameter, or an
            out-of-range value (the message gives the valid range).
    """
    path = Path(path)
    try:
        doc = yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise ParamError(f"{path}: scenario file not found") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" (line {mark.line + 1})" if mark is not None else ""
        raise ParamError(f"{path}: malformed YAML{at}") from None
    if not isinstance(doc, Mapping):
        raise ParamError(f"{path}: expected a mapping of node sections")
    known = {"usv_simulator", "usv_trajectory", "usv_controller", "usv_experiment",
             "usv_recorder"}
    unknown = sorted(set(doc) - known)
    if unknown:
        raise ParamError(f"{path}: unknown section {unknown[0]!r}; valid: "
                         + ", ".join(sorted(known)))
    where = f"{path}: "
    sim = _section(doc, "usv_simulator", str(path))
    traj = _section(doc, "usv_trajectory", str(path))
    ctrl = _section(doc, "usv_controller", str(path))
    exp = _section(doc, "usv_experiment", str(path))
    simulator, simulator_node = split_build(
        sim, (SimulatorConfig, SimulatorNodeConfig), tuple(simulator_param_specs()[:1]),
        where + "usv_simulator.")
    trajectory, trajectory_node = split_build(
        traj, (TrajectoryConfig, TrajectoryNodeConfig), tuple(trajectory_param_specs()[:1]),
        where + "usv_trajectory.")
    controllers = tuple(exp.pop("controllers", CONTROLLER_NAMES))
    ablations = tuple(exp.pop("ablations", ()))
    exp.pop("name", None)
    for kind in controllers:
        if kind not in CONTROLLER_NAMES:
            raise ParamError(f"{where}usv_experiment.controllers: {kind!r} is not one of "
                             + ", ".join(CONTROLLER_NAMES))
    for name in ablations:
        if name not in ABLATIONS:
            raise ParamError(f"{where}usv_experiment.ablations: {name!r} is not one of "
                             + ", ".join(ABLATIONS))
    experiment = build(ExperimentConfig, exp, where=where + "usv_experiment.")
    ctrl = {k: v for k, v in ctrl.items() if k not in ROS_BUILTIN_PARAMETERS}
    node_keys = {spec.name for spec in specs_of(ControllerNodeConfig)}
    node = build(ControllerNodeConfig, {k: v for k, v in ctrl.items() if k in node_keys},
                 where=where + "usv_controller.")
    law = {k: v for k, v in ctrl.items() if k not in node_keys}
    scenario = Scenario(name=path.stem, simulator=simulator, simulator_node=simulator_node,
                        trajectory=trajectory, trajectory_node=trajectory_node,
                        controller_values=law, controller_node=node, experiment=experiment,
                        controllers=controllers, ablations=ablations, source=path)
    # validate the controller section now, so a bad gain fails before any run starts
    controller_config(law, where=where + "usv_controller.")
    for kind in controllers or ("rbf_ftfosmc",):
        scenario.controller(kind)
    for name in ablations:
        scenario.controller(ABLATIONS[name].controller, ABLATIONS[name].controller_overrides)
    return scenario
