"""Record or compare the full time series of every run of the paper scenario (prints JSON).

``record DIR`` runs every controller and ablation of ``config/scenarios/paper.yaml`` offline and
writes one ``DIR/<run>.npz`` per run (t, eta, nu, tau, f_hat, error, surface, f_u, delta, x_r,
diverged). ``compare DIR`` runs them again with the current code and prints, per run and
series, the largest absolute difference to the recording; ``--batch N`` runs each of them as
a batch of ``N`` identical vessels and compares every vessel. Used to show that the batch
refactoring kept the paper scenario's numbers (``<= 1e-9``).

Run: ``.venv/bin/python bench/batch_baseline.py record runs/batch_baseline`` (before a change),
then ``... compare runs/batch_baseline``.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from usv_control.analysis.batch import LogRecorder, simulate_batch  # noqa: E402
from usv_control.apps.experiment import plan_runs, reference_for, simulate  # noqa: E402
from usv_control.config.scenario import load_scenario  # noqa: E402
from usv_sim.parameters import parameter_set  # noqa: E402

SERIES = ("eta", "nu", "tau", "f_hat", "error", "surface", "f_u", "delta", "x_r")


def _logs(batch: int | None):
    sc = load_scenario(ROOT / "config" / "scenarios" / "paper.yaml")
    ref = reference_for(sc)
    period = 1.0 / sc.controller_node.rate_hz
    duration = sc.experiment.duration_s
    for run in plan_runs(sc):
        start = time.perf_counter()
        if batch is None:
            log = simulate(run, ref, duration, period, progress=None)
            yield run.name, [log], time.perf_counter() - start
            continue
        sim = run.simulator
        steps = int(round(duration / period))
        rec = LogRecorder(steps + 1, (batch, 3))
        eta0 = np.tile(np.asarray(sim.initial_pose_ned, float), (batch, 1))
        nu0 = np.tile(np.asarray(sim.initial_velocity, float), (batch, 1))
        res = simulate_batch(run.controller, parameter_set(sim.parameter_set), sim.step_s,
                             sim.disturbance_scale, eta0, nu0, ref, duration, period, [rec])
        logs = [rec.log(run.name, vessel=i, diverged_at_s=float(res.diverged_at_s[i]))
                for i in range(batch)]
        yield run.name, logs, time.perf_counter() - start


def record(out: Path) -> dict:
    """Write one ``.npz`` per run; returns the wall times."""
    out.mkdir(parents=True, exist_ok=True)
    walls = {}
    for name, (log,), wall in _logs(None):
        diverged = log.meta.get("diverged_at_s")
        np.savez_compressed(out / f"{name}.npz", t=log.t,
                            diverged=np.array(np.nan if diverged is None else diverged),
                            **{key: getattr(log, key) for key in SERIES})
        walls[name] = round(wall, 3)
    return {"recorded": str(out), "wall_s": walls}


def compare(directory: Path, batch: int | None) -> dict:
    """Largest absolute difference per run and series (NaN positions must agree)."""
    result = {}
    for name, logs, wall in _logs(batch):
        ref = np.load(directory / f"{name}.npz")
        worst: dict[str, float] = {}
        for log in logs:
            if log.t.shape != ref["t"].shape:
                worst["length"] = float("inf")
                continue
            for key in SERIES:
                a, b = getattr(log, key), ref[key]
                if not np.array_equal(np.isnan(a), np.isnan(b)):
                    worst[key] = float("inf")
                    continue
                both = ~np.isnan(a)
                diff = float(np.abs(a[both] - b[both]).max()) if both.any() else 0.0
                worst[key] = max(worst.get(key, 0.0), diff)
        result[name] = {"max_abs_diff": max(worst.values()), "per_series": worst,
                        "wall_s": round(wall, 3)}
    overall = max(r["max_abs_diff"] for r in result.values())
    return {"compared_to": str(directory), "batch": batch, "overall_max_abs_diff": overall,
            "within_1e-9": overall <= 1e-9, "runs": result}


def main() -> None:
    """Parse the command line and print JSON."""
    parser = argparse.ArgumentParser(description=__doc__,
                                     formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("action", choices=("record", "compare"))
    parser.add_argument("directory", type=Path)
    parser.add_argument("--batch", type=int, default=None,
                        help="compare: run each run as a batch of N identical vessels")
    parser.add_argument("--vector", action="store_true",
                        help="evaluate the element-wise kernels on arrays even for small "
                             "batches (numpy's own pow instead of the C library's)")
    args = parser.parse_args()
    if args.vector:
        from usv_control.control import elementwise

        elementwise.SCALAR_MAX = 0
    if args.action == "record":
        print(json.dumps(record(args.directory), indent=2))
    else:
        print(json.dumps(compare(args.directory, args.batch), indent=2))


if __name__ == "__main__":
    main()
