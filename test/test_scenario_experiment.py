"""Scenario files, the offline runner, the ``usv`` CLI and the pure-core boundary."""

import dataclasses
import json
import subprocess
import sys
from pathlib import Path

import pytest

from usv_control.apps.experiment import plan_runs, run_experiment
from usv_control.config.scenario import ReferencePipeline, load_scenario
from usv_control.params import ParamError

ROOT = Path(__file__).resolve().parents[1]
PAPER = ROOT / "config" / "scenarios" / "paper.yaml"


def write(tmp_path, text):
    path = tmp_path / "s.yaml"
    path.write_text(text)
    return path


def test_paper_scenario_loads_with_table3_defaults():
    sc = load_scenario(PAPER)
    assert sc.controllers == ("rbf_ftfosmc", "ftfosmc", "afntsmc", "nftsmc")
    assert sc.experiment.duration_s >= 63.0
    assert sc.controller_node.rate_hz == 1000.0
    config = sc.controller("rbf_ftfosmc")
    assert config.ftfosmc.m3 == pytest.approx(5 / 3)
    assert config.rbf.nodes == 8 and config.rbf.width == 3.0
    names = [r.name for r in plan_runs(sc)]
    assert names[:4] == list(sc.controllers) and "model_mismatch" in names
    mismatch = next(r for r in plan_runs(sc) if r.name == "model_mismatch")
    assert mismatch.simulator.parameter_set == "A"
    assert mismatch.controller.nominal_model == "B_completed"


@pytest.mark.parametrize("text, message", [
    ("usv_controller: {ros__parameters: {ftfosmc: {alpha_s: -1.0}}}",
     r"usv_controller\.ftfosmc\.alpha_s: invalid value -1\.0; expected \(0, 100\]"),
    ("usv_controller: {ros__parameters: {rate_hz: 1000}}", "write 1000.0"),
    ("usv_simulator: {ros__parameters: {parameter_set: C}}", "one of B_completed, A"),
    ("usv_trajectory: {ros__parameters: {shape: square}}", "one of circle"),
    ("usv_experiment: {ros__parameters: {ablations: [nope]}}", "ablations: 'nope'"),
    ("usv_plotter: {ros__parameters: {}}", "unknown section 'usv_plotter'"),
    ("usv_simulator: {parameter_set: A}", "expected only ros__parameters"),
    ("usv_simulator: [1, 2", "malformed YAML"),
])
def test_bad_scenarios_fail_with_one_clear_message(tmp_path, text, message):
    with pytest.raises(ParamError, match=message):
        load_scenario(write(tmp_path, text))


def test_missing_scenario_file(tmp_path):
    with pytest.raises(ParamError, match="not found"):
        load_scenario(tmp_path / "nope.yaml")


def test_short_experiment_writes_metrics_figures_and_report(tmp_path):
    sc = load_scenario(PAPER)
    exp = dataclasses.replace(sc.experiment, duration_s=4.0, steady_window_s=1.0,
                              reference_pipeline=ReferencePipeline.PATH)
    sc = dataclasses.replace(sc, experiment=exp, controllers=("rbf_ftfosmc", "nftsmc"),
                             ablations=("saturation",))
    messages = []
    result = run_experiment(sc, tmp_path, progress=messages.append)
    data = json.loads((tmp_path / "metrics.json").read_text())
    assert data == result
    assert set(data) == {"scenario", "fixed_time_bound_s", "rbf_ftfosmc", "nftsmc",
                         "saturation"}
    assert data["fixed_time_bound_s"]["total"] == pytest.approx(15.856, abs=1e-3)
    rbf = data["rbf_ftfosmc"]
    for key in ("settling_time_s", "rmse_position_m", "rmse_heading_rad", "iae_position",
                "max_abs_tau", "tau_total_variation", "control_energy", "estimation_rmse"):
        assert key in rbf
    assert "estimation_rmse" not in data["nftsmc"]
    assert max(data["saturation"]["max_abs_tau"][i] - lim
               for i, lim in enumerate([2.0, 2.0, 1.5])) <= 1e-12
    report = (tmp_path / "report.md").read_text()
    assert "0.55" in report and "rbf_ftfosmc" in report
    for name in ("trajectory", "tracking", "errors", "velocities", "control", "uncertainty"):
        assert (tmp_path / f"{name}.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert any("100 %" in m or "90 %" in m for m in messages)  # progress was reported


def test_cli_reports_bad_scenario_in_one_line(tmp_path):
    bad = write(tmp_path, "usv_controller: {ros__parameters: {controller: pid}}")
    proc = subprocess.run([sys.executable, "-m", "usv_control.apps.cli", "experiment", str(bad),
                           "--out", str(tmp_path / "o")], capture_output=True, text=True)
    assert proc.returncode == 2
    lines = proc.stderr.strip().splitlines()
    assert len(lines) == 1 and "controller" in lines[0] and "rbf_ftfosmc" in lines[0]


def test_only_the_simulation_files_arm_the_controller_at_start() -> None:
    """Simulation configs autostart the managed controller; the real-vessel one never does."""
    import yaml

    root = Path(__file__).resolve().parents[1] / "config"
    assert load_scenario(root / "scenarios" / "paper.yaml").controller_node.autostart
    assert load_scenario(root / "realtime.yaml").controller_node.autostart
    vessel = yaml.safe_load((root / "vessel.yaml").read_text())
    assert "autostart" not in vessel["usv_controller"]["ros__parameters"]
    assert "usv_simulator" not in vessel  # a vessel driver takes the simulator's place
    assert not load_scenario(root / "vessel.yaml").controller_node.autostart
