"""The live view over DDS and the shipped layouts, on one recorded lockstep run.

``usv bringup`` runs the lab vessel (allocator, actuators) in lockstep with the recorder and
``--foxglove``; a client of the Foxglove WebSocket protocol written here
(``test/foxglove_client.py``, not the SDK) connects during the run and subscribes. What it
decodes must be what the bag holds: the same CDR bytes for the same header stamps, and a hull
marker to scale at a recorded pose. The layouts are then read and every topic and field they
plot must exist in that bag.
"""

from __future__ import annotations

import json
import signal
import socket
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("rclpy")
pytest.importorskip("foxglove")
pytest.importorskip("websockets")

from foxglove_client import FoxgloveClient  # noqa: E402
from rostest import REPO, ros_env  # noqa: E402

SCENARIO = REPO / "config" / "scenarios" / "lab_vessel.yaml"
LAYOUTS = REPO / "layouts"
DOMAIN = 76
ODOM_WANTED = 20
MARKERS_WANTED = 3


def _free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _distinct_stamps(messages: list[tuple[int, bytes]]) -> int:
    """Distinct header stamps of CDR messages (after the 4-byte encapsulation: sec, nanosec)."""
    return len({payload[4:12] for _, payload in messages})


@pytest.fixture(scope="module")
def live_run(tmp_path_factory):
    """One lockstep run watched live: ``(what the client got, bag folder, bringup output)``."""
    tmp = tmp_path_factory.mktemp("live")
    port, bag, out = _free_port(), tmp / "bag", tmp / "bringup.txt"
    with out.open("w") as sink:
        proc = subprocess.Popen(
            [sys.executable, "-m", "usv_control.apps.cli", "bringup", str(SCENARIO),
             "--mode", "lockstep", "--duration", "120", "--record", str(bag),
             "--foxglove", str(port), "--log-dir", str(tmp / "logs")],
            cwd=REPO, env=ros_env(DOMAIN, tmp), stdout=sink, stderr=subprocess.STDOUT)
    try:
        client = FoxgloveClient(f"ws://127.0.0.1:{port}", timeout_s=120)
        client.want("/odom", "/hull_marker", "/vessel_trail")
        # "did it happen at all": a generous deadline, never a judged duration
        done = client.pump_until(lambda g: _distinct_stamps(g.messages.get("/odom", []))
                                 >= ODOM_WANTED
                                 and len(g.messages.get("/hull_marker", [])) >= MARKERS_WANTED,
                                 300)
        client.close()
        proc.send_signal(signal.SIGINT)
        code = proc.wait(timeout=120)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert done, f"the client got {({t: len(m) for t, m in client.got.messages.items()})}\n" \
        + out.read_text()[-3000:]
    assert code == 0, out.read_text()[-3000:]
    return client.got, bag, out


def _stamp(msg) -> tuple[int, int]:
    return int(msg.header.stamp.sec), int(msg.header.stamp.nanosec)


def test_the_client_decodes_the_bag_s_odometry(live_run):
    from usv_control.bags.reader import read_bag
    from usv_control.bags.typestore import jazzy_typestore

    got, bag, _ = live_run
    channels = {c["topic"]: c for c in got.channels.values()}
    odom = channels["/odom"]
    assert (odom["encoding"], odom["schemaName"], odom["schemaEncoding"]) == \
        ("cdr", "nav_msgs/msg/Odometry", "ros2msg")
    assert "geometry_msgs/PoseWithCovariance pose" in odom["schema"]
    ts = jazzy_typestore()
    recorded = {_stamp(ts.deserialize_cdr(raw, "nav_msgs/msg/Odometry")): raw
                for _, raw in read_bag(bag, raw=True, topics={"/odom"})["/odom"]}
    live = got.messages["/odom"]
    stamps = [_stamp(ts.deserialize_cdr(p, "nav_msgs/msg/Odometry")) for _, p in live]
    # the same bytes for the same stamps (bringup's recorder has no backpressure: under load
    # it may miss a state, so the comparison is on the stamps both hold, most of them)
    both = [(s, p) for s, (_, p) in zip(stamps, live) if s in recorded]
    assert len({s for s, _ in both}) >= ODOM_WANTED // 2
    assert all(recorded[s] == p for s, p in both)
    # in order; a state repeats only at the start (the simulator re-publishes its initial
    # state until the controller answers), and then with the same bytes
    assert stamps == sorted(stamps) and len(set(stamps)) >= ODOM_WANTED
    # the server's log time is the node clock, the simulator's /clock: simulated time, never
    # going back (how far it trails the state it carries depends on how fast the machine steps
    # the loop, so that is not judged)
    log_times = [t for t, _ in live]
    assert log_times == sorted(log_times) and 0 <= log_times[0] < log_times[-1]
    # and decimated for display: the simulator stepped far more states than were shown
    assert len(recorded) > len(live)


def test_the_hull_marker_is_the_vessel_to_scale_at_a_recorded_pose(live_run):
    from usv_control.bags.reader import read_bag
    from usv_control.bags.typestore import jazzy_typestore

    got, bag, _ = live_run
    ts = jazzy_typestore()
    poses = {_stamp(m): m.pose.pose for _, m in read_bag(bag, topics={"/odom"})["/odom"]}
    markers = [ts.deserialize_cdr(p, "visualization_msgs/msg/Marker")
               for _, p in got.messages["/hull_marker"]]
    for m in markers:
        assert m.type == 4 and m.header.frame_id == "odom"  # LINE_STRIP in the world frame
        pose = poses[_stamp(m)]
        assert (m.pose.position.x, m.pose.position.y, m.pose.orientation.z,
                m.pose.orientation.w) == (pose.position.x, pose.position.y,
                                          pose.orientation.z, pose.orientation.w)
        pts = np.array([(p.x, p.y) for p in m.points])
        # CyberShip II, 1.255 m x 0.29 m, drawn about midships, closed, symmetric
        assert pts[:, 0].max() == pytest.approx(1.255 / 2, abs=1e-12)
        assert pts[:, 0].min() == pytest.approx(-1.255 / 2, abs=1e-12)
        assert np.abs(pts[:, 1]).max() == pytest.approx(0.29 / 2, abs=1e-12)
        assert np.allclose(pts[0], pts[-1], atol=1e-12)
        assert sorted(np.round(pts[:, 1], 12)) == sorted(np.round(-pts[:, 1], 12))
    # the same markers are on the ROS graph (the recorder took them)
    assert read_bag(bag, topics={"/hull_marker"})["/hull_marker"]
    # the trail: recorded poses, in time order, the newest one where the hull was drawn
    trails = [ts.deserialize_cdr(p, "nav_msgs/msg/Path")
              for _, p in got.messages.get("/vessel_trail", [])]
    assert trails, "no trail"
    marker_stamps = {_stamp(m) for m in markers}
    for trail in trails:
        stamps = [_stamp(p) for p in trail.poses]
        assert stamps == sorted(stamps) and all(s in poses for s in stamps)
        assert stamps[-1] == _stamp(trail) and trail.header.frame_id == "odom"
        last = trail.poses[-1].pose
        assert (last.position.x, last.position.y) == (poses[stamps[-1]].position.x,
                                                      poses[stamps[-1]].position.y)
    assert any(_stamp(t) in marker_stamps for t in trails)
    assert max(len(t.poses) for t in trails) > 1


def _field(msg, path: str):
    for part in path.split("."):
        msg = getattr(msg, part)
    return msg


def test_every_layout_field_exists_in_the_bag(live_run):
    """Both layouts read the same signals; each topic and field must be in a recorded run."""
    from usv_control.bags.reader import read_bag
    from usv_control.viz.layouts import referenced_fields

    _, bag, _ = live_run
    data = read_bag(bag)
    for topic, field, joint in referenced_fields():
        assert data.get(topic), f"the layouts show {topic}, which the bag lacks"
        if not field:
            continue
        msg = data[topic][-1][1]
        value = _field(msg, field)
        if joint is not None:
            names = list(msg.name)
            assert joint in names, f"{topic} has no joint {joint}"
            assert len(value) == len(names)
        else:
            assert np.isfinite(float(value)), f"{topic}.{field}"


def test_the_files_reference_only_the_checked_fields():
    """What the committed layout files plot is what :func:`referenced_fields` says (so the bag
    check above covers the files), and they are current (``make docs``)."""
    from usv_control.viz.layouts import JOINTS, main, referenced_fields

    assert main(["--check"]) == 0
    doc = json.loads((LAYOUTS / "usv_control.foxglove.json").read_text())

    def walk(node):
        if isinstance(node, dict):
            if "value" in node and isinstance(node["value"], str):
                yield node["value"]
            for v in node.values():
                yield from walk(v)
        elif isinstance(node, list):
            for v in node:
                yield from walk(v)

    expected = {f"{t}.{f}" if j is None else f"{t}.{f}[{JOINTS.index(j)}]"
                for t, f, j in referenced_fields() if f}
    assert set(walk(doc)) == expected
    xml = ET.parse(LAYOUTS / "usv_control.plotjuggler.xml")
    curves = {c.get("name") for c in xml.iter("curve")}
    expected_pj = {f"{t}/{f.replace('.', '/')}" if j is None else f"{t}/{j}/{f}"
                   for t, f, j in referenced_fields() if f}
    assert curves == expected_pj


def test_a_bad_topic_whitelist_is_refused_at_start(tmp_path: Path):
    """A pattern that is no regular expression stops the node with one line and exit code 2."""
    proc = subprocess.run(
        [sys.executable, "-m", "usv_control.nodes.foxglove", "--ros-args", "-p",
         "topic_whitelist:=(odom", "-p", "port:=0"],
        cwd=REPO, env=ros_env(DOMAIN, tmp_path), capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert "topic_whitelist" in proc.stderr


def test_a_taken_port_is_refused_and_sigterm_stops_the_node_cleanly(tmp_path: Path):
    """Port taken: one line, exit 2. Serving: SIGTERM stops it with exit code 0."""
    env = ros_env(DOMAIN, tmp_path)
    with socket.socket() as taken:
        taken.bind(("127.0.0.1", 0))
        taken.listen()
        proc = subprocess.run(
            [sys.executable, "-m", "usv_control.nodes.foxglove", "--ros-args", "-p",
             f"port:={taken.getsockname()[1]}"],
            cwd=REPO, env=env, capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2, proc.stderr
    assert "cannot serve on 127.0.0.1" in proc.stderr and "Traceback" not in proc.stderr
    port = _free_port()
    node = subprocess.Popen([sys.executable, "-m", "usv_control.nodes.foxglove", "--ros-args",
                             "-p", f"port:={port}"], cwd=REPO, env=env,
                            stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
    try:
        client = FoxgloveClient(f"ws://127.0.0.1:{port}", timeout_s=120)
        assert client.pump_until(lambda g: g.server_info is not None, 60)
        assert client.got.server_info["name"] == "usv_foxglove"
        client.close()
        node.send_signal(signal.SIGTERM)
        assert node.wait(timeout=60) == 0, node.stderr.read()
    finally:
        if node.poll() is None:
            node.kill()
            node.wait()
