"""Offline closed loop through the thrust allocator and the actuated CyberShip II.

The loop of :func:`simulate_actuated` is the lab-vessel stack without DDS: at each control
step the controller maps the measurement to a body wrench, :class:`ThrustAllocator` turns it
into actuator commands at the current surge speed (rate-limited over one control period), the
allocator's achieved wrench goes back to the controller (:meth:`feed_achieved`, the
anti-windup input) and :class:`usv_sim.actuated.ActuatedSimulation` runs the servos, the force
model and the hull over the period. Frames: world NED, body FRD; commands ``(n1, n2, n3
[rad/s], delta1, delta2 [rad])`` (docs/actuators.md).
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from usv_control.analysis.batch import BatchStep, LogRecorder, StepProgress
from usv_control.analysis.metrics import control_energy, total_variation
from usv_control.analysis.runlog import RunLog
from usv_control.control.allocation import AllocatorConfig, ThrustAllocator
from usv_control.control.controllers import ControllerConfig, make_controller
from usv_control.control.trajectories import Reference
from usv_control.control.vessel_bounds import capability, max_accelerations, minimum_time_s
from usv_sim.actuated import ActuatedSimulation
from usv_sim.actuators import CyberShip2ActuatorParams, CyberShip2Actuators
from usv_sim.cybership2 import CyberShip2
from usv_sim.faults import ActuatorFault, FaultKind
from usv_sim.kinematics import wrap_angle
from usv_sim.parameters import parameter_set
from usv_sim.simulation import VesselSimulation

__all__ = ["ACTUATOR_NAMES", "ActuatorTrace", "MinimumTimeFigures", "actuator_metrics",
           "capability", "minimum_time_box_for", "minimum_time_for", "plot_actuator_commands",
           "simulate_actuated", "unavailable_now", "fault_metrics", "fault_report",
           "FAULT_HEADING_LIMIT_RAD"]

ACTUATOR_NAMES = ("n1", "n2", "n3", "delta1", "delta2")
_RPM = 60.0 / (2.0 * math.pi)
#: A wrench component counts as not achieved beyond this [N, N m] (the allocator meets
#: feasible requests to ~1e-11 relative).
SATURATION_TOLERANCE = 1e-6


@dataclass
class ActuatorTrace:
    """Per control step: what the allocator commanded and achieved, and what acted.

    Attributes:
        t: Time [s], shape (K,).
        requested: The controller's command [N, N, N m] (body FRD), (K, 3).
        commands: Actuator commands (K, 5) [rad/s, rad].
        achieved: The allocator's achieved wrench (the model applied to ``commands``), (K, 3).
        feasible: The request was met (K,).
        refused: The allocator refused the request (non-finite or beyond its request
            limit) and kept its last safe command (K,).
        actuators: Servo states at the step (K, 5).
        applied: Wrench the actuators applied from the step on (K, 3).
    """

    t: np.ndarray
    requested: np.ndarray
    commands: np.ndarray
    achieved: np.ndarray
    feasible: np.ndarray
    refused: np.ndarray
    actuators: np.ndarray
    applied: np.ndarray

    def cut(self, n: int) -> ActuatorTrace:
        """The first ``n`` steps."""
        return ActuatorTrace(*(getattr(self, f)[:n] for f in self.__dataclass_fields__))


#: What a controller is given of the true state: ``(eta, nu, t) -> (eta, nu, t)``.
SeenState = Callable[[np.ndarray, np.ndarray, float], tuple[np.ndarray, np.ndarray, float]]


def simulate_actuated(controller: ControllerConfig, plant_set: str, step_s: float,
                      disturbance_scale: float, eta0: Sequence[float], nu0: Sequence[float],
                      reference: Reference, duration_s: float, control_period_s: float,
                      actuators: CyberShip2ActuatorParams,
                      allocator: AllocatorConfig | None = None, name: str = "",
                      progress: Callable[[str], None] | None = None,
                      allocator_actuators: CyberShip2ActuatorParams | None = None,
                      seen: SeenState | None = None,
                      stop_when: Callable[[float, np.ndarray], bool] | None = None,
                      faults: Sequence[ActuatorFault] = (), faults_reported: bool = True
                      ) -> tuple[RunLog, ActuatorTrace, dict]:
    """Run one closed loop through the allocator and the actuator model.

    Args:
        controller: The law (its ``anti_windup`` option decides what the fed-back achieved
            wrench does).
        plant_set: Parameter set of the simulated hull.
        step_s: Hull and servo integration step [s]; ``control_period_s`` a multiple of it.
        disturbance_scale: Factor on the eq. 48 disturbance.
        eta0: Initial pose [m, m, rad] (NED).
        nu0: Initial body velocity [m/s, m/s, rad/s] (FRD).
        reference: Reference (world NED).
        duration_s: Simulated time [s].
        control_period_s: Control (and allocation) period [s].
        actuators: Actuator figures, limits and dynamics.
        allocator: Allocation weights.
        name: Run name.
        progress: Called with a one-line status every 10 % (None: silent).
        allocator_actuators: The actuator set the allocator believes in (default:
            ``actuators``, the simulated one).
        seen: What the controller is given of the true ``(eta, nu, t)``: it gets (and the
            log records) ``seen(eta, nu, t)`` and the reference is sampled at that time, one
            step at a time, as the controller node does. The apps pass
            :func:`usv_msgs_py.wire.state_through_odometry` (the odometry message's
            arithmetic; with a reference read from a Path this is the DDS loop bit for
            bit). None: the exact simulated state at ``k * control_period_s``.
        stop_when: Called after each control step with its time and the true tracking
            error ``eta - x_r`` (heading wrapped); ``True`` ends the run there (None: runs
            ``duration_s``).
        faults: Actuator faults of the simulated vessel (:mod:`usv_sim.faults`).
        faults_reported: The allocator is told of each fault from the first control step at
            or after it (as a driver reporting on ``actuator_faults``): the unit is pinned at
            zero when switched off, else at its measured value, updated every step; False:
            the allocator goes on believing in it.

    Returns:
        ``(log, trace, info)``: the :class:`RunLog` (``tau`` is the controller's command),
        the actuator trace, and ``{"diverged_at_s", "wall_time_s"}``.
    """
    law = make_controller(controller, control_period_s)
    hull = VesselSimulation(parameter_set(plant_set), step_s, disturbance_scale,
                            np.asarray(eta0, float), np.asarray(nu0, float))
    vessel = ActuatedSimulation(hull, actuators, faults=faults)
    alloc = ThrustAllocator(CyberShip2Actuators(allocator_actuators or actuators), allocator)
    reported = faults if faults_reported else ()
    steps = int(round(duration_s / control_period_s))
    times = np.arange(steps + 1) * control_period_s
    refs = None if seen is not None else reference.sample_many(times)
    recorder = LogRecorder(steps + 1)
    trace = ActuatorTrace(times.copy(), *(np.full((steps + 1, m), np.nan)
                                          for m in (3, 5, 3)),
                          np.zeros(steps + 1, bool), np.zeros(steps + 1, bool),
                          np.full((steps + 1, 5), np.nan),
                          np.full((steps + 1, 3), np.nan))
    active = np.ones((), bool)
    diverged = None
    meter = StepProgress(progress, steps, name)
    n = 0
    for k in range(steps + 1):
        if seen is not None:
            eta, nu, t = seen(vessel.eta, vessel.nu, vessel.t)
            ref = reference.sample(t)
            x_r, x_r_dot, x_r_ddot = ref.x_r, ref.x_r_dot, ref.x_r_ddot
        else:
            t, eta, nu = float(times[k]), vessel.eta, vessel.nu
            x_r, x_r_dot, x_r_ddot = refs[0][k], refs[1][k], refs[2][k]
        try:
            tau = law.step(t, eta, nu, x_r, x_r_dot, x_r_ddot)
        except ArithmeticError:
            diverged = t
            break
        recorder(BatchStep(k, t, eta, nu, x_r, x_r_dot, x_r_ddot, tau, law.state,
                           vessel.current_disturbance(), active, hull.plant,
                           (vessel.eta, vessel.nu) if seen is not None else None))
        if reported:
            alloc.set_unavailable(unavailable_now(vessel.t, reported, vessel.actuators))
        result = alloc.allocate(tau, float(nu[0]), dt=control_period_s)
        law.feed_achieved(result.achieved)
        trace.t[k] = t
        trace.requested[k], trace.commands[k], trace.achieved[k] = (tau, result.commands,
                                                                    result.achieved)
        trace.feasible[k], trace.refused[k] = result.feasible, result.refused
        trace.actuators[k], trace.applied[k] = vessel.actuators, vessel.tau
        n = k + 1
        if not np.isfinite(tau).all():
            diverged = t
            break
        if stop_when is not None:
            error = vessel.eta - x_r
            error[2] = wrap_angle(float(error[2]))
            if stop_when(t, error):
                break
        if k == steps:
            break
        vessel.set_command(result.commands)
        vessel.advance(control_period_s)
        if not (vessel.healthy and np.isfinite(vessel.eta).all()):
            diverged = t
            break
        meter(k, t)
    wall = meter.elapsed()
    log = recorder.log(name, {"controller": law.name})
    return log, trace.cut(n), {"diverged_at_s": diverged, "wall_time_s": wall}


def unavailable_now(t: float, faults: Sequence[ActuatorFault], values: np.ndarray
                    ) -> dict[int, float]:
    """What a driver reports at ``t`` [s]: each failed unit and the value it holds.

    A unit switched off (``zero``) is reported at zero, a stuck or drifting one at its
    measured value ``values[i]`` (the actuator states).
    """
    return {f.index: (0.0 if f.kind is FaultKind.ZERO else float(values[f.index]))
            for f in faults if t >= f.at_s - 1e-12}


@dataclass(frozen=True)
class MinimumTimeFigures:
    """The minimum time of a run's start error: time-optimal, and the capability-box bound.

    Attributes:
        time_s: The figure the ratios divide by [s]: the time-optimal manoeuvre's ``T*`` when
            IPOPT converged, else the capability-box bound (``source`` says which).
        box_s: The capability-box lower bound [s] (:func:`minimum_time_box_for`).
        optimal_s: The time-optimal ``T*`` [s] (None: not computed or not converged).
        source: ``"time-optimal"`` or ``"capability box"``.
        status: IPOPT's status, or why there is no ``T*``.
        disturbance_scale: The eq. 48 scale of the manoeuvre.
        replay_error: ``[planar m, heading rad, velocity m/s, yaw rate rad/s]`` errors at the
            end of the replay of the optimal commands through the numpy plant (None: none).
        replay_in_band: The replay ended within twice the terminal tolerances.
        tolerances: ``[position m, heading rad, velocity m/s, yaw rate rad/s]`` of the terminal
            set.
        wall_time_s: Wall time of the computation [s].
    """

    time_s: float
    box_s: float
    optimal_s: float | None
    source: str
    status: str
    disturbance_scale: float = 0.0
    replay_error: tuple[float, ...] | None = None
    replay_in_band: bool = False
    tolerances: tuple[float, ...] = ()
    wall_time_s: float = 0.0

    @property
    def optimal(self) -> bool:
        """The time-optimal manoeuvre converged (``time_s`` is ``T*``)."""
        return self.optimal_s is not None


def minimum_time_box_for(log: RunLog, model_set: str, limits: Sequence[float]) -> float:
    """Capability-box rest-to-rest time [s] over the run's initial error under ``limits``.

    :func:`usv_control.analysis.fixed_time.minimum_time_s` with the accelerations of
    :func:`~usv_control.analysis.fixed_time.max_accelerations` for the box ``limits`` (the
    per-axis capability, each met alone: an optimistic box, so the time is a lower bound).
    """
    a_xy, a_psi = max_accelerations(CyberShip2(parameter_set(model_set)).M, limits)
    e0 = log.error[0]
    return float(minimum_time_s(math.hypot(e0[0], e0[1]), e0[2], a_xy, a_psi))


def minimum_time_for(log: RunLog, model_set: str, limits: Sequence[float],
                     reference: Reference | None = None,
                     actuators: CyberShip2ActuatorParams | None = None,
                     disturbance_scale: float = 0.0, position_band_m: float = 0.01,
                     heading_band_rad: float = 0.01, t_max: float = 60.0
                     ) -> MinimumTimeFigures:
    """The minimum time of the run's start: the time-optimal manoeuvre, failing soft to the box.

    The manoeuvre (:func:`usv_control.analysis.minimum_time.minimum_time_actuated`,
    docs/minimum_time.md) starts from the run's first logged pose and velocity with the
    actuators at rest and ends inside the settling bands, moving with ``reference``, under
    ``actuators`` and the eq. 48 disturbance at ``disturbance_scale``, for ``T`` up to
    ``t_max`` [s] (the run's duration: a slower manoeuvre could not settle a run). Without a
    reference, or when IPOPT does not converge, ``time_s`` is the capability-box bound
    (:func:`minimum_time_box_for`) and ``source`` says so.
    """
    import dataclasses

    from usv_control.analysis.minimum_time import TerminalTolerances, minimum_time_actuated

    box = minimum_time_box_for(log, model_set, limits)
    if reference is None or actuators is None:
        return MinimumTimeFigures(box, box, None, "capability box",
                                  "no reference or actuator set given", disturbance_scale)
    tol = dataclasses.replace(TerminalTolerances(), position_m=position_band_m,
                              heading_rad=heading_band_rad)
    start = float(log.t[0])
    if abs(start) > 1e-9:  # the reference is the scenario's from t = 0
        return MinimumTimeFigures(box, box, None, "capability box",
                                  f"the log starts at t = {start:g} s, not 0", disturbance_scale)
    r = minimum_time_actuated(reference, log.eta[0], log.nu[0], plant=model_set,
                              actuators=actuators, disturbance_scale=disturbance_scale,
                              tolerances=tol, box_time_s=box, t_max=t_max)
    replay = (tuple(float(x) for x in r.replay_error)
              if np.all(np.isfinite(r.replay_error)) else None)
    common = {"disturbance_scale": disturbance_scale, "replay_error": replay,
              "replay_in_band": r.replay_in_band, "tolerances": tuple(tol.limits.tolist()),
              "wall_time_s": r.wall_time_s}
    if r.success and math.isfinite(r.time_s):
        return MinimumTimeFigures(float(r.time_s), box, float(r.time_s), "time-optimal",
                                  r.status, **common)
    return MinimumTimeFigures(box, box, None, "capability box",
                              f"IPOPT did not converge ({r.status})", **common)


def actuator_metrics(trace: ActuatorTrace, actuators: CyberShip2ActuatorParams,
                     settle_from_s: float = 5.0) -> dict:
    """Peak, total variation, saturation time and energy of one run's actuator commands.

    Keys: ``peak`` (max |command| per actuator, rad/s or rad), ``peak_fraction`` (of its
    limit), ``total_variation`` (Σ|Δcommand|), ``total_variation_after_5s``,
    ``saturated_time_s`` (steps whose request was not met, times the period),
    ``saturated_time_axes_s`` (per wrench axis, |achieved − requested| > 1e-6),
    ``saturated_fraction``, ``achieved_energy`` (∫ τ_achievedᵀ τ_achieved dt, N² s) and
    ``propeller_effort_s`` (∫ Σ (n_i / n_i,max)² dt over the three propellers).
    """
    t, c = trace.t, trace.commands
    if len(t) < 2:
        raise ValueError("an actuator trace needs at least two steps")
    dt = np.diff(t)
    held = np.append(dt, 0.0)
    upper = np.asarray(actuators.upper, float)
    lower = np.asarray(actuators.lower, float)
    limit = np.maximum(np.abs(upper), np.abs(lower))
    peak = np.max(np.abs(c), axis=0)
    miss = np.abs(trace.achieved - trace.requested) > SATURATION_TOLERANCE
    energy, _ = control_energy(t, trace.achieved)
    n_norm = c[:, :3] / limit[:3]
    return {
        "peak": peak.tolist(),
        "peak_fraction": (peak / limit).tolist(),
        "total_variation": total_variation(c).tolist(),
        "total_variation_after_5s": total_variation(c, t, t_from=float(t[0]) + settle_from_s
                                                    ).tolist(),
        "saturated_time_s": float(np.sum(held[~trace.feasible])),
        "saturated_time_axes_s": [float(np.sum(held[miss[:, i]])) for i in range(3)],
        "saturated_fraction": float(np.sum(held[~trace.feasible]) / (t[-1] - t[0])),
        "refused_steps": int(np.count_nonzero(trace.refused)),
        "achieved_energy": energy,
        "propeller_effort_s": float(np.sum(np.sum(n_norm**2, axis=1) * held)),
    }


def plot_actuator_commands(traces: Mapping[str, ActuatorTrace], out_dir: Path,
                           filename: str) -> Path:
    """One figure: the five actuator commands (rpm, degrees) of several runs, overlaid."""
    from usv_control.analysis.plots import new_figure, plot_decimated, save_figure

    fig, axes = new_figure(5, height=1.7)
    labels = ("n1 [rpm]", "n2 [rpm]", "n3 [rpm]", "δ1 [deg]", "δ2 [deg]")
    for run, trace in traces.items():
        scale = np.array([_RPM, _RPM, _RPM, 180.0 / math.pi, 180.0 / math.pi])
        values = trace.commands * scale
        for i in range(5):
            plot_decimated(axes[i, 0], trace.t, values[:, i], label=run, lw=0.8)
    for i in range(5):
        axes[i, 0].set_ylabel(labels[i])
        axes[i, 0].grid(True, alpha=0.3)
    axes[0, 0].legend(loc="best", fontsize=8)
    axes[4, 0].set_xlabel("t [s]")
    fig.suptitle("actuator commands")
    return save_figure(fig, Path(out_dir) / filename)


def _f(x: float | None, digits: int = 3) -> str:
    if x is None or not math.isfinite(x):
        return "never" if x is None else str(x)
    return f"{x:.{digits}g}"


#: The heading a vessel that lost an actuator should still hold [rad] (the target for actuator
#: faults, docs/nodes.md#actuator-faults).
FAULT_HEADING_LIMIT_RAD = 0.05


def fault_metrics(log: RunLog, fault: ActuatorFault) -> dict:
    """Tracking after ``fault``: the largest heading and planar errors from its time on."""
    after = log.t >= fault.at_s - 1e-12
    e = log.error[after]
    planar = np.hypot(e[:, 0], e[:, 1])
    return {"actuator": fault.actuator, "at_s": fault.at_s, "kind": fault.kind.value,
            "max_heading_error_after_rad": float(np.abs(e[:, 2]).max()) if e.size else None,
            "max_position_error_after_m": float(planar.max()) if e.size else None,
            "rms_position_after_m": float(np.sqrt(np.mean(planar ** 2))) if e.size else None}


def fault_report(metrics: Mapping[str, Mapping], fault: ActuatorFault, reported: bool,
                 before: Sequence[float], after: Sequence[float]) -> list[str]:
    """Markdown lines of the report's actuator-fault section (metrics: name -> with ``fault``)."""
    lim = FAULT_HEADING_LIMIT_RAD
    lines = ["## Actuator fault", "",
             f"At t = {fault.at_s:g} s the {fault.actuator.replace('_', ' ')} fails "
             f"(`{fault.kind.value}`); the allocator is "
             + ("told at once (the driver reports it) and allocates over the others."
                if reported else "**not** told and goes on allocating to it."), "",
             "| capability at rest | X [N] | Y [N] | N [N m] |", "|---|---|---|---|",
             "| before | " + " | ".join(f"{v:.3g}" for v in before) + " |",
             "| after | " + " | ".join(f"{v:.3g}" for v in after) + " |", "",
             f"| run | max heading error after [rad] | within {lim:g} rad | max planar error "
             "after [m] | RMS planar error after [m] |", "|---|---|---|---|---|"]
    for name, m in metrics.items():
        f = m.get("fault") or {}
        h = f.get("max_heading_error_after_rad")
        ok = "yes" if h is not None and h <= lim else "**no**"
        lines.append(f"| {name} | {_f(h)} | {ok} | {_f(f.get('max_position_error_after_m'))} | "
                     f"{_f(f.get('rms_position_after_m'))} |")
    return lines + [""]


def actuator_report(metrics: Mapping[str, Mapping], variants: Mapping[str, tuple[str, str]],
                    limits: Sequence[float], minimum: MinimumTimeFigures | float,
                    figures: Sequence[Path] = ()) -> list[str]:
    """Markdown lines of the report's actuator section.

    Args:
        metrics: Run name -> metrics (with ``actuators``, ``settling_ratio`` and
            ``settling_ratio_box``).
        variants: Run name -> ``(controller, anti-windup mode)``.
        limits: Per-axis capability [N, N, N m] used for the capability-box bound.
        minimum: The minimum time of the start error (:func:`minimum_time_for`); a float is
            taken as the capability-box bound alone.
        figures: Actuator-command figures (linked by file name).
    """
    if not isinstance(minimum, MinimumTimeFigures):
        minimum = MinimumTimeFigures(float(minimum), float(minimum), None, "capability box",
                                     "not computed")
    box_text = (f"Capability-box lower bound (each axis alone at its capability, all box "
                f"corners at once, rest to rest, bang-bang; `fixed_time.minimum_time_s`): "
                f"{minimum.box_s:.3g} s.")
    if minimum.optimal:
        calm = ("calm water" if minimum.disturbance_scale == 0.0 else
                f"eq. 48 disturbance x{minimum.disturbance_scale:g}")
        replay = ""
        if minimum.replay_error is not None:
            e = minimum.replay_error
            replay = (f" Its commands replayed through the simulated plant (1 ms) end "
                      f"{e[0]:.3g} m / {e[1]:.3g} rad from the reference, velocity "
                      f"{e[2]:.2g} m/s and yaw rate {e[3]:.2g} rad/s off "
                      + ("(within twice the terminal set)." if minimum.replay_in_band else
                         "(**outside twice the terminal set**: treat the time with care)."))
        head = (f"Minimum time of the start error: **{minimum.time_s:.3g} s**, the time-optimal "
                f"manoeuvre through these actuators and their servos ({calm}; CasADi + IPOPT, "
                f"docs/minimum_time.md): the earliest time the vessel can be inside the "
                f"settling bands while moving with the reference.{replay} {box_text}")
    else:
        head = (f"Minimum time of the start error: the time-optimal manoeuvre is not available "
                f"({minimum.status}), so the ratio column uses the **capability-box lower "
                f"bound** instead. {box_text}")
    lines = ["## Real actuators: allocation, saturation, anti-windup", "",
             f"Capability at rest (each axis alone): |X| ≤ {limits[0]:.3g} N, "
             f"|Y| ≤ {limits[1]:.3g} N, |N| ≤ {limits[2]:.3g} N·m. {head}", "",
             "| run | controller | anti-windup | settling [s] | ratio to min. time | "
             "ratio to capability-box lower bound | "
             "RMSE pos. [m] | RMSE heading [rad] | saturated [s] | saturated N [s] | "
             "energy [N² s] | propeller effort [s] | RMSE f̂ − f_u x/y/ψ |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for name, m in metrics.items():
        kind, mode = variants.get(name, (name, "none"))
        a = m["actuators"]
        est = m.get("estimation_rmse")
        est = "/".join(_f(x, 2) for x in est) if est is not None else "–"
        lines.append(
            f"| {name} | {kind} | {mode} | {_f(m.get('settling_time_s'))} | "
            f"{_f(m.get('settling_ratio'))} | {_f(m.get('settling_ratio_box'))} | "
            f"{_f(m.get('rmse_position_m'))} | "
            f"{_f(m.get('rmse_heading_rad'))} | {_f(a['saturated_time_s'])} | "
            f"{_f(a['saturated_time_axes_s'][2])} | {_f(a['achieved_energy'])} | "
            f"{_f(a['propeller_effort_s'])} | {est} |")
    lines += ["", "Actuator commands: peak (fraction of the limit) and total variation "
              "Σ|Δ| after 5 s (chattering; rad/s for n, rad for δ).", "",
              "| run | " + " | ".join(f"peak {n}" for n in ACTUATOR_NAMES) + " | "
              + " | ".join(f"TV {n}" for n in ACTUATOR_NAMES) + " |",
              "|---|" + "---|" * 10]
    for name, m in metrics.items():
        a = m["actuators"]
        lines.append(f"| {name} | " + " | ".join(_f(x, 2) for x in a["peak_fraction"])
                     + " | " + " | ".join(_f(x, 3) for x in a["total_variation_after_5s"])
                     + " |")
    lines += ["", *verdict(metrics, variants), ""]
    for fig in figures:
        lines += [f"![{Path(fig).stem}]({Path(fig).name})", ""]
    return lines


def verdict(metrics: Mapping[str, Mapping], variants: Mapping[str, tuple[str, str]]
            ) -> list[str]:
    """Plain statements: best run per mode by steady RMSE, and whether RBF-FTFOSMC leads."""
    out = []
    modes = sorted({mode for _, mode in variants.values()} or {"none"})
    for mode in modes:
        runs = {variants[n][0]: m for n, m in metrics.items() if variants[n][1] == mode}
        if "rbf_ftfosmc" not in runs or len(runs) < 2:
            continue

        def score(m: Mapping) -> tuple[float, float]:
            p, h = m.get("rmse_position_m"), m.get("rmse_heading_rad")
            return (h if h is not None else math.inf, p if p is not None else math.inf)

        ranked = sorted(runs, key=lambda k: score(runs[k]))
        best = ranked[0]
        rbf = runs["rbf_ftfosmc"]
        settled = [k for k in runs if runs[k].get("settling_time_s") is not None]
        text = (f"- anti-windup `{mode}`: lowest steady heading RMSE {best} "
                f"({_f(score(runs[best])[0])} rad; RBF-FTFOSMC {_f(score(rbf)[0])} rad, "
                f"position {_f(score(rbf)[1])} m). Settled: "
                f"{', '.join(settled) if settled else 'none'}. ")
        if not settled:
            text += ("No run settles: no law tracks with these actuators, the RMSEs only rank "
                     "failing runs, and no claim that one law beats another follows.")
        elif "rbf_ftfosmc" in settled and min(
                settled, key=lambda k: runs[k]["settling_time_s"]) == "rbf_ftfosmc":
            text += "RBF-FTFOSMC settles first and beats the baselines here."
        else:
            text += "RBF-FTFOSMC does **not** beat the baselines here."
        out.append(text)
    return out
