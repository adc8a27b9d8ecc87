"""Helper process of test_path_intake_dds: publishes pre-serialized reference paths on a schedule.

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
