"""Tests of the bag I/O core (no DDS) and of the ``usv_recorder`` node (real processes).

DDS tests run the recorder as a subprocess and publish from this process with rclpy in its own
``Context``, each test on its own ROS domain, discovery restricted to localhost, logs in a
temporary folder. Every wait polls a condition against a deadline. Nothing may be lost however
slow the machine: a reliable publisher's history (and the recorder's ``queue_depth``) holds a
whole burst, publishing starts once the recorder has matched, and the test waits until the
recorder has written every message before it stops it.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np
import pytest
import yaml
from rosbags.interfaces import (
    QosDurability,
    QosHistory,
    QosReliability,
)

from usv_control.bags.errors import UnknownTypeError
from usv_control.bags.qos import (
    choose_subscription_qos,
    incompatible_offers,
    qos_from_yaml,
    qos_to_yaml,
)
from usv_control.bags.qos import publisher_offer as offer
from usv_control.bags.reader import read_bag
from usv_control.bags.recovery import recover_bag
from usv_control.bags.scan import scan_mcap
from usv_control.bags.topics import select_topics, topic_wanted
from usv_control.bags.typestore import jazzy_typestore
from usv_control.bags.writer import MAX_CHUNK_SIZE, BagWriter

REPO = Path(__file__).resolve().parents[1]
ODOM = "nav_msgs/msg/Odometry"
WRENCH = "geometry_msgs/msg/Wrench"




# --------------------------------------------------------------------- messages (no ROS)

def _odom(i: int):
    t = jazzy_typestore().types
    return t[ODOM](
        header=t["std_msgs/msg/Header"](t["builtin_interfaces/msg/Time"](i, 1000 * i), "odom"),
        child_frame_id="base_link",
        pose=t["geometry_msgs/msg/PoseWithCovariance"](
            t["geometry_msgs/msg/Pose"](
                t["geometry_msgs/msg/Point"](0.5 * i, -2.0 * i, 0.0),
                t["geometry_msgs/msg/Quaternion"](0.0, 0.0, np.sin(0.01 * i), np.cos(0.01 * i)),
            ),
            np.arange(36, dtype=np.float64) + i,
        ),
        twist=t["geometry_msgs/msg/TwistWithCovariance"](
            t["geometry_msgs/msg/Twist"](
                t["geometry_msgs/msg/Vector3"](1.0 + i, 0.1, 0.0),
                t["geometry_msgs/msg/Vector3"](0.0, 0.0, -0.01 * i),
            ),
            np.zeros(36),
        ),
    )


def _wrench(i: int):
    t = jazzy_typestore().types
    v3 = t["geometry_msgs/msg/Vector3"]
    return t[WRENCH](v3(10.0 * i, -1.0, 0.0), v3(0.0, 0.0, 0.25 * i))


def _cdr(msg) -> bytes:
    return bytes(jazzy_typestore().serialize_cdr(msg, msg.__msgtype__))


def _write_sample_bag(path: Path, **kwargs) -> BagWriter:
    w = BagWriter(path, **kwargs)
    w.add_topic("/odom", ODOM, qos_to_yaml([offer()]))
    w.add_topic("/cmd_wrench", WRENCH, qos_to_yaml([offer(reliable=False)]))
    for i in range(100):
        w.write("/odom", 1_000_000_000 + 10_000_000 * i, _cdr(_odom(i)))
        if i % 10 == 0:
            w.write("/cmd_wrench", 1_000_000_000 + 10_000_000 * i + 1, _cdr(_wrench(i // 10)))
    return w


# ----------------------------------------------------------------------------- unit tests

def test_bag_reads_back_with_rosbags_and_mcap(tmp_path: Path) -> None:
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    bag = tmp_path / "bag"
    with _write_sample_bag(bag) as w:
        pass
    assert w.closed and w.counts == {"/odom": 100, "/cmd_wrench": 10}

    data = read_bag(bag)
    assert {k: len(v) for k, v in data.items()} == {"/odom": 100, "/cmd_wrench": 10}
    for i, (t_ns, m) in enumerate(data["/odom"]):
        assert t_ns == 1_000_000_000 + 10_000_000 * i
        assert m.header.stamp.sec == i and m.header.frame_id == "odom"
        assert m.pose.pose.position.y == -2.0 * i
        assert m.twist.twist.angular.z == pytest.approx(-0.01 * i)
        np.testing.assert_array_equal(m.pose.covariance, np.arange(36) + i)
    assert [m.torque.z for _, m in data["/cmd_wrench"]] == [0.25 * k for k in range(10)]

    # Independent reader: the mcap library with the ROS 2 decoder (what Foxglove uses).
    got: dict[str, list] = {}
    with (bag / "bag.mcap").open("rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        summary = reader.get_summary()
        assert summary is not None and summary.statistics.message_count == 110
        channels = {c.topic: c for c in summary.channels.values()}
        assert channels["/odom"].message_encoding == "cdr"
        assert summary.schemas[channels["/odom"].schema_id].encoding == "ros2msg"
        meta = dict(channels["/odom"].metadata)
        assert meta["topic_type_hash"] == jazzy_typestore().hash_rihs01(ODOM)
        assert qos_from_yaml(meta["offered_qos_profiles"]) == [offer()]
        for _schema, channel, message, decoded in reader.iter_decoded_messages():
            got.setdefault(channel.topic, []).append((message.log_time, decoded))
    assert {k: len(v) for k, v in got.items()} == {"/odom": 100, "/cmd_wrench": 10}
    for (t_a, a), (t_b, b) in zip(data["/odom"], got["/odom"]):
        assert t_a == t_b
        assert (b.header.stamp.sec, b.header.stamp.nanosec) == (a.header.stamp.sec,
                                                                a.header.stamp.nanosec)
        assert b.child_frame_id == "base_link"
        assert b.pose.pose.position.x == a.pose.pose.position.x
        assert b.pose.pose.orientation.z == a.pose.pose.orientation.z
        assert list(b.pose.covariance) == list(a.pose.covariance)
        assert b.twist.twist.linear.x == a.twist.twist.linear.x
    assert [b.force.x for _, b in got["/cmd_wrench"]] == [10.0 * k for k in range(10)]

    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert info["version"] == 9 and info["storage_identifier"] == "mcap"
    assert info["message_count"] == 110
    counts = {t["topic_metadata"]["name"]: t["message_count"]
              for t in info["topics_with_message_count"]}
    assert counts == {"/odom": 100, "/cmd_wrench": 10}
    wrench_meta = next(t["topic_metadata"] for t in info["topics_with_message_count"]
                       if t["topic_metadata"]["name"] == "/cmd_wrench")
    assert wrench_meta["offered_qos_profiles"][0]["reliability"] == "best_effort"


def test_raw_bytes_are_stored_unchanged(tmp_path: Path) -> None:
    blobs = [_cdr(_odom(i)) for i in range(5)]
    with BagWriter(tmp_path / "b") as w:
        w.add_topic("/odom", ODOM)
        for i, blob in enumerate(blobs):
            w.write("/odom", i, blob)
    assert [d for _, d in read_bag(tmp_path / "b", raw=True)["/odom"]] == blobs


@pytest.mark.parametrize(
    ("offers", "reliability", "durability"),
    [
        ([offer(), offer()], QosReliability.RELIABLE, QosDurability.VOLATILE),
        ([offer(), offer(reliable=False)], QosReliability.BEST_EFFORT, QosDurability.VOLATILE),
        ([offer(reliable=False)], QosReliability.BEST_EFFORT, QosDurability.VOLATILE),
        ([offer(latched=True), offer(latched=True)], QosReliability.RELIABLE,
         QosDurability.TRANSIENT_LOCAL),
        ([offer(latched=True), offer()], QosReliability.RELIABLE, QosDurability.VOLATILE),
        ([offer(reliable=False, latched=True)], QosReliability.BEST_EFFORT,
         QosDurability.TRANSIENT_LOCAL),
        ([], QosReliability.RELIABLE, QosDurability.VOLATILE),
    ],
)
def test_qos_decision(offers, reliability, durability) -> None:
    choice = choose_subscription_qos(offers, depth=1000)
    assert (choice.reliability, choice.durability) == (reliability, durability)
    assert choice.depth == 1000
    mixed = len({q.reliability for q in offers}) > 1 or len({q.durability for q in offers}) > 1
    assert bool(choice.notes) == mixed
    assert incompatible_offers(choice, offers) == []


def test_qos_depth_and_incompatibility() -> None:
    assert choose_subscription_qos([offer(depth=5000)], depth=1000).depth == 5000
    with pytest.raises(ValueError):
        choose_subscription_qos([offer()], depth=0)
    latched = choose_subscription_qos([offer(latched=True)])
    assert incompatible_offers(latched, [offer(latched=True), offer()]) == [offer()]
    reliable = choose_subscription_qos([offer()])
    assert incompatible_offers(reliable, [offer(reliable=False)]) == [offer(reliable=False)]


def test_qos_yaml_is_rosbag2_v9_format() -> None:
    profiles = [offer(), offer(reliable=False, latched=True, depth=7)]
    text = qos_to_yaml(profiles)
    items = yaml.safe_load(text)
    assert items[0] == {
        "history": "unknown", "depth": 0, "reliability": "reliable", "durability": "volatile",
        "deadline": {"sec": 9223372036, "nsec": 854775807},
        "lifespan": {"sec": 9223372036, "nsec": 854775807},
        "liveliness": "automatic",
        "liveliness_lease_duration": {"sec": 9223372036, "nsec": 854775807},
        "avoid_ros_namespace_conventions": False,
    }
    assert items[1]["history"] == "keep_last" and items[1]["durability"] == "transient_local"
    assert qos_from_yaml(text) == profiles
    assert qos_to_yaml([]) == "" and qos_from_yaml("") == []
    # rosbag2 metadata version 8 wrote the policies as integers.
    v8 = "- history: 1\n  depth: 3\n  reliability: 2\n  durability: 1\n  liveliness: 1\n"
    (q,) = qos_from_yaml(v8)
    assert (q.history, q.depth, q.reliability, q.durability) == (
        QosHistory.KEEP_LAST, 3, QosReliability.BEST_EFFORT, QosDurability.TRANSIENT_LOCAL)
    with pytest.raises(ValueError):
        qos_from_yaml("history: keep_last")


def test_topic_selection() -> None:
    graph = [
        ("/odom", [ODOM]), ("/rosout", ["rcl_interfaces/msg/Log"]),
        ("/parameter_events", ["rcl_interfaces/msg/ParameterEvent"]),
        ("/nav/_action/status", ["action_msgs/msg/GoalStatusArray"]),
        ("/both", [ODOM, WRENCH]), ("/cmd_wrench", [WRENCH]),
    ]
    selected, rejected = select_topics(graph)
    assert selected == {"/odom": ODOM, "/cmd_wrench": WRENCH}
    assert list(rejected) == ["/both"]
    selected, _ = select_topics(graph, include_hidden=True)
    assert set(selected) == {"/odom", "/rosout", "/parameter_events", "/nav/_action/status",
                             "/cmd_wrench"}
    selected, _ = select_topics(graph, requested={"/rosout", "/odom", "/absent"})
    assert selected == {"/odom": ODOM, "/rosout": "rcl_interfaces/msg/Log"}
    assert not topic_wanted("/a/_hidden/b") and topic_wanted("/a/_hidden/b", {"/a/_hidden/b"})


def test_writer_guards(tmp_path: Path) -> None:
    with BagWriter(tmp_path / "b") as w:
        with pytest.raises(UnknownTypeError):
            w.add_topic("/x", "usv_msgs/msg/DoesNotExist")
        assert not w.has_type("usv_msgs/msg/DoesNotExist") and w.has_type(ODOM)
        w.add_topic("/odom", ODOM)
        with pytest.raises(ValueError):
            w.add_topic("/odom", ODOM)
        with pytest.raises(KeyError):
            w.write("/nope", 0, b"")
    with pytest.raises(RuntimeError):
        w.write("/odom", 0, b"")
    with pytest.raises(FileExistsError):
        BagWriter(tmp_path / "b")
    with pytest.raises(ValueError):
        BagWriter(tmp_path / "c", chunk_size=10)
    w.close()  # idempotent


def test_chunk_size_and_flush(tmp_path: Path) -> None:
    """Small chunks are really written (guards the subclass of rosbags' MCAP writer)."""
    from mcap.reader import make_reader

    with _write_sample_bag(tmp_path / "small", chunk_size=8192):
        pass
    with _write_sample_bag(tmp_path / "big", chunk_size=MAX_CHUNK_SIZE):
        pass
    with (tmp_path / "small" / "small.mcap").open("rb") as f:
        n_small = len(make_reader(f).get_summary().chunk_indexes)
    with (tmp_path / "big" / "big.mcap").open("rb") as f:
        n_big = len(make_reader(f).get_summary().chunk_indexes)
    assert n_big == 1 and n_small >= 8  # ~80 kB of messages


def test_unclosed_bag_keeps_flushed_messages_and_recovers(tmp_path: Path) -> None:
    """What a SIGKILL leaves: flushed chunks are readable; recover_bag closes the bag."""
    bag = tmp_path / "killed"
    w = _write_sample_bag(bag, chunk_size=MAX_CHUNK_SIZE)
    w.flush()
    w.write("/odom", 5_000_000_000, _cdr(_odom(999)))  # pending, never flushed
    # Simulate the kill: copy the files as they are on disk while the writer is still open.
    killed = tmp_path / "copy"
    killed.mkdir()
    (killed / "copy.mcap").write_bytes((bag / "killed.mcap").read_bytes())
    assert not (killed / "metadata.yaml").exists()

    assert len(list(scan_mcap(killed))) == 110
    data = read_bag(killed)
    assert {k: len(v) for k, v in data.items()} == {"/odom": 100, "/cmd_wrench": 10}
    assert data["/odom"][42][1].header.stamp.sec == 42

    # A truncated tail (kill in the middle of a write) is ignored as well.
    raw = (killed / "copy.mcap").read_bytes()
    (killed / "copy.mcap").write_bytes(raw + raw[8:200])
    assert len(list(scan_mcap(killed))) == 110

    counts = recover_bag(killed)
    fixed = tmp_path / "copy_recovered"
    assert counts == {"/odom": 100, "/cmd_wrench": 10}
    assert (fixed / "metadata.yaml").exists()
    again = read_bag(fixed, raw=True)
    assert [d for _, d in again["/odom"]] == [_cdr(_odom(i)) for i in range(100)]
    from rosbags.highlevel import AnyReader

    with AnyReader([fixed]) as reader:
        qos = {c.topic: c.ext.offered_qos_profiles for c in reader.connections}
        assert qos["/cmd_wrench"] == [offer(reliable=False)]
    w.close()
    assert len(read_bag(bag)["/odom"]) == 101


def test_bag_io_imports_without_rclpy() -> None:
    """Every bags module but the replay (writer, qos, scan, reader, recovery, ...) is ROS-free."""
    names = sorted(p.stem for p in (REPO / "usv_control" / "bags").glob("*.py")
                   if p.stem not in ("__init__", "replay"))
    assert {"writer", "qos", "topics", "scan", "reader", "recovery"} <= set(names)
    code = ("import importlib, sys; sys.modules['rclpy'] = None\n"
            f"for m in {names!r}:\n    importlib.import_module('usv_control.bags.' + m)\n"
            "assert 'rclpy' not in {m.split('.')[0] for m in sys.modules if sys.modules[m]}")
    subprocess.run([sys.executable, "-c", code], check=True, cwd=REPO, timeout=60)


# ------------------------------------------------------------------------- DDS (processes)

def _wait(cond: Callable[[], bool], timeout: float, what: str,
          proc: subprocess.Popen | None = None) -> None:
    deadline = time.monotonic() + timeout
    while not cond():
        if proc is not None and proc.poll() is not None:
            raise AssertionError(f"recorder exited (rc={proc.returncode}) while waiting: {what}")
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s waiting for {what}")
        time.sleep(0.01)


@pytest.fixture
def domain() -> int:
    """ROS domain of a DDS test; each test sets its own with ``parametrize("domain", [N])``."""
    raise AssertionError("a DDS test must choose its ROS_DOMAIN_ID")


@pytest.fixture
def ros_env(tmp_path: Path, monkeypatch: pytest.MonkeyPatch, domain: int) -> Iterator[dict]:
    """Environment of one DDS test: its own domain, discovery on localhost only."""
    assert 60 <= domain <= 80
    log_dir = tmp_path / "ros_log"
    log_dir.mkdir()
    env = {"ROS_DOMAIN_ID": str(domain), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
           "ROS_LOG_DIR": str(log_dir)}
    for key, value in env.items():
        monkeypatch.setenv(key, value)
    monkeypatch.delenv("ROS_STATIC_PEERS", raising=False)
    yield {**os.environ, **env}


@pytest.fixture
def ros_node(ros_env: dict) -> Iterator:
    """A node of this test process in its own context on the test's domain."""
    import rclpy
    from rclpy.context import Context

    ctx = Context()
    rclpy.init(context=ctx, domain_id=int(ros_env["ROS_DOMAIN_ID"]))
    node = rclpy.create_node("recorder_test_publisher", context=ctx)
    try:
        yield node
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)


@contextmanager
def recorder(env: dict, tmp_path: Path, *params: str) -> Iterator[tuple[subprocess.Popen, Path]]:
    """Run ``usv_recorder`` as a subprocess; always stopped (and killed if need be) at exit."""
    bag = tmp_path / "bag"
    args = [sys.executable, "-m", "usv_control.nodes.recorder", "--ros-args",
            "-p", f"output:={bag}"]
    for p in params:
        args += ["-p", p]
    out = (tmp_path / "recorder.out").open("w")
    proc = subprocess.Popen(args, cwd=REPO, env=env, stdout=out, stderr=subprocess.STDOUT)
    killed = False
    try:
        _wait(lambda: (bag / "bag.mcap").exists(), 60, "the recorder to create the bag", proc)
        yield proc, bag
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            try:
                proc.wait(timeout=10)
            except subprocess.TimeoutExpired:
                proc.kill()
                proc.wait(timeout=10)
                killed = True
        out.close()
        if killed or proc.returncode == -signal.SIGKILL:
            _shm_clean(env)


def _shm_clean(env: dict) -> None:
    """Remove Fast DDS shared-memory segments a SIGKILLed process left behind."""
    fastdds = Path(sys.executable).with_name("fastdds")
    if fastdds.exists():
        subprocess.run([str(fastdds), "shm", "clean"], env=env, timeout=30,
                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, check=False)


def _qos(reliable: bool = True, latched: bool = False, depth: int = 10):
    from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy

    return QoSProfile(
        depth=depth,
        reliability=ReliabilityPolicy.RELIABLE if reliable else ReliabilityPolicy.BEST_EFFORT,
        durability=DurabilityPolicy.TRANSIENT_LOCAL if latched else DurabilityPolicy.VOLATILE,
    )


def _canonical(data: bytes, msgtype: str) -> bytes:
    """CDR bytes with zeroed alignment padding.

    The C serialiser leaves padding bytes uninitialised (e.g. the 3 bytes after an empty
    ``frame_id``), so two serialisations of one message may differ there and only there.
    """
    store = jazzy_typestore()
    return bytes(store.serialize_cdr(store.deserialize_cdr(data, msgtype), msgtype))


def _assert_same_cdr(recorded: list[bytes], published: list, msgtype: str) -> None:
    """Recorded bytes are the published messages' CDR: same length, same bytes but padding."""
    from rclpy.serialization import deserialize_message, serialize_message

    assert len(recorded) == len(published)
    cls = type(published[0]) if published else None
    for got, msg in zip(recorded, published):
        ref = serialize_message(msg)
        assert len(got) == len(ref)
        assert got == ref or _canonical(got, msgtype) == _canonical(ref, msgtype)
        assert deserialize_message(got, cls) == msg


def _acked(pub, timeout: float = 10.0) -> None:
    from rclpy.duration import Duration

    assert pub.wait_for_all_acked(Duration(seconds=timeout)), f"{pub.topic_name} not acked"


def _ros_odom(i: int):
    from nav_msgs.msg import Odometry

    m = Odometry()
    m.header.stamp.sec, m.header.stamp.nanosec = i // 1000, (i % 1000) * 1_000_000
    m.header.frame_id, m.child_frame_id = "odom", "base_link"
    m.pose.pose.position.x, m.pose.pose.position.y = 0.01 * i, -0.02 * i
    m.pose.pose.orientation.w = 1.0
    m.twist.twist.linear.x, m.twist.twist.angular.z = 1.0, 1e-3 * i
    m.pose.covariance[0] = float(i)
    return m


def _publish_paced(pub, msgs: list, rate_hz: float, extra: Callable[[int], None]) -> list[int]:
    """Publish on a fixed schedule (a slow machine just falls behind it; nothing is lost as
    long as the history holds every message); return each message's wall time before its
    publication [ns, system clock]."""
    sent = []
    t0 = time.perf_counter()
    for i, m in enumerate(msgs):
        left = t0 + i / rate_hz - time.perf_counter()
        if left > 0:
            time.sleep(left)
        sent.append(time.time_ns())
        pub.publish(m)
        extra(i)
    return sent


def _written(bag: Path) -> dict[str, int]:
    """Messages per topic in the flushed part of a bag being recorded."""
    counts: dict[str, int] = {}
    for m in scan_mcap(bag):
        counts[m.topic] = counts.get(m.topic, 0) + 1
    return counts


def _wait_written(bag: Path, want: dict[str, int], proc: subprocess.Popen,
                  timeout: float = 60.0) -> None:
    """Poll the flushed bag until it holds at least ``want`` messages per topic.

    Every 0.1 s: a scan reads the whole file, and the recorder needs the CPU more.
    """
    deadline = time.monotonic() + timeout
    while not all((got := _written(bag)).get(t, 0) >= n for t, n in want.items()):
        if proc.poll() is not None:
            raise AssertionError(f"recorder exited (rc={proc.returncode}) with {got} written")
        if time.monotonic() > deadline:
            raise AssertionError(f"timed out after {timeout} s: {got} written, want {want}")
        time.sleep(0.1)


@pytest.mark.parametrize("domain", [61])
def test_records_1khz_odometry_losslessly_and_latched_path(
    ros_env: dict, ros_node, tmp_path: Path
) -> None:
    from geometry_msgs.msg import PoseStamped, Wrench
    from nav_msgs.msg import Odometry
    from nav_msgs.msg import Path as PathMsg
    from rclpy.serialization import serialize_message

    n_odom = 2000
    path_pub = ros_node.create_publisher(PathMsg, "/reference_path", _qos(latched=True, depth=1))
    path = PathMsg()
    path.header.frame_id = "odom"
    for k in range(5):
        pose = PoseStamped()
        pose.header.stamp.sec = k
        pose.pose.position.x, pose.pose.position.y = float(k), 2.0 * k
        path.poses.append(pose)
    path_pub.publish(path)  # before the recorder exists: only transient local can get it

    # histories that hold the whole run: a slow recorder delays messages, never loses them
    odom_pub = ros_node.create_publisher(Odometry, "/odom", _qos(depth=n_odom))
    wrench_pub = ros_node.create_publisher(Wrench, "/cmd_wrench", _qos(reliable=False,
                                                                       depth=n_odom))
    odoms = [_ros_odom(i) for i in range(n_odom)]
    wrenches = []

    def send_wrench(i: int) -> None:
        if i % 20 == 0:
            w = Wrench()
            w.force.x, w.torque.z = float(i), -0.5 * i
            wrench_pub.publish(w)
            wrenches.append(w)

    t_before = time.time_ns()
    with recorder(ros_env, tmp_path, f"queue_depth:={n_odom}", "flush_period_s:=0.1") as (
            proc, bag):
        for pub in (path_pub, odom_pub, wrench_pub):
            _wait(lambda pub=pub: pub.get_subscription_count() >= 1, 30,
                  f"the recorder to match {pub.topic_name}", proc)
        _acked(path_pub, 30)
        sent_ns = _publish_paced(odom_pub, odoms, 1000.0, send_wrench)
        _acked(odom_pub, 60)
        _wait_written(bag, {"/odom": n_odom, "/reference_path": 1}, proc)
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 0
    t_after = time.time_ns()

    raw = read_bag(bag, raw=True)
    assert len(raw["/odom"]) == n_odom  # nothing lost
    _assert_same_cdr([d for _, d in raw["/odom"]], odoms, ODOM)
    _assert_same_cdr([d for _, d in raw["/reference_path"]], [path], "nav_msgs/msg/Path")
    # Best effort on one machine loses nothing in practice; allow a rare drop all the same.
    assert len(wrenches) - 2 <= len(raw["/cmd_wrench"]) <= len(wrenches)
    wrench_bytes = {serialize_message(w) for w in wrenches}  # no padding in a Wrench
    assert all(d in wrench_bytes for _, d in raw["/cmd_wrench"])
    assert set(raw) == {"/odom", "/reference_path", "/cmd_wrench"}  # no /rosout etc.

    # stamped with the ROS (wall) time at reception: in order, and never before the message
    # was published nor after the recorder stopped (causality, whatever the machine's speed)
    stamps = np.array([t for t, _ in raw["/odom"]])
    assert np.all(np.diff(stamps) >= 0)
    assert np.all(stamps >= np.array(sent_ns)) and t_before <= stamps[0]  # wall-clock order
    assert stamps[-1] <= t_after  # wall-clock order

    decoded = read_bag(bag, topics={"/reference_path"})["/reference_path"][0][1]
    assert [p.pose.position.y for p in decoded.poses] == [0.0, 2.0, 4.0, 6.0, 8.0]

    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    topics = {t["topic_metadata"]["name"]: t for t in info["topics_with_message_count"]}
    counts = {name: t["message_count"] for name, t in topics.items()}
    assert counts == {name: len(v) for name, v in raw.items()}
    assert info["message_count"] == sum(counts.values())
    qos = {name: t["topic_metadata"]["offered_qos_profiles"] for name, t in topics.items()}
    assert qos["/reference_path"][0]["durability"] == "transient_local"
    assert qos["/cmd_wrench"][0]["reliability"] == "best_effort"
    assert qos["/odom"][0]["reliability"] == "reliable"

    out = (tmp_path / "recorder.out").read_text()
    assert f"usv_recorder: recording to {bag}" in out
    assert f"usv_recorder: closed {bag}: {info['message_count']} messages on 3 topics" in out


@pytest.mark.parametrize("domain", [62])
def test_sigterm_closes_cleanly_with_explicit_topics(
    ros_env: dict, ros_node, tmp_path: Path
) -> None:
    from geometry_msgs.msg import Wrench
    from nav_msgs.msg import Odometry

    odom_pub = ros_node.create_publisher(Odometry, "/odom", _qos(depth=50))
    other = ros_node.create_publisher(Wrench, "/not_recorded", _qos(depth=50))
    with recorder(ros_env, tmp_path, "topics:=[odom]", "discovery_period_s:=0.05",
                  "flush_period_s:=0.1") as (proc, bag):
        _wait(lambda: odom_pub.get_subscription_count() >= 1, 30, "match /odom", proc)
        for i in range(50):
            odom_pub.publish(_ros_odom(i))
            other.publish(Wrench())
        _acked(odom_pub, 30)
        _wait_written(bag, {"/odom": 50}, proc)
        assert other.get_subscription_count() == 0
        proc.send_signal(signal.SIGTERM)
        assert proc.wait(timeout=30) == 0
    info = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert [(t["topic_metadata"]["name"], t["message_count"])
            for t in info["topics_with_message_count"]] == [("/odom", 50)]
    assert [m.header.stamp.nanosec for _, m in read_bag(bag)["/odom"]] == [
        (i % 1000) * 1_000_000 for i in range(50)]


def _usv(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "usv_control.apps.cli", *args],
                          capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("domain", [63])
def test_sigkill_keeps_flushed_messages(ros_env: dict, ros_node, tmp_path: Path) -> None:
    """A recorder killed mid-stream: its flushed chunks are read, ``usv bag recover`` closes it."""
    from nav_msgs.msg import Odometry

    msgs = [_ros_odom(i) for i in range(600)]
    odom_pub = ros_node.create_publisher(Odometry, "/odom", _qos(depth=len(msgs)))
    with recorder(ros_env, tmp_path, "flush_period_s:=0.1") as (proc, bag):
        _wait(lambda: odom_pub.get_subscription_count() >= 1, 30, "match /odom", proc)
        for m in msgs[:300]:
            odom_pub.publish(m)
        _acked(odom_pub, 30)
        _wait_written(bag, {"/odom": 300}, proc)
        for m in msgs[300:]:  # the stream goes on while the recorder dies
            odom_pub.publish(m)
        proc.kill()
        assert proc.wait(timeout=10) == -signal.SIGKILL
    assert not (bag / "metadata.yaml").exists()
    kept = [d for _, d in read_bag(bag, raw=True)["/odom"]]
    assert 300 <= len(kept) <= len(msgs)  # every flushed chunk, nothing invented
    _assert_same_cdr(kept, msgs[:len(kept)], ODOM)

    info = _usv("bag", "info", str(bag))
    assert info.returncode == 0, info.stderr
    assert "NOT closed" in info.stdout and f"usv bag recover {bag}" in info.stdout
    # the other commands read the unfinished bag up to its last complete chunk ...
    export = _usv("bag", "export", str(bag), "--out", str(tmp_path / "csv"))
    assert export.returncode == 0, export.stderr
    assert f"{len(kept):>8}  " in export.stdout
    # ... or say in one line why they cannot use it (here: odometry only, no commands)
    analyze = _usv("bag", "analyze", str(bag), "--out", str(tmp_path / "analysis"))
    assert analyze.returncode == 2 and "Traceback" not in analyze.stderr, analyze.stderr
    assert len(analyze.stderr.strip().splitlines()) == 1
    out = tmp_path / "fixed"
    rec = _usv("bag", "recover", str(bag), "--out", str(out))
    assert rec.returncode == 0, rec.stderr
    assert f"recovered {len(kept)} messages on 1 topics" in rec.stdout
    assert (out / "metadata.yaml").exists()
    assert [d for _, d in read_bag(out, raw=True)["/odom"]] == kept
    assert "NOT closed" not in _usv("bag", "info", str(out)).stdout
    for args, needle in (((str(bag), "--out", str(out)), "exists"),  # never overwritten
                         ((str(out),), "nothing to recover")):       # already closed
        again = _usv("bag", "recover", *args)
        assert again.returncode == 2 and needle in again.stderr
        assert len(again.stderr.strip().splitlines()) == 1
    assert recover_bag(bag) == {"/odom": len(kept)}  # the library call, default folder
    assert len(read_bag(tmp_path / "bag_recovered")["/odom"]) == len(kept)


@pytest.mark.parametrize("domain", [64])
def test_sim_time_stamps_and_qos_adaptation(ros_env: dict, ros_node, tmp_path: Path) -> None:
    """use_sim_time stamps follow /clock; a publisher the subscription cannot match (best
    effort on a transient-local topic) makes the recorder re-subscribe."""
    from rclpy.event_handler import PublisherEventCallbacks
    from rclpy.executors import SingleThreadedExecutor
    from rosgraph_msgs.msg import Clock
    from std_msgs.msg import String

    clock_pub = ros_node.create_publisher(Clock, "/clock", _qos())
    matched = {"total": 0}  # subscriptions the latched publisher has matched so far

    def on_matched(info) -> None:
        matched["total"] = info.total_count

    latched = ros_node.create_publisher(  # depth 10: holds the 5-message burst below
        String, "/s", _qos(latched=True, depth=10),
        event_callbacks=PublisherEventCallbacks(matched=on_matched))
    executor = SingleThreadedExecutor(context=ros_node.context)
    executor.add_node(ros_node)

    def spun(cond: Callable[[], bool]) -> Callable[[], bool]:
        return lambda: executor.spin_once(timeout_sec=0.01) or cond()

    latched.publish(String(data="latched"))
    with recorder(ros_env, tmp_path, "use_sim_time:=true", "discovery_period_s:=0.05",
                  "flush_period_s:=0.1") as (proc, bag):
        _wait(lambda: clock_pub.get_subscription_count() >= 1, 30, "match /clock", proc)
        _wait(lambda: latched.get_subscription_count() >= 1, 30, "match /s", proc)
        clock = Clock()
        clock.clock.sec = 100
        clock_pub.publish(clock)
        _acked(clock_pub)
        _acked(latched)
        _wait(spun(lambda: matched["total"] >= 1), 30, "the first subscription", proc)
        best_effort = ros_node.create_publisher(String, "/s", _qos(reliable=False, depth=10))
        # the new subscription must be matched by both writers before they publish (the
        # latched one still counted the old subscription until the recorder removed it)
        _wait(spun(lambda: best_effort.get_subscription_count() >= 1
                   and matched["total"] >= 2), 30, "the recorder to re-subscribe", proc)
        for i in range(5):
            latched.publish(String(data=f"reliable {i}"))
            best_effort.publish(String(data=f"best effort {i}"))
        _wait_written(bag, {"/s": 11}, proc)  # the subscription is best effort: no acks
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 0
    executor.shutdown()
    data = read_bag(bag)
    texts = [m.data for _, m in data["/s"]]
    assert texts[0] == "latched"
    assert [t for t in texts if t.startswith("reliable")] == [f"reliable {i}" for i in range(5)]
    assert [t for t in texts if t.startswith("best")] == [f"best effort {i}" for i in range(5)]
    stamps = {t for t, _ in data["/s"][1:]}
    assert stamps == {100 * 10**9}  # ROS time of the recorder = the last /clock value
    out = (tmp_path / "recorder.out").read_text()
    assert "re-subscribing best_effort, volatile" in out


@pytest.mark.parametrize("domain", [65])
def test_progress_reports_the_fewest_messages_written(ros_env: dict, ros_node,
                                                      tmp_path: Path) -> None:
    """``~/progress`` is the count of the least-written progress topic: what a lockstep
    simulator's backpressure (``max_recorder_lag``) may rely on. It never runs ahead of the
    bag, and it reaches the final count."""
    from geometry_msgs.msg import Wrench
    from nav_msgs.msg import Odometry
    from rclpy.executors import SingleThreadedExecutor
    from std_msgs.msg import UInt64

    from usv_control.nodes.recorder import PROGRESS_QOS

    odom_pub = ros_node.create_publisher(Odometry, "/odom", _qos(depth=100))
    wrench_pub = ros_node.create_publisher(Wrench, "/cmd_wrench", _qos(depth=100))
    seen: list[int] = []
    ros_node.create_subscription(UInt64, "/usv_recorder/progress",
                                 lambda m: seen.append(int(m.data)), PROGRESS_QOS)
    executor = SingleThreadedExecutor(context=ros_node.context)
    executor.add_node(ros_node)

    def spin_until(cond: Callable[[], bool], what: str, proc: subprocess.Popen) -> None:
        deadline = time.monotonic() + 60
        while not cond():
            assert proc.poll() is None, f"recorder exited while waiting for {what}"
            assert time.monotonic() < deadline, f"timed out waiting for {what}: {seen[-3:]}"
            executor.spin_once(timeout_sec=0.05)

    with recorder(ros_env, tmp_path, "topics:=['/odom', '/cmd_wrench']",
                  "progress_topics:=['odom', 'cmd_wrench']", "progress_every:=7",
                  "progress_period_s:=0.2") as (proc, bag):
        for pub in (odom_pub, wrench_pub):
            _wait(lambda pub=pub: pub.get_subscription_count() >= 1, 30,
                  f"the recorder to match {pub.topic_name}", proc)
        spin_until(lambda: bool(seen) and seen[-1] == 0, "the first report (0)", proc)
        for i in range(60):
            odom_pub.publish(_ros_odom(i))
        for _ in range(25):
            wrench_pub.publish(Wrench())
        _acked(odom_pub)
        _acked(wrench_pub)
        spin_until(lambda: seen[-1] == 25, "the report of 25 (the wrench count)", proc)
        # never ahead: no report so far above the 25 wrenches sent (60 odometry, 25 wrenches)
        assert max(seen) == 25, seen
        # the odometry is 35 messages ahead: the report waits for the least-written topic
        for _ in range(10):
            wrench_pub.publish(Wrench())
        spin_until(lambda: seen[-1] == 35, "the report of 35", proc)
        proc.send_signal(signal.SIGINT)
        assert proc.wait(timeout=30) == 0
    assert seen == sorted(seen) and max(seen) == 35  # never decreasing, never above the min
    counts = {t: len(v) for t, v in read_bag(bag, raw=True).items()}
    assert counts == {"/odom": 60, "/cmd_wrench": 35}
