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

import yaml

from usv_control.controllers import CONTROLLER_NAMES, ControllerConfig, controller_config
from usv_control.params import ParamError, ParamSpec, build, flatten, param, specs_of
from usv_control.trajectories import Circle, FigureEight, Reference, StraightLine
from usv_sim.cybership2 import PARAMETER_SETS

__all__ = [
    "ABLATIONS", "Ablation", "ControllerNodeConfig", "ExperimentConfig", "ReferencePipeline",
    "Scenario", "SimulatorConfig", "TrajectoryConfig", "load_scenario", "make_reference",
    "simulator_param_specs", "trajectory_param_specs",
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


SHAPES = ("circle", "line", "figure_eight")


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


@dataclass(frozen=True)
class ControllerNodeConfig:
    """Settings of the controller node that are not gains (section ``usv_controller``)."""

    rate_hz: float = param(1000.0, "control rate [Hz]; the control period is 1/rate_hz",
                           0.1, 10000.0)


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
    trajectory: TrajectoryConfig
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
    """Declarations of the simulator parameters."""
    return [ParamSpec("parameter_set", "B_completed", "CyberShip II parameter set",
                      choices=tuple(PARAMETER_SETS))] + specs_of(SimulatorConfig)


def trajectory_param_specs() -> list[ParamSpec]:
    """Declarations of the trajectory parameters."""
    return [ParamSpec("shape", "circle", "reference shape", choices=SHAPES)] + \
        specs_of(TrajectoryConfig)


def _section(doc: Mapping[str, Any], node: str, where: str) -> dict[str, Any]:
    block = doc.get(node, {}) or {}
    if not isinstance(block, Mapping) or not isinstance(block.get("ros__parameters", {}),
                                                         Mapping):
        raise ParamError(f"{where}: section {node} must be a mapping with ros__parameters")
    unknown = sorted(set(block) - {"ros__parameters"})
    if unknown:
        raise ParamError(f"{where}: {node}.{unknown[0]}: expected only ros__parameters")
    return flatten(block.get("ros__parameters", {}) or {})


def _build_with_choices(cls: type, values: dict[str, Any], choice_specs: list[ParamSpec],
                        where: str):
    values = dict(values)
    extra = {spec.name: spec.validate(values.pop(spec.name), where)
             for spec in choice_specs if spec.name in values}
    return dataclasses.replace(build(cls, values, where=where), **extra)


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
    simulator = _build_with_choices(SimulatorConfig, sim, simulator_param_specs()[:1],
                                    where + "usv_simulator.")
    trajectory = _build_with_choices(TrajectoryConfig, traj, trajectory_param_specs()[:1],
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
    node_keys = {s.name for s in specs_of(ControllerNodeConfig)}
    node = build(ControllerNodeConfig, {k: v for k, v in ctrl.items() if k in node_keys},
                 where=where + "usv_controller.")
    law = {k: v for k, v in ctrl.items() if k not in node_keys}
    scenario = Scenario(name=path.stem, simulator=simulator, trajectory=trajectory,
                        controller_values=law, controller_node=node, experiment=experiment,
                        controllers=controllers, ablations=ablations, source=path)
    # validate the controller section now, so a bad gain fails before any run starts
    controller_config(law, where=where + "usv_controller.")
    for kind in controllers or ("rbf_ftfosmc",):
        scenario.controller(kind)
    for name in ablations:
        scenario.controller(ABLATIONS[name].controller, ABLATIONS[name].controller_overrides)
    return scenario
