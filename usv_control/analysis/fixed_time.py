"""Monte Carlo study of the fixed-time claim: starts, work units, settling times, verdicts.

Pure computation (docs/fixed_time.md); the ``usv study fixed-time`` app only wires the command
line, the executor, the progress lines and the files.

* :func:`sample_starts` draws the initial conditions from a seed: planar error log-uniform over
  ``[d_min, d_max]`` in a uniform random direction, heading error uniform in ``±psi_max``, body
  velocity uniform in ``±nu_max`` per component. Start ``i`` depends on the seed and ``i`` only,
  so the first ``n`` starts of a larger draw are the same starts.
* :func:`plan_units` cuts every (variant or sweep point, controller) into :class:`WorkUnit` of at
  most ``chunk`` vessels, each carrying its own slice of the starts; :func:`run_unit` simulates
  one unit as a batch (:func:`usv_control.analysis.batch.simulate_batch`) and returns a
  :class:`UnitResult`. Units are independent and pure, so any executor gives the same numbers.
* A variant with ``actuated`` runs each start alone through the thrust allocator and the
  CyberShip II actuator model (:func:`usv_control.analysis.actuated.simulate_actuated`, a QP
  per control step, so no batch); its units hold a few starts each, so that every worker is
  used, and its settling times are measured from the logged run by the same rule. An actuated
  variant also has minimum-time units (:attr:`WorkUnit.minimum_time`): the time-optimal
  manoeuvre of each of its starts (:func:`usv_control.analysis.minimum_time.minimum_time_actuated`,
  one optimal control problem per start), the denominator of its settling ratios.
* :func:`collect` joins the unit results per group, :func:`summarize_times` and
  :func:`per_decade` reduce them, and the ``*_verdict`` functions turn them into verdicts.

Conventions: times in seconds; a settling or reaching time is ``+inf`` for a run that had not
settled at the horizon (censored: reported as "> horizon", never dropped) and NaN for a run that
diverged (excluded from every statistic, counted apart with its time). Positions world NED [m],
headings [rad], body velocities FRD [m/s, m/s, rad/s].
"""

from __future__ import annotations

import math
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from usv_control.analysis.batch import BatchStep, simulate_batch
from usv_control.analysis.report import NOT_SUPPORTED, NOT_TESTABLE, PARTLY, SUPPORTED
from usv_control.control.allocation import AllocatorConfig
from usv_control.control.bounds import reaching_time_bound, total_time_bound
from usv_control.control.controllers import ControllerConfig
from usv_control.control.trajectories import Reference
from usv_control.control.vessel_bounds import max_accelerations, minimum_time_s
from usv_sim.actuators import CyberShip2ActuatorParams
from usv_sim.cybership2 import CyberShip2
from usv_sim.parameters import parameter_set

__all__ = [
    "Bands", "GroupResult", "MinimumTimes", "StartSampling", "Starts", "StudySpec",
    "SweepPoint", "TimeSummary", "UnitResult", "Variant", "Verdict", "WorkUnit", "collect",
    "decade_edges",
    "fixed_time_verdict", "group_minimum_time_s", "max_accelerations", "minimum_time_s",
    "per_decade", "plan_units", "plant_accelerations", "reaching_bound_s", "reaching_verdict",
    "run_unit",
    "sample_starts", "saturation_verdict", "scaling_verdict", "slope_per_decade",
    "summarize_times", "sweep_verdict", "unit_cost",
]

#: Wall time of one control step of a batch: ``STEP_COST_S`` plus, per vessel,
#: ``VESSEL_COST_S[kind]`` [s] (measured on an idle core; used for the ETA and the order of
#: submission only, never for a number of the study).
STEP_COST_S = 2.1e-4
VESSEL_COST_S = {"rbf_ftfosmc": 2.1e-6, "ftfosmc": 1.9e-6, "afntsmc": 0.6e-6, "nftsmc": 0.55e-6}
#: Wall time of one actuated run per control step: ``ACTUATED_STEP_COST_S`` (law, allocator
#: QP) plus ``ACTUATED_SUBSTEP_COST_S`` per plant step within it [s] (idle core; ETA only).
ACTUATED_STEP_COST_S = 4.5e-4
ACTUATED_SUBSTEP_COST_S = 5.5e-5
#: Wall time of one start's time-optimal manoeuvre [s], and of a quick plan's (which solves
#: none: the box bound only) (idle core; ETA and order only).
MINIMUM_TIME_COST_S = 25.0
MINIMUM_TIME_QUICK_COST_S = 0.05
#: The time-optimal manoeuvre of a start is sought up to ``max(horizon, this)`` [s].
MINIMUM_TIME_FLOOR_S = 10.0
#: The status of a quick plan's minimum times (none is computed).
QUICK_MINIMUM_TIME_STATUS = "not solved: a --quick plan computes no time-optimal manoeuvre"


# ---------------------------------------------------------------------------------------------
# starts


@dataclass(frozen=True)
class StartSampling:
    """Distribution of the initial conditions around the reference's start ``x_r(0)``.

    Attributes:
        position_error_m: ``(d_min, d_max)`` of the log-uniform planar error [m].
        heading_error_rad: Half-width of the uniform heading error [rad].
        body_velocity_max: Half-widths of the uniform ``u, v, r`` [m/s, m/s, rad/s].
    """

    position_error_m: tuple[float, float] = (0.01, 100.0)
    heading_error_rad: float = math.pi
    body_velocity_max: tuple[float, float, float] = (0.5, 0.5, 0.5)

    def __post_init__(self) -> None:
        lo, hi = self.position_error_m
        if not 0.0 < lo <= hi:
            raise ValueError(f"position_error_m must satisfy 0 < min <= max, got {lo}, {hi}")


@dataclass(frozen=True)
class Starts:
    """Initial conditions of ``n`` runs (row ``i`` is start ``i``).

    Attributes:
        eta0: Poses (NED), ``(n, 3)`` [m, m, rad].
        nu0: Body velocities, ``(n, 3)`` [m/s, m/s, rad/s].
        position_error_m: ``||eta0[:2] - x_r(0)[:2]||``, ``(n,)`` [m].
        heading_error_rad: ``eta0[2] - psi_r(0)``, ``(n,)`` [rad], in ``±heading_error_rad``.
    """

    eta0: np.ndarray
    nu0: np.ndarray
    position_error_m: np.ndarray
    heading_error_rad: np.ndarray

    def __len__(self) -> int:
        return int(self.eta0.shape[0])

    def slice(self, start: int, stop: int) -> Starts:
        """Starts ``start..stop-1``."""
        return Starts(self.eta0[start:stop], self.nu0[start:stop],
                      self.position_error_m[start:stop], self.heading_error_rad[start:stop])


def sample_starts(n: int, seed: int, sampling: StartSampling, x_r0: Sequence[float]) -> Starts:
    """Draw ``n`` starts around the reference pose ``x_r0`` (NED) from ``seed``.

    Each start uses six uniforms ``U`` of row ``i`` of one ``numpy.random.default_rng(seed)``
    draw of shape ``(n, 6)`` (row-major, so row ``i`` does not depend on ``n``):
    ``d = d_min (d_max/d_min)^U0`` (log-uniform), direction ``2 pi U1``, heading error
    ``psi_max (2 U2 - 1)``, ``nu_j = nu_max_j (2 U_{3+j} - 1)``.
    """
    if n < 0:
        raise ValueError(f"n must be >= 0, got {n}")
    u = np.random.default_rng(seed).random((n, 6))
    lo, hi = sampling.position_error_m
    d = lo * (hi / lo) ** u[:, 0]
    direction = 2.0 * math.pi * u[:, 1]
    dpsi = sampling.heading_error_rad * (2.0 * u[:, 2] - 1.0)
    nu0 = np.asarray(sampling.body_velocity_max, dtype=float) * (2.0 * u[:, 3:] - 1.0)
    x = np.asarray(x_r0, dtype=float)
    eta0 = np.column_stack((x[0] + d * np.cos(direction), x[1] + d * np.sin(direction),
                            x[2] + dpsi))
    return Starts(eta0, nu0, d, dpsi)


# ---------------------------------------------------------------------------------------------
# physical minimum time under force limits


# ---------------------------------------------------------------------------------------------
# work units


@dataclass(frozen=True)
class Bands:
    """Bands of the measured times.

    Attributes:
        position_m: Settling band of the planar error norm ``||e_xy||`` [m].
        heading_rad: Settling band of ``|e_psi|`` [rad].
        surface: Reaching band ``eps`` of the sliding variable: reached when
            ``max_i |s_i| <= eps`` from then on (unit of ``s``).
    """

    position_m: float = 0.01
    heading_rad: float = 0.01
    surface: float = 0.05


@dataclass(frozen=True)
class WorkUnit:
    """One batch of runs: a controller on a plant from a slice of the starts.

    Attributes:
        group: Variant or sweep point name.
        kind: Controller name (a key of the group's results).
        index: Position of the unit in the plan.
        first: Index of its first start in the group's starts.
        controller: Controller configuration.
        plant: Parameter set of the simulated plant.
        disturbance_scale: Factor on the eq. 48 disturbance.
        eta0, nu0: Its starts, ``(n, 3)``.
        reference: Reference shared by the runs (NED).
        horizon_s: Simulated time [s].
        control_period_s, step_s: Control period and RK4 step [s].
        bands: Settling and reaching bands.
        exact: Batch arithmetic (see :func:`usv_control.control.controllers.make_controller`).
        actuators: The simulated actuator set of an actuated unit (None: the controller's
            wrench acts on the hull, as a batch).
        allocator: Allocation weights of an actuated unit.
        allocator_actuators: The actuator set the allocator believes in (None: ``actuators``).
        minimum_time: A minimum-time unit of an actuated variant: it computes the
            time-optimal manoeuvre of each of its starts (no controller runs; ``kind`` is
            :data:`MINIMUM_TIME_KIND`).
        quick: A ``--quick`` plan: a minimum-time unit then solves nothing (box bound only).
    """

    group: str
    kind: str
    index: int
    first: int
    controller: ControllerConfig
    plant: str
    disturbance_scale: float
    eta0: np.ndarray
    nu0: np.ndarray
    reference: Reference
    horizon_s: float
    control_period_s: float
    step_s: float
    bands: Bands
    exact: bool = False
    actuators: CyberShip2ActuatorParams | None = None
    allocator: AllocatorConfig | None = None
    allocator_actuators: CyberShip2ActuatorParams | None = None
    minimum_time: bool = False
    quick: bool = False

    @property
    def size(self) -> int:
        """Number of runs."""
        return int(self.eta0.shape[0])

    @property
    def actuated(self) -> bool:
        """Runs through the allocator and the actuator model (one start at a time)."""
        return self.actuators is not None

    @property
    def label(self) -> str:
        """``group/kind[first..last]``."""
        return f"{self.group}/{self.kind}[{self.first}..{self.first + self.size - 1}]"


def unit_cost(unit: WorkUnit) -> float:
    """Estimated wall time of the unit on one idle core [s]."""
    if unit.minimum_time:
        return unit.size * (MINIMUM_TIME_QUICK_COST_S if unit.quick else MINIMUM_TIME_COST_S)
    steps = unit.horizon_s / unit.control_period_s
    if unit.actuated:
        substeps = unit.control_period_s / unit.step_s
        return steps * unit.size * (ACTUATED_STEP_COST_S + substeps * ACTUATED_SUBSTEP_COST_S)
    return steps * (STEP_COST_S + unit.size * VESSEL_COST_S.get(unit.kind, 2e-6))


@dataclass
class UnitResult:
    """Measured times of the runs of one :class:`WorkUnit` (arrays of its size).

    ``+inf``: not settled at the horizon (censored); NaN: the run diverged.

    Attributes:
        index, first: As in the unit.
        settling_s: Settling time of position and heading (the later of the two).
        settling_position_s: ``||e_xy||`` into its band.
        settling_heading_s: ``|e_psi|`` into its band.
        reaching_s: ``max_i |s_i|`` into the ``eps`` band.
        diverged_at_s: Time of divergence (NaN: never).
        wall_time_s: Wall time of the batch [s].
        minimum_time: The minimum times of a minimum-time unit (its time arrays are NaN).
    """

    index: int
    first: int
    settling_s: np.ndarray
    settling_position_s: np.ndarray
    settling_heading_s: np.ndarray
    reaching_s: np.ndarray
    diverged_at_s: np.ndarray
    wall_time_s: float = 0.0
    minimum_time: MinimumTimes | None = None

    @property
    def size(self) -> int:
        """Number of runs."""
        return int(self.settling_s.shape[0])


#: The ``kind`` of a minimum-time unit.
MINIMUM_TIME_KIND = "minimum_time"


@dataclass
class MinimumTimes:
    """Per start of an actuated variant: the time-optimal minimum time and the box bound.

    Attributes:
        time_s: ``T*`` of the time-optimal manoeuvre [s] (docs/minimum_time.md); NaN where
            IPOPT did not converge or the start was not solved (``status`` says why).
        box_s: The capability-box lower bound of :func:`group_minimum_time_s` [s].
        status: ``converged``, ``not converged: <IPOPT status>`` or ``not solved: <why>``.
        replay_in_band: The optimal commands replayed through the numpy plant end within
            twice the terminal set.
        replay_error: ``(n, 4)`` errors at the end of the replay ``[m, rad, m/s, rad/s]``
            (NaN: none).
        wall_time_s: Wall time per start [s].
    """

    time_s: np.ndarray
    box_s: np.ndarray
    status: list[str]
    replay_in_band: np.ndarray
    replay_error: np.ndarray
    wall_time_s: np.ndarray

    def __len__(self) -> int:
        return int(self.time_s.shape[0])

    def slice(self, start: int, stop: int) -> MinimumTimes:
        """Starts ``start..stop-1``."""
        return MinimumTimes(self.time_s[start:stop], self.box_s[start:stop],
                            self.status[start:stop], self.replay_in_band[start:stop],
                            self.replay_error[start:stop], self.wall_time_s[start:stop])

    @staticmethod
    def concatenate(parts: Sequence[MinimumTimes]) -> MinimumTimes:
        """The parts one after the other."""
        return MinimumTimes(*(np.concatenate([getattr(q, f) for q in parts])
                              for f in ("time_s", "box_s")),
                            [x for q in parts for x in q.status],
                            *(np.concatenate([getattr(q, f) for q in parts])
                              for f in ("replay_in_band", "replay_error", "wall_time_s")))


def _run_minimum_time_unit(unit: WorkUnit) -> UnitResult:
    """:func:`run_unit` of a minimum-time unit: the time-optimal manoeuvre of each start.

    From the start at rest (actuators) onto the study's reference, under the unit's
    actuators and disturbance, into the settling bands while moving with the reference
    (:func:`usv_control.analysis.minimum_time.minimum_time_actuated`), for ``T`` up to
    ``max(horizon, MINIMUM_TIME_FLOOR_S)``: a longer manoeuvre could not settle a run within
    the horizon. Each start stops at its first converged guess, with at most 200 IPOPT
    iterations per solve. A quick unit (a check of the pipeline) solves nothing: its starts
    keep the box bound only, with the status :data:`QUICK_MINIMUM_TIME_STATUS`. Nor does a
    unit whose disturbance needs more yaw moment at every instant than the actuators can give
    (:func:`_unholdable_heading`): no run can settle there, so there is no ratio to divide.
    """
    from usv_control.analysis.minimum_time import (
        TerminalTolerances,
        capability_box_time,
        minimum_time_actuated,
    )

    n = unit.size
    b = unit.bands
    tol = TerminalTolerances(position_m=b.position_m, heading_rad=b.heading_rad)
    x_r0 = np.asarray(unit.reference.sample(0.0).x_r, dtype=float)
    times, boxes = np.full(n, np.nan), np.full(n, np.nan)
    in_band, errors, walls = np.zeros(n, bool), np.full((n, 4), np.nan), np.zeros(n)
    status: list[str] = []
    start = time.perf_counter()
    t_max = max(unit.horizon_s, MINIMUM_TIME_FLOOR_S)
    unholdable = _unholdable_heading(unit, t_max)
    for i in range(n):
        box = capability_box_time(unit.eta0[i], x_r0, unit.plant, unit.actuators, tol)
        boxes[i] = box
        if unit.quick or unholdable:
            status.append(QUICK_MINIMUM_TIME_STATUS if unit.quick else unholdable)
            continue
        r = minimum_time_actuated(unit.reference, unit.eta0[i], unit.nu0[i], plant=unit.plant,
                                  actuators=unit.actuators,
                                  disturbance_scale=unit.disturbance_scale, tolerances=tol,
                                  box_time_s=box, t_max=t_max, intervals=20,
                                  all_guesses=False, ipopt={"max_iter": 200})
        walls[i] = r.wall_time_s
        if r.success:
            times[i] = r.time_s
            status.append("converged")
        elif r.solution is None:
            status.append(r.status)  # "not solved: ..." (beyond reach within t_max)
        else:
            status.append(f"not converged: {r.status}")
        in_band[i] = r.replay_in_band
        errors[i] = r.replay_error
    nan = np.full(n, np.nan)
    return UnitResult(index=unit.index, first=unit.first, settling_s=nan,
                      settling_position_s=nan, settling_heading_s=nan, reaching_s=nan,
                      diverged_at_s=nan, wall_time_s=time.perf_counter() - start,
                      minimum_time=MinimumTimes(times, boxes, status, in_band, errors, walls))


def _unholdable_heading(unit: WorkUnit, t_max: float) -> str:
    """Why no run of ``unit`` can hold its heading band ("" if it may).

    When the eq. 48 yaw moment exceeds the actuators' yaw capability at rest (each axis alone,
    :func:`usv_control.analysis.actuated.capability`) at every instant of ``[0, t_max]``, the
    heading cannot be held (docs/fixed_time.md): the study's ``actuators`` variant at x1.
    """
    from usv_control.analysis.minimum_time import capability_at_rest
    from usv_sim.disturbance import PaperDisturbance

    if unit.disturbance_scale == 0.0 or unit.actuators is None:
        return ""
    d = PaperDisturbance(unit.disturbance_scale)
    least = min(abs(d.components(float(t))[2]) for t in np.linspace(0.0, t_max, 1001))
    limit = float(capability_at_rest(unit.actuators)[2])
    if least <= limit:
        return ""
    return (f"not solved: the disturbance's yaw moment (at least {least:.3g} N m over "
            f"{t_max:g} s) exceeds the actuators' {limit:.3g} N m at every instant, so no run "
            "can hold the heading band")


class _LastExit:
    """Recorder: per vessel, the last control step at which each signal was outside its band."""

    def __init__(self, n: int, bands: Bands) -> None:
        self.bands = bands
        self.position = np.full(n, -1, dtype=np.int64)
        self.heading = np.full(n, -1, dtype=np.int64)
        self.surface = np.full(n, -1, dtype=np.int64)

    def __call__(self, step: BatchStep) -> None:
        e = step.state.error
        active = step.active
        b = self.bands
        # "not inside" so that NaN counts as outside, as in metrics.settling_time
        out = ~(np.hypot(e[:, 0], e[:, 1]) <= b.position_m) & active
        self.position[out] = step.k
        out = ~(np.abs(e[:, 2]) <= b.heading_rad) & active
        self.heading[out] = step.k
        out = ~(np.abs(step.state.surface).max(axis=1) <= b.surface) & active
        self.surface[out] = step.k


def _times(last: np.ndarray, steps: int, period: float, diverged: np.ndarray) -> np.ndarray:
    """Settling times from last-exit steps, on the grid of :func:`metrics.settling_time`."""
    t = (last + 1).astype(float) * period
    t[last < 0] = 0.0
    t[last >= steps] = np.inf
    t[diverged] = np.nan
    return t


def run_unit(unit: WorkUnit) -> UnitResult:
    """Simulate one work unit and measure its settling and reaching times.

    The settling time of a signal is the time of the first control sample after its last
    sample outside the band (``0`` if never outside, ``+inf`` if outside at the horizon), the
    definition of :func:`usv_control.analysis.metrics.settling_time` on the control grid.
    """
    if unit.minimum_time:
        return _run_minimum_time_unit(unit)
    if unit.actuated:
        return _run_actuated_unit(unit)
    n = unit.size
    recorder = _LastExit(n, unit.bands)
    start = time.perf_counter()
    result = simulate_batch(unit.controller, parameter_set(unit.plant), unit.step_s,
                            unit.disturbance_scale, unit.eta0, unit.nu0, unit.reference,
                            unit.horizon_s, unit.control_period_s, [recorder],
                            exact=unit.exact)
    wall = time.perf_counter() - start
    steps = int(round(unit.horizon_s / unit.control_period_s))
    diverged_at = np.asarray(result.diverged_at_s, dtype=float).reshape(n)
    diverged = np.isfinite(diverged_at)
    period = unit.control_period_s
    pos = _times(recorder.position, steps, period, diverged)
    hdg = _times(recorder.heading, steps, period, diverged)
    return UnitResult(index=unit.index, first=unit.first, settling_s=np.maximum(pos, hdg),
                      settling_position_s=pos, settling_heading_s=hdg,
                      reaching_s=_times(recorder.surface, steps, period, diverged),
                      diverged_at_s=diverged_at, wall_time_s=wall)


def _last_outside(outside: np.ndarray) -> int:
    """Index of the last ``True`` of a per-step flag series (-1: none)."""
    idx = np.flatnonzero(outside)
    return int(idx[-1]) if idx.size else -1


def _run_actuated_unit(unit: WorkUnit) -> UnitResult:
    """:func:`run_unit` of an actuated unit: each start alone through :func:`simulate_actuated`.

    The settling and reaching times are taken from the logged control steps with the rule of
    :class:`_LastExit` (a sample counts as outside unless it is inside its band, so NaN is
    outside); a run is diverged at the time :func:`simulate_actuated` reports (non-finite
    command or state, or an unhealthy hull).
    """
    from usv_control.analysis.actuated import simulate_actuated  # imports this module

    n = unit.size
    b = unit.bands
    last = np.full((3, n), -1, dtype=np.int64)  # position, heading, surface
    diverged_at = np.full(n, np.nan)
    steps = int(round(unit.horizon_s / unit.control_period_s))
    start = time.perf_counter()
    for i in range(n):
        log, _, info = simulate_actuated(
            unit.controller, unit.plant, unit.step_s, unit.disturbance_scale, unit.eta0[i],
            unit.nu0[i], unit.reference, unit.horizon_s, unit.control_period_s,
            unit.actuators, unit.allocator, allocator_actuators=unit.allocator_actuators)
        e, s = log.error, log.surface
        last[0, i] = _last_outside(~(np.hypot(e[:, 0], e[:, 1]) <= b.position_m))
        last[1, i] = _last_outside(~(np.abs(e[:, 2]) <= b.heading_rad))
        last[2, i] = _last_outside(~(np.abs(s).max(axis=1) <= b.surface))
        if info["diverged_at_s"] is not None:
            diverged_at[i] = float(info["diverged_at_s"])
    wall = time.perf_counter() - start
    diverged = np.isfinite(diverged_at)
    period = unit.control_period_s
    pos, hdg, reach = (_times(last[j], steps, period, diverged) for j in range(3))
    return UnitResult(index=unit.index, first=unit.first, settling_s=np.maximum(pos, hdg),
                      settling_position_s=pos, settling_heading_s=hdg, reaching_s=reach,
                      diverged_at_s=diverged_at, wall_time_s=wall)


# ---------------------------------------------------------------------------------------------
# the study


@dataclass(frozen=True)
class Variant:
    """A plant / controller setting under which every controller runs from the same starts.

    Attributes:
        name: Short name (a key of the results).
        description: One line for the report.
        plant: Simulated plant's parameter set.
        disturbance_scale: Factor on the eq. 48 disturbance.
        controllers: Controller name -> configuration (gains, nominal model, saturation).
        starts: Number of starts per controller.
        horizon_s: Simulated time [s].
        saturation: The controllers' limits ``[N, N, N m]`` (0: unlimited).
        actuators: The simulated actuator set (None: the controllers' wrench acts on the
            hull). With it every start runs alone through the thrust allocator and the actuator
            model (:func:`usv_control.analysis.actuated.simulate_actuated`).
        allocator: Allocation weights (actuated variants).
        allocator_actuators: The actuator set the allocator believes in (None: ``actuators``).
        capability: Per-axis capability ``[|X|, |Y|, |N|]`` of ``actuators`` at rest [N, N,
            N m] (:func:`usv_control.analysis.actuated.capability`): the limits of the minimum
            time of an actuated variant.
        control_period_s: The variant's control (and allocation) period [s] (0: the study's).
        chunk: Starts per work unit (0: the study's ``chunk``).
        anti_windup: The controllers' anti-windup mode (as set in ``controllers``; for the
            report).
    """

    name: str
    description: str
    plant: str
    disturbance_scale: float
    controllers: Mapping[str, ControllerConfig]
    starts: int
    horizon_s: float
    saturation: tuple[float, float, float] = (0.0, 0.0, 0.0)
    actuators: CyberShip2ActuatorParams | None = None
    allocator: AllocatorConfig | None = None
    allocator_actuators: CyberShip2ActuatorParams | None = None
    capability: tuple[float, float, float] = (0.0, 0.0, 0.0)
    control_period_s: float = 0.0
    chunk: int = 0
    anti_windup: str = "none"

    @property
    def actuated(self) -> bool:
        """Runs through the allocator and the actuator model."""
        return self.actuators is not None

    @property
    def saturated(self) -> bool:
        """Force-limited: all three axes clipped, or driven by the actuator model."""
        return self.actuated or all(v > 0.0 for v in self.saturation)

    @property
    def limits(self) -> tuple[float, float, float]:
        """Force limits of the minimum time ``[N, N, N m]``.

        The capability if actuated, else the saturation.
        """
        return tuple(self.capability) if self.actuated else tuple(self.saturation)


@dataclass(frozen=True)
class SweepPoint:
    """One gain setting of the sweep.

    Attributes:
        name: ``gain xfactor`` (``nominal`` for the scenario's gains).
        gain: Swept FTFOSMC gain (``alpha_r``, ``beta_r``, ``alpha_s``, ``beta_s``, or
            ``surface`` for ``alpha_s`` and ``beta_s`` together), ``""`` for nominal.
        factor: Multiple of its scenario value.
        controller: The configuration with the scaled gain.
        value: The scaled gain (``alpha_s`` for ``surface``; NaN for nominal).
        horizon_s: Simulated time of its runs [s] (longer than its bound, so that a censored
            run decides against the bound).
    """

    name: str
    gain: str
    factor: float
    controller: ControllerConfig
    value: float = float("nan")
    horizon_s: float = 40.0

    @property
    def bound_s(self) -> dict[str, float]:
        """Eq. 24 bound terms [s] of these gains (:func:`total_time_bound`)."""
        return total_time_bound(self.controller.ftfosmc)


@dataclass(frozen=True)
class StudySpec:
    """Everything the study runs, fully resolved (built by ``usv_control.config.study``).

    Attributes:
        name: Scenario name.
        seed: Seed of the starts.
        sampling: Distribution of the starts.
        bands: Settling and reaching bands.
        reference: The paper's reference (NED).
        control_period_s, step_s: Control period and RK4 step [s].
        variants: The variants; the first is the primary (unsaturated, the paper's setting).
        sweep: Gain sweep points (may be empty).
        sweep_kind: Controller of the sweep.
        sweep_starts: Starts per sweep point.
        sweep_horizon_s: Shortest horizon of a sweep point [s] (each point has its own).
        chunk: Largest number of vessels in one work unit.
        exact: Batch arithmetic of every unit.
        quick: A ``--quick`` plan (few starts, short horizon).
    """

    name: str
    seed: int
    sampling: StartSampling
    bands: Bands
    reference: Reference
    control_period_s: float
    step_s: float
    variants: tuple[Variant, ...]
    sweep: tuple[SweepPoint, ...] = ()
    sweep_kind: str = "rbf_ftfosmc"
    sweep_starts: int = 0
    sweep_horizon_s: float = 40.0
    chunk: int = 250
    exact: bool = False
    quick: bool = False
    meta: Mapping[str, object] = field(default_factory=dict)

    @property
    def primary(self) -> Variant:
        """The first variant."""
        return self.variants[0]

    def reuses_primary(self, point: SweepPoint) -> bool:
        """Whether ``point`` is the primary variant's own setting.

        Such a point (the nominal gains) takes its runs from the primary variant: the same
        controller and plant, the first starts, and the primary's horizon if it is at least the
        point's.
        """
        prim = self.primary
        return (prim.controllers.get(self.sweep_kind) == point.controller
                and prim.horizon_s >= point.horizon_s and self.sweep_starts <= prim.starts)

    def x_r0(self) -> np.ndarray:
        """Reference pose at t = 0 (NED) [m, m, rad]."""
        return np.asarray(self.reference.sample(0.0).x_r, dtype=float)

    def starts(self, n: int) -> Starts:
        """The first ``n`` starts of the seed."""
        return sample_starts(n, self.seed, self.sampling, self.x_r0())

    def groups(self) -> list[tuple[str, str, ControllerConfig, str, float, int, float]]:
        """``(group, kind, controller, plant, scale, starts, horizon)`` of every batch."""
        rows = []
        for v in self.variants:
            for kind, config in v.controllers.items():
                rows.append((v.name, kind, config, v.plant, v.disturbance_scale, v.starts,
                             v.horizon_s))
        base = self.primary
        for p in self.sweep:
            if self.reuses_primary(p):
                continue
            rows.append((p.name, self.sweep_kind, p.controller, base.plant,
                         base.disturbance_scale, self.sweep_starts, p.horizon_s))
        return rows


def plan_units(spec: StudySpec) -> list[WorkUnit]:
    """Every work unit of the study, in a fixed order (independent of any executor).

    Each (group, controller) runs the first ``starts`` starts of the seed, cut into consecutive
    slices of at most ``chunk`` vessels. After them, each actuated variant's starts are cut the
    same way into minimum-time units (:attr:`WorkUnit.minimum_time`), so that the other units
    keep their indices.
    """
    if spec.chunk < 1:
        raise ValueError(f"chunk must be >= 1, got {spec.chunk}")
    groups = spec.groups()
    starts = spec.starts(max((g[5] for g in groups), default=0))
    variants = {v.name: v for v in spec.variants}
    units: list[WorkUnit] = []
    for group, kind, config, plant, scale, n, horizon in groups:
        v = variants.get(group)
        chunk = (v.chunk if v is not None and v.chunk else spec.chunk)
        period = (v.control_period_s if v is not None and v.control_period_s
                  else spec.control_period_s)
        extra = ({"actuators": v.actuators, "allocator": v.allocator,
                  "allocator_actuators": v.allocator_actuators}
                 if v is not None and v.actuated else {})
        for first in range(0, n, chunk):
            part = starts.slice(first, min(first + chunk, n))
            units.append(WorkUnit(group=group, kind=kind, index=len(units), first=first,
                                  controller=config, plant=plant, disturbance_scale=scale,
                                  eta0=part.eta0, nu0=part.nu0, reference=spec.reference,
                                  horizon_s=horizon, control_period_s=period,
                                  step_s=spec.step_s, bands=spec.bands, exact=spec.exact,
                                  **extra))
    for v in spec.variants:
        if not v.actuated:
            continue
        chunk = v.chunk or spec.chunk
        config = next(iter(v.controllers.values()))  # unused by a minimum-time unit
        for first in range(0, v.starts, chunk):
            part = starts.slice(first, min(first + chunk, v.starts))
            units.append(WorkUnit(
                group=v.name, kind=MINIMUM_TIME_KIND, index=len(units), first=first,
                controller=config, plant=v.plant, disturbance_scale=v.disturbance_scale,
                eta0=part.eta0, nu0=part.nu0, reference=spec.reference, horizon_s=v.horizon_s,
                control_period_s=v.control_period_s or spec.control_period_s,
                step_s=spec.step_s, bands=spec.bands, exact=spec.exact,
                actuators=v.actuators, allocator=v.allocator,
                allocator_actuators=v.allocator_actuators, minimum_time=True, quick=spec.quick))
    return units


# ---------------------------------------------------------------------------------------------
# results


@dataclass
class GroupResult:
    """The runs of one controller in one group, ordered by start.

    Attributes:
        group, kind: Names.
        horizon_s: Simulated time [s].
        starts: The starts.
        settling_s, settling_position_s, settling_heading_s, reaching_s, diverged_at_s:
            As in :class:`UnitResult`, concatenated.
        minimum_time: The time-optimal minimum time of each start (actuated variants; shared
            by every controller of the group), None otherwise.
    """

    group: str
    kind: str
    horizon_s: float
    starts: Starts
    settling_s: np.ndarray
    settling_position_s: np.ndarray
    settling_heading_s: np.ndarray
    reaching_s: np.ndarray
    diverged_at_s: np.ndarray
    minimum_time: MinimumTimes | None = None

    @property
    def diverged(self) -> np.ndarray:
        """Per run: diverged."""
        return np.isfinite(self.diverged_at_s)

    def head(self, n: int, group: str) -> GroupResult:
        """The first ``n`` runs, as group ``group``."""
        return GroupResult(group, self.kind, self.horizon_s, self.starts.slice(0, n),
                           self.settling_s[:n], self.settling_position_s[:n],
                           self.settling_heading_s[:n], self.reaching_s[:n],
                           self.diverged_at_s[:n],
                           None if self.minimum_time is None else self.minimum_time.slice(0, n))


def collect(spec: StudySpec, units: Sequence[WorkUnit],
            results: Sequence[UnitResult]) -> dict[str, dict[str, GroupResult]]:
    """Join unit results into ``{group: {kind: GroupResult}}`` (order of :meth:`groups`).

    The minimum times of an actuated variant's minimum-time units go to every controller's
    :attr:`GroupResult.minimum_time` of that group.
    """
    if len(units) != len(results):
        raise ValueError(f"{len(units)} units but {len(results)} results")
    out: dict[str, dict[str, GroupResult]] = {}
    pending: dict[tuple[str, str], list[UnitResult]] = {}
    minimum: dict[str, list[UnitResult]] = {}
    for unit, res in zip(units, results):
        if res.index != unit.index or res.size != unit.size:
            raise ValueError(f"result {res.index} does not belong to unit {unit.label}")
        if unit.minimum_time:
            if res.minimum_time is None:
                raise ValueError(f"minimum-time unit {unit.label} returned no minimum times")
            minimum.setdefault(unit.group, []).append(res)
            continue
        pending.setdefault((unit.group, unit.kind), []).append(res)
    horizons = {(g[0], g[1]): g[6] for g in spec.groups()}
    counts = {(g[0], g[1]): g[5] for g in spec.groups()}
    all_starts = spec.starts(max(counts.values(), default=0))
    for (group, kind), parts in pending.items():
        parts.sort(key=lambda r: r.first)

        def cat(name: str, parts: list[UnitResult] = parts) -> np.ndarray:
            return np.concatenate([getattr(r, name) for r in parts])

        n = counts[(group, kind)]
        out.setdefault(group, {})[kind] = GroupResult(
            group=group, kind=kind, horizon_s=horizons[(group, kind)],
            starts=all_starts.slice(0, n), settling_s=cat("settling_s"),
            settling_position_s=cat("settling_position_s"),
            settling_heading_s=cat("settling_heading_s"), reaching_s=cat("reaching_s"),
            diverged_at_s=cat("diverged_at_s"))
    for group, parts in minimum.items():
        parts.sort(key=lambda r: r.first)
        joined = MinimumTimes.concatenate([r.minimum_time for r in parts])
        for g in out.get(group, {}).values():
            g.minimum_time = joined.slice(0, len(g.settling_s))
    for p in spec.sweep:
        primary = out.get(spec.primary.name, {}).get(spec.sweep_kind)
        if spec.reuses_primary(p) and primary is not None:
            out[p.name] = {spec.sweep_kind: primary.head(spec.sweep_starts, p.name)}
    return out


@dataclass(frozen=True)
class TimeSummary:
    """Statistics of one kind of time over the runs of a group.

    Medians and the worst value are over the runs that did not diverge, censored runs counted
    as ``+inf`` (so a median or worst value of ``inf`` reads "> horizon").

    Attributes:
        runs: Number of runs.
        settled: Runs with a finite time.
        censored: Runs not settled at the horizon.
        diverged: Runs that diverged.
        median_s: Median [s] (NaN if every run diverged).
        p90_s: 90th percentile [s] (lower order statistic).
        worst_s: Largest value [s] (``inf`` if any run is censored).
        worst_settled_s: Largest finite value [s] (NaN if none).
        above: Non-diverged runs known to be above ``limit_s`` (censored ones included when
            the horizon is at least ``limit_s``).
        undetermined: Censored runs whose horizon is shorter than ``limit_s`` (whether they
            exceed it is unknown).
        limit_s: The limit ``above`` counts against (NaN: none).
        diverged_at_s: ``(first, median, last)`` time of divergence [s], or None.
        diverged_min_error_m: Smallest initial planar error of a diverged run [m], or None.
        settled_max_error_m: Largest initial planar error of a settled run [m], or None.
        horizon_s: Simulated time [s].
    """

    runs: int
    settled: int
    censored: int
    diverged: int
    median_s: float
    p90_s: float
    worst_s: float
    worst_settled_s: float
    above: int
    undetermined: int
    limit_s: float
    diverged_at_s: tuple[float, float, float] | None
    diverged_min_error_m: float | None
    settled_max_error_m: float | None
    horizon_s: float

    def text(self, value: float) -> str:
        """A time as text: ``> horizon`` for ``inf``, ``–`` for NaN."""
        if math.isnan(value):
            return "–"
        if math.isinf(value):
            return f"> {self.horizon_s:g} s"
        return f"{value:.2f} s"


def _order_statistic(values: np.ndarray, q: float) -> float:
    """The lower ``q``-quantile order statistic (works with ``inf``); NaN for no values."""
    if values.size == 0:
        return float("nan")
    v = np.sort(values)
    return float(v[min(v.size - 1, max(0, math.ceil(q * v.size) - 1))])


def summarize_times(times: np.ndarray, error_m: np.ndarray, diverged_at_s: np.ndarray,
                    horizon_s: float, limit_s: float = float("nan")) -> TimeSummary:
    """Reduce one kind of time (``inf`` censored, NaN diverged) of a group's runs.

    Args:
        times: Per run [s].
        error_m: Initial planar error per run [m].
        diverged_at_s: Time of divergence per run (NaN: never).
        horizon_s: Simulated time [s].
        limit_s: A bound to count exceedances against (NaN: none).
    """
    times = np.asarray(times, dtype=float)
    error_m = np.asarray(error_m, dtype=float)
    div_at = np.asarray(diverged_at_s, dtype=float)
    diverged = np.isfinite(div_at)
    kept = times[~diverged]
    settled = np.isfinite(kept)
    censored = np.isinf(kept)
    finite = kept[settled]
    above = undetermined = 0
    if math.isfinite(limit_s):
        above = int(np.count_nonzero(finite > limit_s))
        if horizon_s >= limit_s:
            above += int(censored.sum())
        else:
            undetermined = int(censored.sum())
    div_times = None
    if diverged.any():
        d = np.sort(div_at[diverged])
        div_times = (float(d[0]), float(np.median(d)), float(d[-1]))
    settled_all = np.isfinite(times)
    return TimeSummary(
        runs=int(times.size), settled=int(settled.sum()), censored=int(censored.sum()),
        diverged=int(diverged.sum()),
        median_s=float(np.median(kept)) if kept.size else float("nan"),  # inf: > horizon
        p90_s=_order_statistic(kept, 0.9),
        worst_s=float(np.max(kept)) if kept.size else float("nan"),
        worst_settled_s=float(np.max(finite)) if finite.size else float("nan"),
        above=above, undetermined=undetermined, limit_s=float(limit_s),
        diverged_at_s=div_times,
        diverged_min_error_m=float(np.min(error_m[diverged])) if diverged.any() else None,
        settled_max_error_m=float(np.max(error_m[settled_all])) if settled_all.any() else None,
        horizon_s=float(horizon_s))


def decade_edges(lo: float, hi: float) -> np.ndarray:
    """Powers of ten from below ``lo`` to above ``hi`` (at least two edges)."""
    a = math.floor(math.log10(lo) + 1e-12)
    b = math.ceil(math.log10(hi) - 1e-12)
    return 10.0 ** np.arange(a, max(b, a + 1) + 1)


def per_decade(times: np.ndarray, error_m: np.ndarray, diverged_at_s: np.ndarray,
               horizon_s: float, edges: np.ndarray) -> list[dict[str, float | int]]:
    """:func:`summarize_times` per decade of initial error.

    Returns:
        Rows with ``lo_m``, ``hi_m`` (the decade [m]), ``runs``, ``settled``, ``censored``,
        ``diverged``, ``median_s`` and ``worst_s``.
    """
    rows = []
    error_m = np.asarray(error_m, dtype=float)
    for lo, hi in zip(edges[:-1], edges[1:]):
        sel = (error_m >= lo) & (error_m < hi)
        s = summarize_times(np.asarray(times)[sel], error_m[sel],
                            np.asarray(diverged_at_s)[sel], horizon_s)
        rows.append({"lo_m": float(lo), "hi_m": float(hi), "runs": s.runs, "settled": s.settled,
                     "censored": s.censored, "diverged": s.diverged, "median_s": s.median_s,
                     "worst_s": s.worst_s})
    return rows


def slope_per_decade(times: np.ndarray, error_m: np.ndarray,
                     from_m: float = 1.0) -> tuple[float, int]:
    """Least-squares growth of the settled times per decade of initial error [s/decade].

    Fits ``t = a + b log10(d0)`` over the runs with a finite time and ``d0 >= from_m``;
    returns ``(b, count)``, ``b`` NaN with fewer than 3 runs or one distinct error.
    """
    t = np.asarray(times, dtype=float)
    d = np.asarray(error_m, dtype=float)
    sel = np.isfinite(t) & (d >= from_m)
    if sel.sum() < 3:
        return float("nan"), int(sel.sum())
    x = np.log10(d[sel])
    if np.ptp(x) <= 0:
        return float("nan"), int(sel.sum())
    b = np.polyfit(x, t[sel], 1)[0]
    return float(b), int(sel.sum())


# ---------------------------------------------------------------------------------------------
# verdicts


@dataclass(frozen=True)
class Verdict:
    """A verdict on one claim: a status and a one-paragraph reason with the numbers.

    ``status`` is SUPPORTED, PARTLY SUPPORTED or NOT SUPPORTED.
    """

    claim: str
    status: str
    reason: str

    def markdown(self) -> str:
        """As a Markdown bullet: ``- **claim** — STATUS: reason``."""
        return f"- **{self.claim}** — {self.status}: {self.reason}"


def _s(x: float) -> str:
    return "–" if math.isnan(x) else ("> horizon" if math.isinf(x) else f"{x:.2f} s")


def _diverged_text(s: TimeSummary) -> str:
    if not s.diverged:
        return ""
    first, median, last = s.diverged_at_s
    return (f"{s.diverged} of {s.runs} starts diverged (marked at t = {first:.3f}–{last:.3f} s, "
            f"median {median:.3f} s; every one from an initial error >= "
            f"{s.diverged_min_error_m:.3g} m)")


def fixed_time_verdict(kind: str, combined: TimeSummary, position: TimeSummary,
                       bound_s: float) -> Verdict:
    """Verdict: settling bounded independently of the initial error, below ``bound_s``?

    The question is whether that holds for every start. SUPPORTED: every start settled
    (position and heading) within ``bound_s``. PARTLY SUPPORTED: that holds for every start
    that did not diverge, but some diverged. NOT SUPPORTED: some run that did not diverge
    settled later than ``bound_s``, or not within a horizon of at least ``bound_s``.
    NOT TESTABLE: the only failures are runs censored at a horizon shorter than the bound.
    """
    claim = (f"fixed-time ({kind}): settling below the eq. 24 bound {bound_s:.2f} s from "
             "every start")
    parts = []
    late = combined.above
    censored = combined.censored
    if combined.settled + censored == 0:
        return Verdict(claim, NOT_SUPPORTED, _diverged_text(combined) + "; no run to measure")
    if late or censored:
        status = NOT_SUPPORTED if late else NOT_TESTABLE
        parts.append(f"{late} of {combined.runs - combined.diverged} non-diverged starts settle "
                     f"later than the bound ({censored} not within the {combined.horizon_s:g} s "
                     f"horizon); worst {combined.text(combined.worst_s)}, median "
                     f"{combined.text(combined.median_s)}")
        if combined.undetermined:
            parts.append(f"the horizon is shorter than the bound, so {combined.undetermined} "
                         "censored runs decide nothing")
        if censored and not position.censored and position.settled:
            parts.append(f"position alone settles in every run (worst "
                         f"{position.text(position.worst_s)}), so the heading misses its band")
    else:
        status = PARTLY if combined.diverged else SUPPORTED
        parts.append(f"all {combined.settled} non-diverged starts settle within "
                     f"{_s(combined.worst_s)} (median {_s(combined.median_s)}, bound "
                     f"{bound_s:.2f} s, worst/bound = {combined.worst_s / bound_s:.2f})")
    if combined.diverged:
        parts.append(_diverged_text(combined))
        if combined.settled_max_error_m is not None:
            parts.append(f"the settled starts reach {combined.settled_max_error_m:.3g} m")
    return Verdict(claim, status, "; ".join(parts))


def reaching_verdict(kind: str, reaching: TimeSummary, bound_s: float, eps: float) -> Verdict:
    """Verdict: does the sliding variable reach its ``eps`` band within the eq. 27 bound?

    SUPPORTED: every non-diverged run reached ``max_i |s_i| <= eps`` (for good) within
    ``bound_s``; PARTLY SUPPORTED: more than half did; NOT SUPPORTED: at most half;
    NOT TESTABLE: nothing to measure, or the horizon is shorter than the bound.
    """
    claim = f"reaching ({kind}): |s| into {eps:g} within the eq. 27 bound {bound_s:.2f} s"
    kept = reaching.runs - reaching.diverged
    if kept == 0 or (reaching.undetermined and not reaching.above):
        return Verdict(claim, NOT_TESTABLE, f"{kept} runs to measure, {reaching.undetermined} "
                       "censored at a horizon shorter than the bound")
    within = kept - reaching.above - reaching.undetermined
    text = (f"{within} of {kept} non-diverged runs reach it within the bound ({reaching.censored} "
            f"not within the {reaching.horizon_s:g} s horizon); median "
            f"{reaching.text(reaching.median_s)}, 90th percentile "
            f"{reaching.text(reaching.p90_s)}, worst {reaching.text(reaching.worst_s)}")
    if within == kept:
        status = SUPPORTED
    elif 2 * within > kept:
        status = PARTLY
    else:
        status = NOT_SUPPORTED
    return Verdict(claim, status, text)


def scaling_verdict(slopes: Mapping[str, tuple[float, int]],
                    decades: Mapping[str, list[dict[str, float | int]]],
                    proposed: str = "rbf_ftfosmc",
                    baselines: Sequence[str] = ("afntsmc", "nftsmc")) -> Verdict:
    """Verdict: do the baselines' settling times grow faster with the initial error?

    Compared on the position settling time, against the proposed controller's.

    Args:
        slopes: Per controller, :func:`slope_per_decade` of the position settling time.
        decades: Per controller, :func:`per_decade` of the position settling time.
        proposed: The proposed controller.
        baselines: The baselines.

    SUPPORTED: every baseline grows faster per decade than ``proposed``; PARTLY SUPPORTED: some
    do; NOT SUPPORTED: none does (or no slope could be measured).
    """
    claim = ("baselines' settling grows with the initial error faster than the proposed "
             "controller's")

    def describe(kind: str) -> str:
        b, count = slopes.get(kind, (float("nan"), 0))
        rows = [r for r in decades.get(kind, []) if r["runs"]]
        span = ", ".join(f"{r['lo_m']:g}–{r['hi_m']:g} m: {_s(float(r['median_s']))}"
                         for r in rows)
        return f"{kind}: {b:+.2f} s/decade over {count} settled runs >= 1 m (medians {span})"

    have = [k for k in (proposed, *baselines) if k in slopes]
    ref = slopes.get(proposed, (float("nan"), 0))[0]
    faster = [k for k in baselines if k in slopes and math.isfinite(slopes[k][0])
              and math.isfinite(ref) and slopes[k][0] > ref]
    measured = [k for k in baselines if k in slopes]
    if not measured or not math.isfinite(ref):
        status = NOT_SUPPORTED
    elif len(faster) == len(measured):
        status = SUPPORTED
    elif faster:
        status = PARTLY
    else:
        status = NOT_SUPPORTED
    return Verdict(claim, status, "; ".join(describe(k) for k in have))


def saturation_verdict(variant: str, combined: Mapping[str, TimeSummary],
                       position: Mapping[str, TimeSummary], ratio: Mapping[str, np.ndarray],
                       bound_s: float, critical_error_m: float, what: str = "saturation",
                       notes: Sequence[str] = (), ratio_label: str = "settling/minimum time",
                       critical_label: str = "the bang-bang minimum time") -> Verdict:
    """What saturation (or the actuator model) does to the fixed-time property.

    Args:
        variant: Name of the saturated variant.
        combined: Per controller, summary of the settling time (position and heading).
        position: Per controller, summary of the position settling time.
        ratio: Per controller, settling time over the minimum time of the settled runs
            (position settling over the box bound, or, with the actuators, settling over the
            time-optimal minimum time).
        bound_s: Eq. 24 bound [s].
        critical_error_m: Initial error beyond which the minimum time alone exceeds the bound.
        what: What limits the forces, for the claim (``saturation``, ``the real actuators``).
        notes: Extra statements placed after the minimum-time one (e.g. capability against
            the disturbance).
        ratio_label: What ``ratio`` is, for the text.
        critical_label: What ``critical_error_m`` comes from, for the text.

    SUPPORTED ("the property survives") only if every controller settles every start within the
    bound; PARTLY SUPPORTED if some controller does; NOT SUPPORTED otherwise.
    """
    claim = f"fixed-time under {what} ({variant})"
    ok = [k for k, s in combined.items()
          if s.runs and not s.diverged and not s.censored and s.above == 0]
    parts = [f"{critical_label} alone exceeds {bound_s:.2f} s from "
             f"{critical_error_m:.3g} m on, so no law can keep the bound there", *notes]
    for kind, s in combined.items():
        p = position[kind]
        r = ratio.get(kind, np.zeros(0))
        r = r[np.isfinite(r)]
        rtext = (f"{ratio_label} {np.min(r):.2f}–{np.max(r):.2f} (median "
                 f"{np.median(r):.2f})" if r.size else "no settled run to compare")
        parts.append(f"{kind}: {s.censored} of {s.runs} not settled within "
                     f"{s.horizon_s:g} s (position alone {p.censored}), {s.diverged} diverged, "
                     f"worst {s.text(s.worst_s)} (position {p.text(p.worst_s)}), "
                     f"{s.above} above the bound; {rtext}")
    if len(ok) == len(combined) and ok:
        status = SUPPORTED
    elif ok:
        status = PARTLY
    else:
        status = NOT_SUPPORTED
    return Verdict(claim, status, "; ".join(parts))


def sweep_verdict(rows: Sequence[Mapping[str, object]]) -> Verdict:
    """Is the eq. 24 bound valid over the gain sweep, and how tight?

    Args:
        rows: Per sweep point: ``name``, ``bound_s``, ``worst_s`` (``inf`` if censored),
            ``diverged`` (count) and optionally ``horizon_s``.

    SUPPORTED: the worst settling time is below the bound at every point (diverged runs
    excluded); PARTLY SUPPORTED: at some; NOT SUPPORTED: at none; NOT TESTABLE: at none, and
    only because of runs censored at a horizon shorter than the bound.
    """
    claim = "eq. 24 bound valid over the gain sweep"

    def undetermined(r: Mapping[str, object]) -> bool:
        return math.isinf(float(r["worst_s"])) and \
            float(r.get("horizon_s", math.inf)) < float(r["bound_s"])

    valid = [r for r in rows if float(r["worst_s"]) <= float(r["bound_s"])]
    tight = [float(r["worst_s"]) / float(r["bound_s"]) for r in valid]
    open_ = [r for r in rows if undetermined(r)]
    broken = [r for r in rows if not float(r["worst_s"]) <= float(r["bound_s"])
              and not undetermined(r)]
    parts = [f"valid at {len(valid)} of {len(rows)} points"]
    if tight:
        parts.append(f"worst/bound {min(tight):.2f}–{max(tight):.2f} where valid")
    if broken:
        parts.append("violated at " + ", ".join(
            f"{r['name']} (worst {_s(float(r['worst_s']))} > {float(r['bound_s']):.2f} s)"
            for r in broken))
    if open_:
        parts.append(f"{len(open_)} points undecided (censored at a horizon shorter than the "
                     "bound)")
    div = sum(int(r.get("diverged", 0)) for r in rows)
    if div:
        parts.append(f"{div} diverged runs excluded")
    if rows and len(valid) == len(rows):
        status = SUPPORTED
    elif valid:
        status = PARTLY
    elif broken or not rows:
        status = NOT_SUPPORTED
    else:
        status = NOT_TESTABLE
    return Verdict(claim, status, "; ".join(parts))


def reaching_bound_s(config: ControllerConfig) -> float:
    """Eq. 27 reaching bound [s] of the configuration's FTFOSMC gains."""
    return reaching_time_bound(config.ftfosmc)


def plant_accelerations(plant: str, limits: Sequence[float]) -> tuple[float, float]:
    """:func:`max_accelerations` of a parameter set's inertia."""
    return max_accelerations(CyberShip2(parameter_set(plant)).M, limits)


def group_minimum_time_s(group: GroupResult, bands: Bands, saturation: Sequence[float],
                         plant: str) -> np.ndarray:
    """Per start of ``group``: :func:`minimum_time_s` to the edge of the settling bands [s].

    The distance is the initial planar error less the position band, the rotation the initial
    heading error less the heading band; the accelerations are those of ``plant``'s inertia
    under ``saturation`` (:func:`plant_accelerations`; for an actuated variant its
    :attr:`Variant.limits`, the per-axis capability).
    """
    a_xy, a_psi = plant_accelerations(plant, saturation)
    distance = np.maximum(group.starts.position_error_m - bands.position_m, 0.0)
    heading = np.maximum(np.abs(group.starts.heading_error_rad) - bands.heading_rad, 0.0)
    return minimum_time_s(distance, heading, a_xy, a_psi)
