"""``usv tune``: gains for a vessel, found by a multi-objective search (docs/tuning.md).

Wiring only: load the tune file, open (or resume) the study in its storage, compute the
starts' minimum times once, run the trials through the executor with a progress line per
trial, choose, check the choice on the held-out starts, write ``tuned.yaml``, ``report.md``,
``trials.csv``, ``tune.json`` and the figures into ``--out``. Every number comes from
:mod:`usv_control.studies.tuning`.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

__all__ = ["add_arguments", "run"]


def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``usv tune``."""
    parser.add_argument("scenario", help="scenario YAML, with a usv_tune section for the "
                        "budget, starts, conditions and search space (defaults without one)")
    parser.add_argument("--controller", default=None,
                        help="law to tune (default: usv_tune.controller, rbf_ftfosmc)")
    parser.add_argument("--trials", type=int, default=None,
                        help="completed trials to reach (default: usv_tune.trials); a resumed "
                        "tune runs only the missing ones")
    parser.add_argument("--out", default="runs/tune", help="output folder (default runs/tune)")
    parser.add_argument("--storage", default=None, metavar="URL",
                        help="Optuna RDB storage (default sqlite:///OUT/study.db); give the same "
                        "database URL on several machines to search together")
    parser.add_argument("--quick", action="store_true",
                        help="the file's quick settings: a handful of trials on short runs")
    parser.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                        help="run the starts on this Dask distributed scheduler (extra "
                        "study-dask) instead of local processes")
    parser.add_argument("--connect-timeout", type=float, default=10.0, metavar="S",
                        help="seconds to reach the --scheduler before giving up (default 10)")
    parser.add_argument("--workers", type=int, default=None,
                        help="local worker processes (default: one per core; 1 = this process)")
    parser.add_argument("--no-plots", action="store_true", help="no figures")


def _minimum_times(spec, study, storage: str, run, stream) -> tuple[list, list, str]:
    """The search and held-out starts' minimum times, computed once and kept in the study.

    They depend only on the starts, the vessel and the reference: a study of the same
    storage that has them for the same (fingerprint) lends them, e.g. the tune of another law
    on the same file with a shared ``--storage``.
    """
    import optuna

    from usv_control.studies.tuning.minimum import (
        fingerprint,
        kind_of,
        minimum_time_items,
        start_minimum_time,
    )

    kind = kind_of(spec)
    if kind == "none":
        return ([None] * len(spec.search_starts), [None] * len(spec.held_out_starts),
                "The scenario has no force limits, so there is no minimum time: the first "
                "objective is the settling time itself [s].")
    items = minimum_time_items(spec, spec.search_starts + spec.held_out_starts)
    key = "minimum_times"
    digest = fingerprint(items)
    stored = study.user_attrs.get(key)
    if not stored or stored.get("fingerprint") != digest:
        stored = next((s.user_attrs[key] for s in optuna.get_all_study_summaries(
            storage, include_best_trial=False)
            if s.user_attrs.get(key, {}).get("fingerprint") == digest), None)
        if stored is not None:
            print("minimum times from another study of this storage", file=stream)
    if not stored:
        print(f"minimum times of {len(items)} starts ({kind})...", file=stream, flush=True)
        t0 = time.perf_counter()
        results = run(start_minimum_time, items)
        n = len(spec.search_starts)
        stored = {"search": [r.time_s for r in results[:n]],
                  "held_out": [r.time_s for r in results[n:]],
                  "kinds": [r.kind for r in results], "box": [r.box_s for r in results],
                  "fingerprint": digest}
        print(f"minimum times done in {time.perf_counter() - t0:.0f} s", file=stream,
              flush=True)
    study.set_user_attr(key, stored)
    kinds = stored["kinds"]
    optimal = sum(k == "optimal" for k in kinds)
    if kind == "actuated":
        text = (f"Ratios divide by each start's minimum time: the time-optimal manoeuvre "
                f"through the actuators (docs/minimum_time.md) for {optimal} of {len(kinds)} "
                "starts" + (f", the capability-box lower bound for the other "
                            f"{len(kinds) - optimal} (IPOPT did not converge)"
                            if optimal < len(kinds) else "") + ".")
    else:
        text = ("Ratios divide by each start's minimum time under the box of the command "
                "limits (bang-bang, a lower bound).")
    return stored["search"], stored["held_out"], text


def run(args: argparse.Namespace) -> int:
    """Tune the law of ``args.scenario`` into ``args.out``; returns the exit code."""
    os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")
    from usv_control.apps.study.executors import make_executor
    from usv_control.studies.tuning.evaluate import Unit, simulate_unit
    from usv_control.studies.tuning.report import (
        plot_front,
        plot_held_out,
        report_markdown,
        write_trials,
        write_tuned,
    )
    from usv_control.studies.tuning.search import (
        TrialScores,
        choose,
        completed,
        open_study,
        run_search,
        score_config,
        tune_evaluator,
        vessel_of,
    )
    from usv_control.studies.tuning.space import values_of
    from usv_control.studies.tuning.spec import load_tune

    wall0 = time.perf_counter()
    spec = load_tune(args.scenario, args.controller, args.quick, args.trials)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    storage = args.storage or f"sqlite:///{(out / 'study.db').resolve()}"
    stream = sys.stderr
    with make_executor(args.scheduler, args.workers, args.connect_timeout) as executor:
        def run_units(fn, items):
            return executor.run(fn, items)

        print(f"tune {spec.name}{' (quick)' if spec.quick else ''} on {executor.name}, "
              f"storage {storage}", file=stream, flush=True)
        study = open_study(spec.name, storage, spec.settings.seed, spec.settings.trials)
        t_search, t_held, minimum_text = _minimum_times(spec, study, storage, run_units,
                                                        stream)
        run_search(study, spec.space, spec.settings.trials,
                   tune_evaluator(spec, run_units, t_search), spec.settings.smoothness_weight,
                   stream, spec.name)
        trials = completed(study)
        chosen = choose(trials, spec.settings.smoothness_weight)
        base = {d.name: d.initial for d in spec.space}
        picked = values_of(chosen.params, spec.space) if chosen is not None else base
        print(f"held-out check on {len(spec.held_out_starts)} starts...", file=stream,
              flush=True)
        held_chosen, held_chosen_runs = score_config(spec, picked, spec.held_out_starts,
                                                     t_held, run_units, "held-out ")
        held_base, held_base_runs = score_config(spec, base, spec.held_out_starts, t_held,
                                                 run_units, "held-out base ")
    found = (TrialScores.from_dict(chosen.user_attrs["scores"], chosen.values)
             if chosen is not None else None)
    held = {"chosen": held_chosen, "starting gains": held_base}
    wall = time.perf_counter() - wall0
    header = (f"usv tune {spec.source} --controller {spec.kind}: trial "
              f"{chosen.number if chosen is not None else '-'} of {len(trials)} "
              f"({'chosen' if chosen is not None else 'no feasible trial: the starting gains'})"
              f"\nheld-out: {held_chosen.settled}/{held_chosen.count} starts settled, mean "
              f"ratio {held_chosen.values[0]:.3g}\n"
              f"usv_controller --ros-args --params-file tuned.yaml | usv experiment tuned.yaml")
    write_tuned(spec, picked, out / "tuned.yaml", header)
    write_trials(study.get_trials(deepcopy=False), [d.name for d in spec.space],
                 out / "trials.csv")
    figures: list[str] = []
    if not args.no_plots:
        minimum = "minimum" in minimum_text
        label = "settling / minimum time" if minimum else "settling time [s]"
        figures.append(plot_front(trials, chosen, out / "pareto.png", label).name)
        figures.append(plot_held_out({"chosen": held_chosen_runs,
                                      "starting gains": held_base_runs},
                                     out / "held_out.png", minimum).name)
        figures += _best_run_figures(spec, base, picked, t_search[0], out, Unit,
                                     simulate_unit, vessel_of)
    info = {"trials": len(trials), "wall_s": wall, "storage": storage,
            "executor": executor.name}
    (out / "report.md").write_text(report_markdown(spec, trials, chosen, found, held,
                                                   minimum_text, info, figures))
    summary = {"scenario": str(spec.source), "controller": spec.kind, "quick": spec.quick,
               "trials": len(trials), "chosen_trial": chosen.number if chosen else None,
               "chosen": picked, "starting": base,
               "found": found.as_dict() if found else None,
               "held_out": {k: v.as_dict() for k, v in held.items()},
               "minimum_times": {"search": t_search, "held_out": t_held},
               "wall_time_s": wall, "storage": storage, "executor": executor.name}
    (out / "tune.json").write_text(json.dumps(summary, indent=1) + "\n")
    print(f"tune {spec.name}: {len(trials)} trials, chosen "
          f"{'#' + str(chosen.number) if chosen else 'none (starting gains kept)'}; held-out "
          f"{held_chosen.settled}/{held_chosen.count} settled (starting gains "
          f"{held_base.settled}/{held_base.count}); {wall:.0f} s -> {out}/tuned.yaml",
          file=stream)
    return 0


def _best_run_figures(spec, base, picked, tmin, out, Unit, simulate_unit, vessel_of) -> list[str]:
    """The scenario's own start with the starting and the chosen gains: runs and commands."""
    from usv_control.analysis.plots import plot_runs

    vessel = vessel_of(spec)
    runs = {}
    for name, values in (("starting gains", base), ("chosen gains", picked)):
        runs[name] = simulate_unit(Unit(vessel, spec.controller(values), spec.search_starts[0],
                                        tmin, name), stop_settled=False)
    logs = [r.log for r in runs.values()]
    files = [p.name for p in plot_runs(logs, out, prefix="best_run_")]
    if spec.actuators is not None:
        from usv_control.analysis.actuated import plot_actuator_commands

        files.append(plot_actuator_commands({k: r.trace for k, r in runs.items()}, out,
                                            "best_run_actuators.png").name)
    return files
