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
from rostest import (
    REPO,
    SCENARIO,
    children,
    node_pids,
    ros_env,
    subreaper,
    with_sigint_ignored,
)

from usv_control.apps.demo import DemoSettings, lockstep_run
from usv_control.apps.experiment import plan_runs, reference_for, simulate
from usv_control.bags.reader import read_bag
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
    assert len(data["/controller/command"]) == steps  # one command per state
    assert len(data["/cmd_wrench"]) == steps + 1  # and the zero the controller's shutdown sends
    assert len(data["/reference_path"]) == 1
    assert "/clock" not in data  # lockstep runs on stamps; nobody listens to /clock
    for topic in ("/ground_truth/lumped_uncertainty", "/controller/uncertainty_estimate"):
        assert len(data[topic]) >= steps


def test_bag_without_commands_is_refused_clearly(lockstep_bag, tmp_path: Path) -> None:
    bag, _ = lockstep_bag
    with pytest.raises(BagContentError, match="no valid odometry"):
        runlog_from_bag(bag, namespace="/other_vessel")


def test_bringup_lockstep_records_and_exits_zero(tmp_path: Path) -> None:
    """A recorded lockstep bringup holds every step: the start gates wait for the recorder.

    0.5 s at 1 kHz is the states t = 0, 1 ms, ..., 500 ms, each answered by exactly one
    command; only the initial state may be re-published while the controller starts.
    """
    env = ros_env(47, tmp_path)
    bag = tmp_path / "bag"
    proc = subprocess.run(
        [sys.executable, "-m", "usv_control.apps.cli", "bringup", str(SCENARIO), "--domain", "47",
         "--mode", "lockstep", "--duration", "0.5", "--record", str(bag), "--quiet",
         "--log-dir", str(tmp_path / "logs")],
        cwd=REPO, env=env, capture_output=True, text=True, timeout=300)
    assert proc.returncode == 0, proc.stdout + proc.stderr
    data = read_bag(bag, topics={"/odom", "/cmd_wrench", "/controller/command"})

    def stamps_ms(topic: str) -> list[int]:
        ns = [m.header.stamp.sec * 1_000_000_000 + m.header.stamp.nanosec for _, m in data[topic]]
        assert all(n % 1_000_000 == 0 for n in ns), topic  # whole steps of 1 ms
        return [n // 1_000_000 for n in ns]

    steps = list(range(501))
    odom = stamps_ms("/odom")
    assert sorted(set(odom)) == steps  # every state, once each after the initial one
    assert odom[odom.count(0) - 1:] == steps and odom[:odom.count(0)] == [0] * odom.count(0)
    cmds = data["/cmd_wrench"]
    assert len(cmds) == 502  # one command per state, none lost, and the zero of its shutdown
    last = cmds[-1][1]
    assert (last.force.x, last.force.y, last.torque.z) == (0.0, 0.0, 0.0)
    assert stamps_ms("/controller/command") == steps  # each stamped with its state's time


@pytest.mark.parametrize(("old", "new", "says"), [
    ("rate_hz: 1000.0", "rate_hz: -5.0", "refused a transition"),  # the controller's configure
    ("circle_radius_m: 2.0", "circle_radius_m: -2.0", "died"),  # the trajectory node exits 2
])
def test_bringup_exits_nonzero_when_a_node_fails(tmp_path: Path, old: str, new: str,
                                                 says: str) -> None:
    env = ros_env(23, tmp_path)
    bad = tmp_path / "bad.yaml"
    assert old in SCENARIO.read_text()
    bad.write_text(SCENARIO.read_text().replace(old, new))
    proc = subprocess.run(
        [sys.executable, "-m", "usv_control.apps.cli", "bringup", str(bad), "--domain", "23",
         "--log-dir", str(tmp_path / "logs")],
        cwd=REPO, env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 1, proc.stdout + proc.stderr
    assert says in proc.stdout, proc.stdout
    node = "usv_controller" if "rate_hz" in old else "usv_trajectory"
    assert old.split(":")[0] in (tmp_path / "logs" / f"{node}.log").read_text()


def _wait_for(cond, timeout: float, what: str) -> None:
    import time

    deadline = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.05)


#: A line each node logs once it is up and spinning (the controller: once it has the path).
_UP_LINES = {"usv_simulator": "simulation of the vessel model", "usv_trajectory": " reference: ",
             "usv_controller": "reference path:"}


def _reap(pids: set[int], timeout: float) -> dict[int, int]:
    """Exit codes of those ``pids`` (children of this process) that exit within ``timeout``."""
    import time

    codes: dict[int, int] = {}
    deadline = time.monotonic() + timeout
    while len(codes) < len(pids) and time.monotonic() < deadline:
        for pid in pids - set(codes):
            done, status = os.waitpid(pid, os.WNOHANG)
            if done:
                codes[pid] = os.waitstatus_to_exitcode(status)
        time.sleep(0.05)
    return codes


@pytest.mark.parametrize("how", ["sigint", "sigkill"])
def test_bringup_stops_its_nodes(tmp_path: Path, how: str) -> None:
    """Interrupted, bringup forwards SIGINT; SIGKILLed, Linux sends each node SIGTERM.

    The SIGTERM comes from ``PR_SET_PDEATHSIG``, set in each child before exec. Either way
    every node stops through its own handler (it logs the signal) and exits 0. The nodes
    are this bringup's children, not whatever else runs on the domain; orphaned by the
    SIGKILL they are reaped by this process (a subreaper), which so learns their exit codes.
    """
    import signal

    domain = 45 if how == "sigint" else 46
    env = ros_env(domain, tmp_path)
    logs = tmp_path / "logs"

    def log(name: str) -> str:
        path = logs / f"{name}.log"
        return path.read_text(errors="replace") if path.exists() else ""

    with subreaper():
        proc = subprocess.Popen(
            [sys.executable, "-m", "usv_control.apps.cli", "bringup", str(SCENARIO),
             "--domain", str(domain), "--quiet", "--log-dir", str(logs)],
            cwd=REPO, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
        nodes: dict[int, str] = {}
        codes: dict[int, int] = {}
        survivors: set[int] = set()
        try:
            def three_nodes() -> bool:
                nodes.update(children(proc.pid))
                return len(nodes) == 3

            _wait_for(three_nodes, 60, "three node processes")
            _wait_for(lambda: all(line in log(n) for n, line in _UP_LINES.items()), 60,
                      "every node up (the controller with the path)")
            if how == "sigint":
                proc.send_signal(signal.SIGINT)
                proc.wait(timeout=90)  # bringup waits for its nodes (it escalates after 10 s)
                survivors = set(children(os.getpid())) & set(nodes)  # orphans come to us
            else:
                proc.kill()
                proc.wait(timeout=30)
                codes = _reap(set(nodes), 60)  # the orphans are ours now
        finally:
            if proc.poll() is None:
                proc.kill()
                proc.wait(timeout=30)
            left = set(nodes) - set(codes)
            for pid in left:  # never someone else's process: only this bringup's nodes
                try:
                    os.kill(pid, signal.SIGKILL)
                    os.waitpid(pid, 0)
                except (ProcessLookupError, ChildProcessError):
                    pass
    stopped_by = "SIGINT" if how == "sigint" else "SIGTERM"
    for name in _UP_LINES:
        text = log(name)
        assert f"{stopped_by}: stopping" in text, text
        assert "Traceback" not in text and "SIGKILL" not in text, text
    if how == "sigint":
        assert proc.returncode == 0
        assert not survivors  # bringup waited for every node
    else:
        assert proc.returncode == -signal.SIGKILL
        assert codes == dict.fromkeys(nodes, 0), (nodes, codes)


def test_demo_interrupted_stops_every_run(tmp_path: Path) -> None:
    """Ctrl-C stops both parallel runs, also when the demo inherited SIGINT as ignored."""
    import signal

    env = ros_env(36, tmp_path)
    out = (tmp_path / "demo.out").open("w")  # a file: an unread pipe could fill and block
    proc = subprocess.Popen(with_sigint_ignored(
        [sys.executable, "-m", "usv_control.apps.cli", "demo", str(SCENARIO), "--out",
         str(tmp_path / "demo"), "--controllers", "rbf_ftfosmc", "ftfosmc", "--duration",
         "60", "--domain", "37", "--parallel", "2", "--no-plots"]),
        cwd=REPO, env=env, stdout=out, stderr=subprocess.STDOUT, text=True)
    try:
        _wait_for(lambda: len(node_pids(37)) == 4 and len(node_pids(38)) == 4, 60,
                  "both runs' four nodes")
        proc.send_signal(signal.SIGINT)
        proc.wait(timeout=60)
        _wait_for(lambda: not node_pids(37) and not node_pids(38), 30, "the nodes to exit")
    finally:
        if proc.poll() is None:
            proc.kill()
        for pid in node_pids(37) + node_pids(38):
            os.kill(pid, signal.SIGKILL)
        out.close()
    assert proc.returncode == 130
    assert "usv: interrupted" in (tmp_path / "demo.out").read_text()


@pytest.mark.parametrize(("simulator", "expected"), [
    ({"sensor": {"enabled": True, "mode": "pose"}}, True),   # nested, as files write it
    ({"sensor.enabled": True}, True),                        # flattened, as ROS 2 reads it
    ({"sensor": {"enabled": False}}, False),
    ({"step_s": 0.001}, False),                              # no sensor: the exact state
])
def test_bringup_starts_the_observer_only_for_a_sensing_simulator(tmp_path, simulator, expected):
    """``usv bringup`` adds ``usv_observer`` for a file with its section when the simulator's
    sensor model is on (the observer then is the only source of ``odom``)."""
    import yaml

    from usv_control.apps.bringup import _has_section, _sensor_on

    path = tmp_path / "stack.yaml"
    path.write_text(yaml.safe_dump({"usv_simulator": {"ros__parameters": simulator},
                                    "usv_observer": {"ros__parameters": {}}}))
    assert _has_section(path, "usv_observer")
    assert _sensor_on(path) is expected
    assert _sensor_on(tmp_path / "missing.yaml") is False
