"""A tuned.yaml as ``usv tune`` writes it drives the real nodes (docs/tuning.md#outputs).

The node started with the file reports the tuned gains through its parameter service, and the
lockstep stack over DDS on the same file tracks: it gives the offline run of ``usv experiment
tuned.yaml`` to round-off, and settles.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest
import yaml
from rostest import REPO, node_command, probe, processes, ros_env

from usv_control.analysis.metrics import compute_metrics
from usv_control.apps.demo import DemoSettings, lockstep_run
from usv_control.apps.experiment import plan_runs, reference_for, simulate
from usv_control.bags.runlog import runlog_from_bag
from usv_control.config.scenario import ReferencePipeline, load_scenario
from usv_control.studies.tuning.report import write_tuned
from usv_control.studies.tuning.spec import load_tune

CONTROLLER = "usv_control.nodes.controller"
#: Gains no file of the repository has, so that the node can only have them from tuned.yaml.
TUNED = {"afntsmc.alpha_r": 1.7321, "afntsmc.beta_r": 0.8765, "afntsmc.gamma_k": 2.5}
DURATION = 4.0


@pytest.fixture(scope="module")
def tuned_file(tmp_path_factory) -> Path:
    tmp = tmp_path_factory.mktemp("tuned")
    doc = yaml.safe_load((REPO / "config" / "scenarios" / "paper.yaml").read_text())
    ctrl = doc["usv_controller"]["ros__parameters"]
    ctrl["rate_hz"] = 100.0  # lockstep at 100 Hz: 400 steps
    doc["usv_experiment"]["ros__parameters"].pop("ablations", None)
    doc["usv_tune"] = {"ros__parameters": {
        "controller": "afntsmc", "parameters": list(TUNED), "quick": {"trials": 1}}}
    source = tmp / "paper_100hz.yaml"
    source.write_text(yaml.safe_dump(doc, sort_keys=False))
    return write_tuned(load_tune(source), TUNED, tmp / "tuned.yaml", "usv tune (test)")


def test_the_node_reports_the_tuned_gains(tuned_file, tmp_path: Path) -> None:
    from rcl_interfaces.srv import GetParameters

    env = ros_env(71, tmp_path)
    with processes(env, tmp_path) as start, probe(env) as p:
        ctl = start("controller", node_command(CONTROLLER, params_file=tuned_file))
        getter = p.node.create_client(GetParameters, "/usv_controller/get_parameters")
        values = p.call(getter, GetParameters.Request(names=["controller", *TUNED]),
                        "get_parameters", [ctl]).values
    assert values[0].string_value == "afntsmc"
    assert [v.double_value for v in values[1:]] == list(TUNED.values())


@pytest.mark.parametrize(("executor", "domain"), [("events", 72), ("single_threaded", 99)])
def test_the_tuned_stack_tracks_over_dds_as_offline(tuned_file, tmp_path: Path, monkeypatch,
                                                    executor: str, domain: int) -> None:
    """Also with every node on rclpy's SingleThreadedExecutor (``USV_EXECUTOR``): the same
    numbers."""
    monkeypatch.setenv("USV_EXECUTOR", executor)  # the node processes inherit it
    sc = load_scenario(tuned_file)
    exp = dataclasses.replace(sc.experiment, duration_s=DURATION,
                              reference_pipeline=ReferencePipeline.PATH)
    sc = dataclasses.replace(sc, experiment=exp)
    assert sc.controllers == ("afntsmc",)  # usv experiment tuned.yaml runs the tuned law
    info = lockstep_run(tuned_file, sc, "afntsmc", tmp_path / "bag", tmp_path / "logs",
                        domain, DemoSettings(), progress=None)
    assert set(info["exit_codes"].values()) == {0}
    dds = runlog_from_bag(tmp_path / "bag", "afntsmc")
    (run,) = plan_runs(sc)
    assert run.controller.afntsmc.alpha_r == TUNED["afntsmc.alpha_r"]
    offline = simulate(run, reference_for(sc), DURATION, 0.01, progress=None)
    assert dds.t.size == offline.t.size == round(DURATION / 0.01) + 1
    assert np.max(np.abs(dds.eta - offline.eta)) < 1e-9
    # and it tracks: from 0.14 m off, within 2 cm by the end of the 4 s
    e = np.hypot(dds.error[:, 0], dds.error[:, 1])
    assert e[0] > 0.1 and e[-1] < 0.02
    assert compute_metrics(dds)["peak_error_after_settling"] == \
        compute_metrics(offline)["peak_error_after_settling"]


def test_an_unknown_executor_stops_the_node_in_one_line(tmp_path: Path) -> None:
    import subprocess

    env = ros_env(71, tmp_path) | {"USV_EXECUTOR": "multi"}
    proc = subprocess.run(node_command(CONTROLLER, params_file=None), cwd=REPO, env=env,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    lines = [x for x in proc.stderr.splitlines() if x.startswith("error:")]
    assert len(lines) == 1 and "USV_EXECUTOR='multi'" in lines[0] and "single_threaded" in \
        lines[0], proc.stderr
    assert "Traceback" not in proc.stderr
