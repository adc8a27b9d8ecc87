"""DDS benchmark of the nodes; prints one JSON document on stdout.

Throughputs are the median of three interleaved runs (this machine's DDS figures vary by
a factor of two from one minute to the next).

* ``echo_floor``: a trivial echo pair (``bench/dds_echo.py``: Odometry in, Wrench out, no
  maths) in two processes: round trips per second back to back, and the round-trip latency at
  100 Hz (median, p99). This is the floor of Python DDS round trips on this machine.
* ``lockstep``: ``usv_simulator`` (lockstep) + ``usv_controller`` (RBF-FTFOSMC, odometry
  trigger) + ``usv_trajectory``, no recorder: control steps per second, and the ratio to the
  echo floor.
* ``controller_latency_100hz``: odometry published at 100 Hz from this process to a
  ``usv_controller`` (odometry trigger) and its ``cmd_wrench`` back: latency median and p99,
  against the echo pair's at the same rate.

Each is measured with both executors the nodes can use (``$USV_EXECUTOR``: ``events``, the
default, and ``single_threaded``), the echo pair always with the same executor as the nodes.
Targets (docs/performance.md): lockstep >= 0.9 x the echo floor; controller latency median
<= 1.5 x the echo pair's.
Discovery is restricted to localhost and every part runs on its own ROS domain (95-99).
Run: ``make bench-dds`` or ``.venv/bin/python bench/bench_dds.py [--quick]``.
"""

from __future__ import annotations

import argparse
import json
import os
import re
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SCENARIO = ROOT / "config" / "scenarios" / "paper.yaml"


#: Executor of every node process of the current measurement (``$USV_EXECUTOR``).
_EXECUTOR = {"name": "events"}


def _env(domain: int, log_dir: Path) -> dict[str, str]:
    env = dict(os.environ)
    env.pop("ROS_STATIC_PEERS", None)
    env.update({"ROS_DOMAIN_ID": str(domain), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST",
                "ROS_LOG_DIR": str(log_dir), "PYTHONUNBUFFERED": "1",
                "USV_EXECUTOR": _EXECUTOR["name"]})
    return env


def _start(cmd: list[str], env: dict, log: Path) -> subprocess.Popen:
    return subprocess.Popen(cmd, env=env, cwd=ROOT, stdout=log.open("w"),
                            stderr=subprocess.STDOUT)


def _stop(procs: list[subprocess.Popen]) -> None:
    for p in procs:
        if p.poll() is None:
            p.send_signal(signal.SIGINT)
    for p in procs:
        try:
            p.wait(timeout=10)
        except subprocess.TimeoutExpired:
            p.kill()
            p.wait()


def _node(module: str, *args: str) -> list[str]:
    return [sys.executable, "-m", module, "--ros-args", "--params-file", str(SCENARIO), *args]


def echo_throughput(n: int, tmp: Path) -> float:
    """Back-to-back round trips per second of the echo pair."""
    env = _env(95, tmp)
    echo = _start([sys.executable, str(ROOT / "bench" / "dds_echo.py"), "echo"], env,
                  tmp / "echo.log")
    try:
        out = subprocess.run([sys.executable, str(ROOT / "bench" / "dds_echo.py"), "ping",
                              str(n)], env=env, capture_output=True, text=True, timeout=300,
                             check=True)
        return json.loads(out.stdout)["round_trips_per_s"]
    finally:
        _stop([echo])


def lockstep_steps_per_s(duration_s: float, tmp: Path) -> float:
    """Control steps per second of the lockstep simulator/controller pair."""
    env = _env(96, tmp)
    procs = [
        _start(_node("usv_control.nodes.trajectory", "-p", "start_at_now:=false"), env,
               tmp / "traj.log"),
        _start(_node("usv_control.nodes.controller", "-p", "trigger:=odometry"), env,
               tmp / "ctl.log"),
    ]
    try:
        sim = subprocess.run(_node("usv_control.nodes.simulator", "-p", "mode:=lockstep",
                                   "-p", "odom_rate_hz:=1000.0",
                                   "-p", f"stop_after_s:={duration_s!r}",
                                   "-p", "min_odom_subscribers:=1"),
                             env=env, cwd=ROOT, capture_output=True, text=True, timeout=600)
        found = re.search(r"([0-9.]+) steps/s", sim.stdout + sim.stderr)
        if sim.returncode != 0 or found is None:
            raise RuntimeError(f"lockstep run failed: {sim.stderr[-2000:]}")
        return float(found.group(1))
    finally:
        _stop(procs)


def latency_100hz(target: list[str] | None, domain: int, n: int, tmp: Path) -> dict:
    """Odometry -> wrench latency at 100 Hz against a node started from ``target``."""
    import rclpy
    from geometry_msgs.msg import Wrench
    from nav_msgs.msg import Odometry
    from nav_msgs.msg import Path as PathMsg
    from rclpy.context import Context
    from rclpy.executors import SingleThreadedExecutor

    sys.path.insert(0, str(ROOT))
    from usv_control.control.trajectories import Circle, sample_poses
    from usv_msgs_py.odometry import odometry_from_state
    from usv_msgs_py.path import path_from_reference
    from usv_msgs_py.qos import COMMAND_QOS, ODOMETRY_QOS, PATH_QOS

    env = _env(domain, tmp)
    proc = _start(target, env, tmp / f"latency{domain}.log")
    ctx = Context()
    rclpy.init(context=ctx, domain_id=domain)
    node = rclpy.create_node("bench_latency", context=ctx)
    ex = SingleThreadedExecutor(context=ctx)
    ex.add_node(node)
    sent: dict[int, float] = {}
    lat: list[float] = []

    def on_wrench(_msg: Wrench) -> None:
        t = time.perf_counter()
        if sent:
            k = max(sent)
            lat.append(t - sent.pop(k))
            sent.clear()

    pub = node.create_publisher(Odometry, "odom", ODOMETRY_QOS)
    path_pub = node.create_publisher(PathMsg, "reference_path", PATH_QOS)
    node.create_subscription(Wrench, "cmd_wrench", on_wrench, COMMAND_QOS)
    try:
        deadline = time.monotonic() + 30
        while pub.get_subscription_count() < 1 or node.count_publishers("cmd_wrench") < 1:
            ex.spin_once(timeout_sec=0.05)
            if time.monotonic() > deadline:
                raise RuntimeError("the node under test did not appear")
        now = node.get_clock().now().nanoseconds * 1e-9
        stamps, poses = sample_poses(Circle(), 0.0, 120.0, 0.05)
        path_pub.publish(path_from_reference(stamps + now - 1.0, poses, "odom"))
        t0 = time.perf_counter()
        warmup = 50
        for k in range(n + warmup):
            target_t = t0 + k * 0.01
            while time.perf_counter() < target_t:
                ex.spin_once(timeout_sec=max(0.0, target_t - time.perf_counter()))
            if k == warmup:
                lat.clear()
            stamp = node.get_clock().now().nanoseconds * 1e-9
            sent[k] = time.perf_counter()
            pub.publish(odometry_from_state(np.array([0.1, 0.1, 0.0]), np.zeros(3), stamp))
        end = time.perf_counter() + 0.2
        while time.perf_counter() < end:
            ex.spin_once(timeout_sec=0.01)
    finally:
        node.destroy_node()
        rclpy.try_shutdown(context=ctx)
        _stop([proc])
    us = np.asarray(lat) * 1e6
    return {"samples": int(us.size), "median_us": round(float(np.median(us)), 1),
            "p99_us": round(float(np.percentile(us, 99)), 1)}


def main() -> None:
    """Run the DDS benchmarks and print JSON."""
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--quick", action="store_true", help="short runs (smoke test)")
    args = parser.parse_args()
    # the latency probe runs in this process: it reads the discovery range from os.environ
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    os.environ.pop("ROS_STATIC_PEERS", None)
    n_echo, t_lock, n_lat = (1000, 1.0, 200) if args.quick else (5000, 10.0, 2000)
    repeats = 1 if args.quick else 3
    report: dict = {"executors": {}}
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        for name in ("events", "single_threaded"):  # the nodes' default first
            _EXECUTOR["name"] = name
            floors, locks = [], []
            for _ in range(repeats):  # interleaved, so both see the same machine load
                floors.append(echo_throughput(n_echo, tmp))
                locks.append(lockstep_steps_per_s(t_lock, tmp))
            floor, lockstep = float(np.median(floors)), float(np.median(locks))
            echo_lat = latency_100hz([sys.executable, str(ROOT / "bench" / "dds_echo.py"),
                                      "echo"], 97, n_lat, tmp)
            ctl_lat = latency_100hz(_node("usv_control.nodes.controller", "-p",
                                          "rate_hz:=100.0", "-p", "trigger:=odometry"), 98,
                                    n_lat, tmp)
            report["executors"][name] = {
                "echo_floor": {"round_trips_per_s": floor, "runs": floors,
                               "latency_100hz": echo_lat},
                "lockstep": {"controller": "rbf_ftfosmc", "simulated_s": t_lock,
                             "steps_per_s": lockstep, "runs": locks,
                             "ratio_to_echo_floor": round(lockstep / floor, 3),
                             "target_ratio": 0.9},
                "controller_latency_100hz": {
                    **ctl_lat, "echo_median_us": echo_lat["median_us"],
                    "ratio_to_echo": round(ctl_lat["median_us"] / echo_lat["median_us"], 2),
                    "target_ratio": 1.5},
            }
    events, single = (report["executors"][k]["lockstep"]["steps_per_s"]
                      for k in ("events", "single_threaded"))
    report["lockstep_events_over_single_threaded"] = round(events / single, 2)
    print(json.dumps(report, indent=2))


if __name__ == "__main__":
    main()
