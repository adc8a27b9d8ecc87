"""Offline closed-loop runs of a scenario: every controller on the same plant and reference.

The loop is the same computation the ROS nodes perform, without DDS: at each control step
the reference is sampled, the controller object maps the measurement to ``tau``, and the plant
is integrated with RK4 under a zero-order hold of ``tau`` and the eq. 48 disturbance.
"""

from __future__ import annotations

import dataclasses
import json
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from usv_control.analysis.metrics import compute_metrics
from usv_control.analysis.runlog import RunLog, RunLogBuffer
from usv_control.config.nodes import SimulatorConfig, make_reference
from usv_control.config.scenario import ABLATIONS, ReferencePipeline, Scenario
from usv_control.control.bounds import total_time_bound
from usv_control.control.controllers import ControllerConfig, make_controller
from usv_control.control.trajectories import Reference, SampledReference, sample_poses
from usv_sim.parameters import parameter_set
from usv_sim.simulation import VesselSimulation

__all__ = ["RunSpec", "plan_runs", "reference_for", "run_experiment", "simulate", "summarise",
           "write_outputs"]

Progress = Callable[[str], None]

def _stderr(message: str) -> None:
    print(message, file=sys.stderr, flush=True)


@dataclass(frozen=True)
class RunSpec:
    """One closed-loop run: a name, a controller and a plant configuration."""

    name: str
    description: str
    controller: ControllerConfig
    simulator: SimulatorConfig


def plan_runs(scenario: Scenario) -> list[RunSpec]:
    """The scenario's main controllers, then its ablations, as run specifications."""
    runs = [RunSpec(kind, f"{kind} with the scenario gains", scenario.controller(kind),
                    scenario.simulator) for kind in scenario.controllers]
    for name in scenario.ablations:
        ab = ABLATIONS[name]
        sim = dataclasses.replace(scenario.simulator, **dict(ab.simulator_overrides))
        runs.append(RunSpec(name, ab.description,
                            scenario.controller(ab.controller, ab.controller_overrides), sim))
    return runs


def reference_for(scenario: Scenario) -> Reference:
    """The reference the controller sees: analytic, or rebuilt from a sampled path.

    The ``path`` pipeline samples exactly what the trajectory node publishes (one path of
    ``horizon_s`` from t = 0) and rebuilds it as the controller node does.
    """
    reference = make_reference(scenario.trajectory)
    if scenario.experiment.reference_pipeline is ReferencePipeline.ANALYTIC:
        return reference
    stamps, poses = sample_poses(reference, 0.0, scenario.trajectory_node.horizon_s,
                                 scenario.trajectory.path_period_s)
    return SampledReference(stamps, poses)


def simulate(run: RunSpec, reference: Reference, duration_s: float, control_period_s: float,
             progress: Progress | None = _stderr) -> RunLog:
    """Run one closed loop offline and return its log.

    Args:
        run: Controller and plant configuration.
        reference: Reference fed to the controller (world NED).
        duration_s: Simulated time [s].
        control_period_s: Control period [s]; an integer multiple of the simulator step.
            The run stops early (``meta["diverged_at_s"]``) if the vessel diverges.
        progress: Called with a one-line status every 10 % (None: silent).
    """
    sim = run.simulator
    vessel = VesselSimulation(parameter_set(sim.parameter_set), sim.step_s,
                              sim.disturbance_scale, sim.initial_pose_ned, sim.initial_velocity)
    controller = make_controller(run.controller, control_period_s)
    steps = int(round(duration_s / control_period_s))
    log = RunLogBuffer(steps + 1)
    wall0 = time.perf_counter()
    next_report = 0.1
    diverged_at = None
    times = np.arange(steps + 1) * control_period_s
    refs = reference.sample_many(times)  # the whole reference at once (vectorised)
    for k in range(steps + 1):
        t = k * control_period_s
        x_r, x_r_dot, x_r_ddot = refs[0][k], refs[1][k], refs[2][k]
        eta, nu = vessel.eta, vessel.nu
        tau = controller.step(t, eta, nu, x_r, x_r_dot, x_r_ddot)
        state = controller.state
        delta = vessel.current_disturbance()
        log.append(t, eta=eta, nu=nu, x_r=x_r, x_r_dot=x_r_dot,
                   x_r_ddot=x_r_ddot, tau=tau, error=state.error, surface=state.surface,
                   f_hat=state.f_hat, f_u=vessel.plant.lumped_uncertainty(eta, nu, delta),
                   delta=delta)
        if k == steps:
            break
        vessel.set_command(tau)
        vessel.advance(control_period_s)
        if not vessel.healthy:
            diverged_at = t
            break
        if progress is not None and k >= next_report * steps:
            elapsed = time.perf_counter() - wall0
            progress(f"  [{run.name}] {100 * k / steps:3.0f} %  t = {t:6.1f} s  "
                     f"({t / max(elapsed, 1e-9):5.1f}x real time)")
            next_report += 0.1
    wall = time.perf_counter() - wall0
    meta = {"controller": controller.name, "description": run.description,
            "control_period_s": control_period_s, "simulator_step_s": sim.step_s,
            "plant_parameter_set": sim.parameter_set,
            "nominal_model": run.controller.nominal_model, "wall_time_s": wall,
            "real_time_factor": duration_s / wall if wall > 0 else None,
            "diverged_at_s": diverged_at}
    return log.to_log(run.name, meta)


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
    for i, run in enumerate(runs, 1):
        if progress is not None:
            progress(f"run {i}/{len(runs)}: {run.name} ({run.description})")
        logs.append(simulate(run, reference, exp.duration_s, period, progress))
    return write_outputs(scenario, logs, out_dir, progress, plots)


def write_outputs(scenario: Scenario, logs: list[RunLog], out_dir: str | Path,
                  progress: Progress | None = _stderr, plots: bool = True) -> dict:
    """Write ``metrics.json``, the figures and ``report.md`` of a set of runs.

    Shared by the offline experiment and the DDS demo (logs read back from bags).

    Returns:
        The content of ``metrics.json``.
    """
    from usv_control.analysis.plots import plot_runs
    from usv_control.analysis.report import write_report

    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    result = summarise(scenario, logs)
    (out / "metrics.json").write_text(json.dumps(result, indent=2, allow_nan=False) + "\n")
    main = [log for log in logs if log.name in scenario.controllers] or logs
    figures = plot_runs(main, out) if plots else []
    if plots and len(logs) > len(main):
        figures += plot_runs(logs, out, prefix="all_")
    write_report(out / "report.md", {log.name: result[log.name] for log in logs},
                 result["fixed_time_bound_s"], figures,
                 scenario_summary(scenario), notes=report_notes(logs))
    if progress is not None:
        progress(f"wrote {out / 'metrics.json'}, {out / 'report.md'} and "
                 f"{len(figures)} figures")
    return result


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
