"""``usv study fixed-time``: the Monte Carlo check of the fixed-time claim (docs/fixed_time.md).

Wiring only: load the study file, plan the work units, run them through an executor with a
progress line per finished unit on stderr, then write ``results.json``, ``starts.csv``, the
figures, ``report.md`` and ``run.json`` (wall time, executor) into ``--out``. Every number comes
from :mod:`usv_control.analysis.fixed_time` and its report and plot modules.
"""

from __future__ import annotations

import argparse
import sys
import time

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``usv study fixed-time``."""
    from usv_control.apps.study import common_arguments

    common_arguments(parser, "runs/fixed_time")
    parser.add_argument("--no-plots", action="store_true", help="results and report only")


def describe(unit, result) -> str:
    """A finished fixed-time unit: its runs, the censored and the diverged ones.

    A minimum-time unit: how many of its starts' time-optimal manoeuvres converged.
    """
    import numpy as np

    if result.minimum_time is not None:
        m = result.minimum_time
        converged = int(np.isfinite(m.time_s).sum())
        return (f"{unit.label}: {unit.size} time-optimal manoeuvres, {converged} converged "
                f"({result.wall_time_s:.1f} s)")
    diverged = int(np.isfinite(result.diverged_at_s).sum())
    censored = int(np.isinf(result.settling_s).sum())
    return (f"{unit.label}: {unit.size} runs, {censored} > {unit.horizon_s:g} s, {diverged} "
            f"diverged ({result.wall_time_s:.1f} s)")


def run(args: argparse.Namespace) -> int:
    """Run the study of ``args.scenario`` into ``args.out``; returns the exit code."""
    import csv
    import json
    import os
    from pathlib import Path

    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")

    from usv_control.analysis.fixed_time import collect, plan_units, run_unit, unit_cost
    from usv_control.analysis.fixed_time_report import (
        STARTS_COLUMNS,
        evaluate,
        report_markdown,
        starts_rows,
    )
    from usv_control.apps.study import run_units
    from usv_control.config.study import load_fixed_time_study

    wall0 = time.perf_counter()
    spec = load_fixed_time_study(args.scenario, quick=args.quick)
    units = plan_units(spec)
    costs = [unit_cost(u) for u in units]
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    runs = sum(u.size for u in units)
    results, executor_name, workers = run_units(
        args, run_unit, units, costs, describe,
        f"study {spec.name}{' (quick)' if spec.quick else ''}: {runs} runs in {len(units)} "
        "work units")
    compute_s = time.perf_counter() - wall0
    groups = collect(spec, units, results)
    summary = evaluate(spec, groups)
    (out / "results.json").write_text(json.dumps(summary, indent=1, allow_nan=False) + "\n")
    with open(out / "starts.csv", "w", newline="") as fh:
        writer = csv.writer(fh)
        writer.writerow(STARTS_COLUMNS)
        writer.writerows([[repr(x) if isinstance(x, float) else x for x in row]
                          for row in starts_rows(spec, groups)])
    figures: list[str] = []
    if not args.no_plots:
        from usv_control.analysis.fixed_time_plots import plot_study

        figures = plot_study(spec, groups, summary, out)
    wall = time.perf_counter() - wall0
    info = {"wall_time_s": wall, "compute_time_s": compute_s, "executor": executor_name,
            "workers": workers, "units": len(units), "runs": runs,
            "unit_wall_time_s": [r.wall_time_s for r in results],
            "vessel_seconds": sum(u.size * u.horizon_s for u in units)}
    (out / "run.json").write_text(json.dumps(info, indent=1) + "\n")
    footer = [f"Run: {runs} runs in {len(units)} work units on {executor_name}, wall time "
              f"{wall:.1f} s ({info['vessel_seconds'] / max(compute_s, 1e-9):.0f} simulated "
              "vessel-seconds per second)."]
    (out / "report.md").write_text(report_markdown(summary, figures, footer))
    print(f"wrote {out / 'report.md'}, results.json, starts.csv and {len(figures)} figures "
          f"in {wall:.1f} s", file=sys.stderr)
    for line in summary["verdicts_markdown"]:
        print(line)
    return 0
