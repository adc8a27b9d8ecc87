"""``usv excite`` (record an identification manoeuvre) and ``usv identify`` (fit a bag).

``usv excite SCENARIO --out DIR`` runs the scenario's simulator in lockstep with ``usv_excite``
(its ``usv_excite`` section) and records the bag a vessel's driver would give (with the
simulator's sensor on: its noisy measurements). On a real vessel, run ``usv_excite`` and a
recorder instead (docs/identification.md).

``usv identify BAG --out vessel.yaml`` fits the 3-DOF model to the bag, keeps the last
``--holdout-s`` seconds out of the fit to judge the prediction, and writes the vessel file (which
``parameter_set`` / ``nominal_model`` and ``usv tune`` take), ``report.md`` and a figure next to it.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

__all__ = ["add_excite_arguments", "add_identify_arguments", "run_excite", "run_identify"]

#: What an identification bag records (relative names).
EXCITE_TOPICS = ("odom", "pose", "ground_truth/odom", "cmd_wrench", "excite/command",
                 "ground_truth/applied_wrench")


def add_excite_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``usv excite``."""
    parser.add_argument("scenario", help="scenario YAML with usv_simulator and usv_excite "
                        "sections (e.g. config/scenarios/identify_cybership2.yaml)")
    parser.add_argument("--out", default="runs/excite", help="output folder (the bag is "
                        "OUT/bag; default runs/excite)")
    parser.add_argument("--duration", type=float, default=None,
                        help="override usv_excite.duration_s [s]")
    parser.add_argument("--domain", type=int, default=58, help="ROS_DOMAIN_ID (default 58)")


def run_excite(args: argparse.Namespace) -> int:
    """Record the manoeuvre of ``args.scenario`` into ``args.out``/bag."""
    import yaml

    from usv_control.apps.bringup import (
        NodeDied,
        NodeSpec,
        ProcessGroup,
        log_tail,
        ros_environment,
        wait_for,
    )
    from usv_control.config.scenario import read_scenario_yaml

    scenario = Path(args.scenario)
    doc = read_scenario_yaml(scenario)
    excite = dict((doc.get("usv_excite") or {}).get("ros__parameters") or {})
    sim = dict((doc.get("usv_simulator") or {}).get("ros__parameters") or {})
    if not excite:
        raise ValueError(f"{scenario}: needs a usv_excite section (the manoeuvre)")
    duration = float(args.duration if args.duration is not None
                     else excite.get("duration_s", 120.0))
    sensed = bool((sim.get("sensor") or {}).get("enabled", False))
    out = Path(args.out)
    bag, logs = out / "bag", out / "logs"
    if bag.exists():
        raise FileExistsError(f"{bag} exists: choose another --out")
    out.mkdir(parents=True, exist_ok=True)
    env = ros_environment(args.domain, localhost=True, log_dir=logs / "ros")
    loop_topic = "ground_truth/odom" if sensed else "odom"
    recorded = "[" + ", ".join(f"'{t}'" for t in EXCITE_TOPICS) + "]"
    progress = "['" + loop_topic + "', 'excite/command']"

    def echo(line: str) -> None:
        if line.startswith("[usv_simulator]") or "ERROR" in line or "FATAL" in line:
            print("  " + line, file=sys.stderr)

    start = time.perf_counter()
    with ProcessGroup(env, logs, echo) as group:
        group.start(NodeSpec("usv_recorder", overrides={
            "output": str(bag), "topics": recorded, "progress_topics": progress}))
        wait_for(lambda: any(bag.glob("*.mcap")), 30.0, "the recorder to open the bag", group)
        group.start(NodeSpec("usv_excite", scenario, {
            "autostart": "true", "trigger": "odometry", "odom_topic": loop_topic,
            "duration_s": repr(duration)}))
        # the simulator's gate sees the recorder on the loop's state only: start it once the
        # recorder records the commands too, so the bag holds every one from the first
        wanted = ("recording /cmd_wrench ", "recording /excite/command ")
        wait_for(lambda: all(w in group.log_text("usv_recorder") for w in wanted), 60.0,
                 "the recorder to record the manoeuvre's commands", group)
        group.start(NodeSpec("usv_simulator", scenario, {
            "mode": "lockstep", "stop_after_s": repr(duration),
            "min_odom_subscribers": "2", "min_ground_truth_subscribers": "0",
            "max_recorder_lag": "200", "progress_period_s": repr(max(duration / 10.0, 1.0))}))
        wait_for(lambda: group.returncode("usv_simulator") is not None, duration * 20 + 120,
                 "the manoeuvre to finish", group)
        code = group.returncode("usv_simulator")
        if code != 0:
            raise NodeDied(f"usv_simulator exited with code {code}:\n"
                           + log_tail(group.log_text("usv_simulator")))
        codes = group.stop(["usv_excite"])
        codes.update(group.stop(["usv_recorder"], timeout_s=30.0))
    bad = {n: c for n, c in codes.items() if c != 0}
    if bad:
        raise NodeDied(f"nodes exited with errors {bad}; logs in {logs}")
    (out / "excite.yaml").write_text(yaml.safe_dump({"scenario": str(scenario),
                                                     "duration_s": duration}))
    print(f"manoeuvre of {duration:g} s recorded in {time.perf_counter() - start:.1f} s: {bag}")
    return 0


def add_identify_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``usv identify``."""
    parser.add_argument("bag", help="bag folder of a manoeuvre (usv excite, or a vessel's)")
    parser.add_argument("--out", required=True, help="vessel file to write (*.yaml); the "
                        "report and figure go next to it")
    parser.add_argument("--name", default=None, help="model name (default: the file's stem)")
    parser.add_argument("--holdout-s", type=float, default=20.0,
                        help="last seconds kept out of the fit to judge it (default 20)")
    parser.add_argument("--window-s", type=float, default=3.0,
                        help="integration window of the fit [s] (default 3)")
    parser.add_argument("--velocity-window-s", type=float, default=1.0,
                        help="Savitzky-Golay window when velocities come from poses [s]")
    parser.add_argument("--mass", type=float, default=None, help="rigid-body mass [kg]")
    parser.add_argument("--inertia", type=float, default=None, help="rigid-body Iz [kg m^2]")
    parser.add_argument("--xg", type=float, default=0.0,
                        help="centre of gravity forward of the body origin [m]")
    parser.add_argument("--truth", default=None,
                        help="a known model (preset or vessel file) to compare with")
    parser.add_argument("--namespace", default="", help="namespace of the vessel's topics")
    parser.add_argument("--frames", choices=("enu", "ned"), default="enu",
                        help="frames of the bag's messages (the nodes' frame_convention)")
    parser.add_argument("--no-plots", action="store_true", help="no figure")


def run_identify(args: argparse.Namespace) -> int:
    """Fit ``args.bag`` and write ``args.out``; returns the exit code."""
    from usv_control.bags.manoeuvre import record_from_bag
    from usv_control.studies.identification.fit import fit_model
    from usv_control.studies.identification.report import plot_prediction, report_markdown
    from usv_control.studies.identification.validate import predict
    from usv_msgs_py.frames import FrameConvention
    from usv_sim.parameters import is_vessel_file, parameter_set, write_vessel_file

    out = Path(args.out)
    if not is_vessel_file(out.name):
        raise ValueError(f"--out {out}: a vessel file ends in .yaml")
    if (args.mass is None) != (args.inertia is None):
        raise ValueError("give --mass and --inertia together (or neither)")
    record, info = record_from_bag(args.bag, args.namespace, FrameConvention(args.frames),
                                   args.velocity_window_s)
    end = float(record.t[-1])
    if args.holdout_s <= 0.0 or end - args.holdout_s < 4 * args.window_s:
        raise ValueError(f"the manoeuvre ({end:.1f} s) is too short for a {args.holdout_s:g} s "
                         f"hold-out and {args.window_s:g} s windows")
    fit_part = record.between(0.0, end - args.holdout_s)
    held = record.between(end - args.holdout_s, end + 1.0)
    rigid = None if args.mass is None else (args.mass, args.inertia, args.xg)
    name = args.name or out.stem
    print(f"fitting {fit_part.t.size} samples ({info['measurements']}, {info['commands']})",
          file=sys.stderr)
    fit = fit_model(fit_part, name, window_s=args.window_s, rigid_body=rigid)
    prediction = predict(fit.params, held)
    truth = parameter_set(args.truth) if args.truth else None
    truth_prediction = predict(truth, held) if truth is not None else None
    info.update(fit_s=float(fit_part.t[-1] - fit_part.t[0]), window_s=args.window_s)
    header = (f"Identified by usv identify from {info['bag']} ({info['duration_s']:.1f} s; the "
              f"last {args.holdout_s:g} s held out): free-run position RMS "
              f"{100 * prediction.position_rms_m:.2f} cm over them. Report: "
              f"{out.stem}_report.md")
    write_vessel_file(fit.params, out, header)
    report = out.with_name(out.stem + "_report.md")
    report.write_text(report_markdown(fit, info, prediction, out, truth, truth_prediction,
                                      rigid is not None))
    if not args.no_plots:
        plot_prediction(record, held, prediction, out.with_name(out.stem + "_prediction.png"),
                        truth_prediction)
    print(f"{out}: held-out free run {100 * prediction.position_rms_m:.2f} cm RMS over "
          f"{prediction.duration_s:.1f} s; report {report}")
    return 0
