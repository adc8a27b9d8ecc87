"""Helpers of the nodes that need no DDS: parameter-file checks, angle wrapping fast path."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from usv_control.nodes.common import _params_file_problem
from usv_sim.kinematics import wrap_angle


@pytest.mark.parametrize(("text", "problem"), [
    ("usv_controller:\n  ros__parameters:\n    rate_hz: 100.0\n", None),
    ("usv1:\n  usv_controller:\n    ros__parameters:\n      rate_hz: 100.0\n", None),
    ("/**:\n  ros__parameters:\n    use_sim_time: true\n", None),
    ("usv_controller:\n  rate_hz: 1.0\n", "layout"),
    ("usv_controller: [ros__parameters: {rate_hz: 1.0\n", "not valid YAML at line"),
    ("", "layout"),
])
def test_parameter_file_check(tmp_path: Path, text: str, problem: str | None) -> None:
    f = tmp_path / "p.yaml"
    f.write_text(text)
    found = _params_file_problem(["exe", "--ros-args", "--params-file", str(f)])
    if problem is None:
        assert found is None
    else:
        assert found is not None and problem in found and str(f) in found
    missing = _params_file_problem(["exe", "--params-file", str(tmp_path / "none.yaml")])
    assert missing is not None and "does not exist" in missing


def test_scalar_wrap_matches_the_array_path() -> None:
    rng = np.random.default_rng(3)
    angles = np.concatenate([rng.uniform(-50, 50, 2000), [math.pi, -math.pi, 0.0, 3 * math.pi,
                                                          -3 * math.pi, 1e-300, -1e-300]])
    vector = wrap_angle(angles)
    scalar = np.array([wrap_angle(float(a)) for a in angles])
    np.testing.assert_array_equal(scalar, vector)  # bit for bit
    assert ((scalar > -math.pi) & (scalar <= math.pi)).all()
    assert math.isnan(wrap_angle(math.nan)) and math.isnan(wrap_angle(math.inf))
    assert np.isnan(wrap_angle(np.array([math.nan, math.inf]))).all()


def test_heard_by_all_waits_for_every_servable_subscription():
    """The lockstep start gate: matched >= max(at_least, the graph's servable subscriptions)."""
    from types import SimpleNamespace as NS

    from rclpy.qos import DurabilityPolicy as D
    from rclpy.qos import ReliabilityPolicy as R

    from usv_control.nodes.common import heard_by_all

    def sub(durability=D.VOLATILE, reliability=R.RELIABLE):
        return NS(qos_profile=NS(durability=durability, reliability=reliability))

    def check(matched, graph, at_least=1, offered=(D.VOLATILE, R.RELIABLE)):
        pub = NS(topic_name="/cmd_wrench", get_subscription_count=lambda: matched,
                 qos_profile=NS(durability=offered[0], reliability=offered[1]))
        node = NS(get_subscriptions_info_by_topic=lambda topic: graph)
        return heard_by_all(node, pub, at_least)

    three = [sub(), sub(), sub()]
    assert check(3, three) and not check(2, three)          # the third not matched yet
    assert not check(2, three[:2], at_least=3)              # the simulator not even in the graph
    assert check(3, three[:2], at_least=3)
    assert not check(0, [])                                 # at least one, always
    # a transient-local reader of this volatile writer is never matched: not waited for
    assert check(2, three[:2] + [sub(durability=D.TRANSIENT_LOCAL)])
    # a reliable reader of a best-effort writer neither; a best-effort reader of a reliable
    # writer is served, so waited for
    best_effort = (D.VOLATILE, R.BEST_EFFORT)
    mixed = [sub(reliability=R.RELIABLE), sub(reliability=R.BEST_EFFORT)]
    assert check(1, mixed, offered=best_effort) and not check(0, mixed, offered=best_effort)
    assert not check(1, [sub(reliability=R.BEST_EFFORT)] * 2)
