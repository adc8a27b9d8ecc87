"""Study scenario files: the ``usv_study`` section beside the node sections of a scenario.

A study file is a scenario file (:mod:`usv_control.config.scenario`: plant, reference,
disturbance and gains) plus a ``usv_study: ros__parameters:`` section with the study's settings
(nested keys, flattened to dotted names as ROS 2 does). :func:`load_fixed_time_study` validates
the section with one-line errors that name the file and the parameter, and resolves everything
into a :class:`usv_control.analysis.fixed_time.StudySpec` (docs/fixed_time.md).
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from usv_control.analysis.fixed_time import (
    Bands,
    StartSampling,
    StudySpec,
    SweepPoint,
    Variant,
)
from usv_control.config.nodes import make_reference
from usv_control.config.scenario import (
    ReferencePipeline,
    Scenario,
    load_scenario,
    read_scenario_yaml,
)
from usv_control.control.bounds import total_time_bound
from usv_control.control.controllers import CONTROLLER_NAMES
from usv_control.control.controllers.base import AntiWindup
from usv_control.params import ParamError, ParamSpec, build, flatten, param, take_prefix
from usv_sim.parameters import PARAMETER_SETS, VESSEL_FILE_SUFFIXES

__all__ = ["SECTION", "StudySettings", "checked_names", "checked_values",
           "load_fixed_time_study", "open_study", "study_section"]

SECTION = "usv_study"
SWEEP_GAINS = ("alpha_r", "beta_r", "alpha_s", "beta_s", "surface")  # surface: alpha_s, beta_s
SWEEP_CONTROLLERS = ("rbf_ftfosmc", "ftfosmc")


@dataclass(frozen=True)
class StudySettings:
    """Top-level settings of the fixed-time study (section ``usv_study``)."""

    seed: int = param(12, "seed of the starts", 0, 2.0**63)
    horizon_s: float = param(40.0, "simulated time of each run [s]", 0.0, 1e5, open_low=True)
    chunk: int = param(250, "largest number of vessels in one work unit", 1, 1e6)
    exact: bool = param(False, "batch arithmetic bit for bit as single runs (slower)")
    position_error_m: tuple[float, float] = param(
        (0.01, 100.0), "[min, max] of the log-uniform initial planar error [m]", 0.0, 1e6,
        open_low=True)
    heading_error_rad: float = param(math.pi, "half-width of the uniform heading error [rad]",
                                     0.0, math.pi)
    body_velocity_max: tuple[float, float, float] = param(
        (0.5, 0.5, 0.5), "half-widths of the uniform initial u, v [m/s], r [rad/s]", 0.0, 10.0)
    surface_band: float = param(0.05, "reaching band eps of the sliding variable", 0.0, 1e3,
                                open_low=True)


_VARIANT_KEYS = {
    "starts": ParamSpec("starts", 1000, "starts per controller", 1, 1e7),
    "horizon_s": ParamSpec("horizon_s", 40.0, "simulated time [s]", 0.0, 1e5, open_low=True),
    "plant": ParamSpec("plant", "B_completed", "simulated plant",
                       choices=tuple(PARAMETER_SETS),
                      file_suffixes=VESSEL_FILE_SUFFIXES),
    "nominal_model": ParamSpec("nominal_model", "B_completed", "controllers' model",
                               choices=tuple(PARAMETER_SETS),
                      file_suffixes=VESSEL_FILE_SUFFIXES),
    "disturbance_scale": ParamSpec("disturbance_scale", 1.0, "factor on eq. 48", 0.0, 100.0),
    "saturation": ParamSpec("saturation", (0.0, 0.0, 0.0), "limits [N, N, N m]", 0.0, 1e6,
                            length=3),
    "description": ParamSpec("description", "x", "one line for the report"),
    "actuators": ParamSpec("actuators", False, "run through the thrust allocator and the "
                           "actuator model (usv_simulator actuators.*, usv_allocator)"),
    "control_rate_hz": ParamSpec("control_rate_hz", 0.0, "control rate [Hz] (0: "
                                 "usv_controller.rate_hz)", 0.0, 1e5),
    "anti_windup": ParamSpec("anti_windup", "none", "controllers' anti-windup mode",
                             choices=tuple(m.value for m in AntiWindup)),
    "chunk": ParamSpec("chunk", 0, "starts per work unit (0: usv_study.chunk)", 0, 1e6),
    "controller_file": ParamSpec("controller_file", "x", "the controllers' settings from the "
                                 "usv_controller section of this scenario file (relative to "
                                 "the study file), e.g. a vessel's working settings"),
    "controllers": None,  # a list of names, checked by checked_names
}
_SWEEP_KEYS = {
    "controller": ParamSpec("controller", "rbf_ftfosmc", "swept controller",
                            choices=SWEEP_CONTROLLERS),
    "factors": ParamSpec("factors", (0.316, 3.16), "multiples of the scenario gain", 0.0,
                         1e3, open_low=True),
    "starts": ParamSpec("starts", 100, "starts per point", 0, 1e7),
    "horizon_s": ParamSpec("horizon_s", 25.0, "shortest simulated time of a point [s]", 0.0,
                           1e5, open_low=True),
    "horizon_factor": ParamSpec("horizon_factor", 1.25, "a point runs at least this many "
                                "times its eq. 24 bound", 1.0, 100.0),
}
_QUICK_KEYS = {
    "starts": ParamSpec("starts", 3, "starts per controller and variant", 1, 1e4),
    "horizon_s": ParamSpec("horizon_s", 4.0, "simulated time of every run [s]", 0.0, 1e5,
                           open_low=True),
    "chunk": ParamSpec("chunk", 2, "vessels per work unit", 1, 1e6),
    "sweep_starts": ParamSpec("sweep_starts", 2, "starts per sweep point", 0, 1e4),
    "sweep_factors": ParamSpec("sweep_factors", (3.16,), "sweep factors", 0.0, 1e3,
                               open_low=True),
    "actuated_chunk": ParamSpec("actuated_chunk", 2, "starts per work unit of an actuated "
                                "variant", 1, 1e6),
}


def study_section(path: str | Path, section: str = SECTION) -> dict[str, Any]:
    """The flattened ``section: ros__parameters:`` of a scenario file (``{}`` if absent)."""
    path = Path(path)
    doc = read_scenario_yaml(path)
    block = (doc or {}).get(section) if isinstance(doc, Mapping) else None
    if block is None:
        return {}
    if not isinstance(block, Mapping) or set(block) != {"ros__parameters"} or \
            not isinstance(block["ros__parameters"], Mapping):
        raise ParamError(f"{path}: section {section} must be a mapping with only "
                         "ros__parameters")
    return flatten(block["ros__parameters"])


def checked_values(specs: Mapping[str, ParamSpec], values: Mapping[str, Any], where: str
                   ) -> dict[str, Any]:
    """``values`` validated by ``specs`` (ParamError at ``where`` on an unknown key or value)."""
    out = {}
    for key, value in values.items():
        spec = specs.get(key)
        if spec is None:
            raise ParamError(f"{where}{key}: unknown parameter; valid: " + ", ".join(specs))
        out[key] = spec.validate(value, where)
    return out


def checked_names(value: Any, valid: tuple[str, ...], where: str) -> tuple[str, ...]:
    """``value``: a non-empty list of distinct names from ``valid`` (else ParamError)."""
    if isinstance(value, str) or not isinstance(value, (list, tuple)) or not value:
        raise ParamError(f"{where}: expected a non-empty list of " + ", ".join(valid))
    for name in value:
        if name not in valid:
            raise ParamError(f"{where}: {name!r} is not one of " + ", ".join(valid))
    if len(set(value)) != len(value):
        raise ParamError(f"{where}: a name is listed twice")
    return tuple(value)


def _variants(scenario: Scenario, raw: Mapping[str, Any], controllers: tuple[str, ...],
              horizon_s: float, where: str) -> list[Variant]:
    by_name: dict[str, dict[str, Any]] = {}
    for key, value in raw.items():
        name, _, field = key.partition(".")
        if not field:
            raise ParamError(f"{where}variants.{key}: expected a mapping of settings "
                             "(starts, horizon_s, plant, nominal_model, disturbance_scale, "
                             "saturation, controllers, description, actuators, "
                             "control_rate_hz, anti_windup, chunk, controller_file)")
        by_name.setdefault(name, {})[field] = value
    if not by_name:
        raise ParamError(f"{where}variants: give at least one variant (the first is the "
                         "primary one)")
    sim = scenario.simulator
    out = []
    for name, fields in by_name.items():
        kinds = controllers
        if "controllers" in fields:
            kinds = checked_names(fields.pop("controllers"), controllers,
                           f"{where}variants.{name}.controllers")
        v = checked_values(_VARIANT_KEYS, fields, f"{where}variants.{name}.")
        laws = scenario  # whose usv_controller section the variant's controllers take
        if "controller_file" in v:
            source = Path(scenario.source or ".").parent / v["controller_file"]
            try:
                laws = load_scenario(source)
            except ParamError as exc:
                raise ParamError(f"{where}variants.{name}.controller_file: {exc}") from None
        saturation = tuple(v.get("saturation", laws.controller("rbf_ftfosmc")
                                 .common.saturation))
        overrides: dict[str, Any] = {"saturation": list(saturation)}
        if "nominal_model" in v:
            overrides["nominal_model"] = v["nominal_model"]
        if "anti_windup" in v:
            overrides["anti_windup"] = v["anti_windup"]
        configs = {kind: laws.controller(kind, overrides) for kind in kinds}
        plant = v.get("plant", sim.parameter_set)
        scale = v.get("disturbance_scale", sim.disturbance_scale)
        nominal = configs[kinds[0]].nominal_model
        actuated = _actuated(scenario, v, f"{where}variants.{name}.")
        text = v.get("description") or (
            f"plant {plant}, nominal {nominal}, disturbance x{scale:g}, "
            + ("unsaturated" if not any(saturation) else
               "|tau| <= [" + ", ".join(f"{x:g}" for x in saturation) + "]")
            + (", CyberShip II actuators" if actuated else ""))
        out.append(Variant(name=name, description=text, plant=plant, disturbance_scale=scale,
                           controllers=configs, starts=v.get("starts", 1000),
                           horizon_s=v.get("horizon_s", horizon_s),
                           saturation=saturation,  # type: ignore[arg-type]
                           chunk=int(v.get("chunk", 0)),
                           anti_windup=configs[kinds[0]].common.anti_windup.value,
                           **actuated))
    if out[0].saturated:
        raise ParamError(f"{where}variants.{out[0].name}: the first (primary) variant must be "
                         "unsaturated")
    if tuple(out[0].controllers) != controllers:
        raise ParamError(f"{where}variants.{out[0].name}.controllers: the primary variant runs "
                         "every controller of usv_study.controllers")
    return out


def _actuated(scenario: Scenario, v: Mapping[str, Any], where: str) -> dict[str, Any]:
    """The actuated fields of a :class:`Variant` (``{}`` unless ``actuators: true``).

    The actuator set is the study file's ``usv_simulator: actuators.*`` (the CyberShip II
    defaults of docs/actuators.md unless set), the allocation weights and the allocator's
    actuator set those of its ``usv_allocator`` section (the allocator's defaults without
    one); the capability is :func:`usv_control.analysis.actuated.capability` at rest.
    """
    rate = float(v.get("control_rate_hz", 0.0))
    period = 1.0 / rate if rate > 0 else 1.0 / scenario.controller_node.rate_hz
    step = scenario.simulator.step_s
    if not math.isclose(round(period / step) * step, period, rel_tol=1e-9, abs_tol=1e-12):
        raise ParamError(f"{where}control_rate_hz: the period {period:g} s is not a multiple "
                         f"of usv_simulator.step_s {step:g} s")
    if not v.get("actuators", False):
        if "anti_windup" in v:
            raise ParamError(f"{where}anti_windup: only for a variant with actuators: true")
        return {"control_period_s": period} if rate > 0 else {}
    from usv_control.analysis.actuated import capability  # numpy and the QP only

    weights, believed = ((scenario.allocator[1], scenario.allocator[2])
                         if scenario.allocator is not None else (None, None))
    actuators = scenario.simulator_actuators
    cap = capability(actuators)
    return {"actuators": actuators, "allocator": weights, "allocator_actuators": believed,
            "capability": tuple(float(x) for x in cap), "control_period_s": period}


def _sweep(scenario: Scenario, raw: Mapping[str, Any], factors_override: tuple | None,
           horizon_override: float | None, primary: Variant,
           where: str) -> tuple[str, list[SweepPoint], int, float]:
    gains = raw.pop("gains", SWEEP_GAINS if raw else ())
    v = checked_values(_SWEEP_KEYS, raw, f"{where}sweep.")
    if not raw:
        return "rbf_ftfosmc", [], 0, 25.0
    gains = checked_names(gains, SWEEP_GAINS, f"{where}sweep.gains")
    kind = v.get("controller", "rbf_ftfosmc")
    factors = factors_override if factors_override is not None else v.get("factors",
                                                                           (0.316, 3.16))
    base = primary.controllers.get(kind) or scenario.controller(kind)
    shortest = float(v.get("horizon_s", 25.0))
    factor_h = float(v.get("horizon_factor", 1.25))

    def horizon(config: Any) -> float:
        if horizon_override is not None:
            return horizon_override
        bound = total_time_bound(config.ftfosmc)["total"]
        return float(max(shortest, math.ceil(factor_h * bound)))

    points = [SweepPoint("nominal", "", 1.0, base, horizon_s=horizon(base))]
    for gain in gains:
        for factor in factors:
            if factor == 1.0:
                continue
            names = ("alpha_s", "beta_s") if gain == "surface" else (gain,)
            scaled = {n: getattr(base.ftfosmc, n) * factor for n in names}
            try:
                gains_new = dataclasses.replace(base.ftfosmc, **scaled)
            except ValueError as exc:
                raise ParamError(f"{where}sweep.factors: {gain} x {factor:g}: {exc}") from None
            config = base.with_section("ftfosmc", gains_new)
            points.append(SweepPoint(f"{gain} x{factor:.3g}", gain, float(factor), config,
                                     scaled[names[0]], horizon(config)))
    return kind, points, int(v.get("starts", 100)), shortest


def open_study(path: Path) -> tuple[Scenario, dict[str, Any], tuple[str, ...], str]:
    """The common start of a study file: its scenario, ``usv_study`` values and controllers.

    Returns:
        ``(scenario, values, controllers, where)``: the loaded scenario, the flattened
        ``usv_study`` section without ``controllers``, the validated controller list (default
        all) and the error prefix ``"<path>: usv_study."``.

    Raises:
        ParamError: No section, a bad controller name, or a reference pipeline other than
            ``analytic`` (a study samples the reference itself).
    """
    scenario = load_scenario(path)
    where = f"{path}: {SECTION}."
    values = study_section(path)
    if not values:
        raise ParamError(f"{path}: no {SECTION} section (the study's settings)")
    controllers = checked_names(values.pop("controllers", list(CONTROLLER_NAMES)), CONTROLLER_NAMES,
                         f"{where}controllers")
    if scenario.experiment.reference_pipeline is not ReferencePipeline.ANALYTIC:
        raise ParamError(f"{path}: usv_experiment.reference_pipeline: the study needs the "
                         "analytic reference")
    return scenario, values, controllers, where


def load_fixed_time_study(path: str | Path, quick: bool = False) -> StudySpec:
    """Parse and validate a fixed-time study file into a :class:`StudySpec`.

    Args:
        path: Scenario file with a ``usv_study`` section.
        quick: Apply the section's ``quick.*`` settings (few starts, short horizon, small
            work units) to every variant and the sweep.

    Raises:
        ParamError: One line naming the file and the parameter.
    """
    path = Path(path)
    scenario, values, controllers, where = open_study(path)
    raw_variants = take_prefix(values, "variants")
    raw_sweep = take_prefix(values, "sweep")
    raw_quick = checked_values(_QUICK_KEYS, take_prefix(values, "quick"), f"{where}quick.")
    settings = build(StudySettings, values, where=where)
    lo, hi = settings.position_error_m
    if lo > hi:
        raise ParamError(f"{where}position_error_m: min {lo:g} > max {hi:g}")
    variants = _variants(scenario, raw_variants, controllers, settings.horizon_s, where)
    factors = tuple(raw_quick.get("sweep_factors", (3.16,))) if quick else None
    quick_horizon = float(raw_quick.get("horizon_s", 4.0)) if quick else None
    kind, sweep, sweep_starts, sweep_horizon = _sweep(scenario, raw_sweep, factors,
                                                      quick_horizon, variants[0], where)
    chunk = settings.chunk
    if quick:
        starts = int(raw_quick.get("starts", 3))
        horizon = float(raw_quick.get("horizon_s", 4.0))
        actuated_chunk = int(raw_quick.get("actuated_chunk", 2))
        variants = [dataclasses.replace(v, starts=starts, horizon_s=horizon,
                                        chunk=actuated_chunk if v.actuated else v.chunk)
                    for v in variants]
        sweep_starts = int(raw_quick.get("sweep_starts", 2))
        sweep_horizon = horizon
        chunk = int(raw_quick.get("chunk", 2))
    if sweep_starts == 0:
        sweep = []
    exp = scenario.experiment
    return StudySpec(
        name=scenario.name, seed=settings.seed,
        sampling=StartSampling(settings.position_error_m, settings.heading_error_rad,
                               settings.body_velocity_max),
        bands=Bands(exp.position_band_m, exp.heading_band_rad, settings.surface_band),
        reference=make_reference(scenario.trajectory),
        control_period_s=1.0 / scenario.controller_node.rate_hz,
        step_s=scenario.simulator.step_s, variants=tuple(variants), sweep=tuple(sweep),
        sweep_kind=kind, sweep_starts=sweep_starts, sweep_horizon_s=sweep_horizon,
        chunk=chunk, exact=settings.exact, quick=quick,
        meta={"source": str(path), "controllers": list(controllers)})
