"""The ``usv_tune`` section of a scenario file, resolved into a :class:`TuneSpec`.

A tune file is a scenario file (:mod:`usv_control.config.scenario`: plant, actuators,
reference, the controller's current gains) plus a section ``usv_tune: ros__parameters:`` with
the budget, the starts and conditions every trial runs, and the search space (nested keys,
flattened to dotted names as ROS 2 does; ``tune:`` is accepted as another name of the
section). Every key is declared once below with its description and range; a bad value stops
with one line naming the file and the key (docs/tuning.md#the-usv_tune-section).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from usv_control.config.nodes import InputMode, make_reference
from usv_control.config.scenario import Scenario, load_scenario, read_scenario_yaml
from usv_control.control.allocation import AllocatorConfig
from usv_control.control.controllers import CONTROLLER_NAMES, ControllerConfig
from usv_control.control.trajectories import Reference
from usv_control.estimation import ObserverParams
from usv_control.params import ParamError, build, flatten, param, take_prefix
from usv_control.studies.tuning.space import Dimension, default_parameters, search_space
from usv_sim.actuators import CyberShip2ActuatorParams
from usv_sim.sensors import SENSOR_PRESETS, SensorMode, SensorParams

__all__ = ["SECTIONS", "Start", "TuneSettings", "TuneSpec", "load_tune", "own_start",
           "sample_starts", "tune_section"]

#: Names of the section in a scenario file (the first is the canonical one).
SECTIONS = ("usv_tune", "tune")


@dataclass(frozen=True)
class TuneSettings:
    """The keys of ``usv_tune`` besides the search space and the quick settings.

    The search space is ``parameters`` (dotted controller parameter names) and
    ``ranges.<name>: [low, high]``, for whichever law is tuned, or per law in a block
    ``<law>: {parameters: [...], ranges: {...}}``, which takes precedence; ``quick.*``
    overrides any key below for ``--quick``.
    """

    controller: str = param("rbf_ftfosmc", "law to tune (usv tune --controller overrides)")
    trials: int = param(100, "trials of the search (completed ones; --trials overrides)", 1,
                        1e6)
    seed: int = param(1, "seed of the search starts and conditions (common to all trials)", 0,
                      2.0**63)
    held_out_seed: int = param(1001, "seed of the held-out starts and conditions", 0,
                               2.0**63)
    starts: int = param(8, "starts per trial, the scenario's own start first", 1, 1e4)
    held_out_starts: int = param(40, "held-out starts the chosen gains are checked on", 1,
                                 1e5)
    duration_s: float = param(20.0, "simulated time of every run [s]", 0.0, 1e5,
                              open_low=True)
    hold_s: float = param(5.0, "a run counts as settled if it settles by duration_s - hold_s "
                          "[s]", 0.0, 1e5)
    position_band_m: float = param(0.01, "settling band of the planar error [m]", 0.0, 1e3,
                                   open_low=True)
    heading_band_rad: float = param(0.01, "settling band of the heading error [rad]", 0.0,
                                    math.pi, open_low=True)
    position_error_m: tuple[float, float] = param(
        (0.02, 0.3), "[min, max] of the log-uniform initial planar error from x_r(0) [m]",
        0.0, 1e4, open_low=True)
    heading_error_rad: float = param(0.1, "half-width of the uniform initial heading error "
                                     "[rad]", 0.0, math.pi)
    body_velocity_max: tuple[float, float, float] = param(
        (0.02, 0.02, 0.02), "half-widths of the uniform initial u, v [m/s], r [rad/s]", 0.0,
        10.0)
    disturbance_scale: tuple[float, float] = param(
        (0.0, 0.0), "[min, max] of the uniform factor on the eq. 48 disturbance", 0.0, 100.0)
    actuator_lag_scale: tuple[float, float] = param(
        (1.0, 1.0), "[min, max] of the log-uniform factor on the actuators' time constants "
        "(actuated scenarios)", 0.0, 100.0, open_low=True)
    sensor: str = param("none", "what every run measures through (body-wrench scenarios): none "
                        "(the exact state), scenario (usv_simulator sensor.*) or a preset "
                        "(lab_mocap, rtk_gnss: docs/sensing.md)")
    sensor_rate_hz: float = param(0.0, "the sensor's rate [Hz] (0: the preset's)", 0.0, 1000.0)
    sensor_noise_scale: tuple[float, float] = param(
        (1.0, 1.0), "[min, max] of the log-uniform factor on the preset's noise", 0.0, 100.0,
        open_low=True)
    observer: bool = param(True, "the EKF observer between the sensor and the law (a pose-only "
                           "sensor needs it)")
    command_limit: tuple[float, float, float] = param(
        (0.0, 0.0, 0.0), "|X| N, |Y| N, |N| N m a command may not exceed (0: the "
        "controller's saturation on that axis, none if that is 0 too)", 0.0, 1e6)
    smoothness_weight: float = param(
        0.05, "the choice: trials within this fraction of the best settling ratio are "
        "equally fast, and the smoothest of them is chosen", 0.0, 10.0)


_QUICK = TuneSettings.__dataclass_fields__  # the fields a quick.* key may override
_QUICK_DEFAULTS = {"trials": 3, "starts": 2, "held_out_starts": 2, "duration_s": 4.0,
                   "hold_s": 1.0}


@dataclass(frozen=True)
class Start:
    """One start and its conditions (seeded; the same for every trial of a tune).

    Attributes:
        index: Position in its set.
        eta0: Pose [m, m, rad] (world NED).
        nu0: Body velocity [m/s, m/s, rad/s] (FRD).
        distance_m: Planar distance from ``x_r(0)`` [m].
        disturbance_scale: Factor on the eq. 48 disturbance.
        lag_scale: Factor on the actuators' time constants.
        noise_scale: Factor on the sensor's noise.
        sensor_seed: Seed of the sensor's noise, jitter and dropout streams.
    """

    index: int
    eta0: tuple[float, float, float]
    nu0: tuple[float, float, float]
    distance_m: float
    disturbance_scale: float
    lag_scale: float
    noise_scale: float = 1.0
    sensor_seed: int = 0


@dataclass(frozen=True)
class TuneSpec:
    """Everything a tune runs, resolved.

    Attributes:
        name: ``<scenario>_<controller>``: the study's name in its storage.
        source: The scenario file.
        scenario: The parsed scenario.
        settings: The section's settings (quick ones applied).
        kind: The law tuned.
        base: The law's configuration as the file gives it (the first trial).
        space: The searched dimensions.
        reference: The reference every run tracks (analytic, world NED).
        control_period_s: Control period [s] (``usv_controller.rate_hz``).
        actuators: The simulated actuators (None: body-wrench scenario).
        allocator: Allocation weights of an actuated scenario.
        allocator_actuators: The actuators the allocator believes in.
        command_limit: Per axis [N, N, N m], inf where unlimited.
        sensor: The sensor every run measures through (None: the exact state).
        observer: The EKF's tuning (None: the raw measurements).
        search_starts: The starts of every trial: the scenario's own start (its
            ``usv_simulator`` pose, velocity and disturbance), then ``starts - 1`` sampled.
        held_out_starts: The starts of the held-out check.
        quick: Built with the quick settings.
    """

    name: str
    source: Path
    scenario: Scenario
    settings: TuneSettings
    kind: str
    base: ControllerConfig
    space: tuple[Dimension, ...]
    reference: Reference
    control_period_s: float
    actuators: CyberShip2ActuatorParams | None
    allocator: AllocatorConfig | None
    allocator_actuators: CyberShip2ActuatorParams | None
    command_limit: tuple[float, float, float]
    search_starts: tuple[Start, ...]
    held_out_starts: tuple[Start, ...]
    sensor: SensorParams | None = None
    observer: ObserverParams | None = None
    quick: bool = False

    def controller(self, values: Mapping[str, Any]) -> ControllerConfig:
        """The law with the file's gains and ``values`` (dotted names) in their place."""
        return self.scenario.controller(self.kind, values)


def tune_section(path: str | Path) -> dict[str, Any]:
    """The flattened tune section of a scenario file (``{}`` if it has none)."""
    path = Path(path)
    doc = read_scenario_yaml(path)
    found = [name for name in SECTIONS if isinstance(doc, Mapping) and name in doc]
    if not found:
        return {}
    if len(found) > 1:
        raise ParamError(f"{path}: give one of the sections {' or '.join(SECTIONS)}, not both")
    block = doc[found[0]]
    if isinstance(block, Mapping) and set(block) == {"ros__parameters"}:
        block = block["ros__parameters"]
    if not isinstance(block, Mapping):
        raise ParamError(f"{path}: section {found[0]} must be a mapping (with "
                         "ros__parameters)")
    return flatten(block)


def load_tune(path: str | Path, controller: str | None = None, quick: bool = False,
              trials: int | None = None) -> TuneSpec:
    """Parse and validate a tune file; errors name the file and the key.

    Args:
        path: Scenario file with a ``usv_tune`` section (without one, every default).
        controller: The law to tune, overriding ``usv_tune.controller``.
        quick: Apply ``quick.*`` (a handful of trials on a short run).
        trials: Overrides the budget ``usv_tune.trials``.
    """
    path = Path(path)
    scenario = load_scenario(path)
    values = tune_section(path)
    where = f"{path}: usv_tune."
    per_law = {kind: take_prefix(values, kind) for kind in CONTROLLER_NAMES}
    names = values.pop("parameters", None)
    ranges = take_prefix(values, "ranges")
    quick_values = take_prefix(values, "quick")
    settings = build(TuneSettings, values, where=where)
    for key in quick_values:
        if key not in _QUICK:
            raise ParamError(f"{where}quick.{key}: unknown parameter; valid: "
                             + ", ".join(sorted(_QUICK)))
    if quick:
        merged = {**_QUICK_DEFAULTS, **quick_values}
        settings = build(TuneSettings, {**values, **merged}, where=where)
    if trials is not None:
        if trials < 1:
            raise ParamError(f"--trials: must be >= 1, got {trials}")
        settings = dataclasses.replace(settings, trials=int(trials))
    kind = controller or settings.controller
    if kind not in CONTROLLER_NAMES:
        raise ParamError(f"{where}controller: {kind!r} is not one of "
                         + ", ".join(CONTROLLER_NAMES))
    if settings.hold_s >= settings.duration_s:
        raise ParamError(f"{where}hold_s: must be below duration_s ({settings.duration_s:g} s)")
    for key in ("position_error_m", "disturbance_scale", "actuator_lag_scale",
                "sensor_noise_scale"):
        lo, hi = getattr(settings, key)
        if lo > hi:
            raise ParamError(f"{where}{key}: [min, max] with min <= max, got [{lo}, {hi}]")
    base = scenario.controller(kind)
    for law, block in per_law.items():
        unknown = sorted(k for k in block if k != "parameters" and not k.startswith("ranges."))
        if unknown:
            raise ParamError(f"{where}{law}.{unknown[0]}: unknown key (a law's block holds "
                             "parameters and ranges)")
    own = per_law[kind]  # <law>.parameters, <law>.ranges.*: this law's space
    if "parameters" in own or any(k.startswith("ranges.") for k in own):
        names = own.get("parameters", names)
        ranges = take_prefix(own, "ranges")
        where_space = f"{where}{kind}."
    else:
        where_space = where
    if names is None:
        names = default_parameters(kind)
    elif isinstance(names, str) or not isinstance(names, (list, tuple)) or not names:
        raise ParamError(f"{where}parameters: expected a non-empty list of controller "
                         "parameter names")
    space = search_space(kind, base, list(names), ranges, where_space)
    actuated = scenario.simulator_node.input_mode is InputMode.ACTUATORS
    allocator = scenario.allocator
    saturation = base.common.saturation
    limit = tuple(c if c > 0.0 else (s if s > 0.0 else math.inf)
                  for c, s in zip(settings.command_limit, saturation))
    x_r0 = make_reference(scenario.trajectory).sample(0.0).x_r
    sensor, observer = _sensing(settings, scenario, actuated, where)
    return TuneSpec(
        name=f"{path.stem}_{kind}", source=path, scenario=scenario, settings=settings,
        kind=kind, base=base, space=space, reference=make_reference(scenario.trajectory),
        control_period_s=1.0 / scenario.controller_node.rate_hz,
        actuators=scenario.simulator_actuators if actuated else None,
        allocator=allocator[1] if (actuated and allocator is not None) else None,
        allocator_actuators=allocator[2] if (actuated and allocator is not None) else None,
        command_limit=limit,  # type: ignore[arg-type]
        search_starts=(own_start(scenario, settings),
                       *sample_starts(settings, settings.starts - 1, settings.seed, x_r0,
                                      first_index=1)),
        held_out_starts=sample_starts(settings, settings.held_out_starts,
                                      settings.held_out_seed, x_r0),
        sensor=sensor, observer=observer, quick=quick)


def _sensing(settings: TuneSettings, scenario: Scenario, actuated: bool, where: str
             ) -> tuple[SensorParams | None, ObserverParams | None]:
    """The sensor and observer of every run (``(None, None)``: the exact state)."""
    name = settings.sensor
    if name == "none":
        return None, None
    if name == "scenario":
        sensor = scenario.simulator_sensor
        if sensor is None:
            raise ParamError(f"{where}sensor: scenario, but the file's usv_simulator has no "
                             "sensor.enabled: true")
    elif name in SENSOR_PRESETS:
        sensor = SENSOR_PRESETS[name]
    else:
        raise ParamError(f"{where}sensor: {name!r} is not one of none, scenario, "
                         + ", ".join(SENSOR_PRESETS))
    if actuated:
        raise ParamError(f"{where}sensor: the sensed closed loop drives a body wrench; this "
                         "scenario drives the actuators (usv_simulator input_mode)")
    if settings.sensor_rate_hz:
        sensor = dataclasses.replace(sensor, rate_hz=settings.sensor_rate_hz)
    if not settings.observer and sensor.mode is not SensorMode.ODOMETRY:
        raise ParamError(f"{where}observer: the {name} sensor measures the pose "
                         "only; the law needs the observer's velocity")
    return sensor, (ObserverParams() if settings.observer else None)


def own_start(scenario: Scenario, settings: TuneSettings) -> Start:
    """The scenario's own start: its ``usv_simulator`` initial pose and velocity.

    Its disturbance is the scenario's ``disturbance_scale`` clipped into the tune's range
    (a calm tune of a file with the paper disturbance runs its own start calm too), its
    actuator lags the nominal ones.
    """
    sim = scenario.simulator
    eta0 = tuple(float(x) for x in sim.initial_pose_ned)
    x_r0 = make_reference(scenario.trajectory).sample(0.0).x_r
    lo, hi = settings.disturbance_scale
    return Start(0, eta0, tuple(float(x) for x in sim.initial_velocity),  # type: ignore[arg-type]
                 float(math.hypot(eta0[0] - x_r0[0], eta0[1] - x_r0[1])),
                 float(min(max(sim.disturbance_scale, lo), hi)), 1.0)


def sample_starts(settings: TuneSettings, count: int, seed: int, x_r0: np.ndarray,
                  first_index: int = 0) -> tuple[Start, ...]:
    """``count`` seeded starts around ``x_r0`` (world NED) with their conditions.

    Planar distance log-uniform in ``position_error_m``, direction uniform, heading error and
    body velocity uniform within their half-widths, disturbance scale uniform, actuator lag
    and sensor noise factors log-uniform within their ranges, and a sensor seed of its own.
    One generator per seed, one row of uniforms per start: start ``i`` of a seed is the same
    whatever ``count`` is.
    """
    rng = np.random.default_rng(seed)
    u = rng.random((count, 9))
    lo, hi = settings.position_error_m
    d = lo * (hi / lo) ** u[:, 0]
    direction = 2.0 * math.pi * u[:, 1]
    dpsi = settings.heading_error_rad * (2.0 * u[:, 2] - 1.0)
    nu0 = np.asarray(settings.body_velocity_max) * (2.0 * u[:, 3:6] - 1.0)
    s_lo, s_hi = settings.disturbance_scale
    scale = s_lo + (s_hi - s_lo) * u[:, 6]
    l_lo, l_hi = settings.actuator_lag_scale
    lag = l_lo * (l_hi / l_lo) ** u[:, 7]
    n_lo, n_hi = settings.sensor_noise_scale
    noise = n_lo * (n_hi / n_lo) ** u[:, 8]
    x = np.asarray(x_r0, dtype=float)
    return tuple(
        Start(first_index + i, (float(x[0] + d[i] * math.cos(direction[i])),
                  float(x[1] + d[i] * math.sin(direction[i])), float(x[2] + dpsi[i])),
              (float(nu0[i, 0]), float(nu0[i, 1]), float(nu0[i, 2])), float(d[i]),
              float(scale[i]), float(lag[i]), float(noise[i]),
              int(seed % 2**20) * 1000 + first_index + i)
        for i in range(count))
