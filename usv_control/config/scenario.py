"""Scenario files: one YAML in the ROS 2 parameter-file layout feeds every node and the runner.

A scenario has a ``node_name: ros__parameters:`` section per node (``usv_simulator``,
``usv_trajectory``, ``usv_controller``) plus ``usv_experiment`` for the offline/DDS runner,
so the same file is a ``--params-file`` for ``ros2 run`` and the input of ``usv experiment``.
Nested keys are dotted parameter names (``ftfosmc.alpha_s``), as ROS 2 flattens them. The
node sections are typed by :mod:`usv_control.config.nodes`.
"""

from __future__ import annotations

import enum
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

from usv_control.config.nodes import (
    ACTUATOR_PREFIX,
    FAULT_PREFIX,
    ROS_BUILTIN_PARAMETERS,
    SENSOR_PREFIX,
    ControllerNodeConfig,
    SimulatorConfig,
    SimulatorNodeConfig,
    TrajectoryConfig,
    TrajectoryNodeConfig,
    actuators_from_values,
    allocator_settings,
    fault_from_values,
    sensor_from_values,
    simulator_param_specs,
    split_build,
    trajectory_param_specs,
)
from usv_control.control.controllers import CONTROLLER_NAMES, ControllerConfig, controller_config
from usv_control.control.controllers.base import AntiWindup
from usv_control.params import ParamError, build, flatten, param, specs_of
from usv_sim.actuators import CS2_ACTUATORS, CyberShip2ActuatorParams
from usv_sim.faults import ActuatorFault
from usv_sim.sensors import SensorParams

__all__ = ["ABLATIONS", "Ablation", "ExperimentConfig", "ReferencePipeline", "Scenario",
           "load_scenario"]


class ReferencePipeline(enum.Enum):
    """How the offline runner feeds the reference to the controller."""

    ANALYTIC = "analytic"  # exact x_r, x_r_dot, x_r_ddot of the shape
    PATH = "path"          # sampled into a stamped path and rebuilt, as the ROS nodes do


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
    #: The simulator's actuator set (``usv_simulator: actuators.*``; used in its actuators
    #: input mode).
    simulator_actuators: CyberShip2ActuatorParams = CS2_ACTUATORS
    #: The simulator's sensor model (``usv_simulator: sensor.*``; None unless
    #: ``sensor.enabled``; the DDS simulator uses it in realtime mode, ``usv tune`` with
    #: ``sensor: scenario``).
    simulator_sensor: SensorParams | None = None
    #: ``(fault, reported)`` of the simulator's ``fault.*`` keys (an actuator that fails;
    #: ``reported``: the allocator is told at once), or None.
    simulator_fault: tuple[ActuatorFault, bool] | None = None
    #: ``(node settings, weights, actuator set)`` of the ``usv_allocator`` section, or None
    #: without one (see :func:`usv_control.config.nodes.allocator_settings`).
    allocator: tuple | None = None
    #: Anti-windup modes each controller is run with (``usv_experiment.anti_windup``; empty:
    #: once, with the file's ``usv_controller.anti_windup``).
    anti_windup_variants: tuple[str, ...] = ()

    def controller(self, kind: str, overrides: Mapping[str, Any] | None = None
                   ) -> ControllerConfig:
        """Controller configuration of ``kind`` with the file's gains and ``overrides``."""
        values = {**self.controller_values, **dict(overrides or {}), "controller": kind}
        return controller_config(values, where=self._where("usv_controller"))

    def _where(self, section: str) -> str:
        return f"{self.source or self.name}: {section}."


def _section(doc: Mapping[str, Any], node: str, where: str) -> dict[str, Any]:
    block = doc.get(node, {}) or {}
    if not isinstance(block, Mapping) or not isinstance(block.get("ros__parameters", {}),
                                                         Mapping):
        raise ParamError(f"{where}: section {node} must be a mapping with ros__parameters")
    unknown = sorted(set(block) - {"ros__parameters"})
    if unknown:
        raise ParamError(f"{where}: {node}.{unknown[0]}: expected only ros__parameters")
    return flatten(block.get("ros__parameters", {}) or {})


def read_scenario_yaml(path: str | Path) -> Any:
    """The parsed YAML of a scenario file, or a one-line ``ParamError`` naming the file.

    Raises:
        ParamError: The file is missing, or not YAML (with the line of the first problem).
    """
    path = Path(path)
    try:
        return yaml.safe_load(path.read_text())
    except FileNotFoundError:
        raise ParamError(f"{path}: scenario file not found") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        at = f" (line {mark.line + 1})" if mark is not None else ""
        raise ParamError(f"{path}: malformed YAML{at}") from None


def load_scenario(path: str | Path) -> Scenario:
    """Parse and validate a scenario file; errors name the file and parameter.

    Raises:
        ParamError: On a missing or malformed file, an unknown section or parameter, or an
            out-of-range value (the message gives the valid range).
    """
    path = Path(path)
    doc = read_scenario_yaml(path)
    if not isinstance(doc, Mapping):
        raise ParamError(f"{path}: expected a mapping of node sections")
    known = {"usv_simulator", "usv_trajectory", "usv_controller", "usv_experiment",
             "usv_recorder", "usv_allocator", "usv_observer",
             "usv_study",  # a study's settings (usv_control.config.study), not a node
             "usv_tune", "tune"}  # the tuner's settings (usv_control.studies.tuning.spec)
    unknown = sorted(set(doc) - known)
    if unknown:
        raise ParamError(f"{path}: unknown section {unknown[0]!r}; valid: "
                         + ", ".join(sorted(known)))
    where = f"{path}: "
    sim = _section(doc, "usv_simulator", str(path))
    traj = _section(doc, "usv_trajectory", str(path))
    ctrl = _section(doc, "usv_controller", str(path))
    exp = _section(doc, "usv_experiment", str(path))
    simulator_actuators = actuators_from_values(sim, where + "usv_simulator.")
    simulator_sensor = sensor_from_values(sim, where + "usv_simulator.")
    simulator_fault = fault_from_values(sim, where + "usv_simulator.")
    sim = {k: v for k, v in sim.items()
           if not k.startswith((ACTUATOR_PREFIX, SENSOR_PREFIX, FAULT_PREFIX))}
    simulator, simulator_node = split_build(
        sim, (SimulatorConfig, SimulatorNodeConfig), tuple(simulator_param_specs()[:1]),
        where + "usv_simulator.")
    allocator = (allocator_settings(_section(doc, "usv_allocator", str(path)),
                                    where + "usv_allocator.")
                 if "usv_allocator" in doc else None)
    trajectory, trajectory_node = split_build(
        traj, (TrajectoryConfig, TrajectoryNodeConfig), tuple(trajectory_param_specs()[:1]),
        where + "usv_trajectory.")
    controllers = tuple(exp.pop("controllers", CONTROLLER_NAMES))
    ablations = tuple(exp.pop("ablations", ()))
    variants = exp.pop("anti_windup", ())
    variants = (variants,) if isinstance(variants, str) else tuple(variants)
    modes = tuple(m.value for m in AntiWindup)
    for mode in variants:
        if mode not in modes:
            raise ParamError(f"{where}usv_experiment.anti_windup: {mode!r} is not one of "
                             + ", ".join(modes))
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
                        controllers=controllers, ablations=ablations, source=path,
                        simulator_actuators=simulator_actuators,
                        simulator_sensor=simulator_sensor,
                        simulator_fault=simulator_fault, allocator=allocator,
                        anti_windup_variants=variants)
    # validate the controller section now, so a bad gain fails before any run starts
    controller_config(law, where=where + "usv_controller.")
    for kind in controllers or ("rbf_ftfosmc",):
        scenario.controller(kind)
    for name in ablations:
        scenario.controller(ABLATIONS[name].controller, ABLATIONS[name].controller_overrides)
    return scenario
