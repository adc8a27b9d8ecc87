"""The sensing study: how each controller degrades with real measurements (docs/sensing_study.md).

From a nominal lab condition (motion capture at 50 Hz, 1 mm / 0.1 deg, 10 ms latency, the EKF
on) one factor is varied at a time: control and measurement rate, noise, latency, dropouts,
observer on/off. Every condition runs each controller on the paper's reference and
disturbance with several sensor seeds (common random numbers: the same seed gives the same
noise sample sequence in every condition that shares the rate), through
:func:`usv_control.analysis.sensing.simulate_sensed`; the ``ideal`` condition is the paper's
loop (exact state at 1 kHz), the reference for "within 1.5x of its ideal settling time".

Pure numpy: planning (:func:`plan_units`), one work unit (:func:`run_unit`, picklable for the
study executors), aggregation over seeds (:func:`summarize`) and the verdicts
(:func:`verdicts`). Report and figures are in :mod:`usv_control.analysis.sensing_report`.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from usv_control.analysis.metrics import compute_metrics, steady_window
from usv_control.analysis.sensing import seen_state_error, simulate_sensed
from usv_control.control.controllers import ControllerConfig
from usv_control.control.trajectories import Reference
from usv_control.estimation import ObserverParams
from usv_sim.parameters import parameter_set
from usv_sim.sensors import SensorParams

__all__ = ["FACTORS", "Condition", "SensingSetup", "SensingSpec", "UnitResult", "WorkUnit",
           "best_controller", "level_label", "plan_units", "run_unit", "summarize",
           "unit_cost", "verdicts"]

#: Factors in report order, with their axis label.
FACTORS: dict[str, str] = {
    "rate": "control and measurement rate [Hz]",
    "noise": "measurement noise (position sigma / heading sigma)",
    "latency": "measurement latency [ms]",
    "dropouts": "dropouts (fraction lost / outage length)",
    "observer": "state observer",
}
#: Allowed settling-time degradation against the ideal run (1.5x, docs/sensing_study.md).
SETTLING_TOLERANCE = 1.5


@dataclass(frozen=True)
class Condition:
    """One sensing condition.

    Attributes:
        key: Unique id (``nominal``, ``rate=20``...).
        factor: ``ideal``, ``nominal`` or a key of :data:`FACTORS`.
        level: Display label of the level (``20 Hz``, ``rtk_gnss``...).
        rate_hz: Control rate, and the sensor rate [Hz].
        sensor: Sensor parameters without the seed (``None``: exact state).
        observer: The EKF runs between the sensor and the controller.
    """

    key: str
    factor: str
    level: str
    rate_hz: float
    sensor: SensorParams | None
    observer: bool


@dataclass(frozen=True)
class SensingSetup:
    """What every run shares: plant, reference, disturbance, bands, observer tuning."""

    plant: str
    step_s: float
    disturbance_scale: float
    eta0: tuple[float, float, float]
    nu0: tuple[float, float, float]
    reference: Reference
    duration_s: float
    position_band_m: float
    heading_band_rad: float
    steady_window_s: float
    observer: ObserverParams
    observer_model: str
    timeout_s: float


@dataclass(frozen=True)
class SensingSpec:
    """A resolved study: setup, controllers, conditions and seeds.

    Attributes:
        levels: Per factor, the condition keys of its levels in order of degradation (the
            nominal one included at its place).
    """

    name: str
    setup: SensingSetup
    controllers: Mapping[str, ControllerConfig]
    conditions: tuple[Condition, ...]
    levels: Mapping[str, tuple[str, ...]]
    seeds: tuple[int, ...]
    quick: bool = False
    #: Controller variants (label -> base controller): run like the others, reported beside
    #: them, never ranked against the paper's controllers.
    variants: Mapping[str, str] = field(default_factory=dict)
    meta: dict = field(default_factory=dict)

    def condition(self, key: str) -> Condition:
        """The condition with ``key``."""
        for c in self.conditions:
            if c.key == key:
                return c
        raise KeyError(key)


@dataclass(frozen=True)
class WorkUnit:
    """One run: a condition, a controller and a sensor seed (everything it needs)."""

    index: int
    condition: Condition
    controller: str
    config: ControllerConfig
    seed: int
    setup: SensingSetup

    @property
    def label(self) -> str:
        """``condition / controller / seed``."""
        return f"{self.condition.key} / {self.controller} / seed {self.seed}"


@dataclass
class UnitResult:
    """Metrics of one run (JSON-ready values; None where undefined)."""

    index: int
    metrics: dict
    wall_time_s: float


def plan_units(spec: SensingSpec) -> list[WorkUnit]:
    """Every (condition, controller, seed) run; the exact-state ``ideal`` runs once."""
    units: list[WorkUnit] = []
    for cond in spec.conditions:
        seeds = spec.seeds[:1] if cond.sensor is None else spec.seeds
        for kind, config in spec.controllers.items():
            for seed in seeds:
                units.append(WorkUnit(len(units), cond, kind, config, seed, spec.setup))
    return units


def unit_cost(unit: WorkUnit) -> float:
    """Relative cost: control steps plus the integration steps (for ordering and ETA)."""
    s = unit.setup
    return s.duration_s * (unit.condition.rate_hz + 0.4 / s.step_s)


def run_unit(unit: WorkUnit) -> UnitResult:
    """Simulate one run and measure it (true-state metrics and the seen-state error)."""
    s, c = unit.setup, unit.condition
    sensor = None if c.sensor is None else dataclasses.replace(c.sensor, seed=unit.seed)
    run = simulate_sensed(unit.config, parameter_set(s.plant), s.step_s, s.disturbance_scale,
                          s.eta0, s.nu0, s.reference, s.duration_s, 1.0 / c.rate_hz, sensor,
                          s.observer if c.observer and sensor is not None else None,
                          parameter_set(s.observer_model), s.timeout_s,
                          name=unit.label)
    log = run.log
    diverged = run.info["diverged_at_s"]
    m = compute_metrics(log, s.position_band_m, s.heading_band_rad, s.steady_window_s)
    window = steady_window(log.t, s.steady_window_s)
    seen = seen_state_error(run, window)
    duration = float(log.t[-1] - log.t[0])
    tv = m["tau_total_variation"]
    metrics = {
        "settling_time_s": None if diverged is not None else m["settling_time_s"],
        "rmse_position_m": None if diverged is not None else m["rmse_position_m"],
        "rmse_heading_rad": None if diverged is not None else m["rmse_heading_rad"],
        "tau_total_variation": None if tv is None else float(np.nansum(tv)),
        "tau_total_variation_per_s": (None if tv is None or duration <= 0 else
                                      float(np.nansum(tv)) / duration),
        "control_energy": m["control_energy"],
        "max_abs_tau": m["max_abs_tau"],
        "seen_position_error_m": seen["position_m"],
        "seen_heading_error_rad": seen["heading_rad"],
        "seen_velocity_error_mps": seen["velocity_mps"],
        "seen_yaw_rate_error_radps": seen["yaw_rate_radps"],
        "diverged_at_s": diverged,
        "duration_s": duration,
        "stale_steps": run.info["stale_steps"],
        "first_state_s": run.info["first_state_s"],
        "samples": run.info.get("samples"),
        "dropped": run.info.get("dropped"),
        "rejected": run.info.get("rejected"),
    }
    return UnitResult(unit.index, metrics, run.info["wall_time_s"])


# ---------------------------------------------------------------------- aggregation

_NEVER = math.inf


def _settling(value: float | None) -> float:
    return _NEVER if value is None else float(value)


def _median(values: Sequence[float | None]) -> float | None:
    """Median of the values, None (undefined, e.g. diverged) counting as +inf."""
    xs = np.array([_NEVER if v is None else float(v) for v in values])
    if xs.size == 0:
        return None
    med = float(np.median(xs))
    return med if math.isfinite(med) else None


def summarize(spec: SensingSpec, units: Sequence[WorkUnit], results: Sequence[UnitResult]
              ) -> dict[str, dict[str, dict]]:
    """Per condition and controller: the median over seeds of each metric, and the spread.

    A settling time that never happened, or a diverged run, counts as ``+inf`` in the median
    (the median is None when at least half the seeds never settled).

    Returns:
        ``{condition_key: {controller: {"median": {...}, "min": {...}, "max": {...},
        "runs": n, "never_settled": k, "diverged": j}}}``.
    """
    grouped: dict[tuple[str, str], list[dict]] = {}
    for unit, result in zip(units, results):
        grouped.setdefault((unit.condition.key, unit.controller), []).append(result.metrics)
    keys = ("settling_time_s", "rmse_position_m", "rmse_heading_rad", "tau_total_variation",
            "tau_total_variation_per_s", "control_energy", "seen_position_error_m",
            "seen_heading_error_rad", "seen_velocity_error_mps", "seen_yaw_rate_error_radps")
    out: dict[str, dict[str, dict]] = {}
    for (cond, kind), runs in grouped.items():
        entry: dict = {"median": {}, "min": {}, "max": {}, "runs": len(runs),
                       "never_settled": sum(r["settling_time_s"] is None for r in runs),
                       "diverged": sum(r["diverged_at_s"] is not None for r in runs)}
        for key in keys:
            vals = [r[key] for r in runs]
            entry["median"][key] = _median(vals)
            finite = [float(v) for v in vals if v is not None and math.isfinite(v)]
            entry["min"][key] = min(finite) if finite else None
            entry["max"][key] = (None if len(finite) < len(vals) else max(finite)) \
                if finite else None
        out.setdefault(cond, {})[kind] = entry
    return out


def level_label(spec: SensingSpec, factor: str, key: str) -> str:
    """Display label of level ``key`` of ``factor`` (the nominal one says so)."""
    if key != "nominal":
        return spec.condition(key).level
    n = spec.condition("nominal")
    s = n.sensor
    if factor == "rate":
        text = f"{n.rate_hz:g} Hz"
    elif factor == "noise":
        text = f"{1e3 * s.position_sigma_m:g} mm / {math.degrees(s.heading_sigma_rad):.2g} deg"
    elif factor == "latency":
        text = f"{1e3 * s.latency_s:g} ms"
    elif factor == "dropouts":
        text = ("none" if s.dropout_probability == 0 else
                f"{100 * s.dropout_probability:g} %, {s.dropout_burst_s:g} s")
    else:
        text = "on" if n.observer else "off"
    return f"{text} (nominal)"


def _rank_key(entry: dict) -> tuple[float, float]:
    med = entry["median"]
    rmse = med["rmse_position_m"]
    return (_settling(med["settling_time_s"]), _NEVER if rmse is None else rmse)


def best_controller(by_controller: Mapping[str, dict], exclude=()) -> str:
    """The controller with the shortest median settling time (then the lowest steady RMSE).

    Args:
        by_controller: Summary entries by controller.
        exclude: Labels not to rank (the study's controller variants).
    """
    return min((k for k in by_controller if k not in exclude),
               key=lambda kind: _rank_key(by_controller[kind]))


def verdicts(spec: SensingSpec, summary: Mapping[str, Mapping[str, dict]],
             subject: str = "rbf_ftfosmc") -> dict[str, dict]:
    """Per factor: where ``subject`` stops being the best, and where it stays near its ideal.

    "Near": a median settling time within :data:`SETTLING_TOLERANCE` of the ideal run's.

    Returns:
        ``{factor: {"best": [(level, controller), ...], "stops_being_best_at": level or None,
        "within_tolerance": [levels], "outside_tolerance": [levels], "ideal_settling_s": x,
        "text": one line}}``.
    """
    ideal = summary.get("ideal", {}).get(subject)
    ideal_ts = None if ideal is None else ideal["median"]["settling_time_s"]
    limit = None if ideal_ts is None else SETTLING_TOLERANCE * ideal_ts
    out: dict[str, dict] = {}
    for factor, keys in spec.levels.items():
        best, within, outside = [], [], []
        stops = None
        for key in keys:
            label = level_label(spec, factor, key)
            group = summary.get(key, {})
            if subject not in group:
                continue
            winner = best_controller(group, spec.variants)
            best.append((label, winner))
            if winner != subject and stops is None:
                stops = label
            ts = group[subject]["median"]["settling_time_s"]
            (within if limit is not None and ts is not None and ts <= limit
             else outside).append(label)
        if stops is None:
            first = f"{subject} is the best at every level"
        else:
            first = f"{subject} stops being the best at {stops}"
        if limit is None:
            second = "its ideal run never settled, so no tolerance applies"
        elif not outside:
            second = (f"its settling time stays within {SETTLING_TOLERANCE:g}x its ideal "
                      f"{ideal_ts:.3g} s at every level")
        elif not within:
            second = (f"no level keeps its settling time within {SETTLING_TOLERANCE:g}x its "
                      f"ideal {ideal_ts:.3g} s")
        else:
            second = (f"within {SETTLING_TOLERANCE:g}x its ideal {ideal_ts:.3g} s only at "
                      + ", ".join(within))
        out[factor] = {"best": best, "stops_being_best_at": stops, "within_tolerance": within,
                       "outside_tolerance": outside, "ideal_settling_s": ideal_ts,
                       "text": f"{first}; {second}."}
    return out

