"""Sensing study files: a scenario plus ``usv_observer`` and ``usv_study`` sections.

The scenario sections give the plant, reference, disturbance, gains and settling bands (as in
``paper.yaml``), ``usv_observer`` the filter tuning and timeout the ``usv_observer`` node would
run with, and ``usv_study`` the nominal condition and the levels of each factor (flattened to
dotted names as ROS 2 does). :func:`load_sensing_study` validates everything with one-line
errors naming the file and the parameter and resolves it into a
:class:`usv_control.analysis.sensing_study.SensingSpec` (docs/sensing_study.md).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from usv_control.analysis.sensing_study import Condition, SensingSetup, SensingSpec
from usv_control.config.nodes import (
    EKF_PREFIX,
    ObserverNodeConfig,
    make_reference,
    observer_param_specs,
)
from usv_control.config.study import checked_names, checked_values, open_study, study_section
from usv_control.control.controllers import CONTROLLER_NAMES
from usv_control.estimation import ObserverParams
from usv_control.params import ParamError, ParamSpec, build, param, take_prefix
from usv_sim.sensors import SENSOR_PRESETS, SensorMode, sensor_preset

__all__ = ["NominalSettings", "load_sensing_study"]


@dataclass(frozen=True)
class NominalSettings:
    """The nominal condition (``usv_study.nominal.*``)."""

    rate_hz: float = param(50.0, "control and measurement rate [Hz]", 1.0, 1000.0)
    preset: str = param("lab_mocap", "sensor preset of the nominal condition (docs/sensing.md)")
    latency_s: float = param(0.01, "measurement latency [s]", 0.0, 5.0)
    observer: bool = param(True, "the EKF between the sensor and the controller")
    raw_velocity_sigma: tuple[float, float] = param(
        (0.005, 0.005), "without the observer the sensor also measures body velocity with "
        "these sigmas [m/s on u and v, rad/s on r]", 0.0, 10.0)


_QUICK_KEYS = {
    "duration_s": ParamSpec("duration_s", 4.0, "simulated time of each run [s]", 0.0, 1e5,
                            open_low=True),
    "controllers": None,
    "levels": ParamSpec("levels", 2, "levels kept per factor (the nominal and the last ones)",
                        1, 100),
}
_TOP_KEYS = {
    "duration_s": ParamSpec("duration_s", 63.0, "simulated time of each run [s]", 0.0, 1e5,
                            open_low=True),
    "rate_hz": ParamSpec("rate_hz", (1000.0, 100.0, 50.0, 20.0, 10.0), "rate levels [Hz]",
                         1.0, 1000.0),
    "latency_s": ParamSpec("latency_s", (0.0, 0.01, 0.05, 0.1), "latency levels [s]", 0.0,
                           5.0),
    "observer": None,
}


def _seeds(values: Any, where: str) -> tuple[int, ...]:
    """Sensor seeds: a non-empty list of distinct integers in [0, 2^31 - 1]."""
    values = _sequence(values)
    ok = all(isinstance(v, int) and not isinstance(v, bool) and 0 <= v < 2**31
             for v in values)
    if not values or not ok or len(set(values)) != len(values):
        raise ParamError(f"{where}: invalid value {list(values)!r}; expected a list of "
                         "distinct integers in [0, 2147483647]")
    return tuple(int(v) for v in values)


def _named_levels(raw: Mapping[str, Any], what: str, units: str, where: str
                  ) -> list[tuple[str, tuple[float, float]]]:
    """``name: [a, b]`` pairs in file order (``noise.*`` and ``dropouts.*``)."""
    out = []
    for name, value in raw.items():
        if "." in name:
            raise ParamError(f"{where}{what}.{name}: expected {what}.NAME: [a, b]")
        spec = ParamSpec(f"{what}.{name}", (0.0, 0.0), units, 0.0, 60.0, length=2)
        out.append((name, spec.validate(value, where)))
    if not out:
        raise ParamError(f"{where}{what}: give at least one level ({units})")
    return out


def _sequence(value: Any) -> tuple:
    """Scalars written in YAML are accepted where a list is expected (ROS 2 would refuse)."""
    return value if isinstance(value, (list, tuple)) else (value,)


def load_sensing_study(path: str | Path, quick: bool = False) -> SensingSpec:
    """Parse and validate a sensing study file into a :class:`SensingSpec`.

    Args:
        path: Scenario file with ``usv_observer`` and ``usv_study`` sections.
        quick: Apply ``usv_study.quick.*`` (short runs, one seed, two levels per factor).

    Raises:
        ParamError: One line naming the file and the parameter.
    """
    path = Path(path)
    scenario, values, controllers, where = open_study(path)
    raw_variants = take_prefix(values, "controller_variants")
    nominal = build(NominalSettings, take_prefix(values, "nominal"), where=where + "nominal.")
    noise = _named_levels(take_prefix(values, "noise"), "noise",
                          "[position sigma m, heading sigma rad]", where)
    dropouts = _named_levels(take_prefix(values, "dropouts"), "dropouts",
                             "[fraction lost, outage length s]", where)
    raw_quick = take_prefix(values, "quick")
    quick_controllers = raw_quick.pop("controllers", None)
    quick_seeds = raw_quick.pop("seeds", [1])
    seeds = _seeds(values.pop("seeds", [1, 2, 3]), where + "seeds")
    quick_values = checked_values(_QUICK_KEYS, raw_quick, f"{where}quick.")
    observer_levels = values.pop("observer", [True, False])
    top = checked_values(_TOP_KEYS, values, where)
    observer_levels = tuple(_sequence(observer_levels))
    if not all(isinstance(v, bool) for v in observer_levels) or not observer_levels:
        raise ParamError(f"{where}observer: expected a list of true/false")
    for frac, _burst in (pair for _, pair in dropouts):
        if frac >= 1.0:
            raise ParamError(f"{where}dropouts: a fraction lost must be < 1, got {frac:g}")
    duration = float(top.get("duration_s", scenario.experiment.duration_s))
    rates = tuple(top.get("rate_hz", _TOP_KEYS["rate_hz"].default))
    latencies = tuple(top.get("latency_s", _TOP_KEYS["latency_s"].default))

    # the observer node's section: filter tuning, nominal model, timeout
    obs_values = _observer_section(path)
    ekf = build(ObserverParams, {k[len(EKF_PREFIX):]: v for k, v in obs_values.items()
                                 if k.startswith(EKF_PREFIX)}, prefix=EKF_PREFIX,
                where=f"{path}: usv_observer.")
    node = build(ObserverNodeConfig, {k: v for k, v in obs_values.items()
                                      if not k.startswith(EKF_PREFIX)
                                      and k != "nominal_model"},
                 where=f"{path}: usv_observer.")
    observer_model = obs_values.get("nominal_model", "B_completed")

    if nominal.preset not in SENSOR_PRESETS:
        raise ParamError(f"{where}nominal.preset: {nominal.preset!r} is not one of "
                         + ", ".join(SENSOR_PRESETS))
    base = sensor_preset(nominal.preset, rate_hz=nominal.rate_hz, latency_s=nominal.latency_s)
    vel_sigma = nominal.raw_velocity_sigma

    def sensor_for(rate: float, observer: bool, **changes: Any):
        s = dataclasses.replace(base, rate_hz=rate, **changes)
        if not observer:  # the raw measurements must carry a velocity
            s = dataclasses.replace(s, mode=SensorMode.ODOMETRY, velocity_sigma_mps=vel_sigma[0],
                                    yaw_rate_sigma_radps=vel_sigma[1])
        return s

    conditions: dict[str, Condition] = {}
    levels: dict[str, list[str]] = {}

    def add(factor: str, level: str, sensor, rate: float, observer: bool) -> None:
        """Add a condition; one equal to the nominal condition is the nominal one."""
        nominal_cond = conditions["nominal"]
        if (sensor == nominal_cond.sensor and rate == nominal_cond.rate_hz
                and observer == nominal_cond.observer):
            key = "nominal"
        else:
            key = f"{factor}={level}"
            conditions[key] = Condition(key, factor, level, rate, sensor, observer)
        levels.setdefault(factor, []).append(key)

    conditions["ideal"] = Condition("ideal", "ideal", "exact state at 1 kHz", 1000.0, None,
                                    True)
    conditions["nominal"] = Condition("nominal", "nominal", "nominal", nominal.rate_hz,
                                      sensor_for(nominal.rate_hz, nominal.observer),
                                      nominal.observer)
    try:
        for rate in rates:
            add("rate", f"{rate:g} Hz", sensor_for(rate, nominal.observer), rate,
                nominal.observer)
        for name, (sp, sh) in noise:
            add("noise", name, sensor_for(nominal.rate_hz, nominal.observer,
                                          position_sigma_m=sp, heading_sigma_rad=sh),
                nominal.rate_hz, nominal.observer)
        for lat in latencies:
            add("latency", f"{1e3 * lat:g} ms", sensor_for(nominal.rate_hz, nominal.observer,
                                                           latency_s=lat),
                nominal.rate_hz, nominal.observer)
        for name, (frac, burst) in dropouts:
            add("dropouts", name, sensor_for(nominal.rate_hz, nominal.observer,
                                             dropout_probability=frac, dropout_burst_s=burst),
                nominal.rate_hz, nominal.observer)
        for on in observer_levels:
            add("observer", "on" if on else "off", sensor_for(nominal.rate_hz, on),
                nominal.rate_hz, on)
    except ValueError as exc:
        raise ParamError(f"{where.rstrip('.')}: {exc}") from None
    for rate in rates:
        if abs(1.0 / rate / scenario.simulator.step_s - round(1.0 / rate / scenario.simulator
                                                               .step_s)) > 1e-6:
            raise ParamError(f"{where}rate_hz: {rate:g} Hz is not a whole number of simulator "
                             f"steps of {scenario.simulator.step_s:g} s")
    configs = {kind: scenario.controller(kind) for kind in controllers}
    variants = _controller_variants(scenario, raw_variants, controllers, where)
    if quick:
        kinds = (checked_names(quick_controllers, controllers, f"{where}quick.controllers")
                 if quick_controllers is not None else controllers[:2])
        configs = {k: configs[k] for k in kinds}
        variants = {k: v for k, v in variants.items() if v[0] in kinds}
        duration = float(quick_values.get("duration_s", 4.0))
        seeds = _seeds(quick_seeds, where + "quick.seeds")
        keep = int(quick_values.get("levels", 2))
        levels = {f: _quick_levels(keys, keep) for f, keys in levels.items()}
        used = {"ideal", "nominal"} | {k for keys in levels.values() for k in keys}
        conditions = {k: c for k, c in conditions.items() if k in used}
    configs.update({name: config for name, (_, config) in variants.items()})
    sim = scenario.simulator
    exp = scenario.experiment
    setup = SensingSetup(
        plant=sim.parameter_set, step_s=sim.step_s, disturbance_scale=sim.disturbance_scale,
        eta0=tuple(sim.initial_pose_ned), nu0=tuple(sim.initial_velocity),
        reference=make_reference(scenario.trajectory), duration_s=duration,
        position_band_m=exp.position_band_m, heading_band_rad=exp.heading_band_rad,
        steady_window_s=min(exp.steady_window_s, 0.5 * duration), observer=ekf,
        observer_model=observer_model, timeout_s=node.measurement_timeout_s)
    return SensingSpec(name=scenario.name, setup=setup, controllers=configs,
                       conditions=tuple(conditions.values()),
                       levels={f: tuple(keys) for f, keys in levels.items()}, seeds=seeds,
                       quick=quick, variants={n: kind for n, (kind, _) in variants.items()},
                       meta={"source": str(path), "nominal": {
                           "rate_hz": nominal.rate_hz, "preset": nominal.preset,
                           "latency_s": nominal.latency_s, "observer": nominal.observer,
                           "sensor": _sensor_text(conditions["nominal"].sensor)}})


def _controller_variants(scenario, raw: Mapping[str, Any], controllers: tuple[str, ...],
                         where: str) -> dict[str, tuple[str, Any]]:
    """``controller_variants.NAME.controller: KIND`` plus ``usv_controller`` overrides.

    Returns ``{name: (kind, ControllerConfig)}`` in file order.
    """
    by_name: dict[str, dict[str, Any]] = {}
    for key, value in raw.items():
        name, _, rest = key.partition(".")
        if not rest:
            raise ParamError(f"{where}controller_variants.{key}: expected a mapping with "
                             "controller and usv_controller parameters")
        by_name.setdefault(name, {})[rest] = value
    out = {}
    for name, fields in by_name.items():
        label = f"{where}controller_variants.{name}"
        if name in CONTROLLER_NAMES:
            raise ParamError(f"{label}: a variant needs a name of its own")
        kind = fields.pop("controller", None)
        if kind not in controllers:
            raise ParamError(f"{label}.controller: expected one of " + ", ".join(controllers))
        if not fields:
            raise ParamError(f"{label}: give the usv_controller parameters it changes")
        out[name] = (kind, scenario.controller(kind, fields))
    return out


def _quick_levels(keys: list[str], keep: int) -> tuple[str, ...]:
    """The nominal level and the most degraded ones, ``keep`` in all, in order."""
    if len(keys) <= keep:
        return tuple(keys)
    chosen = {len(keys) - 1 - i for i in range(keep)}
    if "nominal" in keys:
        chosen = {keys.index("nominal")} | set(sorted(chosen, reverse=True)[:keep - 1])
    return tuple(keys[i] for i in sorted(chosen))


def _sensor_text(s) -> str:
    return (f"{s.mode.value} at {s.rate_hz:g} Hz, position sigma {1e3 * s.position_sigma_m:g} mm, "
            f"heading sigma {s.heading_sigma_rad:.4g} rad, latency {1e3 * s.latency_s:g} ms "
            f"+ jitter up to {1e3 * s.jitter_s:g} ms")


def _observer_section(path: Path) -> dict[str, Any]:
    """The flattened ``usv_observer`` section, checked against the node's declarations."""
    values = study_section(path, "usv_observer")
    specs = {s.name: s for s in observer_param_specs()}
    for key, value in values.items():
        if key in ("use_sim_time",):
            continue
        spec = specs.get(key)
        if spec is None:
            raise ParamError(f"{path}: usv_observer.{key}: unknown parameter; valid: "
                             + ", ".join(sorted(specs)))
        spec.validate(value, f"{path}: usv_observer.")
    return {k: v for k, v in values.items() if k != "use_sim_time"}
