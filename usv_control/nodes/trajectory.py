"""``usv_trajectory``: publishes the reference as a time-stamped ``nav_msgs/Path``.

Each pose is stamped with the time at which it is desired (node clock: wall or sim time) and
the path is published reliable and transient-local, so a controller that starts later still
receives it. With ``republish_period_s > 0`` a new window ``[now - 1 s, now + horizon_s]`` is
published periodically (long missions); otherwise one path covers ``horizon_s`` from the
start time.
"""

from __future__ import annotations

import sys

from nav_msgs.msg import Path
from rclpy.node import Node

from usv_control.config.nodes import (
    TrajectoryConfig,
    TrajectoryNodeConfig,
    make_reference,
    split_build,
    trajectory_param_specs,
)
from usv_control.control.trajectories import sample_poses
from usv_control.nodes.common import ParameterSet, run_node
from usv_msgs_py.frames import FrameConvention
from usv_msgs_py.path import path_from_reference
from usv_msgs_py.qos import PATH_QOS

__all__ = ["TrajectoryNode", "main"]


class TrajectoryNode(Node):
    """Samples a core reference into ``reference_path``."""

    def __init__(self) -> None:
        super().__init__("usv_trajectory")
        params = ParameterSet(self, trajectory_param_specs())
        shape, node = split_build(params.values, (TrajectoryConfig, TrajectoryNodeConfig),
                                  tuple(trajectory_param_specs()[:1]), "usv_trajectory.")
        self.shape: TrajectoryConfig = shape
        self.config: TrajectoryNodeConfig = node
        self.reference = make_reference(shape)
        self._pub = self.create_publisher(Path, node.path_topic, PATH_QOS)
        now = self.get_clock().now().nanoseconds * 1e-9
        self.start = now if node.start_at_now else node.start_time_s
        self._publish(0.0)
        if node.republish_period_s > 0.0:
            self.create_timer(node.republish_period_s, self._on_timer)

    def _on_timer(self) -> None:
        now = self.get_clock().now().nanoseconds * 1e-9
        self._publish(max(0.0, now - self.start - 1.0))

    def _publish(self, t0: float) -> None:
        """Publish the reference over ``[t0, t0 + horizon]`` (times since the start)."""
        span = self.reference.duration if self.shape.shape == "waypoints" else None
        t1 = t0 + self.config.horizon_s if span is None else min(t0 + self.config.horizon_s,
                                                                 span)
        stamps, poses = sample_poses(self.reference, t0, t1, self.shape.path_period_s)
        msg = path_from_reference(stamps + self.start, poses, self.config.world_frame,
                                  convention=FrameConvention(self.config.frame_convention))
        self._pub.publish(msg)
        self.get_logger().info(
            f"{self.shape.shape} reference: {len(stamps)} poses for t in "
            f"[{stamps[0] + self.start:.2f}, {stamps[-1] + self.start:.2f}] s",
            once=self.config.republish_period_s > 0.0)


def main(argv: list[str] | None = None) -> int:
    """Entry point of ``usv_trajectory`` (``ros2 run usv_control usv_trajectory``)."""
    return run_node(TrajectoryNode, argv)


if __name__ == "__main__":
    sys.exit(main())
