"""Benchmark of ``usv bag replay`` (and of ``usv_recorder`` fed by it); prints one JSON document.

The bags are made here: ``nav_msgs/Odometry`` (the stack's largest stream message) at 1 kHz.

* ``timing``: the 1 kHz bag replayed at increasing ``--rate`` (with ``--clock``, as in
  ``usv bag replay BAG --rate 2 --clock``) to one reliable subscriber in this process. For
  each rate: the lateness of every publication behind its own target (recorded offset / rate
  from the start; from ``--schedule-csv``), median / p99 / max, and the median over the last
  10 % of the schedule (``end_median_ms``): it stays flat while the replay keeps up and grows
  with the run once it cannot. ``keeps_up`` means ``end_median_ms`` <= 1 ms. ``received``
  is what the one Python subscriber took: past its own speed the replay's reliable
  keep-last-1000 writer overwrites what it has not acknowledged (the replay is not slowed).
* ``max_sustained_messages_per_s``: the highest bag message rate (1 kHz x rate) that kept up.
* ``as_fast_as_possible``: the same bag at rate 1e9 (every target at once): the replay's
  throughput in messages per second, without and with ``--clock``.
* ``bare_publish_loop``: the floor, ``bench/bare_publish.py``: the same bytes through the
  same publishers back to back (no schedule, no clock reads, no sleeps), without and with
  ``/clock``; ``as_fast_as_possible_over_bare`` is the replay's rate over it.
* ``target_paced_at_0_9_of_bare``: the replay with ``--clock`` paced at 0.9 of the
  bare loop's rate measured in this run; ``met`` if its median lateness and the median over
  its last 10 % are both <= 1 ms.
* ``recorder``: a bag replayed as fast as possible into ``usv_recorder`` (queue depth and the
  replayed writer's history hold the whole bag, so nothing may be lost): messages written and
  the recorder's throughput, from the span of its reception stamps. If the replay is the
  slower of the two, that figure is a lower bound (``limited_by``).

Discovery is restricted to localhost; each part runs on its own ROS domain (85-88).
Run: ``make bench-replay`` or ``.venv/bin/python bench/bench_replay.py [--quick]``.
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import platform
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

ODOM = "nav_msgs/msg/Odometry"
KEEPS_UP_MS = 1.0


def _env(domain: int, log_dir: Path) -> dict[str, str]:
    env = dict(os.environ)
    env.pop("ROS_STATIC_PEERS", None)
    env.update({"ROS_DOMAIN_ID": str(domain), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
                "ROS_LOG_DIR": str(log_dir), "PYTHONUNBUFFERED": "1"})
    return env


def make_bag(path: Path, rate_hz: float, duration_s: float, depth: int = 0) -> int:
    """Write an Odometry bag at ``rate_hz`` for ``duration_s``; returns the message size.

    ``depth`` > 0: the bag says its publisher offered keep-last ``depth`` (the replay then
    publishes with that history).
    """
    from nav_msgs.msg import Odometry
    from rclpy.serialization import serialize_message

    from usv_control.bags.qos import publisher_offer, qos_to_yaml
    from usv_control.bags.writer import BagWriter

    offer = publisher_offer(depth=depth)
    n = int(round(rate_hz * duration_s)) + 1
    size = 0
    with BagWriter(path) as bag:
        bag.add_topic("/odom", ODOM, qos_to_yaml([offer]) if depth else "")
        for k in range(n):
            t_ns = 1_000_000_000 + int(round(k * 1e9 / rate_hz))
            m = Odometry()
            m.header.stamp.sec, m.header.stamp.nanosec = divmod(t_ns, 1_000_000_000)
            m.header.frame_id, m.child_frame_id = "odom", "base_link"
            m.pose.pose.position.x, m.pose.pose.orientation.w = 0.01 * k, 1.0
            m.twist.twist.linear.x = 1.0
            data = serialize_message(m)
            size = len(data)
            bag.write("/odom", t_ns, data)
    return size


def _replay_cmd(bag: Path, rate: float, *extra: str) -> list[str]:
    return [sys.executable, "-m", "usv_control.apps.cli", "bag", "replay", str(bag),
            "--rate", repr(rate), "--wait-subscribers", "1", *extra]


def _lateness(schedule_csv: Path) -> dict:
    with schedule_csv.open() as f:
        rows = list(csv.DictReader(f))
    target = np.array([float(r["target_s"]) for r in rows])
    sent = np.array([float(r["sent_s"]) for r in rows])
    late_ms = (sent - target) * 1e3
    tail = late_ms[-max(1, late_ms.size // 10):]
    span = sent[-1] - sent[0] if sent.size > 1 else float("nan")
    return {"published": int(late_ms.size),
            "lateness_ms": {"median": round(float(np.median(late_ms)), 4),
                            "p99": round(float(np.percentile(late_ms, 99)), 4),
                            "max": round(float(late_ms.max()), 4),
                            "min": round(float(late_ms.min()), 4)},
            "end_median_ms": round(float(np.median(tail)), 4),
            "achieved_messages_per_s": round((late_ms.size - 1) / span, 1)}


def _to_probe(cmd: list[str], domain: int, tmp: Path, name: str) -> tuple[int, str]:
    """Run ``cmd`` (a publisher of ``/odom``) against a raw reliable subscriber here.

    Returns the messages received and the command's output.
    """
    import rclpy
    from nav_msgs.msg import Odometry
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.qos import QoSProfile

    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("bench_replay_probe", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    got = [0]

    def count(_data: bytes) -> None:
        got[0] += 1

    node.create_subscription(Odometry, "/odom", count, QoSProfile(depth=10000), raw=True)
    log = (tmp / f"{name}.log").open("w")
    proc = subprocess.Popen(cmd, env=_env(domain, tmp), cwd=ROOT, stdout=log,
                            stderr=subprocess.STDOUT)
    try:
        deadline = time.monotonic() + 600
        while proc.poll() is None:
            ex.spin_once(timeout_sec=0.01)
            if time.monotonic() > deadline:
                raise RuntimeError(f"{name} did not end")
        end = time.monotonic() + 1.0
        while time.monotonic() < end:  # the last acknowledged messages
            ex.spin_once(timeout_sec=0.01)
    finally:
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
            proc.wait(timeout=20)
        log.close()
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
    text = Path(log.name).read_text()
    if proc.returncode != 0:
        raise RuntimeError(f"{name} failed: {text[-2000:]}")
    return got[0], text


def replay_to_probe(bag: Path, rate: float, domain: int, tmp: Path, *extra: str) -> dict:
    """Replay ``bag`` at ``rate`` to a reliable raw subscriber in this process."""
    schedule = tmp / f"schedule_{domain}_{rate:g}.csv"
    got, text = _to_probe(_replay_cmd(bag, rate, "--schedule-csv", str(schedule), *extra),
                          domain, tmp, f"replay_{domain}_{rate:g}")
    return {"rate": rate, **_lateness(schedule), "received": got,
            "all_acknowledged": "not every reader acknowledged" not in text,
            "reported_falling_behind": "falling behind:" in text}


def bare_to_probe(bag: Path, domain: int, tmp: Path, clock: bool) -> dict:
    """``bench/bare_publish.py``: the bag's bytes back to back, no schedule (the floor)."""
    cmd = [sys.executable, str(ROOT / "bench" / "bare_publish.py"), str(bag)]
    got, text = _to_probe(cmd + (["--clock"] if clock else []), domain, tmp,
                          f"bare_{domain}_{int(clock)}")
    line = next(x for x in reversed(text.splitlines()) if x.startswith("{"))
    return {**json.loads(line), "received": got}


def recorder_throughput(n: int, domain: int, tmp: Path) -> dict:
    """A bag of ``n`` messages replayed as fast as possible into ``usv_recorder``."""
    from usv_control.bags.reader import read_bag

    src = tmp / "recorder_src"
    make_bag(src, 1000.0, (n - 1) / 1000.0, depth=n)
    out = tmp / "recorded"
    env = _env(domain, tmp)
    log = (tmp / "recorder.log").open("w")
    rec = subprocess.Popen([sys.executable, "-m", "usv_control.nodes.recorder", "--ros-args",
                            "-p", f"output:={out}", "-p", f"queue_depth:={n}",
                            "-p", "topics:=[/odom]", "-p", "drain_timeout_s:=30.0"],
                           env=env, cwd=ROOT, stdout=log, stderr=subprocess.STDOUT)
    schedule = tmp / "schedule_recorder.csv"
    try:
        replay = subprocess.run(_replay_cmd(src, 1e9, "--schedule-csv", str(schedule)), env=env,
                                cwd=ROOT, capture_output=True, text=True, timeout=600)
        if replay.returncode != 0:
            raise RuntimeError(f"replay failed: {replay.stdout[-1000:]}{replay.stderr[-1000:]}")
        # the replay waited for the recorder's acknowledgements: every message is in the
        # recorder's queue; on SIGINT it takes them all (drain) and closes the bag
        rec.send_signal(signal.SIGINT)
        rec.wait(timeout=600)
    finally:
        if rec.poll() is None:
            rec.kill()
            rec.wait()
        log.close()
    stamps = np.array([t for t, _ in read_bag(out, raw=True).get("/odom", [])])
    sent = _lateness(schedule)
    rec_rate = (stamps.size - 1) / ((stamps[-1] - stamps[0]) * 1e-9) if stamps.size > 1 else 0.0
    replay_rate = sent["achieved_messages_per_s"]
    return {"messages": n, "written": int(stamps.size), "lost": int(n - stamps.size),
            "all_acknowledged": "not every reader acknowledged" not in replay.stdout,
            "replay_messages_per_s": replay_rate,
            "recorder_messages_per_s": round(rec_rate, 1),
            "limited_by": "replay" if rec_rate >= 0.95 * replay_rate else "recorder"}


def main() -> None:
    """Run the replay benchmarks and print JSON."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="short runs (smoke test)")
    args = parser.parse_args()
    # the probe runs in this process: it reads the discovery range from os.environ
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ.pop("ROS_STATIC_PEERS", None)
    duration, rates, n_rec = ((2.0, (1.0, 4.0, 16.0), 2000) if args.quick else
                              (10.0, (1.0, 2.0, 5.0, 10.0, 20.0, 50.0), 20000))
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        bag = tmp / "odom_1khz"
        size = make_bag(bag, 1000.0, duration)
        timing = []
        for rate in rates:
            r = replay_to_probe(bag, rate, 85, tmp, "--clock")
            r["messages_per_s"] = 1000.0 * rate
            r["keeps_up"] = r["end_median_ms"] <= KEEPS_UP_MS
            timing.append(r)
        fastest = {"without_clock": replay_to_probe(bag, 1e9, 86, tmp),
                   "with_clock": replay_to_probe(bag, 1e9, 86, tmp, "--clock")}
        for r in fastest.values():
            r.pop("rate")
        # the issue-13 target, in this run: the bare loop's rate, then the replay paced at
        # 0.9 of it (with /clock, as a user replays for nodes on sim time)
        bare = {"without_clock": bare_to_probe(bag, 88, tmp, False),
                "with_clock": bare_to_probe(bag, 88, tmp, True)}
        floor = bare["with_clock"]["messages_per_s"]
        paced = replay_to_probe(bag, 0.9 * floor / 1000.0, 88, tmp, "--clock")
        recorder = recorder_throughput(n_rec, 87, tmp)
    sustained = [r["messages_per_s"] for r in timing if r["keeps_up"]]
    report = {
        "machine": {"python": platform.python_version(), "cpus": os.cpu_count(),
                    "processor": platform.processor() or platform.machine()},
        "bag": {"type": ODOM, "bytes_per_message": size, "rate_hz": 1000.0,
                "duration_s": duration, "messages": int(duration * 1000) + 1},
        "timing": timing,
        "keeps_up_criterion": f"median lateness over the last 10 % <= {KEEPS_UP_MS} ms",
        "max_sustained_messages_per_s": max(sustained) if sustained else None,
        "as_fast_as_possible": fastest,
        "bare_publish_loop": bare,
        "as_fast_as_possible_over_bare": {
            k: round(fastest[k]["achieved_messages_per_s"] / bare[k]["messages_per_s"], 3)
            for k in bare},
        "target_paced_at_0_9_of_bare": {
            "bare_with_clock_messages_per_s": floor,
            "paced_messages_per_s": round(0.9 * floor, 1),
            "achieved_messages_per_s": paced["achieved_messages_per_s"],
            "lateness_ms": paced["lateness_ms"], "end_median_ms": paced["end_median_ms"],
            "received": paced["received"],
            "reported_falling_behind": paced["reported_falling_behind"],
            "met": paced["lateness_ms"]["median"] <= KEEPS_UP_MS
            and paced["end_median_ms"] <= KEEPS_UP_MS},
        "recorder": recorder,
    }
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
