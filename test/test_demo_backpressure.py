"""The demo's recorder backpressure: a stalled recorder holds the lockstep loop, loses nothing.

``usv demo`` has the simulator wait when it would be more than ``max_recorder_lag`` steps
ahead of what the recorder has written (the recorder's ``~/progress``). Here the recorder is
stopped (SIGSTOP) once the run has started (it reported 50 messages of every step topic), until
the simulator says it waits: without the backpressure the loop would run on and overflow the
recorder's 1000-deep subscriptions (2001 steps). Real processes on ROS domain 66, localhost
discovery; every wait polls a condition.
"""

from __future__ import annotations

import dataclasses
import os
import re
import signal
import threading
import time

import numpy as np
from rostest import SCENARIO, children, node_pids, probe
from std_msgs.msg import UInt64

from usv_control.apps.demo import DemoSettings, lockstep_run
from usv_control.apps.experiment import plan_runs, reference_for, simulate
from usv_control.bags.runlog import runlog_from_bag
from usv_control.config.scenario import ReferencePipeline, load_scenario
from usv_control.nodes.recorder import PROGRESS_QOS

DOMAIN = 66
DURATION = 2.0


def _node_pid(node: str) -> int | None:
    """PID of this test's own ``usv_control.nodes.<node>`` on :data:`DOMAIN`, if it runs.

    Only a child of this process counts: a node left by another run on the domain is not it.
    """
    mine = set(children(os.getpid(), f"usv_control.nodes.{node}".encode()))
    pids = [pid for pid in node_pids(DOMAIN, node) if pid in mine]
    return pids[0] if pids else None


def _wait(cond, timeout: float, what: str, worker: threading.Thread) -> None:
    deadline = time.monotonic() + timeout
    while not cond():
        assert worker.is_alive(), f"the run ended while waiting for {what}"
        assert time.monotonic() < deadline, f"timed out after {timeout} s waiting for {what}"
        time.sleep(0.05)


def test_a_stalled_recorder_holds_the_loop_and_the_bag_keeps_every_step(tmp_path) -> None:
    sc = load_scenario(SCENARIO)
    sc = dataclasses.replace(sc, ablations=(), experiment=dataclasses.replace(
        sc.experiment, duration_s=DURATION, reference_pipeline=ReferencePipeline.PATH))
    settings = DemoSettings(max_recorder_lag=200)
    bag, logs = tmp_path / "bag", tmp_path / "logs"
    result: dict = {}

    def run() -> None:
        try:
            result["info"] = lockstep_run(SCENARIO, sc, "ftfosmc", bag, logs, DOMAIN, settings,
                                          progress=None)
        except BaseException as exc:  # reported by the test thread
            result["error"] = exc

    worker = threading.Thread(target=run)
    worker.start()
    pid = None
    try:
        # the recorder is stopped once it has written 50 messages of every step topic (its own
        # ~/progress, which gates nothing: the probe changes neither the start gates nor the
        # bag), so it is subscribed and recording everything; the simulator is then at most
        # max_recorder_lag (200) steps ahead, far from the run's 2001, and must hold 200 steps
        # after the stop, however fast the machine
        with probe({"ROS_DOMAIN_ID": str(DOMAIN)}) as p:
            reports = p.record(UInt64, "/usv_recorder/progress", PROGRESS_QOS)
            deadline = time.monotonic() + 120
            while not any(m.data >= 50 for m in reports):
                assert worker.is_alive(), "the run ended while waiting for the recorder"
                assert time.monotonic() < deadline, "timed out waiting for the recorder"
                p.executor.spin_once(timeout_sec=0.01)
            pid = _node_pid("recorder")
            assert pid is not None
            os.kill(pid, signal.SIGSTOP)
        sim_log = logs / "usv_simulator.log"
        _wait(lambda: "waiting for the recorder" in sim_log.read_text(), 120,
              "the simulator to wait for the stopped recorder", worker)
        os.kill(pid, signal.SIGCONT)
        pid = None
        worker.join(timeout=300)
    finally:
        if pid is not None:
            os.kill(pid, signal.SIGCONT)
        worker.join(timeout=300)
    assert "error" not in result, result.get("error")
    assert result["info"]["exit_codes"] == dict.fromkeys(
        ("usv_controller", "usv_trajectory", "usv_recorder", "usv_simulator"), 0)
    ended = re.search(r"held (\d+) commands for the recorder", sim_log.read_text())
    assert ended is not None and int(ended.group(1)) >= 1

    dds = runlog_from_bag(bag, "ftfosmc")
    run_spec = next(r for r in plan_runs(sc) if r.name == "ftfosmc")
    period = 1.0 / sc.controller_node.rate_hz
    offline = simulate(run_spec, reference_for(sc), DURATION, period, progress=None)
    # every step is in the bag, and the held steps are the offline loop's to round-off
    assert dds.t.size == offline.t.size == round(DURATION / period) + 1
    np.testing.assert_allclose(dds.t, offline.t, rtol=0, atol=1e-12)
    assert np.max(np.abs(dds.eta - offline.eta)) < 1e-9
    assert np.max(np.abs(dds.nu - offline.nu)) < 1e-9
