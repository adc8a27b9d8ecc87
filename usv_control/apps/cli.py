"""``usv`` command line: offline experiments (and, with ROS installed, the DDS tools)."""

from __future__ import annotations

import argparse
import dataclasses
import signal
import sys
import time
from collections.abc import Sequence

from usv_control.params import ParamError

__all__ = ["main"]


def _experiment(args: argparse.Namespace) -> int:
    from usv_control.apps.experiment import run_experiment
    from usv_control.config.scenario import ExperimentConfig, load_scenario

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


def _demo(args: argparse.Namespace) -> int:
    from usv_control.apps.demo import DemoSettings, run_demo

    settings = DemoSettings(domain=args.domain,
                            ground_truth_decimation=args.ground_truth_decimation,
                            diagnostics_decimation=args.diagnostics_decimation,
                            parallel=args.parallel)
    result = run_demo(args.scenario, args.out, args.controllers, args.duration, settings,
                      plots=not args.no_plots)
    print(_summary_table(result))
    return 0


def _bringup(args: argparse.Namespace) -> int:
    from pathlib import Path

    from usv_control.apps.bringup import run_bringup

    return run_bringup(Path(args.scenario), domain=args.domain, namespace=args.namespace,
                       record=Path(args.record) if args.record else None, mode=args.mode,
                       duration_s=args.duration, localhost=not args.subnet,
                       log_dir=Path(args.log_dir), echo=None if args.quiet else print,
                       activate=not args.no_activate, simulate=not args.no_simulator,
                       foxglove_port=args.foxglove)


def _bag_info(args: argparse.Namespace) -> int:
    from usv_control.bags.info import format_summary, summarize_bag

    for i, bag in enumerate(args.bags):
        if i:
            print()
        print(format_summary(summarize_bag(bag)))
    return 0


def _bag_analyze(args: argparse.Namespace) -> int:
    import dataclasses as dc
    from pathlib import Path

    from usv_control.apps.experiment import write_outputs
    from usv_control.bags.info import open_bag_file
    from usv_control.bags.runlog import runlog_from_bag
    from usv_control.config.scenario import load_scenario
    from usv_msgs_py.frames import FrameConvention

    bags = list(args.bags)
    names = list(args.names) if args.names else [Path(b).resolve().name for b in bags]
    if len(names) != len(bags) or len(set(names)) != len(names):
        raise ValueError("give one distinct --names entry per bag")
    logs = []
    for bag, name in zip(bags, names):
        folder, _ = open_bag_file(bag)
        logs.append(runlog_from_bag(folder, name, args.namespace,
                                    meta={"description": f"from bag {folder}"},
                                    convention=FrameConvention(args.frames)))
        print(f"{name}: {logs[-1].t.size} steps, {logs[-1].t[-1]:.2f} s from {folder}",
              file=sys.stderr)
    scenario = load_scenario(args.scenario)
    scenario = dc.replace(scenario, controllers=tuple(names), ablations=())
    result = write_outputs(scenario, logs, args.out, plots=not args.no_plots)
    print(_summary_table(result))
    return 0


def _bag_export(args: argparse.Namespace) -> int:
    from usv_control.bags.export import export_bag

    written = export_bag(args.bag, args.out, args.format, args.topics)
    for name, rows in written.items():
        print(f"{rows:>8}  {args.out}/{name}")
    return 0


def _bag_recover(args: argparse.Namespace) -> int:
    from usv_control.bags.info import BagError, is_closed, open_bag_file
    from usv_control.bags.recovery import recover_bag

    folder, mcap = open_bag_file(args.bag)
    if is_closed(mcap):
        raise BagError(f"{folder}: the bag is closed (its writer finished it); nothing to "
                       "recover")
    out = args.out or str(folder.with_name(folder.name + "_recovered"))
    counts = recover_bag(folder, out)
    if not counts:
        raise BagError(f"{folder}: no complete chunk to recover (the writer was killed before "
                       "its first flush)")
    print(f"recovered {sum(counts.values())} messages on {len(counts)} topics into {out}")
    for topic, n in sorted(counts.items()):
        print(f"{n:>8}  {topic}")
    return 0


def _bag_replay(args: argparse.Namespace) -> int:
    from pathlib import Path

    from usv_control.bags.replay import ReplayOptions, replay

    opts = ReplayOptions(rate=args.rate, topics=tuple(args.topics or ()), clock=args.clock,
                         loop=args.loop, wait_subscribers=args.wait_subscribers,
                         schedule_csv=Path(args.schedule_csv) if args.schedule_csv else None,
                         behind_ms=args.behind_ms)
    return replay(args.bag, opts)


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

    demo = sub.add_parser("demo", help="the paper scenario in lockstep over DDS, recorded to "
                          "MCAP bags, with metrics, figures and report computed from the bags")
    demo.add_argument("scenario", nargs="?", default="config/scenarios/paper.yaml",
                      help="scenario YAML (default config/scenarios/paper.yaml)")
    demo.add_argument("--out", default="runs/demo", help="output folder (default runs/demo)")
    demo.add_argument("--controllers", nargs="+", default=None,
                      help="override the scenario's controller list")
    demo.add_argument("--duration", type=float, default=None, help="override duration [s]")
    demo.add_argument("--domain", type=int, default=60,
                      help="first ROS_DOMAIN_ID: the runs use domain .. domain + parallel - 1, "
                      "one run per domain at a time")
    demo.add_argument("--ground-truth-decimation", type=int, default=None,
                      help="publish the simulator's ground truth every n-th step "
                      "(default: at most 100 Hz)")
    demo.add_argument("--diagnostics-decimation", type=int, default=None,
                      help="publish the controller's diagnostic vectors every n-th step "
                      "(default: at most 100 Hz)")
    demo.add_argument("--parallel", type=int, default=2, help="runs at a time (default 2)")
    demo.add_argument("--no-plots", action="store_true", help="metrics and report only")
    demo.set_defaults(func=_demo)

    up = sub.add_parser("bringup", help="start simulator, controller and trajectory nodes as "
                        "separate processes from one scenario file")
    up.add_argument("scenario", help="scenario / parameter YAML")
    up.add_argument("--domain", type=int, default=None,
                    help="ROS_DOMAIN_ID (default $ROS_DOMAIN_ID or 42)")
    up.add_argument("--namespace", default=None, help="namespace of every node, e.g. /usv1")
    up.add_argument("--record", default=None, help="record every topic into this bag folder")
    up.add_argument("--mode", choices=("realtime", "lockstep"), default=None,
                    help="simulator mode (default: the scenario's)")
    up.add_argument("--duration", type=float, default=None,
                    help="stop after this much simulated time [s]")
    up.add_argument("--subnet", action="store_true",
                    help="discover peers on the subnet (default: localhost only)")
    up.add_argument("--log-dir", default="runs/bringup_logs", help="node logs")
    up.add_argument("--quiet", action="store_true", help="node output to the log files only")
    up.add_argument("--no-simulator", action="store_true",
                    help="leave the simulator out: a vessel driver publishes odom and takes "
                    "cmd_wrench")
    up.add_argument("--no-activate", action="store_true",
                    help="configure the managed nodes but leave them inactive (no thrust)")
    up.add_argument("--foxglove", type=int, nargs="?", const=8765, default=None,
                    metavar="PORT", help="also serve the live view to Foxglove on "
                    "ws://127.0.0.1:PORT (default port 8765)")
    up.set_defaults(func=_bringup)

    from usv_control.apps.lifecycle import build_parser as lifecycle_parser

    lifecycle_parser(sub.add_parser("lifecycle", help="state and transitions of managed "
                                    "nodes (what ros2 lifecycle does)"))

    from usv_control.apps.study import build_parser as study_parser

    study_parser(sub.add_parser("study", help="Monte Carlo studies over many starts "
                                "(fixed-time claim, ...)"))

    from usv_control.apps import tune as tune_app

    tune = sub.add_parser("tune", help="gains for a vessel: multi-objective search (Optuna) "
                          "over seeded starts, checked on held-out starts; writes tuned.yaml")
    tune_app.add_arguments(tune)
    tune.set_defaults(func=tune_app.run)

    from usv_control.apps import identify as identify_app

    excite = sub.add_parser("excite", help="record an identification manoeuvre: the "
                            "scenario's simulator in lockstep with usv_excite, to a bag")
    identify_app.add_excite_arguments(excite)
    excite.set_defaults(func=identify_app.run_excite)
    identify = sub.add_parser("identify", help="fit a vessel model to a bag of a manoeuvre; "
                              "writes the vessel file, a report and a figure")
    identify_app.add_identify_arguments(identify)
    identify.set_defaults(func=identify_app.run_identify)

    bag = sub.add_parser("bag", help="inspect, replay, analyse and export recorded bags")
    bsub = bag.add_subparsers(dest="bag_command", required=True)
    info = bsub.add_parser("info", help="topics, types, counts, rates, duration, gaps")
    info.add_argument("bags", nargs="+", help="bag folder(s) or .mcap file(s)")
    info.set_defaults(func=_bag_info)
    for name, helptext in (("analyze", "metrics, figures and report of one bag"),
                           ("compare", "several bags side by side in one table and figures")):
        an = bsub.add_parser(name, help=helptext)
        an.add_argument("bags", nargs=1 if name == "analyze" else "+", help="bag folder(s)")
        an.add_argument("--out", required=True, help="output folder")
        an.add_argument("--names", nargs="+", default=None, help="run labels (default: "
                        "the bag folder names)")
        an.add_argument("--namespace", default="", help="namespace of the vessel's topics")
        an.add_argument("--frames", choices=("enu", "ned"), default="enu",
                        help="frames of the bag's messages: enu (REP-103, default) or ned "
                        "(world NED, body FRD), the nodes' frame_convention")
        an.add_argument("--scenario", default="config/scenarios/paper.yaml",
                        help="settling bands, steady window and gains for the bound")
        an.add_argument("--no-plots", action="store_true", help="metrics and report only")
        an.set_defaults(func=_bag_analyze)
    ex = bsub.add_parser("export", help="one CSV or Parquet table per topic")
    ex.add_argument("bag", help="bag folder or .mcap file")
    ex.add_argument("--format", choices=("csv", "parquet"), default="csv")
    ex.add_argument("--out", required=True, help="output folder")
    ex.add_argument("--topics", nargs="+", default=None, help="only these topics")
    ex.set_defaults(func=_bag_export)
    rc = bsub.add_parser("recover", help="rewrite an unfinished bag (recorder killed) as a "
                         "closed one, up to its last complete chunk")
    rc.add_argument("bag", help="bag folder or .mcap file")
    rc.add_argument("--out", default=None, help="new bag folder (default: <bag>_recovered)")
    rc.set_defaults(func=_bag_recover)
    rp = bsub.add_parser("replay", help="publish the recorded messages over DDS")
    rp.add_argument("bag", help="bag folder or .mcap file")
    rp.add_argument("--rate", type=float, default=1.0, help="speed factor (default 1)")
    rp.add_argument("--topics", nargs="+", default=None, help="only these topics")
    rp.add_argument("--clock", action="store_true", help="publish /clock from the bag")
    rp.add_argument("--loop", action="store_true", help="start again at the end")
    rp.add_argument("--wait-subscribers", type=int, default=0,
                    help="wait until every topic has this many subscribers")
    rp.add_argument("--schedule-csv", default=None, metavar="FILE",
                    help="write each publication's target and actual time (CSV) to FILE")
    rp.add_argument("--behind-ms", type=float, default=10.0, metavar="MS",
                    help="say so while running when a message is this late (default 10 ms)")
    rp.set_defaults(func=_bag_replay)
    return parser


def _interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``usv`` console script."""
    args = build_parser().parse_args(argv)
    # Both set explicitly: a process started in the background of a non-interactive shell
    # (CI, nohup, cron) inherits SIGINT ignored, and Python then leaves it ignored.
    for sig in (signal.SIGINT, signal.SIGTERM):  # SIGTERM stops started nodes like Ctrl-C
        signal.signal(sig, _interrupt)
    try:
        return args.func(args)
    except (RuntimeError, TimeoutError) as exc:  # a node died, a run timed out
        print(f"usv: error: {exc}", file=sys.stderr)
        return 1
    except (ParamError, ValueError, OSError) as exc:  # bad input: file, bag, value
        print(f"usv: error: {exc}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print("usv: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
