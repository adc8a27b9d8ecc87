"""Benchmark of the thrust allocation; prints one JSON document on stdout.

* ``allocation_us``: median, p99 and max of one ``ThrustAllocator.allocate`` call [us] in three
  workloads: ``rate_limited_100hz`` (a smooth forward-motion request sequence at 100 Hz with
  rate limits, the closed-loop use), ``rate_limited_saturating`` (the same with requests the
  vessel cannot meet half of the time), ``static`` (random attainable wrenches without rate
  limits, every convex piece tried, from a cold start).
* ``closed_loop``: the offline single-vessel closed loop of the paper scenario's
  RBF-FTFOSMC (config/scenarios/paper.yaml: plant, disturbance, reference, gains) at 100 Hz
  control, once with the body wrench applied exactly (:func:`usv_control.apps.experiment.
  simulate_run`, i.e. :func:`usv_control.analysis.batch.simulate_batch`) and once through the
  thrust allocator and the actuator model of config/scenarios/lab_vessel.yaml
  (:func:`usv_control.analysis.actuated.simulate_actuated`), same duration, alternated within
  this run (best of ``repeats`` each): both real-time factors, ``slowdown`` (actuated wall
  time over body-wrench wall time, minus 1) and the per-step cost over the reference;
  ``plants_alone``: the two plants without controller and allocator (the servos and the
  force model at every integration step against a held body wrench), the same hull.
* ``reference_workload_us``: the same run's cost of 10 000 numpy 3x3 matrix-vector products,
  so results of different days (the machine's speed varies up to 6x) can be compared as ratios
  (``median_over_reference``).

Targets: median <= 500 us (5 % of a 100 Hz control period), also on a slow day; the
actuated closed loop no more than 30 % slower than the body-wrench one (``slowdown`` <= 0.3).
Run: ``.venv/bin/python bench/bench_allocation.py [--quick] [--duration S] [--repeats N]``.
"""

from __future__ import annotations

import argparse
import json
import math
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from usv_control.analysis.actuated import simulate_actuated  # noqa: E402
from usv_control.apps.experiment import RunSpec, reference_for, simulate_run  # noqa: E402
from usv_control.config.scenario import load_scenario  # noqa: E402
from usv_control.control.allocation import ThrustAllocator  # noqa: E402
from usv_sim.actuated import ActuatedSimulation  # noqa: E402
from usv_sim.actuators import CS2_ACTUATORS, CyberShip2Actuators  # noqa: E402
from usv_sim.parameters import parameter_set  # noqa: E402
from usv_sim.simulation import VesselSimulation  # noqa: E402

PAPER = ROOT / "config" / "scenarios" / "paper.yaml"
LAB = ROOT / "config" / "scenarios" / "lab_vessel.yaml"

DT = 0.01


def _stats(samples_s: list[float]) -> dict[str, float]:
    us = np.asarray(samples_s) * 1e6
    return {"median": round(float(np.median(us)), 2),
            "p99": round(float(np.percentile(us, 99)), 2),
            "max": round(float(us.max()), 2), "calls": int(us.size)}


def reference_workload(repeats: int = 7) -> float:
    """Best-of-``repeats`` wall time [us] of 10 000 numpy 3x3 matvecs."""
    rng = np.random.default_rng(0)
    m, v = rng.standard_normal((3, 3)), rng.standard_normal(3)
    best = math.inf
    for _ in range(repeats):
        start = time.perf_counter()
        for _ in range(10_000):
            v = m @ v
            v /= 1.0 + abs(v[0])
        best = min(best, time.perf_counter() - start)
    return best * 1e6


def bench_sequence(n: int, scale: float) -> dict:
    """Rate-limited allocation of a smooth request sequence at 100 Hz, ``u`` varying."""
    allocator = ThrustAllocator()
    clock = time.perf_counter
    samples, met = [], 0
    for k in range(n):
        t = k * DT
        tau = scale * np.array([1.0 + 0.6 * math.sin(0.2 * t), 0.3 * math.sin(0.5 * t),
                                0.4 * math.sin(0.3 * t)])
        u = 0.3 + 0.2 * math.sin(0.1 * t)
        start = clock()
        r = allocator.allocate(tau, u, DT)
        samples.append(clock() - start)
        met += r.feasible
    return {**_stats(samples), "feasible_fraction": round(met / n, 3)}


def bench_static(n: int) -> dict:
    """Cold-start allocation of random attainable wrenches, no rate limits."""
    model, allocator = CyberShip2Actuators(), ThrustAllocator()
    rng = np.random.default_rng(1)
    clock = time.perf_counter
    samples = []
    for _ in range(n):
        a = rng.uniform(CS2_ACTUATORS.lower, CS2_ACTUATORS.upper)
        a[3:] = np.clip(a[3:], -0.5, 0.5)
        u = float(rng.uniform(-0.3, 1.0))
        tau = model.wrench(a, u)
        allocator.reset()
        start = clock()
        allocator.allocate(tau, u)
        samples.append(clock() - start)
    return _stats(samples)


def bench_closed_loop(duration_s: float, repeats: int, ref_us: float) -> dict:
    """Real-time factors of the paper's RBF-FTFOSMC at 100 Hz: body wrench vs actuators."""
    paper, lab = load_scenario(PAPER), load_scenario(LAB)
    controller = paper.controller("rbf_ftfosmc")
    sim = paper.simulator
    reference = reference_for(paper)
    weights = lab.allocator[1] if lab.allocator is not None else None
    period = 0.01
    run = RunSpec("rbf_ftfosmc", "bench", controller, sim)

    def body() -> float:
        start = time.perf_counter()
        simulate_run(run, reference, duration_s, period, progress=None)
        return time.perf_counter() - start

    def actuated() -> float:
        start = time.perf_counter()
        _, _, info = simulate_actuated(controller, sim.parameter_set, sim.step_s,
                                       sim.disturbance_scale, sim.initial_pose_ned,
                                       sim.initial_velocity, reference, duration_s, period,
                                       lab.simulator_actuators, weights)
        if info["diverged_at_s"] is not None:
            raise RuntimeError(f"actuated run diverged at {info['diverged_at_s']} s")
        return time.perf_counter() - start

    walls: dict[str, list[float]] = {"body_wrench": [], "actuators": []}
    for _ in range(repeats):  # alternated: a slow spell of the machine hits both
        walls["body_wrench"].append(body())
        walls["actuators"].append(actuated())
    steps = round(duration_s / period)
    out: dict = {"controller": "rbf_ftfosmc", "scenario": "paper", "control_rate_hz": 100.0,
                 "simulator_step_s": sim.step_s, "duration_s": duration_s,
                 "repeats": repeats}
    for key, w in walls.items():
        best = min(w)
        out[key] = {"wall_time_s_best": round(best, 3),
                    "wall_time_s_all": [round(x, 3) for x in w],
                    "real_time_factor": round(duration_s / best, 2),
                    "step_us": round(best / steps * 1e6, 1),
                    "step_over_reference": round(best / steps * 1e6 / ref_us, 4)}
    ratio = min(walls["actuators"]) / min(walls["body_wrench"])
    out["actuated_over_body_wall_time"] = round(ratio, 3)
    out["slowdown"] = round(ratio - 1.0, 3)
    out["target_slowdown"] = 0.3
    return out


def bench_plants(duration_s: float, repeats: int) -> dict:
    """The plants alone, same hull and step: a held body wrench against held actuator commands.

    The actuator mode adds the servos and the force model to every integration step; this is
    its cost without the controller and the allocator (best of ``repeats`` each, alternated).
    """
    paper = load_scenario(PAPER)
    sim = paper.simulator
    command = np.array([60.0, 60.0, 20.0, 0.1, 0.1])  # rad/s, rad: ahead, turning
    model = CyberShip2Actuators()
    tau = model.wrench(command, 0.0)

    def hull() -> VesselSimulation:
        return VesselSimulation(parameter_set(sim.parameter_set), sim.step_s,
                                sim.disturbance_scale, np.asarray(sim.initial_pose_ned, float),
                                np.asarray(sim.initial_velocity, float))

    def body() -> float:
        h = hull()
        h.set_command(tau)
        start = time.perf_counter()
        for _ in range(round(duration_s / DT)):
            h.advance(DT)
        return time.perf_counter() - start

    def actuated() -> float:
        a = ActuatedSimulation(hull())
        a.set_command(command)
        start = time.perf_counter()
        for _ in range(round(duration_s / DT)):
            a.advance(DT)
        return time.perf_counter() - start

    walls: dict[str, list[float]] = {"body_wrench": [], "actuators": []}
    for _ in range(repeats):
        walls["body_wrench"].append(body())
        walls["actuators"].append(actuated())
    steps = round(duration_s / sim.step_s)
    out: dict = {"duration_s": duration_s, "integration_steps": steps}
    for key, w in walls.items():
        out[key] = {"wall_time_s_best": round(min(w), 4),
                    "per_integration_step_us": round(min(w) / steps * 1e6, 2)}
    out["actuated_over_body_wall_time"] = round(min(walls["actuators"])
                                                / min(walls["body_wrench"]), 3)
    return out


def main() -> None:
    """Run the benchmarks and print JSON."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="fewer samples (smoke test)")
    parser.add_argument("--duration", type=float, default=None,
                        help="closed-loop simulated time [s] (default 20, quick 3)")
    parser.add_argument("--repeats", type=int, default=None,
                        help="closed-loop runs of each kind (default 3, quick 1)")
    args = parser.parse_args()
    n = 1000 if args.quick else 6000
    ref = reference_workload()
    result = {
        "rate_limited_100hz": bench_sequence(n, 1.0),
        "rate_limited_saturating": bench_sequence(n, 2.5),
        "static": bench_static(n // 3),
    }
    duration, repeats = args.duration or (3.0 if args.quick else 20.0), args.repeats or (
        1 if args.quick else 3)
    loop = bench_closed_loop(duration, repeats, ref)
    loop["plants_alone"] = bench_plants(duration, repeats)
    for row in result.values():
        row["median_over_reference"] = round(row["median"] / ref, 4)
    report = {
        "machine": {"python": platform.python_version(), "numpy": np.__version__,
                    "processor": platform.processor() or platform.machine()},
        "reference_workload_us": round(ref, 1),
        "allocation_us": result,
        "target_median_us": 500.0,
        "closed_loop": loop,
    }
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
