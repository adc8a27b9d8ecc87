"""Benchmark of the pure core; prints one JSON document on stdout.

* ``controller_step_us``: median and p99 of one ``step`` of each controller (bounded-cost
  fractional operators), after 2 s of warm-up history.
* ``controller_step_vs_history_us``: RBF-FTFOSMC step with full-memory and bounded-cost
  operators after 1 min, 10 min and 1 h of history, with the bytes the operators hold.
* ``fractional_operators``: the operator benchmark of ``bench_fractional.py``.
* ``offline_closed_loop``: wall time and real-time factor of one 63 s paper run at 1 kHz.
* ``plot_runs``: wall time of the comparison figures (``plot_runs``) of four such runs
  (63 001 samples each; every line decimated to at most ``MAX_POINTS`` points).

Targets: RBF-FTFOSMC step <= 50 us median with bounded operators, flat in history
length; one offline paper run >= 20x real time. Run: ``make bench`` or
``.venv/bin/python bench/bench_core.py [--quick]``.
"""

from __future__ import annotations

import argparse
import json
import platform
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "bench"))

from usv_control.analysis.runlog import RunLog  # noqa: E402
from usv_control.apps.experiment import plan_runs, reference_for, simulate  # noqa: E402
from usv_control.config.scenario import load_scenario  # noqa: E402
from usv_control.control.controllers import controller_config, make_controller  # noqa: E402
from usv_control.control.trajectories import Circle  # noqa: E402

#: The paper's law (config/scenarios/paper.yaml): the step costs measured since the start.
PAPER_LAW = dict(load_scenario(ROOT / "config" / "scenarios" / "paper.yaml").controller_values)

DT = 1e-3
REF = Circle()


def _percentiles(samples_s: list[float]) -> dict[str, float]:
    us = np.asarray(samples_s) * 1e6
    return {"median": round(float(np.median(us)), 2), "p99": round(float(np.percentile(us, 99)),
                                                                   2)}


def _time_steps(controller, n: int, t0: float = 0.0) -> list[float]:
    eta = np.array([0.11, 0.09, 0.01])
    nu = np.array([0.05, 0.0, 0.01])
    out = []
    clock = time.perf_counter
    for k in range(n):
        t = t0 + k * DT
        r = REF.sample(t)
        start = clock()
        controller.step(t, eta, nu, r.x_r, r.x_r_dot, r.x_r_ddot)
        out.append(clock() - start)
    return out


def bench_controllers(n: int) -> dict:
    """Median/p99 step time of every controller (the paper's settings, bounded operators)."""
    result = {}
    for kind in ("rbf_ftfosmc", "ftfosmc", "afntsmc", "nftsmc"):
        c = make_controller(controller_config({**PAPER_LAW, "controller": kind}), DT)
        _time_steps(c, 2000)
        result[kind] = _percentiles(_time_steps(c, n))
    return result


def _operators(controller) -> list:
    return [controller._op_e, controller._op_g, controller._op_rho]


def _prefill(controller, history_steps: int) -> None:
    """Load ``history_steps`` samples of history into the FTFOSMC operators quickly."""
    rng = np.random.default_rng(0)
    for op in _operators(controller):
        history = 1e-3 * rng.standard_normal((history_steps, 3))
        prefill = getattr(op, "_prefill", None)
        if prefill is not None:
            prefill(history)
        else:
            for row in history:
                op.update(row)


def bench_history(histories_s: tuple[int, ...], n: int) -> dict:
    """RBF-FTFOSMC step time and operator memory against history length."""
    out = {}
    for memory in ("bounded", "full"):
        rows = {}
        for seconds in histories_s:
            c = make_controller(controller_config({**PAPER_LAW,
                                                   "ftfosmc_options.memory": memory}), DT)
            steps = int(seconds / DT)
            if memory == "full" or hasattr(c._op_e, "_prefill"):
                _prefill(c, steps)
                samples = _time_steps(c, n, t0=seconds)
            else:  # bounded operators without bulk loading: their cost is flat anyway
                _prefill(c, min(steps, 20000))
                samples = _time_steps(c, n, t0=seconds)
            rows[f"{seconds}s"] = {**_percentiles(samples), "operator_bytes": int(
                sum(op.memory_bytes for op in _operators(c)))}
        out[memory] = rows
    return out


def bench_closed_loop(duration_s: float) -> tuple[dict, RunLog]:
    """One offline run of the paper scenario (rbf_ftfosmc) at 1 kHz; returns its log too."""
    sc = load_scenario(ROOT / "config" / "scenarios" / "paper.yaml")
    run = plan_runs(sc)[0]
    ref = reference_for(sc)
    start = time.perf_counter()
    log = simulate(run, ref, duration_s, 1.0 / sc.controller_node.rate_hz, progress=None)
    wall = time.perf_counter() - start
    return {"controller": run.name, "simulated_s": duration_s, "wall_s": round(wall, 3),
            "real_time_factor": round(duration_s / wall, 2),
            "per_step_us": round(wall / (duration_s / DT) * 1e6, 2)}, log


def bench_plots(log: RunLog, runs: int = 4) -> dict:
    """Wall time of ``plot_runs`` on ``runs`` copies of one log (as many samples each)."""
    import dataclasses
    import tempfile

    from usv_control.analysis.plots import MAX_POINTS, plot_runs

    logs = [dataclasses.replace(log, name=f"{log.name}_{k}") for k in range(runs)]
    with tempfile.TemporaryDirectory() as out:
        start = time.perf_counter()
        paths = plot_runs(logs, Path(out))
        wall = time.perf_counter() - start
    return {"runs": runs, "samples_per_run": int(log.t.size), "figures": len(paths),
            "max_points_per_line": MAX_POINTS, "wall_s": round(wall, 3)}


def main() -> None:
    """Run the benchmarks and print JSON."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="fewer samples (smoke test)")
    args = parser.parse_args()
    n = 500 if args.quick else 5000
    histories = (60,) if args.quick else (60, 600, 3600)
    report = {
        "machine": {"python": platform.python_version(), "numpy": np.__version__,
                    "processor": platform.processor() or platform.machine()},
        "controller_step_us": bench_controllers(n),
        "controller_step_vs_history_us": bench_history(histories, min(n, 2000)),
    }
    report["offline_closed_loop"], log = bench_closed_loop(5.0 if args.quick else 63.0)
    report["plot_runs"] = bench_plots(log)
    try:
        from bench_fractional import bench_operators
        report["fractional_operators"] = bench_operators(histories_s=histories)
    except ImportError as exc:  # pragma: no cover - reported, not hidden
        report["fractional_operators"] = {"error": str(exc)}
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
