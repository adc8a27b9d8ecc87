"""``usv`` command line: offline experiments (and, with ROS installed, the DDS tools)."""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from collections.abc import Sequence

from usv_control.params import ParamError

__all__ = ["main"]


def _experiment(args: argparse.Namespace) -> int:
    from usv_control.experiment import run_experiment
    from usv_control.scenario import ExperimentConfig, load_scenario

    scenario = load_scenario(args.scenario)
    changes = {}
    if args.controllers is not None:
        changes["controllers"] = tuple(args.controllers)
    if args.no_ablations:
        changes["ablations"] = ()
    if args.duration is not None:
        exp = ExperimentConfig(**{**scenario.experiment.__dict__, "duration_s": args.duration})
        changes["experiment"] = exp
    if changes:
        scenario = dataclasses.replace(scenario, **changes)
    start = time.perf_counter()
    result = run_experiment(scenario, args.out, plots=not args.no_plots)
    print(f"experiment {scenario.name}: {len(result) - 2} runs in "
          f"{time.perf_counter() - start:.1f} s -> {args.out}", file=sys.stderr)
    print(_summary_table(result))
    return 0


def _summary_table(result: dict) -> str:
    rows = ["run                 settling[s]  rmse_pos[m]  rmse_psi[rad]  TV(tau) X/Y/N"]
    for name, m in result.items():
        if not isinstance(m, dict) or "rmse_position_m" not in m:
            continue
        ts = m["settling_time_s"]
        tv = "/".join(f"{v:.1f}" for v in m["tau_total_variation"])
        rows.append(f"{name:<19} {('never' if ts is None else f'{ts:.3f}'):>11}  "
                    f"{m['rmse_position_m']:11.3e}  {m['rmse_heading_rad']:13.3e}  {tv}")
    return "\n".join(rows)


def build_parser() -> argparse.ArgumentParser:
    """The ``usv`` argument parser."""
    parser = argparse.ArgumentParser(prog="usv", description=__doc__)
    sub = parser.add_subparsers(dest="command", required=True)
    exp = sub.add_parser("experiment", help="offline closed-loop runs of a scenario file")
    exp.add_argument("scenario", help="scenario YAML (e.g. config/scenarios/paper.yaml)")
    exp.add_argument("--out", default="runs/paper", help="output folder (default runs/paper)")
    exp.add_argument("--controllers", nargs="+", default=None,
                     help="override the scenario's controller list")
    exp.add_argument("--no-ablations", action="store_true", help="skip the ablation runs")
    exp.add_argument("--duration", type=float, default=None, help="override duration [s]")
    exp.add_argument("--no-plots", action="store_true", help="metrics and report only")
    exp.set_defaults(func=_experiment)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``usv`` console script."""
    args = build_parser().parse_args(argv)
    try:
        return args.func(args)
    except ParamError as exc:
        print(f"usv: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("usv: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
