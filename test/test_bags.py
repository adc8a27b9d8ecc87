"""Bag tools: info, analyze/compare, export, truncated and foreign files, replay over DDS.

The golden bag is generated in a fixture: an offline closed-loop run (RBF-FTFOSMC, 3 s at
1 kHz, the path reference pipeline) written with the stack's own message conversions and
topic names, as the recorder would store it. Analysing it must give back the offline run.
"""

from __future__ import annotations

import csv
import dataclasses
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from rostest import REPO, SCENARIO, probe, processes, ros_env

from usv_control.apps.experiment import plan_runs, reference_for, simulate, summarise
from usv_control.bags.info import BagError, summarize_bag
from usv_control.bags.reader import read_bag
from usv_control.bags.runlog import runlog_from_bag
from usv_control.bags.writer import BagWriter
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
    from usv_msgs_py.odometry import odometry_from_state
    from usv_msgs_py.path import path_from_reference
    from usv_msgs_py.vector3 import vector3_stamped_from_array
    from usv_msgs_py.wrench import wrench_from_tau, wrench_stamped_from_tau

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
            path_from_reference(stamps, poses, "odom")))
        for k, t in enumerate(log.t):
            t_ns = int(round(t * 1e9)) + 200_000
            if k not in drop:
                bag.write("/odom", t_ns, serialize_message(
                    odometry_from_state(log.eta[k], log.nu[k], t)))
            bag.write("/cmd_wrench", t_ns + 1000, serialize_message(wrench_from_tau(log.tau[k])))
            bag.write("/controller/command", t_ns + 2000, serialize_message(
                wrench_stamped_from_tau(log.tau[k], t)))
            bag.write("/controller/uncertainty_estimate", t_ns + 3000, serialize_message(
                vector3_stamped_from_array(log.f_hat[k], t, "world")))
            if ground_truth:
                bag.write("/ground_truth/lumped_uncertainty", t_ns + 4000, serialize_message(
                    vector3_stamped_from_array(log.f_u[k], t, "world")))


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
    assert any("unfinished" in n and f"usv bag recover {cut}" in n for n in s.notes)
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


def _thin_bag(src: Path, dst: Path, topics: tuple[str, ...],
              every: int) -> dict[str, list[tuple[int, bytes]]]:
    """Write every ``every``-th message of ``topics`` of ``src`` into a new bag ``dst``.

    ``/odom`` says what its publisher offered (reliable, keep-last 1, as the recorder stores
    it in ``metadata.yaml``); the other topics say nothing.
    """
    from usv_control.bags.qos import publisher_offer, qos_to_yaml

    offered = qos_to_yaml([publisher_offer(depth=1)])
    types = {"/odom": "nav_msgs/msg/Odometry", "/cmd_wrench": "geometry_msgs/msg/Wrench"}
    recorded = read_bag(src, raw=True, topics=set(topics))
    thin = {topic: recorded[topic][::every] for topic in topics}
    with BagWriter(dst) as bag:
        for topic in topics:
            bag.add_topic(topic, types[topic], offered if topic == "/odom" else "")
        for t_ns, name, data in sorted((t, topic, d) for topic in topics
                                       for t, d in thin[topic]):
            bag.write(name, t_ns, data)
    return thin


_DONE = re.compile(r"done \((\d+) pass(?:es)?, (\d+) messages\); lateness behind schedule "
                   r"\[ms\]: median ([0-9.]+), p99 ([0-9.]+), max ([0-9.]+)")


def test_replay_is_byte_exact_and_keeps_its_schedule(golden, tmp_path: Path) -> None:
    """Every message in order, byte for byte, each published no earlier than its own target
    (recorded offset / rate from the start); judged against the replay's schedule, not the
    wall-clock speed of this machine."""
    from geometry_msgs.msg import Wrench
    from nav_msgs.msg import Odometry
    from rclpy.qos import QoSProfile
    from rosgraph_msgs.msg import Clock

    from usv_msgs_py.qos import CLOCK_QOS

    tmp, _, _ = golden
    bag = tmp_path / "bag_50hz"
    thin = _thin_bag(tmp / "rbf_ftfosmc", bag, ("/odom", "/cmd_wrench"), 20)  # 50 Hz each
    order = sorted((t, topic) for topic, msgs in thin.items() for t, _ in msgs)
    rate = 2.0
    schedule_csv = tmp_path / "schedule.csv"
    env = ros_env(33, tmp_path)
    with processes(env, tmp_path) as start, probe(env) as p:
        got: dict[str, list[bytes]] = {topic: [] for topic in thin}
        for topic, cls in (("/odom", Odometry), ("/cmd_wrench", Wrench)):
            p.node.create_subscription(cls, topic, lambda d, box=got[topic]: box.append(
                bytes(d)), QoSProfile(depth=5000), raw=True)
        clocks = p.record(Clock, "/clock", CLOCK_QOS)
        proc = start("replay", [sys.executable, "-m", "usv_control.apps.cli", "bag", "replay",
                                str(bag), "--rate", str(rate), "--clock",
                                "--wait-subscribers", "1", "--schedule-csv", str(schedule_csv)])
        p.spin_until(lambda: all(len(got[t]) == len(thin[t]) for t in thin), 120,
                     "every replayed message", [proc])
        p.spin_until(lambda: proc.proc.poll() is not None, 60, "the replay to end")
    assert proc.proc.returncode == 0, proc.text()
    for topic in thin:
        assert got[topic] == [d for _, d in thin[topic]], topic

    with schedule_csv.open() as f:
        rows = list(csv.DictReader(f))
    assert [(int(r["log_time_ns"]), r["topic"]) for r in rows] == order  # published in order
    assert [int(r["index"]) for r in rows] == list(range(len(order)))
    assert {r["pass"] for r in rows} == {"1"}
    log_ns = np.array([t for t, _ in order])
    target = np.array([float(r["target_s"]) for r in rows])
    sent = np.array([float(r["sent_s"]) for r in rows])
    np.testing.assert_allclose(target, (log_ns - log_ns[0]) * 1e-9 / rate, rtol=0, atol=2e-9)
    late = sent - target
    assert late.min() >= -1e-6, "a message went out before its target"
    assert np.all(np.diff(sent) >= 0)
    # (never early: the rate is kept; how late it runs is the machine's, measured by
    # bench/bench_replay.py, not judged here)

    done = _DONE.search(proc.text())
    assert done is not None, proc.text()
    assert (int(done[1]), int(done[2])) == (1, len(order))
    # the falling-behind summary agrees with the schedule (10 ms: the default)
    if late.max() < 0.010:
        assert "; never 10 ms behind" in proc.text(), proc.text()
    else:
        assert "fell 10 ms or more behind" in proc.text(), proc.text()
    assert float(done[3]) == pytest.approx(np.median(late) * 1e3, abs=2e-3)  # 3 decimals, ms
    assert float(done[5]) == pytest.approx(late.max() * 1e3, abs=2e-3)

    assert clocks, "no /clock from the replay"  # best effort: a subset, in order
    clock_ns = [c.clock.sec * 10**9 + c.clock.nanosec for c in clocks]
    assert set(clock_ns) <= set(log_ns.tolist())
    assert np.all(np.diff(clock_ns) > 0)


def test_a_replay_that_cannot_keep_its_rate_says_so(golden, tmp_path: Path) -> None:
    """At rate 1e9 every message is due at once: the replay falls behind and must say so
    while it runs and in its closing line, with the worst lateness of its schedule."""
    from geometry_msgs.msg import Wrench
    from rclpy.qos import QoSProfile

    tmp, _, _ = golden
    bag = tmp_path / "bag_200hz"
    want = _thin_bag(tmp / "rbf_ftfosmc", bag, ("/cmd_wrench",), 5)["/cmd_wrench"]
    schedule_csv = tmp_path / "schedule.csv"
    env = ros_env(90, tmp_path)
    with processes(env, tmp_path) as start, probe(env) as p:
        got: list[bytes] = []
        p.node.create_subscription(Wrench, "/cmd_wrench", lambda d: got.append(bytes(d)),
                                   QoSProfile(depth=5000), raw=True)
        proc = start("replay", [sys.executable, "-m", "usv_control.apps.cli", "bag", "replay",
                                str(bag), "--rate", "1e9", "--behind-ms", "0.5",
                                "--wait-subscribers", "1", "--schedule-csv", str(schedule_csv)])
        p.spin_until(lambda: proc.proc.poll() is not None, 120, "the replay to end", [proc])
    assert proc.proc.returncode == 0, proc.text()
    with schedule_csv.open() as f:
        late_ms = [1e3 * (float(r["sent_s"]) - float(r["target_s"])) for r in csv.DictReader(f)]
    assert len(late_ms) == len(want)
    assert max(late_ms) > 0.5  # the premise: ~0.1 s of publishing, all due at t = 0
    text = proc.text()
    reports = re.findall(r"falling behind: ([0-9.]+) ms late at bag time ([0-9.]+) s", text)
    assert reports, text
    first_late = next(x for x in late_ms if x >= 0.5)
    assert float(reports[0][0]) == pytest.approx(first_late, abs=0.06)
    summary = re.search(r"fell 0.5 ms or more behind \((\d+) reports?, worst ([0-9.]+) ms\)",
                        text)
    assert summary is not None, text
    assert int(summary[1]) == len(reports)  # at most once a second, each one counted
    assert float(summary[2]) == pytest.approx(max(late_ms), abs=0.06)


def test_replay_loops_until_sigint(golden, tmp_path: Path) -> None:
    """Each pass is the whole bag in order; SIGINT ends the loop with exit 0. Counted, not
    timed: the test waits for two and a half passes, however long they take."""
    import signal

    from geometry_msgs.msg import Wrench
    from rclpy.qos import QoSProfile

    tmp, _, _ = golden
    bag = tmp_path / "bag_100hz"
    want = [d for _, d in _thin_bag(tmp / "rbf_ftfosmc", bag, ("/cmd_wrench",), 10)
            ["/cmd_wrench"]]
    n = len(want)
    env = ros_env(34, tmp_path)
    with processes(env, tmp_path) as start, probe(env) as p:
        got: list[bytes] = []
        p.node.create_subscription(Wrench, "/cmd_wrench", lambda d: got.append(bytes(d)),
                                   QoSProfile(depth=5000), raw=True)
        proc = start("replay", [sys.executable, "-m", "usv_control.apps.cli", "bag", "replay",
                                str(bag), "--rate", "4", "--loop", "--wait-subscribers", "1"])
        p.spin_until(lambda: len(got) >= 2 * n + n // 2, 120, "two and a half passes", [proc])
        proc.proc.send_signal(signal.SIGINT)
        p.spin_until(lambda: proc.proc.poll() is not None, 30, "the replay to stop")
        done = _DONE.search(proc.text())
        assert done is not None, proc.text()
        passes, published = int(done[1]), int(done[2])
        p.spin_until(lambda: len(got) >= published, 30, "every published message")
    assert proc.proc.returncode == 0
    assert "Traceback" not in proc.text()
    assert passes >= 3 and passes == -(-published // n)
    assert len(got) == published
    assert got == (want * passes)[:published]  # every pass complete and in order
