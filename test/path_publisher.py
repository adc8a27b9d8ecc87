"""Helper process of test_path_intake_dds and bench/bench_path_dds.py: publishes paths.

Pre-serialized reference paths, on a schedule.

``python test/path_publisher.py POSES T0 GO_FILE``: builds two ``nav_msgs/Path`` variants of
``POSES`` poses (a figure eight over 120 s from ``T0 - 1`` s, the second moved 1 cm north) and
serializes them once; publishes the first (the path is transient local: the controller gets
it whenever it matches) and prints ``ready``. Then it waits for ``GO_FILE``, JSON
``{"m0": monotonic seconds, "schedule": [s, ...]}``, and publishes the variants in turn, as
raw bytes, at the ``time.monotonic()`` instants ``m0 + s`` (the monotonic clock is shared by
the processes of one machine). Publishing serialized bytes costs this process almost
nothing, so the machine's load is the same with and without path updates. Prints
``published N`` (the first path included) and exits after the last instant; SIGINT/SIGTERM
end it early.
"""

from __future__ import annotations

import json
import signal
import sys
import time


def intake_odometry(t0: float):
    """A still vessel's ``nav_msgs/Odometry`` near the paths' start, stamped ``t0`` [s]."""
    import numpy as np

    from usv_msgs_py.odometry import odometry_from_state

    return odometry_from_state(np.array([0.1, 0.1, 0.0]), np.zeros(3), t0)


def set_stamp(msg, ns: int) -> None:
    """Restamp ``msg`` with ``ns`` nanoseconds."""
    msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(ns, 1_000_000_000)


def stamp_ns(stamp) -> int:
    """A ``builtin_interfaces/Time`` in nanoseconds."""
    return stamp.sec * 1_000_000_000 + stamp.nanosec


def start_intake_stack(p, start, tmp_path, poses: int, t0: float, diagnostics_period_s: float):
    """The controller (config/realtime.yaml) and this helper, both up and matched.

    ``p`` and ``start``: the probe and the process starter of ``test/rostest.py``. Returns
    ``(controller, helper, commands, diagnostics, odom_pub, go_file)``: the probe records
    ``controller/command`` and ``/diagnostics`` and publishes ``odom``; the helper has
    published its first path and waits for ``go_file``.
    """
    from pathlib import Path as FilePath

    from diagnostic_msgs.msg import DiagnosticArray
    from geometry_msgs.msg import WrenchStamped
    from nav_msgs.msg import Odometry
    from rostest import REPO, node_command

    from usv_msgs_py.qos import ANALYSIS_QOS, DIAGNOSTICS_QOS, ODOMETRY_PUBLISHER_QOS

    ctl = start("controller", node_command(
        "usv_control.nodes.controller", "-p", f"diagnostics_period_s:={diagnostics_period_s}",
        params_file=REPO / "config" / "realtime.yaml"))
    commands = p.record(WrenchStamped, "controller/command", ANALYSIS_QOS)
    diags = p.record(DiagnosticArray, "/diagnostics", DIAGNOSTICS_QOS)
    odom_pub = p.node.create_publisher(Odometry, "odom", ODOMETRY_PUBLISHER_QOS)
    p.spin_until(lambda: odom_pub.get_subscription_count() > 0
                 and len(p.node.get_publishers_info_by_topic("/controller/command")) > 0,
                 30, "the controller", [ctl])
    go = FilePath(tmp_path) / "go.json"
    helper = start("path_publisher", [sys.executable, str(FilePath(__file__).resolve()),
                                      str(poses), str(t0), str(go)])
    p.spin_until(lambda: "ready" in helper.text(), 120, "the path publisher", [helper])
    assert f"ready {poses} poses" in helper.text(), helper.text()
    return ctl, helper, commands, diags, odom_pub, go


def main(argv: list[str]) -> int:
    from pathlib import Path as FilePath

    import numpy as np
    import rclpy
    from nav_msgs.msg import Path
    from rclpy.serialization import serialize_message

    from usv_control.control.trajectories import FigureEight, sample_poses
    from usv_msgs_py.path import path_from_reference
    from usv_msgs_py.qos import PATH_QOS

    poses, t0, go = int(argv[0]), float(argv[1]), FilePath(argv[2])
    stop = []
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.append(1))
    horizon = 120.0
    stamps, ned = sample_poses(FigureEight(), 0.0, horizon, horizon / (poses - 1))
    stamps, ned = stamps[:poses], ned[:poses]
    variants = [serialize_message(path_from_reference(stamps + t0 - 1.0, ned + shift))
                for shift in (np.zeros(3), np.array([0.01, 0.0, 0.0]))]
    rclpy.init(args=None, signal_handler_options=rclpy.signals.SignalHandlerOptions.NO)
    node = rclpy.create_node("test_path_publisher")
    pub = node.create_publisher(Path, "reference_path", PATH_QOS)
    pub.publish(variants[0])
    sent = 1
    print(f"ready {len(stamps)} poses, {len(variants[0])} bytes", flush=True)
    while not stop and not go.is_file():
        time.sleep(0.005)
    plan = {"m0": 0.0, "schedule": []} if stop else json.loads(go.read_text())
    m0 = plan["m0"]
    for s in plan["schedule"]:
        while not stop and time.monotonic() < m0 + s:
            time.sleep(min(0.005, max(0.0, m0 + s - time.monotonic())))
        if stop:
            break
        pub.publish(variants[sent % 2])
        sent += 1
    print(f"published {sent}", flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
