"""The paper's controller settings, for the tests of the laws themselves.

The core's defaults are a real vessel's (finite force limits, the auxiliary system, tuned
gains: docs/practical.md); the paper's Table 3 law is ``config/scenarios/paper.yaml``. Tests
that check the paper's law build it from that file.
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping
from pathlib import Path
from typing import Any

from usv_control.config.scenario import load_scenario
from usv_control.control.controllers import CommonOptions, ControllerConfig, controller_config

PAPER_FILE = Path(__file__).resolve().parents[1] / "config" / "scenarios" / "paper.yaml"
#: The flattened law parameters of paper.yaml's usv_controller section.
PAPER_LAW: dict[str, Any] = dict(load_scenario(PAPER_FILE).controller_values)


def paper_config(kind: str = "rbf_ftfosmc", values: Mapping[str, Any] | None = None
                 ) -> ControllerConfig:
    """The paper's configuration of ``kind`` with ``values`` (dotted names) in their place."""
    return controller_config({**PAPER_LAW, "controller": kind, **dict(values or {})})


def paper_common(**changes: Any) -> CommonOptions:
    """The paper's common options (unlimited, no anti-windup, no auxiliary system), changed."""
    return dataclasses.replace(paper_config().common, **changes)
