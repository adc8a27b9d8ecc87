"""Trivial echo pair over DDS: the floor of Python round trips on this machine.

``python bench/dds_echo.py echo`` answers every ``odom`` (``nav_msgs/Odometry``) with a zero
``cmd_wrench`` (``geometry_msgs/Wrench``); ``python bench/dds_echo.py ping N`` sends ``N``
odometry messages, each only after the answer to the previous one arrived, and prints JSON
with the round trips per second. Same messages and QoS as the simulator/controller pair, no
maths. The caller sets ``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` and ``ROS_DOMAIN_ID``.
"""

from __future__ import annotations

import json
import sys
import time

import rclpy
from geometry_msgs.msg import Wrench
from nav_msgs.msg import Odometry
from rclpy.node import Node

sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parents[1]))
from usv_control.nodes.common import make_executor  # noqa: E402
from usv_msgs_py.qos import COMMAND_QOS, ODOMETRY_QOS  # noqa: E402


class Echo(Node):
    """Answers each odometry message with a wrench."""

    def __init__(self) -> None:
        super().__init__("dds_echo")
        self._pub = self.create_publisher(Wrench, "cmd_wrench", COMMAND_QOS)
        self.create_subscription(Odometry, "odom", lambda _m: self._pub.publish(Wrench()),
                                 ODOMETRY_QOS)


class Ping(Node):
    """Sends odometry, waits for the wrench, repeats."""

    def __init__(self, n: int) -> None:
        super().__init__("dds_ping")
        self.n, self.sent, self.received = n, 0, 0
        self._pub = self.create_publisher(Odometry, "odom", ODOMETRY_QOS)
        self.create_subscription(Wrench, "cmd_wrench", self._on_wrench, COMMAND_QOS)
        self.t_first = None

    def send(self) -> None:
        """Publish the next odometry message."""
        msg = Odometry()
        msg.header.stamp.sec = self.sent
        self._pub.publish(msg)
        self.sent += 1

    def _on_wrench(self, _msg: Wrench) -> None:
        self.received += 1
        if self.received == 1:
            self.t_first = time.perf_counter()
        if self.sent < self.n:
            self.send()


def main() -> int:
    """``echo`` or ``ping N``."""
    rclpy.init()
    role = sys.argv[1]
    node = Echo() if role == "echo" else Ping(int(sys.argv[2]))
    ex = make_executor()  # as the nodes use ($USV_EXECUTOR)
    ex.add_node(node)
    try:
        if role == "echo":
            while rclpy.ok():  # as run_node spins (EventsExecutor.spin() never returns)
                ex.spin_once(timeout_sec=0.1)
            return 0
        deadline = time.monotonic() + 30.0
        while node.count_subscribers("odom") < 1 or node.count_publishers("cmd_wrench") < 1:
            ex.spin_once(timeout_sec=0.05)
            if time.monotonic() > deadline:
                raise SystemExit("ping: the echo node did not appear")
        while node.received == 0:  # until the first answer (matching may lag discovery)
            node.send()
            ex.spin_once(timeout_sec=0.1)
        node.sent = 1
        while node.received < node.n:
            ex.spin_once(timeout_sec=1.0)
        wall = time.perf_counter() - node.t_first
        print(json.dumps({"round_trips": node.n - 1, "wall_s": round(wall, 3),
                          "round_trips_per_s": round((node.n - 1) / wall, 1)}))
        return 0
    except (KeyboardInterrupt, rclpy.executors.ExternalShutdownException):
        return 0
    finally:
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == "__main__":
    sys.exit(main())
