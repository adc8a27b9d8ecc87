"""The lockstep DDS run (real processes, recorded bag) against the offline run of the same loop.

Same controller, step and reference pipeline (the sampled path the trajectory node
publishes): the trajectories must agree to round-off, because the only differences are the
message conversions (NED/ENU, FRD/FLU, yaw quaternions, nanosecond stamps).
"""

from __future__ import annotations

import dataclasses
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from rostest import REPO, SCENARIO, ros_env

from usv_control.apps.demo import DemoSettings, lockstep_run
from usv_control.apps.experiment import plan_runs, reference_for, simulate
from usv_control.bags.bagio import read_bag
from usv_control.bags.runlog import BagContentError, runlog_from_bag
from usv_control.config.scenario import ReferencePipeline, load_scenario

DURATION = 2.0


def _scenario(duration: float):
    sc = load_scenario(SCENARIO)
    exp = dataclasses.replace(sc.experiment, duration_s=duration,
                              reference_pipeline=ReferencePipeline.PATH)
    return dataclasses.replace(sc, experiment=exp, ablations=())


@pytest.fixture(scope="module")
def lockstep_bag(tmp_path_factory) -> tuple[Path, dict]:
    tmp = tmp_path_factory.mktemp("lockstep")
    sc = _scenario(DURATION)
    settings = DemoSettings(ground_truth_decimation=1, diagnostics_decimation=1)
    info = lockstep_run(SCENARIO, sc, "rbf_ftfosmc", tmp / "bag", tmp / "logs", 21, settings,
                        progress=None)
    return tmp / "bag", info


def test_lockstep_over_dds_matches_offline(lockstep_bag) -> None:
    bag, info = lockstep_bag
    assert info["exit_codes"] == {"usv_controller": 0, "usv_trajectory": 0, "usv_recorder": 0,
                                  "usv_simulator": 0}
    dds = runlog_from_bag(bag, "rbf_ftfosmc")
    sc = _scenario(DURATION)
    run = next(r for r in plan_runs(sc) if r.name == "rbf_ftfosmc")
    period = 1.0 / sc.controller_node.rate_hz
    offline = simulate(run, reference_for(sc), DURATION, period, progress=None)
    # every step of the run is in the bag, first to last
    assert dds.t.size == offline.t.size == round(DURATION / period) + 1
    np.testing.assert_allclose(dds.t, offline.t, rtol=0, atol=1e-12)
    # the closed loops agree to round-off (tau is O(10-100 N) at the start)
    assert np.max(np.abs(dds.eta - offline.eta)) < 1e-9
    assert np.max(np.abs(dds.nu - offline.nu)) < 1e-9
    assert np.max(np.abs(dds.tau - offline.tau)) < 1e-6 * max(1.0, np.max(np.abs(offline.tau)))
    # the estimate and the ground truth came through too (decimation 1: every step)
    assert np.isfinite(dds.f_hat).all() and np.isfinite(dds.f_u).all()
    np.testing.assert_allclose(dds.f_hat, offline.f_hat, rtol=0, atol=1e-7)
    np.testing.assert_allclose(dds.f_u, offline.f_u, rtol=0, atol=1e-7)


def test_lockstep_bag_holds_the_stack_topics(lockstep_bag) -> None:
    bag, _ = lockstep_bag
    data = read_bag(bag, raw=True)
    steps = round(DURATION * 1000) + 1
    odom = len(data["/odom"])
    assert steps <= odom <= steps + 50  # t0 may be re-published while the controller starts
    assert len(data["/cmd_wrench"]) == len(data["/controller/command"]) == steps
    assert len(data["/reference_path"]) == 1
    assert "/clock" not in data  # lockstep runs on stamps; nobody listens to /clock
    for topic in ("/ground_truth/lumped_uncertainty", "/controller/uncertainty_estimate"):
        assert len(data[topic]) >= steps


def test_bag_without_commands_is_refused_clearly(lockstep_bag, tmp_path: Path) -> None:
    bag, _ = lockstep_bag
    with pytest.raises(BagContentError, match="no valid odometry"):
        runlog_from_bag(bag, namespace="/other_vessel")


def test_bringup_lockstep_records_and_exits_zero(tmp_path: Path) -> None:
    env = ros_env(22, tmp_path)
    bag = tmp_path / "bag"
    proc = subprocess.run(
        [sys.executable, "-m", "usv_control.apps.cli", "bringup", str(SCENARIO), "--domain", "22",
         "--mode", "lockstep", "--duration", "0.5", "--record", str(bag), "--quiet",
         "--log-dir", str(tmp_path / "logs")],
        cwd=REPO, env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    data = read_bag(bag, raw=True, topics={"/odom", "/cmd_wrench"})
    assert len(data["/cmd_wrench"]) >= 400  # most of the 501 steps (recorder joins late)


def test_bringup_exits_nonzero_when_a_node_dies(tmp_path: Path) -> None:
    env = ros_env(23, tmp_path)
    bad = tmp_path / "bad.yaml"
    bad.write_text(SCENARIO.read_text().replace("rate_hz: 1000.0", "rate_hz: -5.0"))
    proc = subprocess.run(
        [sys.executable, "-m", "usv_control.apps.cli", "bringup", str(bad), "--domain", "23",
         "--log-dir", str(tmp_path / "logs")],
        cwd=REPO, env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert "usv_controller" in proc.stdout and "died" in proc.stdout
    assert "rate_hz" in (tmp_path / "logs" / "usv_controller.log").read_text()


def _node_pids(domain: int) -> list[int]:
    """PIDs of usv node processes running on ``domain`` (from /proc)."""
    pids = []
    for entry in Path("/proc").iterdir():
        if not entry.name.isdigit():
            continue
        try:
            cmd = (entry / "cmdline").read_bytes()
            env = (entry / "environ").read_bytes().split(b"\0")
        except OSError:
            continue
        if b"usv_control.nodes." in cmd and f"ROS_DOMAIN_ID={domain}".encode() in env:
            pids.append(int(entry.name))
    return pids


def _wait_for(cond, timeout: float, what: str) -> None:
    import time

    deadline = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.05)


@pytest.mark.parametrize("how", ["sigint", "sigkill"])
def test_bringup_stops_its_nodes(tmp_path: Path, how: str) -> None:
    import signal

    domain = 31 if how == "sigint" else 32
    env = ros_env(domain, tmp_path)
    logs = tmp_path / "logs"
    proc = subprocess.Popen(
        [sys.executable, "-m", "usv_control.apps.cli", "bringup", str(SCENARIO), "--domain",
         str(domain), "--quiet", "--log-dir", str(logs)],
        cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        _wait_for(lambda: len(_node_pids(domain)) == 3, 30, "three node processes")
        _wait_for(lambda: "reference path" in (logs / "usv_controller.log").read_text(), 30,
                  "the controller to receive the path")
        proc.send_signal(signal.SIGINT if how == "sigint" else signal.SIGKILL)
        proc.wait(timeout=30)
        _wait_for(lambda: not _node_pids(domain), 20, "the nodes to exit")
    finally:
        if proc.poll() is None:
            proc.kill()
        for pid in _node_pids(domain):
            os.kill(pid, signal.SIGKILL)
    assert proc.returncode == (0 if how == "sigint" else -signal.SIGKILL)


def test_demo_interrupted_stops_every_run(tmp_path: Path) -> None:
    import signal

    env = ros_env(36, tmp_path)
    proc = subprocess.Popen(
        [sys.executable, "-m", "usv_control.apps.cli", "demo", str(SCENARIO), "--out",
         str(tmp_path / "demo"), "--controllers", "rbf_ftfosmc", "ftfosmc", "--duration",
         "60", "--domain", "37", "--parallel", "2", "--no-plots"],
        cwd=REPO, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    try:
        _wait_for(lambda: len(_node_pids(37)) == 4 and len(_node_pids(38)) == 4, 60,
                  "both runs' four nodes")
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=60)
        _wait_for(lambda: not _node_pids(37) and not _node_pids(38), 30, "the nodes to exit")
    finally:
        if proc.poll() is None:
            proc.kill()
        for pid in _node_pids(37) + _node_pids(38):
            os.kill(pid, signal.SIGKILL)
    assert proc.returncode == 130
