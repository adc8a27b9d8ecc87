"""Batched closed-loop throughput; prints one JSON document on stdout.

* ``reference_workload``: wall time of 10 000 single-vessel plant RK4 steps (with the eq. 48
  disturbance), measured before and after the batch runs. Divide any absolute figure by it (or
  compare it across days) to judge a figure of another day on this noisy machine.
* ``throughput``: per controller and batch size ``N`` in {1, 16, 256, 1024}: vessel-seconds
  simulated per wall second at 1 kHz (control and RK4 step 1 ms, the paper's reference and
  disturbance, seeded random starts up to ~2 m / 1 rad / 0.3 m/s off). ``N = 1`` is measured
  twice: ``single`` (``(3,)`` vectors, the offline experiment's and the node's path) and
  ``batch_of_one`` (``(1, 3)`` arrays). ``N=...`` rows are exact batches (every vessel bit for
  bit its single run), ``fast N=...`` rows ``exact=False`` batches. ``ratio`` is the
  throughput over that of ``single`` of the same controller in the same run (target >= 50 at
  N >= 256).
* ``two_processes``: RBF-FTFOSMC at N = 1024 in two processes at once (one per core), exact
  and fast, their summed throughput (target >= 1000 vessel-s/s on a fast day).
* ``memory_per_vessel_bytes``: bytes of controller and plant state per vessel (operator
  windows, modes and tails, RBF weights, ...), and the peak of all numpy allocations of one
  step (state plus temporaries) per vessel, both at N = 256.
* ``offline_paper_run``: real-time factor of one 63 s paper run (RBF-FTFOSMC), target >= 20.

Run: ``.venv/bin/python bench/bench_batch.py [--quick]`` (about 2 minutes; ``--quick`` about
20 s).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import os
import platform
import sys
import time
import tracemalloc
from pathlib import Path

# one BLAS thread per process: large products would otherwise start threads that fight the
# other core's work (docs/batch.md); set before numpy loads BLAS
os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

import numpy as np  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from usv_control.analysis.batch import run_batch  # noqa: E402
from usv_control.apps.experiment import plan_runs, reference_for, simulate  # noqa: E402
from usv_control.config.scenario import load_scenario  # noqa: E402
from usv_control.control.controllers import CONTROLLER_NAMES, make_controller  # noqa: E402
from usv_sim.cybership2 import CyberShip2  # noqa: E402
from usv_sim.disturbance import PaperDisturbance  # noqa: E402
from usv_sim.parameters import parameter_set  # noqa: E402
from usv_sim.simulation import VesselSimulation  # noqa: E402

SCENARIO = load_scenario(ROOT / "config" / "scenarios" / "paper.yaml")
DT = 1.0 / SCENARIO.controller_node.rate_hz
SIZES = (1, 16, 256, 1024)


def reference_workload(steps: int = 10_000) -> float:
    """Wall seconds of ``steps`` single-vessel RK4 steps of the plant (best of 3)."""
    plant = CyberShip2()
    dist = PaperDisturbance()
    tau = np.array([1.0, 0.2, -0.1])
    best = np.inf
    for _ in range(3):
        eta, nu = np.zeros(3), np.array([0.1, 0.0, 0.0])
        start = time.perf_counter()
        for k in range(steps):
            eta, nu = plant.rk4_step(eta, nu, tau, 1e-3, k * 1e-3, dist)
        best = min(best, time.perf_counter() - start)
    return best


def _starts(n: int, seed: int = 12) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    eta = np.column_stack([rng.uniform(-2.0, 2.0, (n, 2)), rng.uniform(-1.0, 1.0, n)])
    nu = rng.uniform(-0.3, 0.3, (n, 3))
    return eta, nu


def _run(kind: str, n: int | None, seconds: float, exact: bool = True) -> dict:
    """One timed batch; ``n=None`` is the single-vessel path."""
    config = SCENARIO.controller(kind)
    sim = SCENARIO.simulator
    eta0, nu0 = _starts(1 if n is None else n)
    if n is None:
        eta0, nu0 = eta0[0], nu0[0]
    vessels = VesselSimulation(parameter_set(sim.parameter_set), DT, sim.disturbance_scale,
                               eta0, nu0)
    controller = make_controller(config, DT, batch=n, exact=exact)
    res = run_batch(controller, vessels, reference_for(SCENARIO), seconds, DT)
    diverged = 0 if n is None else int(np.count_nonzero(~np.isnan(res.diverged_at_s)))
    return {"vessels": 1 if n is None else n, "simulated_s": round(res.t_end, 3),
            "wall_s": round(res.wall_time_s, 3),
            "vessel_s_per_s": round(res.vessel_seconds_per_s, 1),
            "step_us": round(res.wall_time_s / max(res.steps, 1) * 1e6, 1),
            "diverged": diverged}


def _seconds(n: int | None, quick: bool) -> float:
    """Simulated seconds per measurement: enough steps to average, bounded wall time."""
    if n is None:
        return 1.0 if quick else 3.0
    if n <= 16:
        return 0.5 if quick else 1.5
    return 0.3 if quick else 1.0


def bench_throughput(kinds: tuple[str, ...], quick: bool) -> dict:
    """Throughput per controller and batch size, with ratios to the single path.

    ``N=...`` rows are exact batches (bit for bit as single runs); ``fast N=...`` rows use
    ``exact=False`` (numpy's power, one operator product for all vessels).
    """
    out = {}
    for kind in kinds:
        rows = {"single": _run(kind, None, _seconds(None, quick))}
        for n in SIZES:
            key = "batch_of_one" if n == 1 else f"N={n}"
            rows[key] = _run(kind, n, _seconds(n, quick))
        for n in SIZES[2:]:
            rows[f"fast N={n}"] = _run(kind, n, _seconds(n, quick), exact=False)
        base = rows["single"]["vessel_s_per_s"]
        for row in rows.values():
            row["ratio"] = round(row["vessel_s_per_s"] / base, 1)
        out[kind] = rows
    return out


def _worker(args: tuple[str, int, float, bool]) -> float:
    kind, n, seconds, exact = args
    return _run(kind, n, seconds, exact)["vessel_s_per_s"]


def bench_two_processes(quick: bool) -> dict:
    """Two processes at N = 1024 at once (exact, then fast): summed throughput."""
    seconds = 0.3 if quick else 1.0
    ctx = multiprocessing.get_context("spawn")
    out = {"controller": "rbf_ftfosmc", "vessels_per_process": 1024, "processes": 2}
    with ctx.Pool(2) as pool:
        for label, exact in (("exact", True), ("fast", False)):
            rates = pool.map(_worker, [("rbf_ftfosmc", 1024, seconds, exact)] * 2)
            out[label] = {"vessel_s_per_s_each": [round(r, 1) for r in rates],
                          "vessel_s_per_s_total": round(sum(rates), 1)}
    return out


def _state_bytes(obj, seen: set[int]) -> int:
    """Bytes of every numpy array reachable through ``obj``'s attributes (no duplicates)."""
    if id(obj) in seen:
        return 0
    seen.add(id(obj))
    if isinstance(obj, np.ndarray):
        return 0 if obj.base is not None and id(obj.base) in seen else int(obj.nbytes)
    if isinstance(obj, (list, tuple)):
        return sum(_state_bytes(x, seen) for x in obj)
    if isinstance(obj, dict):
        return sum(_state_bytes(x, seen) for x in obj.values())
    if hasattr(obj, "__dict__"):
        return sum(_state_bytes(x, seen) for x in vars(obj).values())
    if hasattr(obj, "__slots__"):
        return sum(_state_bytes(getattr(obj, a, None), seen) for a in obj.__slots__)
    return 0


def bench_memory(n: int = 256) -> dict:
    """State bytes and the traced peak of numpy allocations of a step, per vessel."""
    config = SCENARIO.controller("rbf_ftfosmc")
    eta0, nu0 = _starts(n)
    vessels = VesselSimulation(parameter_set("B_completed"), DT, 1.0, eta0, nu0)
    controller = make_controller(config, DT, batch=n)
    ref = reference_for(SCENARIO)
    run_batch(controller, vessels, ref, 0.3, DT)  # allocate, fold the windows twice
    state = _state_bytes(controller, set()) + _state_bytes(vessels, set())
    tracemalloc.start()
    tracemalloc.reset_peak()
    before = tracemalloc.get_traced_memory()[0]
    r = ref.sample(0.3)
    for _ in range(130):  # at least one fold of the block
        tau = controller.step(0.3, vessels.eta, vessels.nu, r.x_r, r.x_r_dot, r.x_r_ddot)
        vessels.set_command(tau)
        vessels.advance(DT)
    peak = tracemalloc.get_traced_memory()[1] - before
    tracemalloc.stop()
    return {"vessels": n, "controller": "rbf_ftfosmc", "state_bytes": int(state / n),
            "step_peak_new_bytes": int(peak / n)}


def bench_offline_run(quick: bool) -> dict:
    """One paper run (RBF-FTFOSMC) through the experiment's ``simulate``."""
    duration = 5.0 if quick else SCENARIO.experiment.duration_s
    run = plan_runs(SCENARIO)[0]
    log = simulate(run, reference_for(SCENARIO), duration, DT, progress=None)
    wall = log.meta["wall_time_s"]
    return {"controller": run.name, "simulated_s": duration, "wall_s": round(wall, 3),
            "real_time_factor": round(duration / wall, 2)}


def main() -> None:
    """Run the benchmarks and print JSON."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--quick", action="store_true", help="shorter runs (smoke test)")
    parser.add_argument("--controllers", default="all",
                        help="comma-separated controllers, or 'all' (default)")
    args = parser.parse_args()
    kinds = CONTROLLER_NAMES if args.controllers == "all" else tuple(
        args.controllers.split(","))
    start = time.perf_counter()
    ref_before = reference_workload()
    report = {
        "machine": {"python": platform.python_version(), "numpy": np.__version__,
                    "processor": platform.processor() or platform.machine()},
        "reference_workload": {"what": "10000 single-vessel plant RK4 steps",
                               "before_s": round(ref_before, 4)},
        "throughput": bench_throughput(kinds, args.quick),
        "two_processes": bench_two_processes(args.quick),
        "memory_per_vessel_bytes": bench_memory(),
        "offline_paper_run": bench_offline_run(args.quick),
    }
    report["reference_workload"]["after_s"] = round(reference_workload(), 4)
    report["bench_wall_s"] = round(time.perf_counter() - start, 1)
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
