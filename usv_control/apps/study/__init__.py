"""``usv study``: Monte Carlo studies of the controllers, one sub-command per study.

Each study is a module of this package registered in :data:`STUDIES` (sub-command -> module
name, help). A study module provides ``add_arguments(parser)`` (its own options, beside the
common ones of :func:`common_arguments`) and ``run(args) -> int``; it is imported only when its
sub-command runs. Studies run their work units through :mod:`usv_control.apps.study.executors`.
"""

from __future__ import annotations

import argparse
import importlib
import sys
import time
from collections.abc import Callable, Sequence
from typing import Any

from usv_control.studies.progress import clock_text

__all__ = ["STUDIES", "Progress", "build_parser", "common_arguments", "run_units"]

#: sub-command -> (module, one-line help)
STUDIES: dict[str, tuple[str, str]] = {
    "fixed-time": ("usv_control.apps.study.fixed_time",
                   "Monte Carlo check of the fixed-time claim: thousands of starts per "
                   "controller, variants, gain sweep, figures and report.md"),
    "sensing": ("usv_control.apps.study.sensing",
                "how each controller degrades with real measurements: rate, noise, latency, "
                "dropouts and the observer, one factor at a time; figures and report.md"),
}



class Progress:
    """One stderr line per finished work unit: what it found, elapsed time, cost-weighted ETA.

    Args:
        units: The work units, in item order.
        costs: Relative cost of each unit (the ETA weights).
        describe: ``describe(unit, result)``: the line's text about that unit.
        stream: Where the lines go.
    """

    def __init__(self, units: Sequence[Any], costs: Sequence[float],
                 describe: Callable[[Any, Any], str], stream=sys.stderr) -> None:
        self.units, self.costs, self.describe = units, costs, describe
        self.total = sum(costs) or 1.0
        self.done = 0.0
        self.count = 0
        self.start = time.perf_counter()
        self.stream = stream

    def __call__(self, index: int, result: Any) -> None:
        """Report unit ``index`` finished with ``result`` (an executor's ``on_done``)."""
        self.count += 1
        self.done += self.costs[index]
        elapsed = time.perf_counter() - self.start
        eta = elapsed * (self.total - self.done) / max(self.done, 1e-9)
        width = len(str(len(self.units)))
        print(f"[{self.count:>{width}}/{len(self.units)}] "
              f"{self.describe(self.units[index], result)} | elapsed {clock_text(elapsed)}, "
              f"ETA {clock_text(eta)}", file=self.stream, flush=True)


def run_units(args: argparse.Namespace, fn: Callable[[Any], Any], units: Sequence[Any],
              costs: Sequence[float], describe: Callable[[Any, Any], str],
              headline: str) -> tuple[list[Any], str, int]:
    """Run ``fn`` on every unit, costliest first, on the executor ``args`` asks for.

    Prints ``headline`` and the executor, then one :class:`Progress` line per finished unit.

    Returns:
        ``(results in unit order, executor name, workers)``.
    """
    from usv_control.apps.study.executors import make_executor

    order = sorted(range(len(units)), key=lambda i: (-costs[i], i))
    with make_executor(args.scheduler, args.workers, args.connect_timeout) as executor:
        print(f"{headline} on {executor.name}", file=sys.stderr, flush=True)
        results = executor.run(fn, units, Progress(units, costs, describe), order)
        return results, executor.name, executor.workers


def common_arguments(parser: argparse.ArgumentParser, default_out: str) -> None:
    """The options every study takes: scenario, ``--out``, ``--quick``, executor."""
    parser.add_argument("scenario", help="study scenario YAML (a scenario file with a "
                        "usv_study section)")
    parser.add_argument("--out", default=default_out,
                        help=f"output folder (default {default_out})")
    parser.add_argument("--quick", action="store_true",
                        help="the file's quick settings: a few starts, short horizon")
    parser.add_argument("--scheduler", default=None, metavar="tcp://HOST:PORT",
                        help="run the work units on this Dask distributed scheduler "
                        "(extra study-dask) instead of local processes")
    parser.add_argument("--connect-timeout", type=float, default=10.0, metavar="S",
                        help="seconds to reach the --scheduler before giving up (default 10)")
    parser.add_argument("--workers", type=int, default=None,
                        help="local worker processes (default: one per core; 1 = in this "
                        "process)")


def _dispatch(args: argparse.Namespace) -> int:
    module = importlib.import_module(STUDIES[args.study][0])
    return module.run(args)


def build_parser(parser: argparse.ArgumentParser) -> argparse.ArgumentParser:
    """Add the study sub-commands to ``parser`` (the ``usv study`` parser)."""
    sub = parser.add_subparsers(dest="study", required=True)
    for name, (module_name, helptext) in STUDIES.items():
        p = sub.add_parser(name, help=helptext, description=helptext)
        module = importlib.import_module(module_name)
        module.add_arguments(p)
        p.set_defaults(func=_dispatch)
    return parser
