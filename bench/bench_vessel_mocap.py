"""Benchmark of config/vessel.yaml's stack on a motion-capture lab over DDS; prints JSON on stdout.

The scenario is ``config/scenarios/vessel_mocap.yaml``: a simulated CyberShip II publishes only
a 50 Hz pose (1 mm / 0.1 deg, 10 ms latency, 2 ms jitter), ``usv_observer`` turns it into
odometry, and ``usv_controller`` runs its defaults (the working settings of docs/practical.md:
100 Hz timer, force limits [2 N, 2 N, 1.5 N m], the auxiliary system, the tuned gains) on the
figure-eight. ``usv bringup --mode realtime`` runs the real processes on one ROS domain with
localhost discovery and records every topic; the tracking error is then taken from the bag
against the **ground truth** (``ground_truth/odom``, not the estimate the controller saw).

For each disturbance scale (calm water, and 0.45 of eq. 48, the largest those limits hold along
the figure-eight: docs/practical.md#feasible-disturbance):

* ``rms_planar_last_10s_m``: RMS of the planar ground-truth error over the last 10 s of the run
  (the target, docs/practical.md#targets: < 0.02 m in both conditions, 60 s runs);
* ``max_abs_command``: the largest |X|, |Y|, |N| the controller published (must stay within
  the limits);
* ``offline_rms_planar_last_10s_m``: the same figure from the offline sensed loop
  (``simulate_sensed``: the same sensor model and EKF without transport), to see what DDS adds;
* ``wall_s``: wall time of the DDS run (it is a realtime run: about the simulated duration on an
  unloaded machine).

Run: ``.venv/bin/python bench/bench_vessel_mocap.py [--quick]`` (``--quick``: 20 s runs).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import yaml

ROOT = Path(__file__).resolve().parents[1]
if str(ROOT) not in sys.path:
    sys.path.insert(0, str(ROOT))

SCENARIO = ROOT / "config" / "scenarios" / "vessel_mocap.yaml"
SCALES = (0.0, 0.45)
DOMAIN = 94


def _scenario_at(scale: float, folder: Path) -> Path:
    doc = yaml.safe_load(SCENARIO.read_text())
    doc["usv_simulator"]["ros__parameters"]["disturbance_scale"] = scale
    out = folder / f"vessel_mocap_{scale:g}.yaml"
    out.write_text(yaml.safe_dump(doc, sort_keys=False))
    return out


def _rms_last(t: np.ndarray, error: np.ndarray, window_s: float) -> float:
    keep = t >= t[-1] - window_s
    return float(np.sqrt(np.mean(error[keep, 0] ** 2 + error[keep, 1] ** 2)))


def _dds_run(scenario: Path, duration: float, folder: Path) -> dict:
    from usv_control.bags.runlog import runlog_from_bag

    env = dict(os.environ)
    env.pop("ROS_STATIC_PEERS", None)
    env.update({"ROS_DOMAIN_ID": str(DOMAIN), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
                "ROS_LOG_DIR": str(folder / "ros_logs"), "PYTHONUNBUFFERED": "1"})
    bag = folder / "bag"
    cmd = [str(Path(sys.executable).with_name("usv")), "bringup", str(scenario), "--mode",
           "realtime", "--duration", str(duration), "--record", str(bag), "--domain",
           str(DOMAIN), "--log-dir", str(folder / "logs"), "--quiet"]
    start = time.perf_counter()
    done = subprocess.run(cmd, env=env, cwd=ROOT, capture_output=True, text=True,
                          timeout=duration * 10 + 120)
    wall = time.perf_counter() - start
    if done.returncode != 0:
        raise RuntimeError(f"usv bringup exited {done.returncode}:\n{done.stderr[-2000:]}")
    truth = runlog_from_bag(bag, "dds", state_topic="ground_truth/odom")
    return {"rms_planar_last_10s_m": _rms_last(truth.t, truth.error, 10.0),
            "max_abs_command": np.abs(truth.tau).max(axis=0).round(4).tolist(),
            "simulated_s": float(truth.t[-1] - truth.t[0]), "wall_s": round(wall, 1)}


def _offline_rms(scenario: Path, duration: float) -> float:
    """The offline sensed loop of the same file (no transport): the figure DDS is compared to."""
    from usv_control.analysis.sensing import simulate_sensed
    from usv_control.config.nodes import make_reference
    from usv_control.config.scenario import load_scenario
    from usv_control.estimation import ObserverParams
    from usv_sim.parameters import parameter_set

    sc = load_scenario(scenario)
    sim = sc.simulator
    plant = parameter_set(sim.parameter_set)
    run = simulate_sensed(sc.controller("rbf_ftfosmc"), plant, sim.step_s, sim.disturbance_scale,
                          np.asarray(sim.initial_pose_ned), np.asarray(sim.initial_velocity),
                          make_reference(sc.trajectory), duration,
                          1.0 / sc.controller_node.rate_hz, sc.simulator_sensor,
                          ObserverParams(), plant)
    return _rms_last(run.log.t, run.log.error, 10.0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true", help="20 s runs instead of 60 s")
    args = ap.parse_args()
    duration = 20.0 if args.quick else 60.0
    results = {}
    with tempfile.TemporaryDirectory(prefix="bench_mocap_") as tmp:
        for scale in SCALES:
            folder = Path(tmp) / f"scale_{scale:g}"
            folder.mkdir()
            print(f"disturbance x{scale:g}: {duration:g} s realtime over DDS ...", file=sys.stderr)
            scenario = _scenario_at(scale, folder)
            res = _dds_run(scenario, duration, folder)
            res["offline_rms_planar_last_10s_m"] = _offline_rms(scenario, duration)
            results[f"disturbance_{scale:g}"] = res
            print(f"  RMS {100 * res['rms_planar_last_10s_m']:.2f} cm over DDS, "
                  f"{100 * res['offline_rms_planar_last_10s_m']:.2f} cm offline",
                  file=sys.stderr)
    print(json.dumps({"scenario": str(SCENARIO.relative_to(ROOT)), "duration_s": duration,
                      "target_rms_m": 0.02, "results": results}, indent=2))


if __name__ == "__main__":
    main()
