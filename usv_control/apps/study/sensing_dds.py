"""The sensing study's nominal point through the real nodes over DDS, lockstep or real time.

Lockstep (the default): ``usv_simulator`` steps one control period per command with its sensor
model on (the nominal settings and the study's first seed), publishing what the sensor has
available, the exact state and ``/clock``; ``usv_observer`` (``publish_on: clock``) fuses the
measurements and publishes its estimate at each step; ``usv_controller`` steps on it (``trigger:
odometry``). The loop runs on simulated time alone, as fast as the machine allows, whatever its
load (every wall-clock timeout is long; the recorder holds the simulator back when it falls
behind), so the numbers are the same on any machine. Real time (``lockstep=False``):
``usv_simulator`` (realtime, its sensor model on with the nominal settings and the study's first
seed, owning ``/clock``), ``usv_observer`` and ``usv_controller`` (at the nominal rate, stepping
on the observer's ``odom``) and ``usv_trajectory`` run as processes on their own domain with
localhost-only discovery, every topic recorded. Everything runs on the simulator's clock
(``use_sim_time``), which starts at 0 when the simulator starts, so the reference, the first
measurement and the first command have the offline run's timing; the simulator is started last,
once the controller is active and the path is out. The run is then read back from the bag, the
true state from ``ground_truth/odom`` with each command held from its stamp
(:func:`usv_control.bags.runlog.runlog_from_bag`), and scored with the offline metrics.

Real time is not simulated time: the measurement delivery is rounded to the simulator's timer
tick, and a node delayed by the machine's load acts late. So the numbers are compared with
tolerances (:data:`TOLERANCES`), not bit for bit, and the report gives both sides. On a machine
too slow for real time the simulator lets simulated time slip (``max_catch_up_periods: 1``)
rather than integrate late periods under one command; the report gives the real-time factor.
"""

from __future__ import annotations

import dataclasses
import enum
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import yaml

from usv_control.analysis.metrics import compute_metrics
from usv_control.analysis.sensing_study import SensingSpec
from usv_control.apps.bringup import (
    LOCKSTEP_WATCHDOG_S,
    RECORDED_LOCKSTEP_GATES,
    NodeSpec,
    ProcessGroup,
    ros_environment,
    wait_for,
)

__all__ = ["TOLERANCES", "run_nominal_over_dds"]

#: Agreement asked of the DDS run against the offline nominal median: settling time within
#: this fraction (or 0.1 s), steady position RMSE within this factor.
TOLERANCES = {"settling_relative": 0.25, "settling_absolute_s": 0.1, "rmse_factor": 2.0}
#: Simulator timer [Hz] (a measurement is published at the first tick after it is available:
#: a 10-12 ms late 50 Hz sample still reaches the observer before the next control step).
SIM_TICK_HZ = 200.0
#: Ground truth decimation of the ticks (100 Hz).
TRUTH_DECIMATION = 2
#: Topics the recorder counts for the lockstep simulator's backpressure (one message a step).
LOCKSTEP_STEP_TOPICS = ("ground_truth/odom", "odom", "cmd_wrench")
#: Steps the lockstep simulator may run ahead of the recorder.
RECORDER_LAG = 200
#: Below this real-time factor (simulated over wall time, from the simulator's final log line)
#: the run is reported as having fallen behind real time.
KEPT_PACE = 0.95


def _sensor_parameters(sensor) -> dict[str, Any]:
    out: dict[str, Any] = {"enabled": True}
    for f in dataclasses.fields(sensor):
        value = getattr(sensor, f.name)
        out[f.name] = value.value if isinstance(value, enum.Enum) else value
    return out


def params_document(scenario_file: Path, spec: SensingSpec, controller: str,
                    duration_s: float, lockstep: bool = True) -> dict:
    """The parameter file of the DDS run: the study file's node sections, adapted."""
    doc = yaml.safe_load(Path(scenario_file).read_text())
    nominal = spec.condition("nominal")
    sensor = dataclasses.replace(nominal.sensor, seed=spec.seeds[0])
    rate = nominal.rate_hz

    def section(name: str) -> dict:
        return dict((doc.get(name) or {}).get("ros__parameters", {}) or {})

    sim = section("usv_simulator")
    sim.update({"mode": "realtime", "odom_rate_hz": SIM_TICK_HZ, "publish_clock": True,
                "stop_after_s": float(duration_s), "ground_truth_decimation": TRUTH_DECIMATION,
                "watchdog_s": 0.5, "sensor": _sensor_parameters(sensor),
                # time starts once the controller, the observer and the recorder are matched
                "min_command_publishers": 1, "min_ground_truth_subscribers": 1,
                # a slow machine slows simulated time (every node runs on /clock) rather
                # than integrating late periods under one command
                "max_catch_up_periods": 1})
    ctrl = section("usv_controller")
    ctrl.update({"controller": controller, "rate_hz": float(rate), "trigger": "odometry",
                 "autostart": False, "input_timeout_s": float(spec.setup.timeout_s),
                 "use_sim_time": True})
    obs = section("usv_observer")
    obs.update({"publish_rate_hz": float(rate), "publish_on": "timer",
                "input": "pose" if sensor.mode.value == "pose" else "odometry",
                "use_sim_time": True})
    if not nominal.observer:
        raise ValueError("the DDS point needs the nominal condition with the observer on")
    if lockstep:
        sim.update({"mode": "lockstep", "odom_rate_hz": float(rate), "publish_clock": True,
                    "ground_truth_decimation": 1, "watchdog_s": LOCKSTEP_WATCHDOG_S,
                    # the recorder on the measurements and the truth, the observer on the
                    # measurements before the first state; until the first measurement comes
                    # out nothing can answer: the simulator runs up to it
                    "min_odom_subscribers": 1, "min_ground_truth_subscribers": 1,
                    "min_measurement_subscribers": 2, "run_up_to_measurement": True,
                    "max_recorder_lag": RECORDER_LAG})
        for key in ("min_command_publishers", "max_catch_up_periods"):
            sim.pop(key, None)
        obs.update({"publish_on": "clock"})
        # the first command only once every cmd_wrench subscriber of the loop hears it: the
        # simulator, the recorder and (its model input) the observer; a command sent before
        # the simulator is matched is lost, and the loop stalls on a state already answered
        ctrl.update({k: int(v) for k, v in RECORDED_LOCKSTEP_GATES["usv_controller"].items()})
        if str(obs.get("wrench_input", "cmd_wrench")) == "cmd_wrench":
            ctrl["min_command_subscribers"] += 1
    traj = section("usv_trajectory")
    traj.update({"start_at_now": False, "start_time_s": 0.0, "use_sim_time": True,
                 "horizon_s": max(float(traj.get("horizon_s", 70.0)), duration_s + 5.0)})
    return {"usv_simulator": {"ros__parameters": sim},
            "usv_controller": {"ros__parameters": ctrl},
            "usv_observer": {"ros__parameters": obs},
            "usv_trajectory": {"ros__parameters": traj},
            "usv_recorder": {"ros__parameters": {"use_sim_time": True, **(
                {"progress_topics": list(LOCKSTEP_STEP_TOPICS)} if lockstep else {})}}}


def _pace(log_path: Path) -> float | None:
    """Real-time factor of the simulator from its ``simulation ended`` log line (None if absent)."""
    import re

    try:
        text = log_path.read_text(errors="replace")
    except OSError:
        return None
    m = re.search(r"simulation ended at t = ([0-9.]+) s:.*?; ([0-9.]+) s wall time", text)
    if m is None or float(m.group(2)) <= 0.0:
        return None
    return float(m.group(1)) / float(m.group(2))


def run_nominal_over_dds(spec: SensingSpec, scenario_file: str | Path, controller: str,
                         out_dir: Path, offline: dict | None, duration_s: float | None = None,
                         domain: int | None = None, lockstep: bool = True) -> dict:
    """Run the nominal point of ``controller`` over DDS and compare it with ``offline``.

    Args:
        spec: The loaded study.
        scenario_file: The study file (its node sections are the nodes' parameters).
        controller: The law to run.
        out_dir: Where the parameter file, the bag and the node logs go.
        offline: The study summary entry of (nominal, controller), or None.
        duration_s: Simulated (and wall) time [s]; default the study's duration.
        domain: ``ROS_DOMAIN_ID`` (default ``$ROS_DOMAIN_ID`` or 42).
        lockstep: Step the loop on simulated time (default) rather than in real time.

    Returns:
        ``{"ok", "metrics", "offline", "lines", "bag", "wall_time_s"}``; ``ok`` is whether
        every :data:`TOLERANCES` check held (False with the reason when the run failed).
    """
    from usv_control.bags.runlog import runlog_from_bag

    duration = float(duration_s if duration_s is not None else spec.setup.duration_s)
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    params = out_dir / "params.yaml"
    params.write_text(yaml.safe_dump(params_document(Path(scenario_file), spec, controller,
                                                     duration, lockstep)))
    how = "lockstep on simulated time" if lockstep else "in real time"
    bag = out_dir / "bag"
    if bag.exists():
        import shutil

        shutil.rmtree(bag)
    if domain is None:
        domain = int(os.environ.get("ROS_DOMAIN_ID", "42"))
    env = ros_environment(domain, localhost=True, log_dir=out_dir / "logs" / "ros")
    say = print if sys.stderr is None else (lambda m: print(m, file=sys.stderr, flush=True))
    say(f"DDS nominal point: {controller}, {duration:g} s {how} on ROS_DOMAIN_ID "
        f"{domain} (localhost only), bag {bag}")
    wall0 = time.perf_counter()
    try:
        with ProcessGroup(env, out_dir / "logs") as group:
            group.start(NodeSpec("usv_recorder", params, {"output": str(bag)}))
            wait_for(lambda: any(bag.glob("*.mcap")), 30.0, "the recorder to open the bag",
                     group)
            for node in ("usv_trajectory", "usv_observer", "usv_controller"):
                group.start(NodeSpec(node, params))
            arm = subprocess.run([sys.executable, "-m", "usv_control.apps.lifecycle", "set",
                                  "usv_controller", "configure", "activate"], env=env,
                                 capture_output=True, text=True, timeout=120)
            if arm.returncode != 0:
                raise RuntimeError("controller did not activate: " + arm.stderr.strip())
            group.start(NodeSpec("usv_simulator", params))
            wait_for(lambda: group.returncode("usv_simulator") is not None,
                     duration * 4 + 60.0, "the simulation to finish", group)
            codes = group.stop()
    except (RuntimeError, TimeoutError, subprocess.TimeoutExpired) as exc:
        return {"ok": False, "lines": [f"The DDS run failed: {exc}"], "bag": str(bag)}
    wall = time.perf_counter() - wall0
    bad = {n: c for n, c in codes.items() if c not in (0, None)}
    log = runlog_from_bag(bag, name=f"{controller} over DDS", state_topic="ground_truth/odom")
    # stamps are simulated time from 0 (the simulator owns /clock): put the rows back there, so
    # a first state the recorder subscribed too late for does not shift the settling time
    log.t = log.t + log.meta["t0_s"]
    s = spec.setup
    m = compute_metrics(log, s.position_band_m, s.heading_band_rad,
                        min(s.steady_window_s, 0.5 * duration))
    tv = sum(m["tau_total_variation"]) / max(m["duration_s"], 1e-9)
    got = {"settling_time_s": m["settling_time_s"], "rmse_position_m": m["rmse_position_m"],
           "tau_total_variation_per_s": tv, "rows": len(log)}
    lines = [f"`{controller}` at the nominal point through the nodes (simulator with its "
             f"sensor, usv_observer, usv_controller at {spec.condition('nominal').rate_hz:g} "
             f"Hz) over DDS {how}, {duration:g} s, sensor seed {spec.seeds[0]}, scored "
             "on `ground_truth/odom` from the bag:", "",
             "| | settling [s] | steady RMSE [m] | TV of tau [N/s] |", "|---|---|---|---|"]

    def row(label: str, d: dict) -> str:
        ts, rm, tv_ = (d.get(k) for k in ("settling_time_s", "rmse_position_m",
                                          "tau_total_variation_per_s"))
        return (f"| {label} | {'never' if ts is None else f'{ts:.3g}'} | "
                f"{'-' if rm is None else f'{rm:.3g}'} | {'-' if tv_ is None else f'{tv_:.3g}'} |")

    lines.append(row("DDS", got))
    ok = not bad
    if offline is not None and duration == s.duration_s:
        ref = offline["median"]
        lines.append(row("offline (median of the seeds)", ref))
        checks = []
        if ref["settling_time_s"] is None or got["settling_time_s"] is None:
            checks.append(ref["settling_time_s"] is None and got["settling_time_s"] is None)
        else:
            allowed = max(TOLERANCES["settling_relative"] * ref["settling_time_s"],
                          TOLERANCES["settling_absolute_s"])
            checks.append(abs(got["settling_time_s"] - ref["settling_time_s"]) <= allowed)
        if ref["rmse_position_m"] and got["rmse_position_m"]:
            ratio = got["rmse_position_m"] / ref["rmse_position_m"]
            f = TOLERANCES["rmse_factor"]
            checks.append(1.0 / f <= ratio <= f)
        ok = ok and all(checks)
        lines += ["", ("Agreement: " + ("within" if ok else "OUTSIDE") + " the tolerances "
                       f"(settling within {100 * TOLERANCES['settling_relative']:g} % or "
                       f"{TOLERANCES['settling_absolute_s']:g} s, steady RMSE within a factor "
                       f"{TOLERANCES['rmse_factor']:g})." + (f" Node exit codes: {bad}."
                                                            if bad else ""))]
    else:
        lines += ["", "No offline run of the same duration to compare with."]
    expected = (int(round(duration * spec.condition("nominal").rate_hz)) + 1 if lockstep
                else int(duration * SIM_TICK_HZ / TRUTH_DECIMATION))
    pace = _pace(out_dir / "logs" / "usv_simulator.log")
    got["real_time_factor"] = pace
    got["lockstep"] = lockstep
    if pace is not None and pace < KEPT_PACE and not lockstep:
        lines.append(f"The machine could not keep real time: simulated time ran at {pace:.2f}x "
                     "the wall clock (the simulator lets it slip rather than integrate late "
                     "periods under one command; every node runs on its /clock).")
    lines.append(f"Wall time of the DDS run {wall:.1f} s; the simulator at "
                 f"{'?' if pace is None else f'{pace:.3f}'}x real time; {len(log)} "
                 f"ground-truth rows of {expected} "
                 + ("steps." if lockstep else "ticks' worth (a late tick publishes one state "
                    "for the periods it catches up)."))
    return {"ok": ok, "metrics": got, "offline": None if offline is None else
            offline["median"], "lines": lines, "bag": str(bag), "wall_time_s": wall}
