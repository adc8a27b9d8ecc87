"""Bag tools: info, analyze/compare, export, truncated and foreign files, replay over DDS.

The golden bag is generated in a fixture: an offline closed-loop run (RBF-FTFOSMC, 3 s at
1 kHz, the path reference pipeline) written with the stack's own message conversions and
topic names, as the recorder would store it. Analysing it must give back the offline run.
"""

from __future__ import annotations

import csv
import dataclasses
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from rostest import REPO, SCENARIO, probe, processes, ros_env

from usv_control.apps.experiment import plan_runs, reference_for, simulate, summarise
from usv_control.bags.bagio import BagWriter, read_bag
from usv_control.bags.info import BagError, summarize_bag
from usv_control.bags.runlog import runlog_from_bag
from usv_control.config.scenario import ReferencePipeline, load_scenario

DURATION = 3.0
DROPPED = (1200, 1201, 1202, 2500)  # odometry samples left out of the "lossy" bag


def _scenario():
    sc = load_scenario(SCENARIO)
    exp = dataclasses.replace(sc.experiment, duration_s=DURATION,
                              reference_pipeline=ReferencePipeline.PATH)
    return dataclasses.replace(sc, experiment=exp, ablations=())


def _offline():
    sc = _scenario()
    run = next(r for r in plan_runs(sc) if r.name == "rbf_ftfosmc")
    return sc, simulate(run, reference_for(sc), DURATION, 1e-3, progress=None)


def _write_bag(path: Path, log, *, ground_truth: bool = True, drop=()) -> None:
    """Store a run the way the recorder does (log time = stamp + 0.2 ms)."""
    from rclpy.serialization import serialize_message

    from usv_control.control.trajectories import Circle, sample_poses
    from usv_msgs_py import messages as m

    stamps, poses = sample_poses(Circle(), 0.0, 70.0, 0.05)
    with BagWriter(path) as bag:
        topics = {"/odom": "nav_msgs/msg/Odometry", "/cmd_wrench": "geometry_msgs/msg/Wrench",
                  "/controller/command": "geometry_msgs/msg/WrenchStamped",
                  "/controller/uncertainty_estimate": "geometry_msgs/msg/Vector3Stamped",
                  "/reference_path": "nav_msgs/msg/Path"}
        if ground_truth:
            topics["/ground_truth/lumped_uncertainty"] = "geometry_msgs/msg/Vector3Stamped"
        for name, msgtype in topics.items():
            bag.add_topic(name, msgtype)
        bag.write("/reference_path", 0, serialize_message(
            m.path_from_reference(stamps, poses, "odom")))
        for k, t in enumerate(log.t):
            t_ns = int(round(t * 1e9)) + 200_000
            if k not in drop:
                bag.write("/odom", t_ns, serialize_message(
                    m.odometry_from_state(log.eta[k], log.nu[k], t)))
            bag.write("/cmd_wrench", t_ns + 1000, serialize_message(m.wrench_from_tau(log.tau[k])))
            bag.write("/controller/command", t_ns + 2000, serialize_message(
                m.wrench_stamped_from_tau(log.tau[k], t)))
            bag.write("/controller/uncertainty_estimate", t_ns + 3000, serialize_message(
                m.vector3_stamped_from_array(log.f_hat[k], t, "world")))
            if ground_truth:
                bag.write("/ground_truth/lumped_uncertainty", t_ns + 4000, serialize_message(
                    m.vector3_stamped_from_array(log.f_u[k], t, "world")))


@pytest.fixture(scope="module")
def golden(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("bags")
    sc, log = _offline()
    _write_bag(tmp / "rbf_ftfosmc", log)
    _write_bag(tmp / "vessel", log, ground_truth=False)
    _write_bag(tmp / "lossy", log, drop=DROPPED)
    return tmp, sc, log


def _usv(*args: str, cwd: Path = REPO) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "usv_control.apps.cli", *args], cwd=cwd,
                          capture_output=True, text=True, timeout=300)


# ------------------------------------------------------------------------------ info


def test_info_counts_rates_and_dropped_hints(golden) -> None:
    tmp, _, log = golden
    n = log.t.size
    s = summarize_bag(tmp / "rbf_ftfosmc")
    by = {t.topic: t for t in s.topics}
    assert s.closed and s.messages == 5 * n + 1
    assert by["/odom"].count == n and by["/odom"].rate_hz == pytest.approx(1000.0, rel=1e-6)
    assert by["/odom"].stamped and not by["/cmd_wrench"].stamped
    assert by["/odom"].stamp_gaps == 0 and by["/odom"].metadata_count == n
    assert s.duration_s == pytest.approx(DURATION + 204e-6, abs=1e-9)  # path at 0, last +0.2 ms
    lossy = {t.topic: t for t in summarize_bag(tmp / "lossy").topics}["/odom"]
    assert lossy.count == n - len(DROPPED)
    assert lossy.stamp_gaps == 2 and lossy.missing_estimate == len(DROPPED)
    out = _usv("bag", "info", str(tmp / "lossy"))
    assert out.returncode == 0
    assert "/odom" in out.stdout and "4 messages probably dropped" in out.stdout


def test_truncated_and_foreign_bags_give_clear_errors(golden, tmp_path: Path) -> None:
    tmp, _, log = golden
    cut = tmp_path / "cut"
    cut.mkdir()
    data = (tmp / "rbf_ftfosmc" / "rbf_ftfosmc.mcap").read_bytes()
    (cut / "cut.mcap").write_bytes(data[: len(data) // 2])
    s = summarize_bag(cut)
    assert not s.closed
    odom = {t.topic: t for t in s.topics}["/odom"]
    assert 0 < odom.count < log.t.size
    assert any("not closed" in n for n in s.notes)
    partial = runlog_from_bag(cut, "cut")  # still analysable up to the last chunk
    np.testing.assert_allclose(partial.eta, log.eta[: partial.t.size], rtol=0, atol=1e-12)
    foreign = tmp_path / "foreign"
    foreign.mkdir()
    (foreign / "x.mcap").write_bytes(b"#ROSBAG V2.0\n" + bytes(100))
    with pytest.raises(BagError, match="not an MCAP file"):
        summarize_bag(foreign)
    empty = tmp_path / "empty"
    empty.mkdir()
    (empty / "e.mcap").write_bytes(data[:8])
    with pytest.raises(BagError, match="no readable message"):
        summarize_bag(empty)
    for bad in (foreign, tmp_path / "missing"):
        out = _usv("bag", "info", str(bad))
        assert out.returncode == 2 and "Traceback" not in out.stderr
        assert out.stderr.count("\n") == 1 and out.stderr.startswith("usv: error:")


# --------------------------------------------------------------------- analyze/compare


def test_analyze_reproduces_the_offline_metrics(golden, tmp_path: Path) -> None:
    tmp, sc, log = golden
    dds = runlog_from_bag(tmp / "rbf_ftfosmc")
    np.testing.assert_array_equal(dds.tau, log.tau)
    assert np.max(np.abs(dds.eta - log.eta)) < 1e-12
    out = _usv("bag", "analyze", str(tmp / "rbf_ftfosmc"), "--out", str(tmp_path / "a"),
               "--no-plots")
    assert out.returncode == 0, out.stderr
    import json

    got = json.loads((tmp_path / "a" / "metrics.json").read_text())["rbf_ftfosmc"]
    want = summarise(sc, [log])["rbf_ftfosmc"]
    for key in ("settling_time_s", "rmse_position_m", "rmse_heading_rad", "iae_position",
                "control_energy"):
        assert got[key] == pytest.approx(want[key], rel=1e-9), key
    assert got["estimation_rmse"] == pytest.approx(list(want["estimation_rmse"]), rel=1e-9)


def test_vessel_bag_without_ground_truth_has_no_estimation_metrics(golden, tmp_path) -> None:
    tmp, _, _ = golden
    out = _usv("bag", "compare", str(tmp / "rbf_ftfosmc"), str(tmp / "vessel"), "--out",
               str(tmp_path / "c"))
    assert out.returncode == 0, out.stderr
    import json

    metrics = json.loads((tmp_path / "c" / "metrics.json").read_text())
    assert "estimation_rmse" in metrics["rbf_ftfosmc"]
    assert "estimation_rmse" not in metrics["vessel"]
    assert metrics["vessel"]["rmse_position_m"] == metrics["rbf_ftfosmc"]["rmse_position_m"]
    assert (tmp_path / "c" / "errors.png").stat().st_size > 10_000
    report = (tmp_path / "c" / "report.md").read_text()
    assert "`vessel`" in report and "`rbf_ftfosmc`" in report


# ---------------------------------------------------------------------------- export


@pytest.mark.parametrize("fmt", ["csv", "parquet"])
def test_export_tables(golden, tmp_path: Path, fmt: str) -> None:
    tmp, _, log = golden
    out = _usv("bag", "export", str(tmp / "rbf_ftfosmc"), "--format", fmt, "--out",
               str(tmp_path / "x"))
    assert out.returncode == 0, out.stderr
    path = tmp_path / "x" / f"odom.{fmt}"
    if fmt == "csv":
        with path.open() as f:
            rows = list(csv.DictReader(f))
        east = np.array([float(r["pose.pose.position.x"]) for r in rows])
        stamp = np.array([int(r["header.stamp.nanosec"]) for r in rows])
    else:
        import pyarrow.parquet as pq

        table = pq.read_table(path).to_pydict()
        rows = table["log_time_ns"]
        east = np.array(table["pose.pose.position.x"])
        stamp = np.array(table["header.stamp.nanosec"])
    assert len(rows) == log.t.size
    np.testing.assert_array_equal(east, log.eta[:, 1])  # ENU x = NED y
    assert stamp[1] == 1_000_000
    poses = tmp_path / "x" / f"reference_path.poses.{fmt}"
    assert poses.exists()


# ---------------------------------------------------------------------------- replay


def test_replay_is_byte_exact_and_keeps_timing(golden, tmp_path: Path) -> None:
    from geometry_msgs.msg import Wrench
    from nav_msgs.msg import Odometry
    from rosgraph_msgs.msg import Clock

    from usv_msgs_py.qos import CLOCK_QOS

    tmp, _, _ = golden
    bag = tmp_path / "bag"
    shutil.copytree(tmp / "rbf_ftfosmc", bag)
    recorded = read_bag(bag, raw=True, topics={"/odom", "/cmd_wrench"})
    env = ros_env(33, tmp_path)
    rate = 2.0
    with processes(env, tmp_path) as start, probe(env) as p:
        from rclpy.qos import QoSProfile

        got: dict[str, list] = {"/odom": [], "/cmd_wrench": []}
        arrivals: list[float] = []
        import time

        def keep(topic):
            def cb(data):
                got[topic].append(bytes(data))
                arrivals.append(time.perf_counter())
            return cb

        p.node.create_subscription(Odometry, "/odom", keep("/odom"), QoSProfile(depth=5000),
                                   raw=True)
        p.node.create_subscription(Wrench, "/cmd_wrench", keep("/cmd_wrench"),
                                   QoSProfile(depth=5000), raw=True)
        clocks = p.record(Clock, "/clock", CLOCK_QOS)
        proc = start("replay", [sys.executable, "-m", "usv_control.apps.cli", "bag", "replay",
                                str(bag), "--rate", str(rate), "--topics", "/odom",
                                "/cmd_wrench", "--clock", "--wait-subscribers", "1"])
        n = len(recorded["/odom"])
        p.spin_until(lambda: len(got["/odom"]) == n and len(got["/cmd_wrench"]) == n, 60,
                     "every replayed message", [proc])
        p.spin_until(lambda: proc.proc.poll() is not None, 30, "the replay to end")
    assert proc.proc.returncode == 0
    for topic in got:
        assert got[topic] == [d for _, d in recorded[topic]], topic
    span = (recorded["/odom"][-1][0] - recorded["/odom"][0][0]) * 1e-9 / rate
    assert arrivals[-1] - arrivals[0] == pytest.approx(span, rel=0.1, abs=0.05)
    assert clocks, "no /clock from the replay"
    clock_ns = {c.clock.sec * 10**9 + c.clock.nanosec for c in clocks}
    assert clock_ns <= {t for t, _ in recorded["/odom"]} | {t for t, _ in recorded["/cmd_wrench"]}


def test_replay_loops_until_sigint(golden, tmp_path: Path) -> None:
    import signal

    from geometry_msgs.msg import Wrench
    from rclpy.qos import QoSProfile

    tmp, _, _ = golden
    env = ros_env(34, tmp_path)
    n = 3001
    with processes(env, tmp_path) as start, probe(env) as p:
        got = p.record(Wrench, "/cmd_wrench", QoSProfile(depth=5000))
        proc = start("replay", [sys.executable, "-m", "usv_control.apps.cli", "bag", "replay",
                                str(tmp / "rbf_ftfosmc"), "--rate", "5", "--topics",
                                "/cmd_wrench", "--loop", "--wait-subscribers", "1"])
        p.spin_until(lambda: len(got) > n + 100, 60, "a second pass", [proc])
        proc.proc.send_signal(signal.SIGINT)
        p.spin_until(lambda: proc.proc.poll() is not None, 20, "the replay to stop")
    assert proc.proc.returncode == 0
    assert "done (2 passes)" in proc.text() or "done (3 passes)" in proc.text()
