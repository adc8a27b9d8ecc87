"""Offline closed-loop runs of a scenario: every controller on the same plant and reference.

The loop is the same computation the ROS nodes perform, without DDS: at each control step
the reference is sampled, the controller object maps the measurement to ``tau``, and the plant
is integrated with RK4 under a zero-order hold of ``tau`` and the eq. 48 disturbance.
"""

from __future__ import annotations

import dataclasses
import json
import sys
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from usv_control.analysis.batch import LogRecorder, simulate_batch
from usv_control.analysis.metrics import compute_metrics
from usv_control.analysis.runlog import RunLog
from usv_control.config.nodes import InputMode, SimulatorConfig, make_reference
from usv_control.config.scenario import ABLATIONS, ReferencePipeline, Scenario
from usv_control.control.allocation import AllocatorConfig
from usv_control.control.bounds import total_time_bound
from usv_control.control.controllers import ControllerConfig
from usv_control.control.trajectories import Reference, SampledReference, sample_poses
from usv_msgs_py.wire import reference_through_path, state_through_odometry
from usv_sim.actuators import CyberShip2ActuatorParams
from usv_sim.faults import ActuatorFault
from usv_sim.parameters import parameter_set

__all__ = ["RunSpec", "plan_runs", "reference_for", "run_experiment", "simulate",
           "simulate_run", "summarise", "write_outputs"]

Progress = Callable[[str], None]

def _stderr(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


@dataclass(frozen=True)
class RunSpec:
    """One closed-loop run: a name, a controller and a plant configuration.

    With ``actuators`` the run goes through the thrust allocator and the actuator model
    (the simulator's ``input_mode: actuators``; :mod:`usv_control.analysis.actuated`).
    """

    name: str
    description: str
    controller: ControllerConfig
    simulator: SimulatorConfig
    actuators: CyberShip2ActuatorParams | None = None
    allocator: AllocatorConfig | None = None
    allocator_actuators: CyberShip2ActuatorParams | None = None
    anti_windup: str = "none"
    #: Actuator faults of the simulated vessel, and whether the allocator is told of them.
    faults: tuple[ActuatorFault, ...] = ()
    faults_reported: bool = True


def plan_runs(scenario: Scenario) -> list[RunSpec]:
    """The scenario's main controllers, then its ablations, as run specifications.

    With ``usv_experiment.anti_windup`` (a list of modes) each controller runs once per mode,
    named ``kind`` for ``none`` and ``kind+mode`` otherwise. With the simulator's
    ``input_mode: actuators`` every run goes through the allocator and the actuator model.
    """
    extra: dict = {}
    if scenario.simulator_node.input_mode is InputMode.ACTUATORS:
        weights, believed = ((scenario.allocator[1], scenario.allocator[2])
                             if scenario.allocator is not None else (None, None))
        extra = {"actuators": scenario.simulator_actuators, "allocator": weights,
                 "allocator_actuators": believed}
        if scenario.simulator_fault is not None:
            extra.update(faults=(scenario.simulator_fault[0],),
                         faults_reported=scenario.simulator_fault[1])
    runs = []
    for kind in scenario.controllers:
        if not scenario.anti_windup_variants:
            config = scenario.controller(kind)
            runs.append(RunSpec(kind, f"{kind} with the scenario gains", config,
                                scenario.simulator, anti_windup=config.common.anti_windup.value,
                                **extra))
            continue
        for mode in scenario.anti_windup_variants:
            name = kind if mode == "none" else f"{kind}+{mode}"
            runs.append(RunSpec(name, f"{kind} with the scenario gains, anti-windup {mode}",
                                scenario.controller(kind, {"anti_windup": mode}),
                                scenario.simulator, anti_windup=mode, **extra))
    for name in scenario.ablations:
        ab = ABLATIONS[name]
        sim = dataclasses.replace(scenario.simulator, **dict(ab.simulator_overrides))
        runs.append(RunSpec(name, ab.description,
                            scenario.controller(ab.controller, ab.controller_overrides), sim,
                            **extra))
    return runs


def reference_for(scenario: Scenario) -> Reference:
    """The reference the controller sees: analytic, or rebuilt from a sampled path.

    The ``path`` pipeline samples exactly what the trajectory node publishes (one path of
    ``horizon_s`` from t = 0), passes it through the Path message's arithmetic
    (:func:`usv_msgs_py.wire.reference_through_path`: nanosecond stamps, quaternion
    headings) and rebuilds it as the controller node does.
    """
    reference = make_reference(scenario.trajectory)
    if scenario.experiment.reference_pipeline is ReferencePipeline.ANALYTIC:
        return reference
    stamps, poses = sample_poses(reference, 0.0, scenario.trajectory_node.horizon_s,
                                 scenario.trajectory.path_period_s)
    return SampledReference(*reference_through_path(stamps, poses))


def simulate(run: RunSpec, reference: Reference, duration_s: float, control_period_s: float,
             progress: Progress | None = _stderr) -> RunLog:
    """Run one closed loop offline and return its log.

    This is the batch runner (:func:`usv_control.analysis.batch.simulate_batch`) with one
    vessel.

    Args:
        run: Controller and plant configuration.
        reference: Reference fed to the controller (world NED).
        duration_s: Simulated time [s].
        control_period_s: Control period [s]; an integer multiple of the simulator step.
            The run stops early (``meta["diverged_at_s"]``) if the vessel diverges.
        progress: Called with a one-line status every 10 % (None: silent).
    """
    return simulate_run(run, reference, duration_s, control_period_s, progress)[0]


def simulate_run(run: RunSpec, reference: Reference, duration_s: float,
                 control_period_s: float, progress: Progress | None = _stderr,
                 wire: bool = False) -> tuple[RunLog, object | None]:
    """:func:`simulate`, also returning the actuator trace of an actuated run (else None).

    An actuated run (``run.actuators``) is :func:`usv_control.analysis.actuated.
    simulate_actuated`: allocator at the control rate with the current surge speed, its
    achieved wrench fed back to the controller, servos and force model in the plant. With
    ``wire`` its controller sees the state as the odometry message carries it (the
    ``path`` reference pipeline: the DDS loop bit for bit); body-wrench runs ignore it.
    """
    sim = run.simulator
    if run.actuators is not None:
        from usv_control.analysis.actuated import simulate_actuated

        log, trace, info = simulate_actuated(
            run.controller, sim.parameter_set, sim.step_s, sim.disturbance_scale,
            sim.initial_pose_ned, sim.initial_velocity, reference, duration_s,
            control_period_s, run.actuators, run.allocator, run.name, progress,
            run.allocator_actuators, state_through_odometry if wire else None,
            faults=run.faults, faults_reported=run.faults_reported)
        wall = info["wall_time_s"]
        log.meta.update({"description": run.description, "control_period_s": control_period_s,
                         "simulator_step_s": sim.step_s, "plant_parameter_set": sim.parameter_set,
                         "nominal_model": run.controller.nominal_model, "wall_time_s": wall,
                         "real_time_factor": duration_s / wall if wall > 0 else None,
                         "diverged_at_s": info["diverged_at_s"], "input_mode": "actuators",
                         "anti_windup": run.anti_windup})
        return log, trace
    steps = int(round(duration_s / control_period_s))
    recorder = LogRecorder(steps + 1)
    result = simulate_batch(run.controller, parameter_set(sim.parameter_set), sim.step_s,
                            sim.disturbance_scale, np.asarray(sim.initial_pose_ned, float),
                            np.asarray(sim.initial_velocity, float), reference, duration_s,
                            control_period_s, [recorder], progress, run.name)
    wall = result.wall_time_s
    meta = {"controller": result.meta["controller"],
            "description": run.description,
            "control_period_s": control_period_s, "simulator_step_s": sim.step_s,
            "plant_parameter_set": sim.parameter_set,
            "nominal_model": run.controller.nominal_model, "wall_time_s": wall,
            "real_time_factor": duration_s / wall if wall > 0 else None,
            "diverged_at_s": result.diverged_at_s}
    return recorder.log(run.name, meta), None


def run_experiment(scenario: Scenario, out_dir: str | Path,
                   progress: Progress | None = _stderr, plots: bool = True) -> dict:
    """Run every planned run, then write ``metrics.json``, figures and ``report.md``.

    Returns:
        The content of ``metrics.json``.
    """
    exp = scenario.experiment
    period = 1.0 / scenario.controller_node.rate_hz
    reference = reference_for(scenario)
    runs = plan_runs(scenario)
    logs: list[RunLog] = []
    traces = {}
    for i, run in enumerate(runs, 1):
        if progress is not None:
            progress(f"run {i}/{len(runs)}: {run.name} ({run.description})")
        log, trace = simulate_run(run, reference, exp.duration_s, period, progress,
                                  wire=exp.reference_pipeline is ReferencePipeline.PATH)
        logs.append(log)
        if trace is not None:
            traces[run.name] = (trace, run)
    return write_outputs(scenario, logs, out_dir, progress, plots, traces or None)


def write_outputs(scenario: Scenario, logs: list[RunLog], out_dir: str | Path,
                  progress: Progress | None = _stderr, plots: bool = True,
                  traces: dict | None = None) -> dict:
    """Write ``metrics.json``, the figures and ``report.md`` of a set of runs.

    Shared by the offline experiment and the DDS demo (logs read back from bags).
    ``traces`` (run name -> ``(ActuatorTrace, RunSpec)``, actuated runs) adds the actuator
    metrics per run (``actuators``, ``actuator_capability``, ``minimum_time_s`` (the
    time-optimal manoeuvre's, or the box bound where it failed: ``minimum_time_source``),
    ``minimum_time_box_s``, ``settling_ratio`` and ``settling_ratio_box``, ``anti_windup``),
    one figure of
    the actuator commands per controller and the report's actuator section.

    Returns:
        The content of ``metrics.json``.
    """
    from usv_control.analysis.plots import plot_runs
    from usv_control.analysis.report import write_report

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    result = summarise(scenario, logs)
    section: list[str] = []
    if traces:
        section = _actuator_outputs(scenario, logs, traces, result, out, plots)
    (out / "metrics.json").write_text(json.dumps(result, indent=2, allow_nan=False) + "\n")
    main = [log for log in logs if log.name in scenario.controllers] or logs
    figures = plot_runs(main, out) if plots else []
    if plots and len(logs) > len(main):
        figures += plot_runs(logs, out, prefix="all_")
    write_report(out / "report.md", {log.name: result[log.name] for log in logs},
                 result["fixed_time_bound_s"], figures,
                 scenario_summary(scenario), notes=report_notes(logs))
    if section:
        report = out / "report.md"
        text = report.read_text(encoding="utf-8")
        head, sep, tail = text.partition("## Fixed-time bound")
        report.write_text(head + "\n".join(section) + "\n" + sep + tail if sep
                          else text + "\n" + "\n".join(section) + "\n", encoding="utf-8")
    if progress is not None:
        progress(f"wrote {out / 'metrics.json'}, {out / 'report.md'} and "
                 f"{len(figures)} figures")
    return result


def _actuator_outputs(scenario: Scenario, logs: list[RunLog], traces: dict, result: dict,
                      out: Path, plots: bool) -> list[str]:
    """Add the actuator metrics to ``result``, draw the command figures; the report lines."""
    from usv_control.analysis.actuated import (
        actuator_metrics,
        actuator_report,
        capability,
        fault_metrics,
        fault_report,
        minimum_time_for,
        plot_actuator_commands,
        unavailable_now,
    )

    first_trace, first_run = next(iter(traces.values()))
    limits = capability(first_run.actuators)
    by_name = {log.name: log for log in logs}
    exp = scenario.experiment
    minimum = minimum_time_for(by_name[next(iter(traces))], first_run.simulator.parameter_set,
                               limits, reference_for(scenario), first_run.actuators,
                               first_run.simulator.disturbance_scale, exp.position_band_m,
                               exp.heading_band_rad, t_max=max(exp.duration_s, 10.0))
    variants, metrics = {}, {}
    for name, (trace, run) in traces.items():
        m = result[name]
        m["actuators"] = actuator_metrics(trace, run.actuators)
        m["minimum_time_s"] = minimum.time_s
        m["minimum_time_box_s"] = minimum.box_s
        m["minimum_time_source"] = minimum.source
        m["minimum_time_status"] = minimum.status
        m["minimum_time_replay_error"] = (list(minimum.replay_error)
                                          if minimum.replay_error is not None else None)
        ts = m.get("settling_time_s")
        m["settling_ratio"] = (ts / minimum.time_s if ts is not None and minimum.time_s > 0
                               else None)
        m["settling_ratio_box"] = (ts / minimum.box_s if ts is not None and minimum.box_s > 0
                                   else None)
        m["anti_windup"] = run.anti_windup
        m["actuator_capability"] = limits.tolist()
        variants[name] = (run.controller.kind, run.anti_windup)
        metrics[name] = m
    figures = []
    if plots:
        for kind in dict.fromkeys(kind for kind, _ in variants.values()):
            group = {n: traces[n][0] for n, (k, _) in variants.items() if k == kind}
            figures.append(plot_actuator_commands(group, out, f"actuators_{kind}.png"))
    lines = actuator_report(metrics, variants, limits, minimum, figures)
    if first_run.faults:  # one fault per scenario (the simulator's fault.* keys)
        fault = first_run.faults[0]
        k = int(np.searchsorted(first_trace.t, fault.at_s - 1e-12))
        after = capability(first_run.actuators, 0.0, unavailable_now(
            fault.at_s, first_run.faults, first_trace.actuators[min(k, len(first_trace.t) - 1)]))
        for name, m in metrics.items():
            m["fault"] = fault_metrics(by_name[name], fault)
            m["actuator_capability_after_fault"] = after.tolist()
        lines += fault_report(metrics, fault, first_run.faults_reported, limits, after)
    return lines


def summarise(scenario: Scenario, logs: list[RunLog]) -> dict:
    """Metrics of every run plus the fixed-time bound, as written to ``metrics.json``.

    Top-level keys: ``scenario``, ``fixed_time_bound_s`` and one key per run name.
    """
    exp = scenario.experiment
    runs = {}
    for log in logs:
        metrics = compute_metrics(log, position_band=exp.position_band_m,
                                  heading_band=exp.heading_band_rad,
                                  steady_window_s=exp.steady_window_s)
        metrics["diverged_at_s"] = log.meta.get("diverged_at_s")
        metrics["wall_time_s"] = log.meta.get("wall_time_s")
        metrics["real_time_factor"] = log.meta.get("real_time_factor")
        metrics["description"] = log.meta.get("description")
        runs[log.name] = metrics
    gains = scenario.controller("rbf_ftfosmc").ftfosmc
    return {"scenario": scenario.name, "fixed_time_bound_s": total_time_bound(gains), **runs}


def scenario_summary(scenario: Scenario) -> dict:
    """Plain-dict description of the scenario for the report."""
    return {
        "scenario": scenario.name,
        "simulator": dataclasses.asdict(scenario.simulator),
        "trajectory": dataclasses.asdict(scenario.trajectory),
        "controller_rate_hz": scenario.controller_node.rate_hz,
        "experiment": {k: (v.value if hasattr(v, "value") else v)
                       for k, v in dataclasses.asdict(scenario.experiment).items()},
        "controllers": list(scenario.controllers),
        "ablations": list(scenario.ablations),
    }


def report_notes(logs: list[RunLog]) -> list[str]:
    """Per-run facts worth a line in the report (divergence, speed)."""
    notes = []
    for log in logs:
        meta = log.meta
        if meta.get("diverged_at_s") is not None:
            notes.append(f"{log.name}: diverged at t = {meta['diverged_at_s']:.3f} s "
                         "(run stopped; its metrics cover the part before)")
        rtf = meta.get("real_time_factor")
        if rtf:
            notes.append(f"{log.name}: {meta['wall_time_s']:.1f} s wall time, "
                         f"{rtf:.1f}x real time")
    return notes
