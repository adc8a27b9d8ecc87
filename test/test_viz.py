"""The live view's pure parts: hull outline, marker, served topics, schema."""

from __future__ import annotations

import numpy as np
import pytest

from usv_control.viz.bridge import ros2msg_schema, served_topics
from usv_control.viz.hull import hull_outline


def _shoelace(p: np.ndarray) -> float:
    x, y = p[:, 0], p[:, 1]
    return 0.5 * float(np.sum(x[:-1] * y[1:] - x[1:] * y[:-1]))


def test_hull_outline_by_hand():
    L, B, f = 2.0, 0.5, 0.25
    p = hull_outline(L, B, bow_fraction=f, points_per_side=2001)
    assert np.allclose(p[0], p[-1]) and np.allclose(p[0], [L / 2, 0.0])
    assert p[:, 0].min() == -L / 2 and np.abs(p[:, 1]).max() == B / 2
    # area: parallel body B * (1 - f) L plus the parabolic bow 2/3 * B * f L
    assert _shoelace(p) == pytest.approx(B * (1 - f) * L + 2 / 3 * B * f * L, rel=1e-6)
    # counter-clockwise (positive area) and symmetric about the centreline
    assert _shoelace(p) > 0
    assert np.allclose(p[::-1] * [1, -1], p)


@pytest.mark.parametrize("args", [(0.0, 1.0), (1.0, -1.0), (float("nan"), 1.0),
                                  (1.0, 1.0, 0.0), (1.0, 1.0, 0.3, 1)])
def test_hull_outline_refuses_nonsense(args):
    with pytest.raises(ValueError):
        hull_outline(*args)


def test_hull_marker_at_the_odometry_pose():
    pytest.importorskip("visualization_msgs")
    from usv_msgs_py.marker import hull_marker
    from usv_msgs_py.odometry import odometry_from_state

    odom = odometry_from_state(np.array([3.0, -2.0, 0.4]), np.zeros(3), 12.5)
    outline = hull_outline(1.0, 0.2)
    m = hull_marker(odom, outline)
    assert m.type == m.LINE_STRIP and m.header.frame_id == "odom"
    assert (m.header.stamp.sec, m.header.stamp.nanosec) == (12, 500_000_000)
    # NED (north 3, east -2) is ENU (x = east -2, y = north 3); yaw = pi/2 - 0.4
    assert (m.pose.position.x, m.pose.position.y) == pytest.approx((-2.0, 3.0))
    assert 2 * np.arctan2(m.pose.orientation.z, m.pose.orientation.w) == \
        pytest.approx(np.pi / 2 - 0.4)
    assert [(q.x, q.y) for q in m.points] == [tuple(r) for r in outline]
    with pytest.raises(ValueError):
        hull_marker(odom, np.array([[0.0, np.nan], [1.0, 0.0]]))


def test_served_topics():
    known = {"nav_msgs/msg/Odometry", "rcl_interfaces/msg/Log"}
    graph = [("/odom", ["nav_msgs/msg/Odometry"]), ("/rosout", ["rcl_interfaces/msg/Log"]),
             ("/ns/_hidden", ["nav_msgs/msg/Odometry"]), ("/mine", ["my_pkg/msg/Thing"]),
             ("/two", ["nav_msgs/msg/Odometry", "rcl_interfaces/msg/Log"]),
             ("/usv1/odom", ["nav_msgs/msg/Odometry"])]
    served, refused = served_topics(graph, ".*", known)
    assert served == {"/odom": "nav_msgs/msg/Odometry", "/usv1/odom": "nav_msgs/msg/Odometry"}
    assert set(refused) == {"/mine", "/two"}
    served, _ = served_topics(graph, "/usv1/.*", known)
    assert served == {"/usv1/odom": "nav_msgs/msg/Odometry"}
    served, _ = served_topics(graph, "/rosout", known)  # named: served
    assert served == {"/rosout": "rcl_interfaces/msg/Log"}
    with pytest.raises(ValueError, match="topic_whitelist"):
        served_topics(graph, "(odom", known)


def test_ros2msg_schema_has_the_dependencies():
    text = ros2msg_schema("geometry_msgs/msg/WrenchStamped")
    assert text.splitlines()[:2] == ["std_msgs/Header header", "geometry_msgs/Wrench wrench"]
    assert "MSG: builtin_interfaces/Time" in text and "MSG: geometry_msgs/Vector3" in text
    with pytest.raises(KeyError):
        ros2msg_schema("my_pkg/msg/Nothing")
