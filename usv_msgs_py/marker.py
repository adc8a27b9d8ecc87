"""``visualization_msgs/Marker`` of a hull outline at a vessel's pose (the live view's ship).

The marker is a ``LINE_STRIP`` in the odometry's world frame and stamp, posed at the
odometry's pose; its points are the body-frame outline (z = 0), so a viewer draws the hull to
scale where the vessel is, whatever the frame convention of the stack (the outline is
symmetric). Needs ``visualization_msgs``.
"""

from __future__ import annotations

import numpy as np
from geometry_msgs.msg import Point
from nav_msgs.msg import Odometry
from visualization_msgs.msg import Marker

__all__ = ["hull_marker"]


def hull_marker(odometry: Odometry, outline: np.ndarray, *, namespace: str = "hull",
                marker_id: int = 0, line_width_m: float = 0.02,
                rgba: tuple[float, float, float, float] = (1.0, 0.55, 0.0, 1.0)) -> Marker:
    """The outline as a ``LINE_STRIP`` at the pose of ``odometry``.

    Args:
        odometry: The vessel's state; its header (stamp, world frame) and pose are copied.
        outline: ``(n, 2)`` body-frame points [m] (see :func:`usv_control.viz.hull.hull_outline`).
        namespace: ``Marker.ns``.
        marker_id: ``Marker.id`` (one per vessel in a namespace).
        line_width_m: Line width [m] (``scale.x``).
        rgba: Colour, each in [0, 1].

    Returns:
        The marker (``ADD``, no lifetime: each new one replaces the last).
    """
    pts = np.asarray(outline, dtype=float)
    if pts.ndim != 2 or pts.shape[1] != 2 or len(pts) < 2 or not np.all(np.isfinite(pts)):
        raise ValueError(f"outline must be finite (n >= 2, 2) points, got shape {pts.shape}")
    m = Marker()
    m.header = odometry.header
    m.ns = namespace
    m.id = int(marker_id)
    m.type = Marker.LINE_STRIP
    m.action = Marker.ADD
    m.pose = odometry.pose.pose
    m.scale.x = float(line_width_m)
    m.color.r, m.color.g, m.color.b, m.color.a = (float(c) for c in rgba)
    m.frame_locked = False
    m.points = [Point(x=float(x), y=float(y), z=0.0) for x, y in pts]
    return m
