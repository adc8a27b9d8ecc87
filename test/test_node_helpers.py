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
