"""``usv study sensing``: how each controller degrades with real measurements.

Wiring only: load the study file, plan the runs, run them through an executor (both cores by
default) with a progress line per finished run on stderr, then write ``results.json``,
``runs.csv``, one degradation figure per factor, ``report.md`` and ``run.json`` into ``--out``.
With ``--dds`` the nominal point of one controller also runs through the real nodes
(simulator with its sensor model, ``usv_observer``, controller) in real time, recorded, and
the report sets its numbers beside the offline ones. Every number comes from
:mod:`usv_control.analysis.sensing_study` and :mod:`usv_control.analysis.sensing_report`.
"""

from __future__ import annotations

import argparse
import sys
import time

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``usv study sensing``."""
    from usv_control.apps.study import common_arguments

    common_arguments(parser, "runs/sensing")
    parser.add_argument("--no-plots", action="store_true", help="results and report only")
    parser.add_argument("--dds", metavar="CONTROLLER", nargs="?", const="rbf_ftfosmc",
                        default=None,
                        help="also run the nominal point of CONTROLLER (default rbf_ftfosmc) "
                        "through the nodes over DDS, lockstep on simulated time")
    parser.add_argument("--dds-realtime", action="store_true",
                        help="run the DDS point in real time instead (it takes its duration "
                        "in wall time, and a loaded machine changes its numbers)")
    parser.add_argument("--dds-duration", type=float, default=None, metavar="S",
                        help="simulated time of the DDS run [s] (default: the study's "
                        "duration)")
    parser.add_argument("--domain", type=int, default=None,
                        help="ROS_DOMAIN_ID of the DDS run (default $ROS_DOMAIN_ID or 42)")


def describe(unit, result) -> str:
    """A finished sensing run: its settling time and steady RMSE."""
    m = result.metrics
    ts, rmse = m["settling_time_s"], m["rmse_position_m"]
    return (f"{unit.label}: settling {'never' if ts is None else f'{ts:.3g} s'}, RMSE "
            f"{'-' if rmse is None else f'{rmse:.2e} m'} ({result.wall_time_s:.1f} s)")


def run(args: argparse.Namespace) -> int:
    """Run the study of ``args.scenario`` into ``args.out``; returns the exit code."""
    import csv
    import json
    import os
    from pathlib import Path

    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

    from usv_control.analysis.metrics import to_jsonable
    from usv_control.analysis.sensing_report import report_markdown
    from usv_control.analysis.sensing_study import plan_units, run_unit, summarize, unit_cost
    from usv_control.analysis.sensing_study import verdicts as make_verdicts
    from usv_control.apps.study import run_units
    from usv_control.config.sensing_study import load_sensing_study

    wall0 = time.perf_counter()
    spec = load_sensing_study(args.scenario, quick=args.quick)
    if args.dds is not None and args.dds not in spec.controllers:
        print(f"usv study sensing: --dds {args.dds}: not a controller of the study ("
              + ", ".join(spec.controllers) + ")", file=sys.stderr)
        return 2
    units = plan_units(spec)
    costs = [unit_cost(u) for u in units]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    results, executor_name, workers = run_units(
        args, run_unit, units, costs, describe,
        f"study {spec.name}{' (quick)' if spec.quick else ''}: {len(units)} runs "
        f"({len(spec.conditions)} conditions x {len(spec.controllers)} controllers x "
        f"{len(spec.seeds)} seeds)")
    compute_s = time.perf_counter() - wall0
    summary = summarize(spec, units, results)
    verdict = make_verdicts(spec, summary)
    dds = None
    if args.dds is not None:
        from usv_control.apps.study.sensing_dds import run_nominal_over_dds

        dds = run_nominal_over_dds(spec, args.scenario, args.dds, out / "dds",
                                   summary.get("nominal", {}).get(args.dds),
                                   duration_s=args.dds_duration, domain=args.domain,
                                   lockstep=not args.dds_realtime)
    (out / "results.json").write_text(json.dumps(to_jsonable(
        {"summary": summary, "verdicts": verdict, "levels": spec.levels,
         "conditions": {c.key: {"factor": c.factor, "level": c.level, "rate_hz": c.rate_hz,
                                "observer": c.observer,
                                "sensor": None if c.sensor is None else {
                                    "mode": c.sensor.mode.value,
                                    "position_sigma_m": c.sensor.position_sigma_m,
                                    "heading_sigma_rad": c.sensor.heading_sigma_rad,
                                    "latency_s": c.sensor.latency_s,
                                    "jitter_s": c.sensor.jitter_s,
                                    "dropout_probability": c.sensor.dropout_probability,
                                    "dropout_burst_s": c.sensor.dropout_burst_s}}
                        for c in spec.conditions},
         "dds": dds}), indent=1, allow_nan=False) + "\n")
    columns = ["condition", "factor", "level", "controller", "seed", "settling_time_s",
               "rmse_position_m", "rmse_heading_rad", "tau_total_variation",
               "control_energy", "seen_position_error_m", "seen_heading_error_rad",
               "seen_velocity_error_mps", "diverged_at_s", "wall_time_s"]
    with open(out / "runs.csv", "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(columns)
        for unit, result in zip(units, results):
            m = result.metrics
            writer.writerow([unit.condition.key, unit.condition.factor, unit.condition.level,
                             unit.controller, unit.seed] + ["" if m[c] is None else repr(m[c])
                                                            for c in columns[5:-1]]
                            + [f"{result.wall_time_s:.3f}"])
    figures: list[str] = []
    if not args.no_plots:
        from usv_control.analysis.sensing_report import plot_factors

        figures = plot_factors(spec, summary, out)
    wall = time.perf_counter() - wall0
    simulated = sum(u.setup.duration_s for u in units)
    info = {"wall_time_s": wall, "compute_time_s": compute_s, "executor": executor_name,
            "workers": workers, "runs": len(units), "simulated_s": simulated,
            "run_wall_time_s": [r.wall_time_s for r in results]}
    (out / "run.json").write_text(json.dumps(info, indent=1) + "\n")
    footer = [f"Run: {len(units)} runs on {executor_name}, wall time {wall:.1f} s "
              f"({simulated / max(compute_s, 1e-9):.0f} simulated seconds per second)."]
    (out / "report.md").write_text(report_markdown(spec, summary, verdict, figures, footer,
                                                   dds))
    print(f"wrote {out / 'report.md'}, results.json, runs.csv and {len(figures)} figures in "
          f"{wall:.1f} s", file=sys.stderr)
    for factor, v in verdict.items():
        print(f"{factor}: {v['text']}")
    if dds is not None:
        for line in dds.get("lines", []):
            print(line)
        return 0 if dds.get("ok", False) else 1
    return 0
