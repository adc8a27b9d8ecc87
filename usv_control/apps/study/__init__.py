"""``usv study``: Monte Carlo studies of the controllers, one sub-command per study.

Each study is a module of this package registered in :data:`STUDIES` (sub-command -> module
name, help). A study module provides ``add_arguments(parser)`` (its own options, beside the
common ones of :func:`common_arguments`) and ``run(args) -> int``; it is imported only when its
sub-command runs. Studies run their work units through :mod:`usv_control.apps.study.executors`.
"""

from __future__ import annotations

import argparse
import importlib

__all__ = ["STUDIES", "build_parser", "common_arguments"]

#: sub-command -> (module, one-line help)
STUDIES: dict[str, tuple[str, str]] = {
    "fixed-time": ("usv_control.apps.study.fixed_time",
                   "Monte Carlo check of the fixed-time claim: thousands of starts per "
                   "controller, variants, gain sweep, figures and report.md"),
}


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
