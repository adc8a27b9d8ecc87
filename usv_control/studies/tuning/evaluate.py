"""One start's closed loop and its scores: the work unit of a tune.

A :class:`Unit` carries everything its run needs (the vessel, the law's configuration, the
start and its conditions), so it can run in any process. :func:`evaluate_start` runs it
through the same closed loops as ``usv experiment`` (the batch runner for a body-wrench
scenario, :func:`usv_control.analysis.actuated.simulate_actuated` through the allocator and
the actuator model for an actuated one; analytic reference, exact state) and scores it
(docs/tuning.md#objectives-and-constraints):

* ``settling_s``: the time from which the planar error stays within the position band and the
  heading error within the heading band, if that is at least ``hold_s`` before the end (a run
  that enters the band only in its last seconds has not shown that it stays);
* ``ratio``: ``settling_s`` over the start's minimum time. A run that settles too late (within
  the last ``hold_s``) counts with its settling time, one that never settles with
  ``duration_s + hold_s log2(1 + E)``, ``E`` the RMS over its last ``hold_s`` of the larger
  of the two errors in units of their bands (a diverged run: ``E = 1e6``): every run that
  settles in time ranks before every one that does not, and among those that do not, the
  nearer the better, so the search has a slope to follow before anything settles;
* ``total_variation``: the total variation of the commands over the run, each command
  normalised by its range (actuators: the five commands over their position range; body
  wrench: ``X, Y, N`` over twice the command limit, or per newton without one) [-];
* ``energy``: ``int tau^T tau dt`` of the wrench that acted, over the run [N^2 s];
* ``excess``: the largest command beyond its limit, as a fraction of the limit (0 within).

A run ends once it has held both bands for ``hold_s`` (:class:`SettleWatch`), or at
``duration_s``: what comes after says nothing more about the manoeuvre, and a tune's runs cost
about half. Total variation and energy are therefore those of the manoeuvre and the hold.
"""

from __future__ import annotations

import dataclasses
import math
import time
from dataclasses import dataclass

import numpy as np

from usv_control.analysis.actuated import ActuatorTrace, simulate_actuated
from usv_control.analysis.batch import LogRecorder, RunComplete, simulate_batch
from usv_control.analysis.metrics import settling_time
from usv_control.analysis.runlog import RunLog
from usv_control.analysis.sensing import simulate_sensed
from usv_control.control.allocation import AllocatorConfig
from usv_control.control.controllers import ControllerConfig
from usv_control.control.trajectories import Reference
from usv_control.estimation import ObserverParams
from usv_control.studies.tuning.spec import Start
from usv_sim.actuators import CyberShip2ActuatorParams
from usv_sim.parameters import parameter_set
from usv_sim.sensors import SensorParams

__all__ = ["SettleWatch", "Simulated", "StartScore", "Unit", "Vessel", "evaluate_start",
           "scaled_lags", "simulate_unit"]


@dataclass(frozen=True)
class Vessel:
    """What stays the same for every run of a tune.

    Attributes:
        plant_set: Parameter set of the simulated hull.
        step_s: Integration step [s].
        reference: Reference (world NED).
        control_period_s: Control period [s].
        duration_s: Simulated time of a run [s].
        hold_s: Time a settled run must have stayed in the bands at the end [s].
        position_band_m, heading_band_rad: Settling bands [m], [rad].
        actuators: Simulated actuators (None: the body wrench acts exactly).
        allocator: Allocation weights (actuated).
        allocator_actuators: Actuators the allocator believes in (default ``actuators``).
        command_limit: Per axis [N, N, N m] (inf: none).
        sensor: What the law is given of the state (None: the exact state; a body-wrench
            vessel only): :func:`usv_control.analysis.sensing.simulate_sensed`, the sensor's
            noise scaled and seeded per start.
        observer: The EKF between the sensor and the law (None: the raw measurements).
    """

    plant_set: str
    step_s: float
    reference: Reference
    control_period_s: float
    duration_s: float
    hold_s: float
    position_band_m: float
    heading_band_rad: float
    actuators: CyberShip2ActuatorParams | None = None
    allocator: AllocatorConfig | None = None
    allocator_actuators: CyberShip2ActuatorParams | None = None
    command_limit: tuple[float, float, float] = (math.inf, math.inf, math.inf)
    sensor: SensorParams | None = None
    observer: ObserverParams | None = None


@dataclass(frozen=True)
class Unit:
    """One closed-loop run of a tune: a law on a vessel from a start.

    Attributes:
        vessel: The vessel and the run settings.
        controller: The law with the trial's gains.
        start: Start and conditions.
        minimum_time_s: The start's minimum time [s] (None: none is known; the ratio is then
            the settling time in seconds).
        label: For progress lines.
    """

    vessel: Vessel
    controller: ControllerConfig
    start: Start
    minimum_time_s: float | None
    label: str = ""


@dataclass(frozen=True)
class StartScore:
    """The scores of one run (see the module docstring for the definitions).

    Attributes:
        index: The start's index.
        settled: Settled at least ``hold_s`` before the end.
        diverged: The run diverged (non-finite or runaway state or command).
        settling_s: Settling time [s] (inf if not settled).
        ratio: Settling over minimum time; for a run that never settled, the censored value
            of the module docstring.
        total_variation: Normalised total variation of the commands over the run.
        energy: ``int tau^T tau dt`` of the acting wrench over the run [N^2 s].
        excess: Largest command beyond its limit, fraction of the limit.
        wall_s: Wall time of the run [s].
        end_s: When the run ended [s] (settled and held, or its duration).
    """

    index: int
    settled: bool
    diverged: bool
    settling_s: float
    ratio: float
    total_variation: float
    energy: float
    excess: float
    wall_s: float
    end_s: float = math.nan


def scaled_lags(actuators: CyberShip2ActuatorParams, factor: float
                ) -> CyberShip2ActuatorParams:
    """``actuators`` with every servo time constant multiplied by ``factor``."""
    if factor == 1.0:
        return actuators
    return dataclasses.replace(actuators, tau_main=actuators.tau_main * factor,
                               tau_bow=actuators.tau_bow * factor,
                               tau_rudder=actuators.tau_rudder * factor)


@dataclass
class Simulated:
    """One run of a unit, before scoring.

    Attributes:
        log: The run (true state, reference, the controller's command).
        trace: The actuator trace of an actuated run (None for body wrench).
        commands: What was sent to the vessel, per control step: the actuator commands
            ``(K, 5)`` or the body wrench ``(K, 3)``.
        span: Range of each command (the total variation's normalisation).
        acting: The wrench that acted on the hull, per control step ``(K, 3)`` [N, N, N m].
        excess: Largest command beyond its limit, fraction of the limit.
        diverged: The run diverged.
    """

    log: RunLog
    trace: ActuatorTrace | None
    commands: np.ndarray
    span: np.ndarray
    acting: np.ndarray
    excess: float
    diverged: bool


class SettleWatch:
    """``stop_when`` of a run: true once the error has stayed in both bands for ``hold_s``.

    Args:
        position_band_m: Band of the planar error norm [m].
        heading_band_rad: Band of the heading error [rad].
        hold_s: Time in the bands [s].
    """

    def __init__(self, position_band_m: float, heading_band_rad: float, hold_s: float) -> None:
        self.bands = (position_band_m, heading_band_rad)
        self.hold_s = hold_s
        self.entered: float | None = None

    def __call__(self, t: float, error: np.ndarray) -> bool:
        """Whether the run can end at ``t`` with tracking error ``error`` (world NED)."""
        inside = (math.hypot(float(error[0]), float(error[1])) <= self.bands[0]
                  and abs(float(error[2])) <= self.bands[1])
        if not inside:
            self.entered = None
            return False
        if self.entered is None:
            self.entered = t
        return t - self.entered >= self.hold_s - 1e-9


class _StopWhenSettled:
    """A batch-runner recorder that ends the run when its :class:`SettleWatch` says so."""

    def __init__(self, watch: SettleWatch) -> None:
        self.watch = watch

    def __call__(self, step) -> None:
        if self.watch(step.t, step.state.error):
            raise RunComplete


def simulate_unit(unit: Unit, stop_settled: bool = True) -> Simulated:
    """Run ``unit``'s closed loop (no scoring).

    Args:
        unit: The run.
        stop_settled: End it once it has held the bands for ``hold_s`` (else it runs its
            whole duration, e.g. for a figure).
    """
    v, s = unit.vessel, unit.start
    watch = (SettleWatch(v.position_band_m, v.heading_band_rad, v.hold_s) if stop_settled
             else None)
    if v.actuators is not None:
        simulated = scaled_lags(v.actuators, s.lag_scale)
        log, trace, info = simulate_actuated(
            unit.controller, v.plant_set, v.step_s, s.disturbance_scale, s.eta0, s.nu0,
            v.reference, v.duration_s, v.control_period_s, simulated, v.allocator,
            unit.label, None, v.allocator_actuators or v.actuators, stop_when=watch)
        span = np.asarray(simulated.upper) - np.asarray(simulated.lower)
        # the allocator's commands are within the actuators' limits by construction
        return Simulated(log, trace, trace.commands, span, trace.applied, 0.0,
                         info["diverged_at_s"] is not None)
    if v.sensor is not None:
        sensor = dataclasses.replace(v.sensor, seed=s.sensor_seed,
                                     position_sigma_m=v.sensor.position_sigma_m * s.noise_scale,
                                     heading_sigma_rad=min(math.pi, v.sensor.heading_sigma_rad
                                                           * s.noise_scale))
        sensed = simulate_sensed(unit.controller, parameter_set(v.plant_set), v.step_s,
                                 s.disturbance_scale, s.eta0, s.nu0, v.reference, v.duration_s,
                                 v.control_period_s, sensor, v.observer, name=unit.label,
                                 stop_when=watch)
        log = sensed.log
        diverged = sensed.info.get("diverged_at_s") is not None
    else:
        steps = int(round(v.duration_s / v.control_period_s))
        recorder = LogRecorder(steps + 1)
        result = simulate_batch(unit.controller, parameter_set(v.plant_set), v.step_s,
                                s.disturbance_scale, np.asarray(s.eta0, float),
                                np.asarray(s.nu0, float), v.reference, v.duration_s,
                                v.control_period_s,
                                [recorder] + ([_StopWhenSettled(watch)] if watch else []),
                                None, unit.label)
        log = recorder.log(unit.label)
        diverged = result.diverged_at_s is not None and bool(np.isfinite(result.diverged_at_s))
    limit = np.asarray(v.command_limit, dtype=float)
    limited = np.isfinite(limit)
    excess = 0.0
    if limited.any() and log.tau.size:
        over = np.abs(log.tau[:, limited]) / limit[limited] - 1.0
        excess = max(0.0, float(np.nanmax(over)))
    return Simulated(log, None, log.tau, np.where(limited, 2.0 * limit, 1.0), log.tau, excess,
                     diverged)


def evaluate_start(unit: Unit) -> StartScore:
    """Run ``unit`` and score it."""
    wall0 = time.perf_counter()
    v, s = unit.vessel, unit.start
    run = simulate_unit(unit)
    log = run.log
    t = log.t
    if run.diverged or t.size < 2 or not np.isfinite(log.error).all():
        return StartScore(s.index, False, True, math.inf, _censored(unit, DIVERGED_ERROR),
                          math.inf, math.inf, run.excess, time.perf_counter() - wall0,
                          float(t[-1]) if t.size else 0.0)
    e = log.error
    ts_pos = settling_time(t, np.hypot(e[:, 0], e[:, 1]), v.position_band_m)
    ts_psi = settling_time(t, e[:, 2], v.heading_band_rad)
    ts = math.inf if ts_pos is None or ts_psi is None else max(ts_pos, ts_psi)
    settled = ts <= v.duration_s - v.hold_s
    tmin = unit.minimum_time_s
    if math.isfinite(ts):
        ratio = ts / tmin if tmin else ts
    else:
        tail = t >= t[-1] - v.hold_s
        worst = np.maximum(np.hypot(e[tail, 0], e[tail, 1]) / v.position_band_m,
                           np.abs(e[tail, 2]) / v.heading_band_rad)
        ratio = _censored(unit, float(np.sqrt(np.mean(worst**2))))
    if not settled:
        ts = math.inf
    commands = run.commands[np.isfinite(run.commands).all(axis=1)]
    variation = float((np.abs(np.diff(commands, axis=0)) / run.span).sum())
    ok = np.isfinite(run.acting).all(axis=1)
    sq = np.sum(run.acting[ok] ** 2, axis=1)
    energy = float(np.sum(0.5 * (sq[1:] + sq[:-1]) * np.diff(t[ok])))
    return StartScore(s.index, settled, False, ts, ratio, variation, energy, run.excess,
                      time.perf_counter() - wall0, float(t[-1]))


#: The error (in band units) a diverged run is scored with.
DIVERGED_ERROR = 1e6


def _censored(unit: Unit, error: float) -> float:
    """The ratio of a run that never settled, ``error`` band units off over its last hold."""
    v = unit.vessel
    score = v.duration_s + v.hold_s * math.log2(1.0 + min(error, DIVERGED_ERROR))
    tmin = unit.minimum_time_s
    return score / tmin if tmin else score
